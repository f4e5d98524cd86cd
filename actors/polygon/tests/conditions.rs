//! Harder conditions, made by the test from the fixtures with a known effect on the ground
//! truth: a slightly tilted camera, coloured and uneven light, a hard shadow, a speck on the
//! table beside the object, a webcam's YUYV frame, JPEGs of quality 95 and 90. Each must still meet
//! IoU ≥ 0.95 and Hausdorff ≤ 3 mm, but for the known gaps listed below.

mod common;
use common::*;
use opencv::core::{BORDER_REPLICATE, Mat, Point, Scalar, Size, Vector};
use opencv::imgproc;
use opencv::prelude::*;
use polygon::Homography;
use polygon::dataset::GroundTruth;

/// Score one variant against the targets; a miss is pushed to `fails` (all variants are scored
/// before failing). Every variant meets them: the last known gap, the large clamp's JPEG quality
/// 90 (0.9726 / 3.65 mm, 0.9613 / 7.91 before `segment::BLOCK_CODED_MIN_CHROMA`), closed with
/// `tint::BLOCK_CODED_MIN_NOISE`, and its list of regression bounds went with it.
fn check(gt: &GroundTruth, img: &Mat, h: Homography, what: &str, fails: &mut Vec<String>) {
    let out = match run(img, h) {
        Ok(o) => o,
        Err(e) => return fails.push(format!("{} {what}: {e}", gt.name)),
    };
    let (iou, hd) = score(&out, &gt.outline_mm);
    println!("{} {what}: IoU {iou:.4}, Hausdorff {hd:.2} mm", gt.name);
    if let Some(dir) = std::env::var_os("CELL_CONDITIONS_DUMP") {
        // Developer aid: the variant's image and its outline in pixels, to look at a miss.
        std::fs::create_dir_all(&dir).unwrap();
        let stem = std::path::PathBuf::from(dir).join(format!("{} {what}", gt.name));
        let png = format!("{}.png", stem.display());
        assert!(opencv::imgcodecs::imwrite_def(&png, img).unwrap(), "cannot write {png}");
        std::fs::write(
            format!("{}.json", stem.display()),
            serde_json::to_string(&out.outline_px).unwrap(),
        )
        .unwrap();
    }
    if iou < MIN_IOU || hd > MAX_HAUSDORFF_MM {
        fails.push(format!(
            "{} {what}: IoU {iou:.4} (min {MIN_IOU}), Hausdorff {hd:.2} mm (max {MAX_HAUSDORFF_MM})",
            gt.name
        ));
    }
}

/// Score the variant `what` of every fixture: `make` turns a fixture and its image into the
/// variant's frame and its pixel → table homography. Fails after all are scored, listing the misses.
fn check_all(what: &str, make: impl Fn(&GroundTruth, Mat) -> (Mat, Homography)) {
    let mut fails = Vec::new();
    for gt in fixtures() {
        let (frame, h) = make(&gt, image(&gt));
        check(&gt, &frame, h, what, &mut fails);
    }
    assert!(fails.is_empty(), "{fails:#?}");
}

/// The object's ground-truth region moved by `shift` pixels, filled (0/255) on a grid of `sub` x
/// `sub` samples a pixel of `img`. Pixel (u, v) spans u − 1/2 .. u + 1/2 (centres at integers, as
/// the homography has them); its samples k = 0..sub are centred on u − 1/2 + (k + 1/2) / sub, so a
/// point x lies at sample index sub (x + 1/2) − 1/2, rounded to the nearest sample (at `sub` 1,
/// the nearest pixel).
fn region_mask(gt: &GroundTruth, img: &Mat, shift: [f64; 2], sub: i32) -> Mat {
    let inv = gt.homography.inverse();
    let at = |x: f64| (sub as f64 * (x + 0.5) - 0.5).round() as i32;
    let pts: Vector<Point> = gt
        .outline_mm
        .iter()
        .map(|p| {
            let q = inv.apply(p[0], p[1]);
            Point::new(at(q[0] + shift[0]), at(q[1] + shift[1]))
        })
        .collect();
    let mut m = Mat::new_rows_cols_with_default(
        img.rows() * sub,
        img.cols() * sub,
        opencv::core::CV_8UC1,
        Scalar::all(0.0),
    )
    .unwrap();
    let polys: Vector<Vector<Point>> = [pts].into_iter().collect();
    imgproc::fill_poly_def(&mut m, &polys, Scalar::all(255.0)).unwrap();
    m
}

