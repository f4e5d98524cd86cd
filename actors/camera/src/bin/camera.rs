//! The camera actor as a process: opens the `[camera]` source of the cell configuration and
//! reports each frame (sequence number, timestamp, source, size) on standard output.
//!
//! Usage: `camera [CELL.toml] [--frames N]` (defaults: `config/cell.toml`, all frames of a
//! finite source, 10 of a device).

use anyhow::{Context, Result};
use std::path::PathBuf;

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("camera: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run() -> Result<()> {
    let mut cfg_path = PathBuf::from("config/cell.toml");
    let mut frames: Option<u64> = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--frames" {
            frames = Some(args.next().context("--frames needs a number")?.parse()?);
        } else {
            cfg_path = PathBuf::from(a);
        }
    }
    let cfg = shared::CellConfig::load(&cfg_path)?;
    let limit = frames.unwrap_or(if cfg.camera.source == shared::CameraKind::Device {
        10
    } else {
        u64::MAX
    });
    let mut src = camera::open(&cfg.camera)?;
    let mut n = 0;
    while n < limit {
        let Some(f) = src.next_frame()? else { break };
        println!(
            "{} seq={} t_ms={} {}x{}",
            f.source,
            f.seq,
            f.timestamp_ms(),
            f.width(),
            f.height()
        );
        n += 1;
    }
    eprintln!("camera: {n} frame(s) from {}", src.name());
    Ok(())
}
