//! `cellctl polygon`: the object outline on the table from one top-down image (report §V-A).

use anyhow::{Context, Result, bail};
use clap::Args as ClapArgs;
use polygon::{CameraFile, Homography, Polygonizer};
use shared::HandFile;
use std::path::PathBuf;

/// Extract the object's outline (table mm) from IMAGE, and its C-space outline for the hand's
/// fingertip radius.
#[derive(ClapArgs)]
#[command(
    after_help = "Example:\n  cellctl polygon config/objects/011_banana.png --camera config/objects/011_banana.camera.toml --hand config/hand.toml --svg banana.svg"
)]
pub struct Args {
    /// The image: one object lying on the table, seen from above (PNG; a JPEG is read with a
    /// warning: its compression costs the outline its accuracy, docs/vision.md "Camera formats").
    image: PathBuf,
    /// Camera calibration TOML (`homography_px_to_table_mm`, written by `cellctl calibrate`).
    #[arg(long, default_value = "config/camera.toml", conflicts_with = "homography")]
    camera: PathBuf,
    /// The pixel → table-mm homography inline, nine numbers row-major: 'h11,h12,...,h33'.
    #[arg(long, allow_hyphen_values = true)]
    homography: Option<String>,
    /// The hand (config/hand.toml): its fingertip_radius_mm gives `cspace_outline_mm`.
    #[arg(long)]
    hand: Option<PathBuf>,
    /// Douglas–Peucker tolerance on the table, mm (default: [polygon] tolerance_mm).
    #[arg(long, allow_hyphen_values = true)]
    tolerance_mm: Option<f64>,
    /// Cell configuration ([polygon]); embedded defaults when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print one JSON object {"outline_mm", "cspace_outline_mm", "area_mm2", "pixels"}.
    #[arg(long)]
    json: bool,
    /// Write the image with the outline (red) and C-space outline (cyan) over it to this SVG.
    #[arg(long)]
    svg: Option<PathBuf>,
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let cell = super::load_cell_config(args.config.as_deref())?;
    let mut cfg = cell.polygon;
    if let Some(t) = args.tolerance_mm {
        if !(t.is_finite() && t > 0.0) {
            bail!("--tolerance-mm {t}: must be a positive number of millimetres");
        }
        cfg.tolerance_mm = t;
    }
    let polygonizer = match &args.homography {
        Some(text) => Polygonizer::new(cfg, Homography::parse(text).context("--homography")?)?,
        None => Polygonizer::for_camera(cfg, &CameraFile::load(&args.camera)?)?,
    };
    let h = *polygonizer.homography();
    let radius = match &args.hand {
        Some(p) => Some(
            HandFile::load(p)?
                .fingertip_radius()
                .with_context(|| format!("{}", p.display()))?,
        ),
        None => None,
    };
    let img = camera::read_image(&args.image)?;
    let name = args.image.display().to_string();
    if let Some(w) = camera::lossy_warning(&name) {
        eprintln!("{w}");
    }
    let out = polygonizer.polygonize_mat(&img).with_context(|| name.clone())?;
    let json = out.to_json(radius).with_context(|| name.clone())?;
    if let Some(path) = &args.svg {
        let inv = h.inverse();
        let cspace_px: Vec<[f64; 2]> = json["cspace_outline_mm"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|p| Some(inv.apply(p[0].as_f64()?, p[1].as_f64()?)))
                    .collect()
            })
            .unwrap_or_default();
        let mut rings: Vec<(&[[f64; 2]], &str)> = vec![(&out.outline_px, "red")];
        if !cspace_px.is_empty() {
            rings.push((&cspace_px, "cyan"));
        }
        let caption = format!("{name}: {} vertices, {:.0} mm²", out.outline_mm.len(), out.area_mm2);
        let svg = polygon::svg::overlay(&img, &rings, &caption)?;
        std::fs::write(path, svg).with_context(|| format!("{}", path.display()))?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&json)?);
        return Ok(());
    }
    let choice = if out.candidates > 1 {
        let c = out.blob.centroid_mm;
        let d = (c[0] - cfg.pickup_centre_mm[0]).hypot(c[1] - cfg.pickup_centre_mm[1]);
        if d <= cfg.pickup_radius_mm {
            format!(
                " (the largest of {} candidate blobs in the pick-up zone)",
                out.candidates
            )
        } else {
            format!(
                " (of {} candidate blobs none lies in the pick-up zone: the nearest, {d:.0} mm from its centre)",
                out.candidates
            )
        }
    } else {
        String::new()
    };
    println!(
        "{name}: {} vertices, {:.0} mm², {} pixels{choice}",
        out.outline_mm.len(),
        out.area_mm2,
        out.pixels
    );
    for p in &out.outline_mm {
        println!("  {:9.2} {:9.2}", p[0], p[1]);
    }
    if let Some(c) = json["cspace_outline_mm"].as_array() {
        println!(
            "C-space outline (fingertip radius {:.2} mm): {} vertices",
            radius.unwrap_or(0.0),
            c.len()
        );
    }
    Ok(())
}