/// The share of each pixel that the object's ground-truth region, moved by `shift` pixels,
/// covers (0..1, row-major): the region filled at 8x8 samples a pixel, then averaged.
fn coverage(gt: &GroundTruth, img: &Mat, shift: [f64; 2]) -> Vec<f32> {
    let fine = region_mask(gt, img, shift, 8);
    let mut out = Mat::default();
    imgproc::resize(&fine, &mut out, img.size().unwrap(), 0.0, 0.0, imgproc::INTER_AREA).unwrap();
    out.data_bytes().unwrap().iter().map(|&b| b as f32 / 255.0).collect()
}

#[test]
fn tilted_camera() {
    check_all("tilted camera", |gt, img| {
        let (w, h) = (img.cols() as f64, img.rows() as f64);
        // Pixels -> pixels of a camera tilted by a few degrees and turned by 2°: a rotation and
        // a perspective term about the image centre.
        let (c, s) = (2f64.to_radians().cos(), 2f64.to_radians().sin());
        let centre = Homography([1.0, 0.0, w / 2.0, 0.0, 1.0, h / 2.0, 0.0, 0.0, 1.0]);
        let warp = centre
            .compose(&Homography([c, -s, 0.0, s, c, 0.0, 1.5e-4, -1.0e-4, 1.0]))
            .compose(&centre.inverse());
        let mut m = Mat::default();
        let wm = Mat::from_slice_2d(&warp.rows()).unwrap();
        imgproc::warp_perspective(
            &img,
            &mut m,
            &wm,
            Size::new(img.cols(), img.rows()),
            imgproc::INTER_LINEAR,
            BORDER_REPLICATE,
            Scalar::all(0.0),
        )
        .unwrap();
        // New pixel p' = W p, so table = H W⁻¹ p'.
        (m, gt.homography.compose(&warp.inverse()))
    });
}

#[test]
fn coloured_uneven_light() {
    check_all("coloured uneven light", |gt, img| {
        let mut m = img.try_clone().unwrap();
        let (w, cols) = (img.cols() as usize, img.cols() as f64);
        let data = m.data_bytes_mut().unwrap();
        for (i, px) in data.chunks_exact_mut(3).enumerate() {
            let x = (i % w) as f64 / cols;
            // Warm light, brighter to the right: B x0.75, G x0.95, R x1.15, times 0.8..1.1.
            let ramp = 0.8 + 0.3 * x;
            for (c, g) in [0.75, 0.95, 1.15].iter().enumerate() {
                px[c] = (px[c] as f64 * g * ramp).round().clamp(0.0, 255.0) as u8;
            }
        }
        (m, gt.homography)
    });
}

/// Spatial width of [`table_light`], pixels.
const LIGHT_SIGMA_PX: f64 = 4.0;
/// Range width of [`table_light`], a share of the table's median grey.
const LIGHT_RANGE: f64 = 0.08;

