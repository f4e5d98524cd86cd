//! The plain pipeline the benchmark compares against: grey conversion, Otsu threshold
//! (object darker or brighter than the mean, whichever is the minority), largest external
//! contour, Douglas–Peucker in pixels. No flat-fielding, no shadow handling, no blob rules,
//! no sub-pixel edge: the report's textbook steps only.

use crate::error::cv;
use crate::{Bgr, PolygonError};
use opencv::core::{Mat, Point, Vector};
use opencv::imgproc;

/// Otsu + largest contour + DP (tolerance in pixels); returns the ring in pixels.
pub fn otsu_contour(img: &Bgr, tolerance_px: f64) -> Result<Vec<[f64; 2]>, PolygonError> {
    let src = img.to_mat()?;
    let mut grey = Mat::default();
    imgproc::cvt_color_def(&src, &mut grey, imgproc::COLOR_BGR2GRAY).map_err(cv("grey"))?;
    let mut bin = Mat::default();
    imgproc::threshold(
        &grey,
        &mut bin,
        0.0,
        255.0,
        imgproc::THRESH_BINARY | imgproc::THRESH_OTSU,
    )
    .map_err(cv("Otsu"))?;
    if opencv::core::count_non_zero(&bin).map_err(cv("count"))? as usize * 2 > img.width * img.height {
        let mut inv = Mat::default();
        opencv::core::bitwise_not_def(&bin, &mut inv).map_err(cv("invert"))?;
        bin = inv;
    }
    let c = crate::image::largest_contour(&bin, "the thresholded image")?;
    let mut approx: Vector<Point> = Vector::new();
    imgproc::approx_poly_dp(&c, &mut approx, tolerance_px, true).map_err(cv("DP"))?;
    Ok(approx.iter().map(|p| [p.x as f64, p.y as f64]).collect())
}
