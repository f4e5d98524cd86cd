//! The polygonization actor as a process: opens the `[camera]` source of the cell
//! configuration, loads the calibration it names (`camera.calibration`), and prints one JSON
//! line per frame: `{"seq", "source", "outline_mm", "area_mm2", "pixels"}`, or
//! `{"seq", "source", "error"}` when the frame gives no outline (empty table, blank or
//! saturated image, object cut by the border).
//!
//! Usage: `polygon [CELL.toml] [--frames N]` (defaults: `config/cell.toml`, all frames of a
//! finite source, 10 of a device).

use anyhow::Result;
use polygon::{CameraFile, Polygonizer};

fn main() -> std::process::ExitCode {
    cell_bus::actor::exit_code("polygon", run())
}

fn run() -> Result<()> {
    let Some(args) = camera::cli::FrameArgs::parse(
        "polygon",
        "polygonizes each frame of the [camera] source with the [polygon] settings and the calibration file \
         [camera] calibration names; prints one JSON line per frame",
        std::env::args().skip(1),
    )?
    else {
        return Ok(());
    };
    let cfg = shared::CellConfig::load(&args.config)?;
    let p = Polygonizer::for_camera(cfg.polygon, &CameraFile::load(&cfg.camera.calibration)?)?;
    let limit = args.limit(&cfg.camera);
    let mut src = camera::open(&cfg.camera)?;
    if let Some(w) = src.lossy_warning() {
        eprintln!("polygon: {w}");
    }
    let (mut n, mut warned) = (0, false);
    while n < limit {
        let Some(f) = src.next_frame()? else { break };
        // Once, at the first lossy file (a directory may mix PNG and JPEG files).
        if !warned && let Some(w) = camera::lossy_warning(&f.source) {
            eprintln!("polygon: {w}");
            warned = true;
        }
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
