//! The coarse object mask: thresholds on the flat-fielded features, then morphology.
//!
//! **Thresholding by a background model, not Otsu.** Otsu splits the grey-level histogram
//! in two, which fails exactly where this cell needs it not to: white objects on a grey table
//! (the threshold lands between the object and the table's *dark* side), objects of
//! several colours, vignetting (the table is darker in the corners than some objects), coloured
//! light, and shadows (a shadow is darker than the table, like a black object). The table model
//! ([`crate::TableModel`]) divides out illumination, and a pixel is object when it differs from
//! the table beyond what the table's own texture does (measured in the same image):
//!
//! * chroma `k > median_k + K·σ_k + T·max(0, 1 − s)` (a colour that the table's grey has not;
//!   `T` = [`SHADOW_TINT`] allows a shadow's slight tint), or
//! * brightness `s > 1 + K·σ_s` (brighter than the table), or
//! * `s < shadow_floor` (darker than any shadow the cell's light casts).
//!
//! A neutral darkening between `shadow_floor` and the table is shadow and stays table. Dark
//! grey parts enclosed by the object (a can's lid) are recovered by hole filling.
//!
//! Then a morphological *close* (11x11 ellipse) bridges small gaps on the object's edge and an
//! *open* (3x3) removes isolated noise pixels; specks are rejected later by area ([`crate::blob`]).

use crate::Features;
use crate::PolygonError;
use crate::error::cv;
use crate::image::{mask_to_mat, mat_bytes};
use opencv::core::{BORDER_CONSTANT, Mat, Point, Size};
use opencv::imgproc;

/// Threshold factor `K` on the table's spread.
pub const K_SIGMA: f64 = 6.0;

/// Chroma a shadow may carry per unit of darkening: shadows are lit by the ambient light only,
/// whose colour differs slightly from the key light's (measured ≈ 0.07 on the YCB renderings).
pub const SHADOW_TINT: f32 = 0.12;

/// Diameter of the closing's elliptic kernel, pixels.
pub const CLOSE_PX: i32 = 11;

/// The coarse mask (0 or 255), row-major.
pub fn coarse_mask(f: &Features, shadow_floor: f64) -> Result<Vec<u8>, PolygonError> {
    let kt = (f.chroma_median + K_SIGMA * f.sigma_chroma) as f32;
    let bt = (1.0 + K_SIGMA * f.sigma_brightness) as f32;
    let dt = shadow_floor as f32;
    let raw: Vec<u8> = f
        .chroma
        .iter()
        .zip(&f.brightness)
        .map(|(&k, &s)| {
            let kt_s = kt + SHADOW_TINT * (1.0 - s).max(0.0);
            if k > kt_s || s > bt || s < dt { 255 } else { 0 }
        })
        .collect();
    let m = mask_to_mat(&raw, f.width, f.height)?;
    let close = ellipse(CLOSE_PX)?;
    let mut closed = Mat::default();
    morph(&m, &mut closed, imgproc::MORPH_CLOSE, &close)?;
    let mut opened = Mat::default();
    morph(&closed, &mut opened, imgproc::MORPH_OPEN, &ellipse(3)?)?;
    mat_bytes(&opened)
}

/// An elliptic structuring element of `n x n` pixels.
pub(crate) fn ellipse(n: i32) -> Result<Mat, PolygonError> {
    imgproc::get_structuring_element(imgproc::MORPH_ELLIPSE, Size::new(n, n), Point::new(-1, -1))
        .map_err(cv("structuring element"))
}

pub(crate) fn morph(src: &Mat, dst: &mut Mat, op: i32, kernel: &Mat) -> Result<(), PolygonError> {
    imgproc::morphology_ex(
        src,
        dst,
        op,
        kernel,
        Point::new(-1, -1),
        1,
        BORDER_CONSTANT,
        opencv::core::Scalar::all(0.0),
    )
    .map_err(cv("morphology"))
}
