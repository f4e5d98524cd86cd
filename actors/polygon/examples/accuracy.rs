//! Print the per-object accuracy table (Markdown) on an image set in the `objects.json` format.
//! Usage: `cargo run -p polygon --release --example accuracy [DIR]` (default `../shared/objects`
//! from the workspace root).

mod common;

use polygon::{Polygonizer, metrics};
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let set = common::image_set_from_args()?;
    println!("| object | vertices | area mm² (truth) | IoU | Hausdorff mm |");
    println!("|---|---:|---:|---:|---:|");
    for gt in &set {
        let p = Polygonizer::new(shared::PolygonSection::default(), gt.homography)?;
        let img = camera::read_image(&gt.image)?;
        let out = p.polygonize_mat(&img);
        match &out {
            Ok(o) => println!(
                "| {} | {} | {:.0} ({:.0}) | {:.4} | {:.2} |",
                gt.name,
                o.outline_mm.len(),
                o.area_mm2,
                polygon::geometry::signed_area(&gt.outline_mm).abs(),
                metrics::iou(&o.outline_mm, &gt.outline_mm),
                metrics::hausdorff(&o.outline_mm, &gt.outline_mm)
            ),
            Err(e) => println!("| {} | error: {e} | | | |", gt.name),
        }
        let Ok(o) = out else { continue };
        if let Some(d) = std::env::var_os("DUMP") {
            let path = PathBuf::from(d).join(format!("{}.json", gt.name));
            std::fs::write(path, serde_json::to_string(&o.outline_px)?)?;
        }
        if std::env::var_os("WORST").is_some() {
            let far = |a: &[[f64; 2]], b: &[[f64; 2]]| {
                a.iter()
                    .map(|q| (metrics::directed_hausdorff(&[*q, *q, *q], b, 1.0), *q))
                    .fold((0.0, [0.0, 0.0]), |m, x| if x.0 > m.0 { x } else { m })
            };
            let (d1, q1) = far(&o.outline_mm, &gt.outline_mm);
            let (d2, q2) = far(&gt.outline_mm, &o.outline_mm);
            let inv = gt.homography.inverse();
            println!(
                "   worst extracted vertex {d1:.2} mm at px {:?}; worst truth vertex {d2:.2} mm at px {:?}",
                inv.apply(q1[0], q1[1]),
                inv.apply(q2[0], q2[1])
            );
        }
    }
    Ok(())
}
