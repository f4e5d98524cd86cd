//! The polygonization actor as a process: opens the `[camera]` source of the cell
//! configuration, loads the calibration it names (`camera.calibration`), and prints one JSON
//! line per frame: `{"seq", "source", "outline_mm", "area_mm2", "pixels"}`, or
//! `{"seq", "source", "error"}` when the frame gives no outline (empty table, blank or
//! saturated image, object cut by the border).
//!
//! Usage: `polygon [CELL.toml] [--frames N]` (defaults: `config/cell.toml`, all frames of a
//! finite source, 10 of a device).

use anyhow::{Context, Result};
use polygon::{CameraFile, Polygonizer};
use std::path::{Path, PathBuf};

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("polygon: error: {e:#}");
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
    let h = CameraFile::load(Path::new(&cfg.camera.calibration))?.homography()?;
    let p = Polygonizer::new(cfg.polygon, h)?;
    let limit = frames.unwrap_or(if cfg.camera.source == shared::CameraKind::Device {
        10
    } else {
        u64::MAX
    });
    let mut src = camera::open(&cfg.camera)?;
    let mut n = 0;
    while n < limit {
        let Some(f) = src.next_frame()? else { break };
        let mut line = match p.polygonize_mat(&f.image) {
            Ok(o) => o.to_json(None)?,
            Err(e) => serde_json::json!({ "error": e.to_string() }),
        };
        line["seq"] = f.seq.into();
        line["source"] = f.source.clone().into();
        println!("{line}");
        n += 1;
    }
    eprintln!("polygon: {n} frame(s) from {}", src.name());
    Ok(())
}
