//! The camera actor as a process: opens the `[camera]` source of the cell configuration and
//! reports each frame (sequence number, timestamp, source, size) on standard output.
//!
//! Usage: `camera [CELL.toml] [--frames N]` (defaults: `config/cell.toml`, all frames of a
//! finite source, 10 of a device).

use anyhow::Result;

fn main() -> std::process::ExitCode {
    cell_bus::actor::exit_code("camera", run())
}

fn run() -> Result<()> {
    let Some(args) = camera::cli::FrameArgs::parse(
        "camera",
        "prints one line per frame of the [camera] source (source, seq, timestamp, size)",
        std::env::args().skip(1),
    )?
    else {
        return Ok(());
    };
    let cfg = shared::CellConfig::load(&args.config)?;
    let limit = args.limit(&cfg.camera);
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
