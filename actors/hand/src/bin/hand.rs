//! The hand actor's process. Until the cell wires it to the journal and the bus, it opens
//! the configured port, identifies the firmware, says whether the boot id is the persisted
//! one, settles a turn left in flight by the previous run (from the firmware's memory,
//! nothing moves), and prints the encoder and buttons.
//!
//! Usage: `hand --config config/cell.toml`

use anyhow::Context;
use hand::{Driver, DriverConfig, FileMemory};
use shared::{CellConfig, HandFile};
use std::path::PathBuf;

fn main() -> std::process::ExitCode {
    cell_bus::actor::exit_code("hand", run())
}

fn run() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let config = match (args.next().as_deref(), args.next()) {
        (Some("--config"), Some(p)) => PathBuf::from(p),
        _ => anyhow::bail!("usage: hand --config config/cell.toml"),
    };
    let cfg = CellConfig::load(&config)?;
    let spec = HandFile::load(&cfg.hand.hand_file)?.to_spec()?;
    let memory = FileMemory::new(&cfg.hand.memory_file);
    let mut drv = Driver::open(DriverConfig::from_section(&cfg.hand), spec, memory)
        .with_context(|| format!("opening the hand on {}", cfg.hand.port))?;
    let id = drv.identity().cloned().context("no identity")?;
    println!(
        "firmware {} boot {:08x} ({}), {} steps/mm, {} counts/mm, watchdog {} ms",
        id.firmware,
        id.boot_id,
        if drv.boot_matched() {
            "same boot as persisted"
        } else {
            "new boot: configuration unknown"
        },
        id.steps_per_mm,
        id.counts_per_mm,
        id.watchdog_ms
    );
    if let Some((seq, answer)) = drv.pending_outcome()? {
        println!("the turn in flight when the host last stopped (seq {seq}) ended: {answer:?}");
    }
    let enc = drv.read_encoder()?;
    let (lo, hi) = drv.read_buttons()?;
    println!("encoder {enc} counts; buttons lo {lo:#06b} hi {hi:#06b}");
    Ok(())
}
