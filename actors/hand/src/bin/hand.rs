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

const USAGE: &str = "usage: hand --config CELL.toml";

/// The config path from the arguments (without the program name); `None`: `--help`.
fn parse(args: &[String]) -> anyhow::Result<Option<PathBuf>> {
    Ok(match args.iter().map(String::as_str).collect::<Vec<_>>()[..] {
        ["--config", p] => Some(PathBuf::from(p)),
        ["--help" | "-h"] => None,
        [] => anyhow::bail!("--config CELL.toml is required ({USAGE})"),
        ["--config"] => anyhow::bail!("--config needs a file ({USAGE})"),
        _ => anyhow::bail!("unexpected arguments {args:?} ({USAGE})"),
    })
}

fn run() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(config) = parse(&args)? else {
        println!("{USAGE}: open the hand's port, identify its firmware and print the encoder and buttons");
        return Ok(());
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

#[cfg(test)]
mod tests {
    use super::*;

    fn args(a: &[&str]) -> Vec<String> {
        a.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn the_config_is_required_and_anything_else_refused_with_the_usage() {
        assert_eq!(
            parse(&args(&["--config", "c.toml"])).unwrap(),
            Some(PathBuf::from("c.toml"))
        );
        assert_eq!(parse(&args(&["--help"])).unwrap(), None);
        assert_eq!(parse(&args(&["-h"])).unwrap(), None);
        for (bad, says) in [
            (&[][..], "--config CELL.toml is required"),
            (&["--config"][..], "--config needs a file"),
            (&["--config", "a", "b"][..], "unexpected arguments"),
            (&["c.toml"][..], "unexpected arguments"),
            (&["--port", "/dev/ttyUSB0"][..], "unexpected arguments"),
        ] {
            let e = parse(&args(bad)).unwrap_err().to_string();
            assert!(e.contains(says) && e.contains(USAGE), "{bad:?}: {e}");
        }
    }
}
