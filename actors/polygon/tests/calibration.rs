//! Calibration on synthetic chessboards rendered by the test under a known homography:
//! the recovered pixel → table map agrees within 0.5 mm over the working area.

use opencv::core::{CV_8UC1, Mat, Scalar};
use opencv::prelude::*;
use polygon::Homography;
use polygon::calibrate::{Board, detect_corners, fit};

/// A slightly tilted camera: table mm → pixels (the inverse of what calibration recovers).
fn camera() -> Homography {
    // 1.2 px/mm, rotated 3°, with a mild perspective term (tilt of a few degrees).
    let (c, s) = (3f64.to_radians().cos(), 3f64.to_radians().sin());
    Homography([
        1.2 * c,
        1.2 * s,
        320.0,
        1.2 * s,
        -1.2 * c,
        240.0,
        0.00012,
        -0.00008,
        1.0,
    ])
}

/// Render a board whose first inner corner lies at table point `origin`, squares of `sq` mm,
/// 4x4 supersampled, plus a deterministic noise pattern.
fn render(board: &Board, origin: [f64; 2], seed: u32) -> Mat {
    let to_table = camera().inverse();
    let (w, h) = (640, 480);
    let mut m = Mat::new_rows_cols_with_default(h, w, CV_8UC1, Scalar::all(0.0)).unwrap();
    let data = m.data_bytes_mut().unwrap();
    let sq = board.square_mm;
    let mut rng = seed.wrapping_mul(2654435761);
    for v in 0..h as usize {
        for u in 0..w as usize {
            let mut acc = 0.0;
            for a in 0..4 {
                for b in 0..4 {
                    let (uu, vv) = (u as f64 + (a as f64 - 1.5) / 4.0, v as f64 + (b as f64 - 1.5) / 4.0);
                    let t = to_table.apply(uu, vv);
                    let (bx, by) = ((t[0] - origin[0]) / sq, -(t[1] - origin[1]) / sq);
                    let inside = bx > -1.0 && by > -1.0 && bx < board.cols as f64 && by < board.rows as f64;
                    let dark = inside && (bx.floor() as i64 + by.floor() as i64).rem_euclid(2) == 0;
                    acc += if dark { 30.0 } else { 215.0 };
                }
            }
            rng ^= rng << 13;
            rng ^= rng >> 17;
            rng ^= rng << 5;
            let noise = (rng % 7) as f64 - 3.0;
            data[v * w as usize + u] = (acc / 16.0 + noise).clamp(0.0, 255.0) as u8;
        }
    }
    m
}

#[test]
fn recovers_the_homography_within_half_a_millimetre() {
    let board = Board::parse("9x6", 20.0).unwrap();
    let origin = [-90.0, 55.0];
    let sets: Vec<Vec<[f64; 2]>> = (0..2)
        .map(|i| detect_corners(&render(&board, origin, i + 1), &board, "synthetic").unwrap())
        .collect();
    let cal = fit(&sets, &board, [640, 480]).unwrap();
    assert!(cal.rms_error_mm < 0.2, "rms {}", cal.rms_error_mm);
    assert!(cal.max_error_mm < 0.5, "max {}", cal.max_error_mm);
    // Truth in the board frame: table mm minus the board origin.
    let truth = Homography([1.0, 0.0, -origin[0], 0.0, 1.0, -origin[1], 0.0, 0.0, 1.0]).compose(&camera().inverse());
    // Working area: the board's span plus a margin, sampled every 5 px.
    let mut worst = 0.0f64;
    let to_px = camera();
    let (lo, hi) = (
        [origin[0] - 20.0, origin[1] - 120.0],
        [origin[0] + 180.0, origin[1] + 20.0],
    );
    let mut x = lo[0];
    while x <= hi[0] {
        let mut y = lo[1];
        while y <= hi[1] {
            let p = to_px.apply(x, y);
            let (a, b) = (cal.homography.apply(p[0], p[1]), truth.apply(p[0], p[1]));
            worst = worst.max(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt());
            y += 4.0;
        }
        x += 4.0;
    }
    println!(
        "calibration: RMS {:.3} mm, max {:.3} mm at the corners; worst over the working area {worst:.3} mm",
        cal.rms_error_mm, cal.max_error_mm
    );
    assert!(worst < 0.5, "worst disagreement over the working area {worst:.3} mm");
    // The file round-trips.
    let text = cal.to_camera_file("test").to_toml();
    let back: polygon::CameraFile = toml::from_str(&text).unwrap();
    assert_eq!(back.homography().unwrap(), cal.homography);
}

#[test]
fn an_image_without_a_board_is_named() {
    let board = Board::parse("9x6", 20.0).unwrap();
    let blank = Mat::new_rows_cols_with_default(480, 640, CV_8UC1, Scalar::all(128.0)).unwrap();
    let e = detect_corners(&blank, &board, "empty.png").unwrap_err().to_string();
    assert!(e.contains("empty.png") && e.contains("9x6"), "{e}");
}
