//! Choice of the object among the blobs of the coarse mask.
//!
//! Connected components (8-connected) of the mask are measured in table mm² through the
//! homography's local area scale. A blob smaller than `min_blob_mm2` is a speck and is never
//! the object. Of the others, **the largest blob whose centroid lies in the pick-up zone** (a
//! disc in table mm, `[polygon] pickup_centre_mm, pickup_radius_mm`) is the object; if none lies
//! in the zone, the one whose centroid is nearest to it. If the chosen blob touches the image
//! border the object is cut and the result is [`PolygonError::CutByBorder`] (never a partial
//! outline). A blob touching the border is not silently skipped in favour of a smaller one.

use crate::error::cv;
use crate::image::mask_to_mat;
use crate::{Homography, PolygonError};
use opencv::core::Mat;
use opencv::imgproc;
use opencv::prelude::*;
use shared::PolygonSection;

/// One connected component.
#[derive(Debug, Clone, PartialEq)]
pub struct Blob {
    /// Label in the label image.
    pub label: i32,
    /// Area in pixels.
    pub area_px: i32,
    /// Approximate area on the table, mm².
    pub area_mm2: f64,
    /// Centroid on the table, mm.
    pub centroid_mm: [f64; 2],
    /// Bounding box `[x, y, w, h]`, pixels.
    pub bbox: [i32; 4],
    /// Which image edge it touches, if any.
    pub touches: Option<&'static str>,
}

/// The chosen blob as a 0/255 mask, and all non-speck candidates.
pub fn choose(
    mask: &[u8],
    width: usize,
    height: usize,
    h: &Homography,
    cfg: &PolygonSection,
) -> Result<(Vec<u8>, Blob, Vec<Blob>), PolygonError> {
    let m = mask_to_mat(mask, width, height)?;
    let (mut labels, mut stats, mut centroids) = (Mat::default(), Mat::default(), Mat::default());
    let n =
        imgproc::connected_components_with_stats(&m, &mut labels, &mut stats, &mut centroids, 8, opencv::core::CV_32S)
            .map_err(cv("connected components"))?;
    let mut blobs = Vec::new();
    let mut largest = 0.0f64;
    for l in 1..n {
        let s = |k: i32| stats.at_2d::<i32>(l, k).copied().map_err(cv("component stats"));
        let (x, y, w, hh, a) = (
            s(imgproc::CC_STAT_LEFT)?,
            s(imgproc::CC_STAT_TOP)?,
            s(imgproc::CC_STAT_WIDTH)?,
            s(imgproc::CC_STAT_HEIGHT)?,
            s(imgproc::CC_STAT_AREA)?,
        );
        let cu = *centroids.at_2d::<f64>(l, 0).map_err(cv("centroid"))?;
        let cv_ = *centroids.at_2d::<f64>(l, 1).map_err(cv("centroid"))?;
        let area_mm2 = a as f64 * h.mm2_per_px(cu, cv_);
        largest = largest.max(area_mm2);
        if area_mm2 < cfg.min_blob_mm2 {
            continue;
        }
        let touches = if x == 0 {
            Some("left")
        } else if y == 0 {
            Some("top")
        } else if x + w >= width as i32 {
            Some("right")
        } else if y + hh >= height as i32 {
            Some("bottom")
        } else {
            None
        };
        blobs.push(Blob {
            label: l,
            area_px: a,
            area_mm2,
            centroid_mm: h.apply(cu, cv_),
            bbox: [x, y, w, hh],
            touches,
        });
    }
    let dist = |b: &Blob| {
        let (dx, dy) = (
            b.centroid_mm[0] - cfg.pickup_centre_mm[0],
            b.centroid_mm[1] - cfg.pickup_centre_mm[1],
        );
        (dx * dx + dy * dy).sqrt()
    };
    let in_zone = blobs
        .iter()
        .filter(|b| dist(b) <= cfg.pickup_radius_mm)
        .max_by(|a, b| a.area_mm2.total_cmp(&b.area_mm2));
    let chosen = in_zone
        .or_else(|| blobs.iter().min_by(|a, b| dist(a).total_cmp(&dist(b))))
        .cloned()
        .ok_or(PolygonError::EmptyTable {
            min_blob_mm2: cfg.min_blob_mm2,
            largest_mm2: largest,
        })?;
    if let Some(side) = chosen.touches {
        return Err(PolygonError::CutByBorder {
            area_mm2: chosen.area_mm2,
            side,
        });
    }
    let lab = labels.data_typed::<i32>().map_err(cv("labels"))?;
    let out = lab.iter().map(|&l| if l == chosen.label { 255 } else { 0 }).collect();
    Ok((out, chosen, blobs))
}
