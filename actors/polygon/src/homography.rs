//! The pixel → table homography and the camera calibration file `config/camera.toml`.
//!
//! With pixel centres at integer `(u, v)` (OpenCV), a point of the table plane is
//! `[x y w]^T = H [u v 1]^T`, `(x_mm, y_mm) = (x/w, y/w)`. `H` is stored row-major.

use crate::PolygonError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A 3x3 homography, row-major, mapping pixels to table millimetres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homography(pub [f64; 9]);

impl Homography {
    /// Build from rows; rejects non-finite or singular matrices.
    pub fn new(h: [f64; 9]) -> Result<Self, PolygonError> {
        if !h.iter().all(|v| v.is_finite()) {
            return Err(PolygonError::Homography(format!("non-finite entry in {h:?}")));
        }
        let m = Self(h);
        let scale = h.iter().map(|v| v.abs()).fold(0.0, f64::max);
        if m.det().abs() <= 1e-12 * scale.powi(3) {
            return Err(PolygonError::Homography(format!("singular matrix {h:?}")));
        }
        Ok(m)
    }

    /// Check that the homography maps the whole `width x height` frame to the table: its
    /// denominator `w = h31·u + h32·v + h33`, affine in the pixel, must keep one sign over
    /// the frame, so it is checked at the frame's four corners (pixel edges, `−½` to
    /// `size − ½`). Where `w` changes sign the table's horizon crosses the image and part of
    /// it maps to infinity: not a camera looking down at the table.
    pub fn check_frame(&self, width: usize, height: usize) -> Result<(), PolygonError> {
        let h = &self.0;
        let (u1, v1) = (width as f64 - 0.5, height as f64 - 0.5);
        let ws = [(-0.5, -0.5), (u1, -0.5), (-0.5, v1), (u1, v1)].map(|(u, v)| h[6] * u + h[7] * v + h[8]);
        let (lo, hi) = ws
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &w| (a.min(w), b.max(w)));
        if lo <= 0.0 && hi >= 0.0 {
            return Err(PolygonError::Homography(format!(
                "the table's horizon crosses the {width}x{height} frame (the homography's w = h31·u + h32·v + h33 \
                 runs from {lo:.4} to {hi:.4} over its corners): part of the image maps to infinity; this is not \
                 the homography of a camera looking down at the table"
            )));
        }
        Ok(())
    }

    /// Parse `"h11,h12,…,h33"` (nine numbers, commas or spaces).
    pub fn parse(text: &str) -> Result<Self, PolygonError> {
        let vals: Result<Vec<f64>, _> = text
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .map(str::parse::<f64>)
            .collect();
        let vals = vals.map_err(|e| PolygonError::Homography(format!("{text:?}: {e}")))?;
        let arr: [f64; 9] = vals
            .try_into()
            .map_err(|v: Vec<f64>| PolygonError::Homography(format!("{text:?}: {} numbers, need 9", v.len())))?;
        Self::new(arr)
    }

    /// From three rows.
    pub fn from_rows(r: [[f64; 3]; 3]) -> Result<Self, PolygonError> {
        Self::new([
            r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
        ])
    }

    /// The three rows.
    pub fn rows(&self) -> [[f64; 3]; 3] {
        let h = self.0;
        [[h[0], h[1], h[2]], [h[3], h[4], h[5]], [h[6], h[7], h[8]]]
    }

    /// Determinant.
    pub fn det(&self) -> f64 {
        let h = self.0;
        h[0] * (h[4] * h[8] - h[5] * h[7]) - h[1] * (h[3] * h[8] - h[5] * h[6]) + h[2] * (h[3] * h[7] - h[4] * h[6])
    }

    /// Map a pixel `(u, v)` to the table, mm.
    pub fn apply(&self, u: f64, v: f64) -> [f64; 2] {
        let h = self.0;
        let w = h[6] * u + h[7] * v + h[8];
        [(h[0] * u + h[1] * v + h[2]) / w, (h[3] * u + h[4] * v + h[5]) / w]
    }

    /// The inverse homography (table mm → pixels).
    pub fn inverse(&self) -> Self {
        let h = self.0;
        let d = self.det();
        Self([
            (h[4] * h[8] - h[5] * h[7]) / d,
            (h[2] * h[7] - h[1] * h[8]) / d,
            (h[1] * h[5] - h[2] * h[4]) / d,
            (h[5] * h[6] - h[3] * h[8]) / d,
            (h[0] * h[8] - h[2] * h[6]) / d,
            (h[2] * h[3] - h[0] * h[5]) / d,
            (h[3] * h[7] - h[4] * h[6]) / d,
            (h[1] * h[6] - h[0] * h[7]) / d,
            (h[0] * h[4] - h[1] * h[3]) / d,
        ])
    }

    /// Product `self * other` (apply `other` first).
    pub fn compose(&self, other: &Self) -> Self {
        let (a, b) = (self.0, other.0);
        let mut c = [0.0; 9];
        for i in 0..3 {
            for j in 0..3 {
                c[3 * i + j] = (0..3).map(|k| a[3 * i + k] * b[3 * k + j]).sum();
            }
        }
        Self(c)
    }

    /// Area scale at pixel `(u, v)`: table mm² per pixel (|det| of the Jacobian).
    pub fn mm2_per_px(&self, u: f64, v: f64) -> f64 {
        let e = 0.5;
        let a = self.apply(u - e, v);
        let b = self.apply(u + e, v);
        let c = self.apply(u, v - e);
        let d = self.apply(u, v + e);
        let (jx, jy) = ([b[0] - a[0], b[1] - a[1]], [d[0] - c[0], d[1] - c[1]]);
        (jx[0] * jy[1] - jx[1] * jy[0]).abs()
    }
}

