//! Camera-to-table calibration from images of a chessboard lying on the table.
//!
//! For each image, `findChessboardCorners` finds the `cols x rows` inner corners and
//! `cornerSubPix` refines them to a fraction of a pixel. The table frame is the board's:
//! origin at the inner corner nearest the image's top-left, `x` along that corner's row,
//! `y` perpendicular so that the frame is right-handed seen from above (the homography's
//! Jacobian then has a negative determinant, as image rows run down); corner `(i, j)` lies at
//! `(i·S, −j·S)` mm. The board must not move between the images; several images average the
//! detection noise. `findHomography` (least squares over all corners of all images) gives
//! `H: pixels → mm`; the reprojection error is the distance on the table between each corner's
//! true position and its detection mapped by `H` (RMS and maximum, mm).

use crate::error::cv;
use crate::{CameraFile, Homography, PolygonError};
use opencv::calib3d;
use opencv::core::{Mat, Point2f, Size, TermCriteria, TermCriteria_Type, Vector};
use opencv::imgproc;
use opencv::prelude::*;

/// The chessboard: inner corners per row (`cols`) and per column (`rows`), square size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Board {
    /// Inner corners along a row.
    pub cols: usize,
    /// Inner corners along a column.
    pub rows: usize,
    /// Side of a square, mm.
    pub square_mm: f64,
}

impl Board {
    /// Parse `"COLSxROWS"` with the square size.
    pub fn parse(spec: &str, square_mm: f64) -> Result<Self, PolygonError> {
        let bad = || PolygonError::BadBoard(format!("{spec:?}: expected COLSxROWS of inner corners, e.g. 9x6"));
        let (c, r) = spec.split_once(['x', 'X']).ok_or_else(bad)?;
        let (cols, rows): (usize, usize) = (
            c.trim().parse().map_err(|_| bad())?,
            r.trim().parse().map_err(|_| bad())?,
        );
        if cols < 3 || rows < 3 {
            return Err(bad());
        }
        if !(square_mm.is_finite() && square_mm > 0.0) {
            return Err(PolygonError::BadBoard(format!(
                "square size {square_mm} mm: must be a positive number of millimetres"
            )));
        }
        Ok(Self { cols, rows, square_mm })
    }

    /// Table position of corner number `k` (row-major, as detected), mm.
    pub fn corner_mm(&self, k: usize) -> [f64; 2] {
        let (i, j) = (k % self.cols, k / self.cols);
        [i as f64 * self.square_mm, -(j as f64) * self.square_mm]
    }
}

/// The result of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Pixels → table mm.
    pub homography: Homography,
    /// RMS reprojection error on the table, mm.
    pub rms_error_mm: f64,
    /// Largest reprojection error, mm.
    pub max_error_mm: f64,
    /// Images whose board was found.
    pub images: usize,
    /// Image size `[width, height]`.
    pub image_size: [u32; 2],
}

impl Calibration {
    /// As the contents of `config/camera.toml`.
    pub fn to_camera_file(&self, source: &str) -> CameraFile {
        CameraFile {
            homography_px_to_table_mm: self.homography.rows(),
            rms_error_mm: Some(self.rms_error_mm),
            max_error_mm: Some(self.max_error_mm),
            image_size: Some(self.image_size),
            source: Some(source.to_string()),
        }
    }
}

/// Find and refine the board's inner corners in one image; `name` is used in errors.
/// Returns them in the frame convention of the module doc (first = nearest the top-left).
pub fn detect_corners(img: &Mat, board: &Board, name: &str) -> Result<Vec<[f64; 2]>, PolygonError> {
    let mut grey = Mat::default();
    if img.channels() == 1 {
        grey = img.try_clone().map_err(cv("copy"))?;
    } else {
        imgproc::cvt_color_def(img, &mut grey, imgproc::COLOR_BGR2GRAY).map_err(cv("grey"))?;
    }
    let size = Size::new(board.cols as i32, board.rows as i32);
    let mut corners: Vector<Point2f> = Vector::new();
    let flags = calib3d::CALIB_CB_ADAPTIVE_THRESH | calib3d::CALIB_CB_NORMALIZE_IMAGE;
    let found =
        calib3d::find_chessboard_corners(&grey, size, &mut corners, flags).map_err(cv("findChessboardCorners"))?;
    if !found || corners.len() != board.cols * board.rows {
        return Err(PolygonError::File {
            path: name.to_string(),
            message: format!("no {}x{} chessboard (inner corners) found", board.cols, board.rows),
        });
    }
    let crit = TermCriteria::new(
        TermCriteria_Type::COUNT as i32 + TermCriteria_Type::EPS as i32,
        50,
        1e-4,
    )
    .map_err(cv("criteria"))?;
    imgproc::corner_sub_pix(&grey, &mut corners, Size::new(5, 5), Size::new(-1, -1), crit)
        .map_err(cv("cornerSubPix"))?;
    let mut pts: Vec<[f64; 2]> = corners.iter().map(|p| [p.x as f64, p.y as f64]).collect();
    let (first, last) = (pts[0], pts[pts.len() - 1]);
    if first[0] + first[1] > last[0] + last[1] {
        pts.reverse();
    }
    Ok(pts)
}