/// The light on the table at pixel `i` of the `w x h` grey image `grey` (`object` 0/255 the
/// object's pixels, `table` the table's median grey): a bilateral mean of the table pixels
/// around it, weighted by a Gaussian of their distance (σ [`LIGHT_SIGMA_PX`]) and of their grey's
/// difference from the pixel's (σ = [`LIGHT_RANGE`] times `table`). On an edge pixel, part
/// object, the range is centred on a grey the object pulls, so the mean leans to table pixels of
/// that grey (the large clamp's edge pixels in the shadow: the factor 0.07 higher on average than
/// with the range centred on the nearby table's median).
///
/// The range weight keeps the mean on the pixel's own side of the rendered soft shadow's edge.
/// A plain Gaussian mean of the table pixels (normalised convolution, the variant until
/// 2026-12-24) takes, beside the object, most of its weight from the lit table farther out, so
/// it saw more light than reaches a pixel already in the rendered shadow: that shadow was then
/// darkened by up to 25 % (below the ambient level, which no table pixel can fall under) along
/// the extra-large clamp (366 pixels at least 3 px from the object), the large clamp (45) and the
/// Rubik's cube (33); with the range weight 30, 0 and 0. The table's texture survives in the
/// ratio `grey / L` (its spread in the shadow on flat, lit table 0.90x the plain mean's).
fn table_light(grey: &[u8], object: &[u8], w: usize, h: usize, i: usize, table: f64) -> f64 {
    let r = (3.0 * LIGHT_SIGMA_PX) as isize;
    let (u, v) = ((i % w) as isize, (i / w) as isize);
    let g0 = grey[i] as f64;
    let (inv_s, inv_r) = (
        -0.5 / (LIGHT_SIGMA_PX * LIGHT_SIGMA_PX),
        -0.5 / (LIGHT_RANGE * table).powi(2),
    );
    let (mut sum, mut weight) = (0.0, 0.0);
    for y in (v - r).max(0)..(v + r + 1).min(h as isize) {
        for x in (u - r).max(0)..(u + r + 1).min(w as isize) {
            let j = y as usize * w + x as usize;
            if object[j] != 0 {
                continue;
            }
            let g = grey[j] as f64;
            let d2 = ((x - u).pow(2) + (y - v).pow(2)) as f64;
            let k = (d2 * inv_s + (g - g0).powi(2) * inv_r).exp();
            sum += k * g;
            weight += k;
        }
    }
    if weight > 0.0 { sum / weight } else { g0 }
}

#[test]
fn hard_shadow() {
    check_all("hard shadow", |gt, img| {
        let obj = region_mask(gt, &img, [0.0, 0.0], 1);
        // A point-like key light: the silhouette shifted by (-9, -6) px casts a sharp-edged
        // shadow in which the table gets 55 % of its light (the ambient part). Where the
        // rendered soft shadow is already that dark it stays as it is (one shadow does not
        // darken another): the factor is min(1, 0.55 T / L), T the table's median grey and L
        // the table's light at the pixel ([`table_light`]). It falls on the table's share of
        // each pixel, `t = min(β, 1 − α)` with α the share the object covers and β the share
        // the shifted silhouette covers ([`coverage`]; an upper bound of the exact share of
        // β's region off α's, off by more than 0.01 on a few dozen pixels a fixture): the pixel
        // times `1 − t (1 − factor)`. An object's edge pixel is part object, part table, and
        // its cast shadow darkens the table's part; scaling the whole pixel also scales the
        // object's part of it, by up to 11 % of its colour on edge pixels (an approximation;
        // until 2026-12-24 every edge pixel in the shifted silhouette was darkened in full, a
        // dark line of the object's own colour along its shadow side, and the shadow's own edge
        // fell on whole pixels). The region is `outline_m` alone: holes and extra parts of the
        // ground truth are not shadowed apart.
        let mut grey = Mat::default();
        imgproc::cvt_color_def(&img, &mut grey, imgproc::COLOR_BGR2GRAY).unwrap();
        let mut sorted = grey.data_bytes().unwrap().to_vec();
        sorted.sort_unstable();
        let table = sorted[sorted.len() / 2] as f64;
        let (gb, ob) = (grey.data_bytes().unwrap(), obj.data_bytes().unwrap());
        let (w, h) = (img.cols() as usize, img.rows() as usize);
        let mut m = img.try_clone().unwrap();
        let (alpha, beta) = (coverage(gt, &img, [0.0, 0.0]), coverage(gt, &img, [-9.0, -6.0]));
        let data = m.data_bytes_mut().unwrap();
        for (i, px) in data.chunks_exact_mut(3).enumerate() {
            let t = beta[i].min(1.0 - alpha[i]) as f64;
            if t > 0.0 {
                let light = table_light(gb, ob, w, h, i, table);
                let f = (0.55 * table / light.max(1.0)).min(1.0);
                let k = 1.0 - t * (1.0 - f);
                for c in px.iter_mut() {
                    *c = (*c as f64 * k).round() as u8;
                }
            }
        }
        (m, gt.homography)
    });
}

