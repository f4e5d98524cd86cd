//! Frames that must give a clear error, never a garbage polygon: an empty table, a blank or a
//! saturated image, an object cut by the image border.

mod common;
use common::*;
use opencv::core::{BORDER_REPLICATE, CV_8UC3, Mat, Scalar, Size};
use opencv::imgproc;
use opencv::prelude::*;
use polygon::{Homography, PolygonError};

fn h() -> Homography {
    fixtures()[0].homography
}

#[test]
fn blank_image() {
    let m = Mat::new_rows_cols_with_default(240, 320, CV_8UC3, Scalar::all(128.0)).unwrap();
    let e = run(&m, h()).unwrap_err();
    assert!(matches!(e, PolygonError::Blank { .. }), "{e}");
    assert!(e.to_string().contains("blank"), "{e}");
}

#[test]
fn saturated_image() {
    let mut m = image(&fixtures()[0]);
    let rows = m.rows();
    let mut top = Mat::roi_mut(&mut m, opencv::core::Rect::new(0, 0, 320, rows * 3 / 4)).unwrap();
    top.set_to_def(&Scalar::all(255.0)).unwrap();
    let e = run(&m, h()).unwrap_err();
    assert!(matches!(e, PolygonError::Saturated { .. }), "{e}");
    assert!(e.to_string().contains("saturated"), "{e}");
}

#[test]
fn empty_table() {
    // The fixture's table with the object painted over by the table around it (the image's own
    // texture, shifted): only table remains.
    let gt = &fixtures()[1];
    let img = image(gt);
    let (w, hh) = (img.cols(), img.rows());
    // A table-only strip from the far side of the crop, stretched over the whole frame.
    let inv = gt.homography.inverse();
    let ys: Vec<f64> = gt.outline_mm.iter().map(|p| inv.apply(p[0], p[1])[1]).collect();
    let top = ys.iter().cloned().fold(f64::INFINITY, f64::min) as i32;
    assert!(top > 40, "fixture object too close to the top");
    let strip = Mat::roi(&img, opencv::core::Rect::new(0, 0, w, top - 10))
        .unwrap()
        .try_clone()
        .unwrap();
    let mut m = Mat::default();
    imgproc::resize(&strip, &mut m, Size::new(w, hh), 0.0, 0.0, imgproc::INTER_LINEAR).unwrap();
    let e = run(&m, gt.homography).unwrap_err();
    assert!(matches!(e, PolygonError::EmptyTable { .. }), "{e}");
    assert!(e.to_string().contains("empty table"), "{e}");
}

#[test]
fn object_cut_by_the_border() {
    let gt = &fixtures()[0];
    let img = image(gt);
    // Shift the image so the object's centroid lands on the left edge.
    let inv = gt.homography.inverse();
    let n = gt.outline_mm.len() as f64;
    let c = gt
        .outline_mm
        .iter()
        .fold([0.0, 0.0], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n]);
    let cu = inv.apply(c[0], c[1])[0];
    let shift = Mat::from_slice_2d(&[[1.0f64, 0.0, -cu], [0.0, 1.0, 0.0]]).unwrap();
    let mut m = Mat::default();
    imgproc::warp_affine(
        &img,
        &mut m,
        &shift,
        img.size().unwrap(),
        imgproc::INTER_NEAREST,
        BORDER_REPLICATE,
        Scalar::all(0.0),
    )
    .unwrap();
    let h2 = gt
        .homography
        .compose(&Homography([1.0, 0.0, cu, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]));
    let e = run(&m, h2).unwrap_err();
    assert!(matches!(e, PolygonError::CutByBorder { side: "left", .. }), "{e}");
    assert!(e.to_string().contains("cut by the image border"), "{e}");
}

#[test]
fn unreadable_camera_file_is_named() {
    let e = polygon::CameraFile::load("no/such/camera.toml".as_ref())
        .unwrap_err()
        .to_string();
    assert!(e.contains("no/such/camera.toml"), "{e}");
}

#[test]
fn a_frame_of_another_size_than_the_calibration_is_refused() {
    let gt = &fixtures()[0];
    let camera = polygon::CameraFile::load(&gt.image.with_extension("camera.toml")).unwrap();
    assert_eq!(camera.image_size, Some([320, 240]));
    let p = polygon::Polygonizer::for_camera(shared::PolygonSection::default(), &camera).unwrap();
    let img = image(gt);
    assert!(p.polygonize_mat(&img).is_ok());
    let mut big = Mat::default();
    imgproc::resize(&img, &mut big, Size::new(640, 480), 0.0, 0.0, imgproc::INTER_LINEAR).unwrap();
    let e = p.polygonize_mat(&big).unwrap_err();
    assert!(matches!(e, PolygonError::BadImage(_)), "{e}");
    assert!(
        e.to_string().contains("640x480") && e.to_string().contains("320x240"),
        "{e}"
    );
}

#[test]
fn a_homography_whose_horizon_crosses_the_frame_is_refused() {
    let img = image(&fixtures()[0]);
    // w = 0.01 u − 1 changes sign at u = 100, inside the 320-pixel frame.
    let e = run(&img, Homography::parse("1,0,0,0,1,0,0.01,0,-1").unwrap()).unwrap_err();
    assert!(matches!(e, PolygonError::Homography(_)), "{e}");
    assert!(e.to_string().contains("horizon crosses the 320x240 frame"), "{e}");
    // The same sign everywhere, however small the perspective term: accepted.
    assert!(
        Homography::parse("1,0,0,0,1,0,0.001,0,1")
            .unwrap()
            .check_frame(320, 240)
            .is_ok()
    );
}