/// Fit the homography to the corners of one or more images of the same, unmoved board.
pub fn fit(corner_sets: &[Vec<[f64; 2]>], board: &Board, image_size: [u32; 2]) -> Result<Calibration, PolygonError> {
    let mut px: Vector<Point2f> = Vector::new();
    let mut mm: Vector<Point2f> = Vector::new();
    let mut pairs = Vec::new();
    for set in corner_sets {
        for (k, p) in set.iter().enumerate() {
            let t = board.corner_mm(k);
            px.push(Point2f::new(p[0] as f32, p[1] as f32));
            mm.push(Point2f::new(t[0] as f32, t[1] as f32));
            pairs.push((*p, t));
        }
    }
    if pairs.len() < 4 {
        return Err(PolygonError::Homography("fewer than 4 corners".into()));
    }
    let mut mask = Mat::default();
    let hm = calib3d::find_homography(&px, &mm, &mut mask, 0, 3.0).map_err(cv("findHomography"))?;
    if hm.empty() {
        return Err(PolygonError::Homography("findHomography found none".into()));
    }
    let mut h = [0.0; 9];
    for (i, v) in h.iter_mut().enumerate() {
        *v = *hm
            .at_2d::<f64>((i / 3) as i32, (i % 3) as i32)
            .map_err(cv("homography"))?;
    }
    let mut hom = Homography::new(h)?;
    // Handedness: mirror y if the detected order made the frame left-handed.
    let jac = {
        let (a, b, c) = (hom.apply(0.0, 0.0), hom.apply(1.0, 0.0), hom.apply(0.0, 1.0));
        (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    };
    if jac > 0.0 {
        for p in &mut pairs {
            p.1[1] = -p.1[1];
        }
        // Re-fit with the mirrored targets so the least squares are exact for this frame.
        let mm2: Vector<Point2f> = pairs
            .iter()
            .map(|(_, t)| Point2f::new(t[0] as f32, t[1] as f32))
            .collect();
        let hm = calib3d::find_homography(&px, &mm2, &mut mask, 0, 3.0).map_err(cv("findHomography"))?;
        for (i, v) in h.iter_mut().enumerate() {
            *v = *hm
                .at_2d::<f64>((i / 3) as i32, (i % 3) as i32)
                .map_err(cv("homography"))?;
        }
        hom = Homography::new(h)?;
    }
    let errs: Vec<f64> = pairs
        .iter()
        .map(|(p, t)| {
            let q = hom.apply(p[0], p[1]);
            ((q[0] - t[0]).powi(2) + (q[1] - t[1]).powi(2)).sqrt()
        })
        .collect();
    let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
    Ok(Calibration {
        homography: hom,
        rms_error_mm: rms,
        max_error_mm: errs.iter().cloned().fold(0.0, f64::max),
        images: corner_sets.len(),
        image_size,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn board_spec() {
        let b = Board::parse("9x6", 25.0).unwrap();
        assert_eq!((b.cols, b.rows), (9, 6));
        assert_eq!(b.corner_mm(10), [25.0, -25.0]);
        let e = Board::parse("9by6", 25.0).unwrap_err().to_string();
        assert!(e.starts_with("chessboard: \"9by6\": expected COLSxROWS"), "{e}");
        assert!(Board::parse("2x6", 25.0).is_err());
        for bad in [0.0, -20.0, f64::NAN] {
            let e = Board::parse("9x6", bad).unwrap_err().to_string();
            assert!(
                e.starts_with(&format!("chessboard: square size {bad} mm: must be a positive")),
                "{e}"
            );
        }
    }
}