/// A webcam's uncompressed YUYV frame (4:2:2) of the scene `img` (8-bit BGR, even width): each
/// pixel's luma and, for each horizontal pair of pixels, one Cb and one Cr (the mean of the pair's,
/// rounded), in BT.601's limited range (Y 16–235, Cb and Cr 16–240) as a camera sends it; then
/// decoded as OpenCV's V4L2 capture decodes such a frame (`COLOR_YUV2BGR_YUYV`).
fn yuyv_frame(img: &Mat) -> Mat {
    let (w, h) = (img.cols() as usize, img.rows() as usize);
    assert!(w % 2 == 0, "a YUYV frame has an even width");
    let bgr = img.data_bytes().unwrap();
    let mut packed = vec![0u8; 2 * w * h];
    let byte = |x: f64| x.round().clamp(0.0, 255.0) as u8;
    for (src, dst) in bgr.chunks_exact(6).zip(packed.chunks_exact_mut(4)) {
        let yuv = |px: &[u8]| {
            let (b, g, r) = (px[0] as f64, px[1] as f64, px[2] as f64);
            [
                16.0 + 219.0 / 255.0 * (0.299 * r + 0.587 * g + 0.114 * b),
                128.0 + 224.0 / 255.0 * (-0.168736 * r - 0.331264 * g + 0.5 * b),
                128.0 + 224.0 / 255.0 * (0.5 * r - 0.418688 * g - 0.081312 * b),
            ]
        };
        let (p, q) = (yuv(&src[..3]), yuv(&src[3..]));
        dst.copy_from_slice(&[
            byte(p[0]),
            byte((p[1] + q[1]) / 2.0),
            byte(q[0]),
            byte((p[2] + q[2]) / 2.0),
        ]);
    }
    let frame = Mat::new_rows_cols_with_data(h as i32, 2 * w as i32, &packed)
        .unwrap()
        .reshape(2, h as i32)
        .unwrap()
        .try_clone()
        .unwrap();
    let mut out = Mat::default();
    imgproc::cvt_color_def(&frame, &mut out, imgproc::COLOR_YUV2BGR_YUYV).unwrap();
    out
}

/// A webcam's uncompressed YUYV frame ([`yuyv_frame`]): OpenCV's V4L2 default format on a webcam
/// that offers it, ahead of MJPEG. (Compressed frames, JPEG files, MJPEG and video, are measured
/// apart: docs/vision.md, "Camera formats".)
#[test]
fn webcam_yuyv_frame() {
    check_all("webcam YUYV", |gt, img| (yuyv_frame(&img), gt.homography));
}

/// A JPEG of quality 90 (a JPEG file, or a webcam's MJPEG stream; OpenCV's encoder, 4:2:0
/// chroma), decoded again: the pipeline sees its block grid ([`polygon::codec`]) and asks colour
/// to stand out of the codec's ringing ([`polygon::segment::coarse_mask`]).
#[test]
fn jpeg_quality_90() {
    check_all("JPEG quality 90", |gt, img| {
        (frames::jpeg(&img, 90).unwrap(), gt.homography)
    });
}

/// A JPEG of quality 95 (a common default of JPEG writers and MJPEG webcams), whose brightness
/// blocks hardly show (luma blockiness 1.01–1.19 on the 14 renderings, under
/// [`polygon::codec::BLOCK_CODED`]): the grid of its colour tells the pipeline it is
/// block-coded.
#[test]
fn jpeg_quality_95() {
    check_all("JPEG quality 95", |gt, img| {
        (frames::jpeg(&img, 95).unwrap(), gt.homography)
    });
}

#[test]
fn speck_beside_the_object() {
    check_all("speck beside it", |gt, mut img| {
        let inv = gt.homography.inverse();
        let c = gt.outline_mm.iter().fold([0.0, 0.0], |a, p| [a[0] + p[0], a[1] + p[1]]);
        let n = gt.outline_mm.len() as f64;
        let far = gt.outline_mm.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
        // A dark mark 5 mm across, 12 mm to the right of the object, level with its centroid.
        let q = inv.apply(far + 12.0, c[1] / n);
        imgproc::circle(
            &mut img,
            Point::new(q[0].round() as i32, q[1].round() as i32),
            3,
            Scalar::new(35.0, 30.0, 30.0, 0.0),
            imgproc::FILLED,
            imgproc::LINE_8,
            0,
        )
        .unwrap();
        (img, gt.homography)
    });
}
