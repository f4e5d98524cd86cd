//! Print the per-object accuracy table (Markdown) on an image set in the `objects.json` format.
//! Usage: `cargo run -p polygon --release --example accuracy [DIR]` (default `../shared/objects`
//! from the workspace root).

use polygon::{Polygonizer, dataset, metrics};
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or(root.join("../shared/objects"));
    let set = dataset::load(&dir)?;
    println!("| object | vertices | area mm² (truth) | IoU | Hausdorff mm |");
    println!("|---|---:|---:|---:|---:|");
    for gt in &set {
        let p = Polygonizer::new(shared::PolygonSection::default(), gt.homography)?;
        let img = camera::read_image(&gt.image)?;
        match p.polygonize_mat(&img) {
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
    }
    Ok(())
}
