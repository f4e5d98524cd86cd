//! `cellctl calibrate`: the camera's pixel → table homography from chessboard images.

use anyhow::{Context, Result, bail};
use camera::FrameSource;
use clap::Args as ClapArgs;
use polygon::calibrate::{Board, detect_corners, fit};
use std::path::PathBuf;

/// Calibrate the camera to the table from images of a chessboard lying on it (unmoved).
#[derive(ClapArgs)]
#[command(
    after_help = "Example:\n  cellctl calibrate --images calib/ --board 9x6 --square-mm 25 --out config/camera.toml"
)]
pub struct Args {
    /// Directory of board images (every image file in it, in name order).
    #[arg(long)]
    images: PathBuf,
    /// Inner corners of the board, COLSxROWS (a board of 10x7 squares has 9x6).
    #[arg(long)]
    board: String,
    /// Side of one square, mm.
    #[arg(long, allow_hyphen_values = true)]
    square_mm: f64,
    /// Where to write the camera TOML.
    #[arg(long, default_value = "config/camera.toml")]
    out: PathBuf,
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let board = Board::parse(&args.board, args.square_mm)?;
    let mut src = camera::DirectorySource::open(&args.images, false)?;
    let mut sets = Vec::new();
    let mut size: Option<[u32; 2]> = None;
    while let Some(f) = src.next_frame()? {
        let s = [f.width() as u32, f.height() as u32];
        match size {
            None => size = Some(s),
            Some(first) if first != s => bail!(
                "{}: {}x{} pixels, but the first image is {}x{}: all images must come from the same camera setting",
                f.source,
                s[0],
                s[1],
                first[0],
                first[1]
            ),
            _ => {}
        }
        sets.push(detect_corners(&f.image, &board, &f.source)?);
        eprintln!("{}: {} corners", f.source, board.cols * board.rows);
    }
    let size = size.context("no images")?;
    let cal = fit(&sets, &board, size)?;
    let text = cal.to_camera_file(&format!(
        "cellctl calibrate: {} image(s) of {}, {} x {} inner corners, {} mm squares",
        cal.images,
        args.images.display(),
        board.cols,
        board.rows,
        board.square_mm
    ));
    std::fs::write(&args.out, text.to_toml()).with_context(|| format!("{}", args.out.display()))?;
    println!(
        "wrote {}: {} image(s), reprojection error RMS {:.3} mm, max {:.3} mm",
        args.out.display(),
        cal.images,
        cal.rms_error_mm,
        cal.max_error_mm
    );
    Ok(())
}
