//! The queue of objects: every image of a directory in the format of the shared YCB
//! renderings (`objects.json` with per image `file` and `homography_px_to_table_mm`),
//! polygonized as the cell does it ([`polygon::Polygonizer`]); the ground-truth outline of
//! `objects.json` is not used.

use crate::Job;
use polygon::{PolygonError, Polygonizer};
use shared::PolygonSection;
use std::path::Path;

/// The jobs of `dir`, in `objects.json` order; an image that cannot be polygonized is a
/// job with the error (the comparison lists it as skipped). Err: `objects.json` unusable.
pub fn load_objects(dir: &Path, cfg: &PolygonSection) -> Result<Vec<Job>, PolygonError> {
    let truth = polygon::dataset::load(dir)?;
    Ok(truth
        .into_iter()
        .map(|gt| {
            let outline = camera::read_image(&gt.image)
                .map_err(|e| e.to_string())
                .and_then(|img| {
                    Polygonizer::new(*cfg, gt.homography)
                        .and_then(|p| p.polygonize_mat(&img))
                        .map(|o| o.outline_mm)
                        .map_err(|e| format!("{}: {e}", gt.image.display()))
                });
            Job { name: gt.name, outline }
        })
        .collect())
}
