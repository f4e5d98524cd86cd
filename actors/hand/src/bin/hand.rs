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
    const USAGE: &str = "usage: hand --config CELL.toml";
    let args: Vec<String> = std::env::args().skip(1).collect();
    let config = match args.iter().map(String::as_str).collect::<Vec<_>>()[..] {
        ["--config", p] => PathBuf::from(p),
        ["--help" | "-h"] => {
            println!("{USAGE}: open the hand's port, identify its firmware and print the encoder and buttons");
            return Ok(());
        }
        [] => anyhow::bail!("--config CELL.toml is required ({USAGE})"),
        ["--config"] => anyhow::bail!("--config needs a file ({USAGE})"),
        _ => anyhow::bail!("unexpected arguments {args:?} ({USAGE})"),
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