/// `config/camera.toml`: the calibrated pixel → table homography and how well it fits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    /// 3x3 homography, rows, pixels → table millimetres.
    pub homography_px_to_table_mm: [[f64; 3]; 3],
    /// RMS distance on the table between the board's corners and their mapped detections, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rms_error_mm: Option<f64>,
    /// Largest such distance, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_error_mm: Option<f64>,
    /// Image size the calibration was made at, `[width, height]` pixels.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_size: Option<[u32; 2]>,
    /// Where the homography came from (free text).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
}

impl CameraFile {
    /// Read and validate a camera file.
    pub fn load(path: &Path) -> Result<Self, PolygonError> {
        let err = |message: String| PolygonError::File {
            path: path.display().to_string(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let f: CameraFile = toml::from_str(&text).map_err(|e| err(e.to_string()))?;
        f.homography().map_err(|e| err(e.to_string()))?;
        Ok(f)
    }

    /// The homography.
    pub fn homography(&self) -> Result<Homography, PolygonError> {
        Homography::from_rows(self.homography_px_to_table_mm)
    }

    /// The file's text, with a comment header.
    pub fn to_toml(&self) -> String {
        let body = toml::to_string(self).expect("camera file serialises");
        format!(
            "# Camera-to-table calibration: [x y w]^T = H [u v 1]^T, pixels (u right, v down, pixel\n\
             # centres at integers) -> table millimetres (`cellctl calibrate` writes this file).\n{body}"
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_inverse_round_trip() {
        let h = Homography::parse("0.8333, 0, -266.25, 0, -0.8333, 199.58, 0.00001, 0.00002, 1").unwrap();
        let p = h.apply(100.0, 50.0);
        let q = h.inverse().apply(p[0], p[1]);
        assert!((q[0] - 100.0).abs() < 1e-9 && (q[1] - 50.0).abs() < 1e-9);
        assert!(
            Homography::parse("1,2,3")
                .unwrap_err()
                .to_string()
                .contains("3 numbers")
        );
        assert!(
            Homography::parse("1,0,0,0,1,0,0,0,0")
                .unwrap_err()
                .to_string()
                .contains("singular")
        );
        let r = h.rows();
        assert_eq!(Homography::from_rows(r).unwrap(), h);
        assert!((h.mm2_per_px(320.0, 240.0) - 0.8333f64.powi(2)).abs() < 0.05);
    }

    #[test]
    fn shipped_camera_file_loads() {
        let f = CameraFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/camera.toml")).unwrap();
        let h = f.homography().unwrap();
        let text = f.to_toml();
        let back: CameraFile = toml::from_str(&text).unwrap();
        assert_eq!(back.homography().unwrap(), h);
    }
}
