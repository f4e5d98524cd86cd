//! Image sets with ground truth in the format of `objects.json` (the shared YCB renderings and
//! the bundled copy in `config/objects/`): per image a file name, `homography_px_to_table_mm`
//! (3x3 rows) and `outline_m` (outer ring, metres, counter-clockwise).

use crate::{Homography, PolygonError};
use std::path::{Path, PathBuf};

/// One image with its ground truth.
#[derive(Debug, Clone)]
pub struct GroundTruth {
    /// Image path.
    pub image: PathBuf,
    /// Short name (file stem).
    pub name: String,
    /// Pixels → table mm.
    pub homography: Homography,
    /// Ground-truth outer ring, table mm.
    pub outline_mm: Vec<[f64; 2]>,
    /// The object's height (`object_height_m`), mm, when the entry has it.
    pub object_height_mm: Option<f64>,
}

/// Read `dir/objects.json`.
pub fn load(dir: &Path) -> Result<Vec<GroundTruth>, PolygonError> {
    let path = dir.join("objects.json");
    let err = |message: String| PolygonError::File {
        path: path.display().to_string(),
        message,
    };
    let text = std::fs::read_to_string(&path).map_err(|e| err(e.to_string()))?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
    let images = v["images"].as_array().ok_or_else(|| err("no `images` array".into()))?;
    images
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let field = |k: &str| err(format!("images[{i}].{k} missing or malformed"));
            let file = e["file"].as_str().ok_or_else(|| field("file"))?;
            let rows: [[f64; 3]; 3] = serde_json::from_value(e["homography_px_to_table_mm"].clone())
                .map_err(|_| field("homography_px_to_table_mm"))?;
            let ring: Vec<[f64; 2]> = serde_json::from_value(e["outline_m"].clone()).map_err(|_| field("outline_m"))?;
            Ok(GroundTruth {
                image: dir.join(file),
                name: file.trim_end_matches(".png").to_string(),
                homography: Homography::from_rows(rows).map_err(|e| err(format!("images[{i}]: {e}")))?,
                outline_mm: ring.iter().map(|p| [p[0] * 1000.0, p[1] * 1000.0]).collect(),
                object_height_mm: e["object_height_m"].as_f64().map(|h| h * 1000.0),
            })
        })
        .collect()
}
