//! Measure the pipeline on frames as other cameras and sources deliver them, made from an image
//! set in the `objects.json` format (default `../shared/objects`): JPEG at several qualities (a
//! JPEG file, a webcam's MJPEG stream, and the same kind of loss as a video file's), sensor noise,
//! a darker and a brighter exposure, and a slight defocus. Prints, per condition, how many images
//! meet IoU ≥ 0.95 and Hausdorff ≤ 3 mm and the misses (docs/vision.md, "Camera formats").
//! A measurement, not a test: these are known gaps. The uncompressed YUYV frame of a webcam and
//! JPEG quality 95 and 90 on the fixtures are enforced by `tests/conditions.rs`.
//!
//! Usage: `cargo run -p polygon --release --example camera_conditions [DIR]`.

mod common;

use common::frames::jpeg;
use opencv::core::{Mat, Size};
use opencv::imgproc;
use opencv::prelude::*;
use polygon::{Polygonizer, metrics};

/// The frame with Gaussian noise of `sigma` grey levels on every channel (a fixed seed).
fn noisy(img: &Mat, sigma: f64) -> anyhow::Result<Mat> {
    let mut out = img.try_clone()?;
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut uniform = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    for px in out.data_bytes_mut()? {
        // Box-Muller.
        let g = (-2.0 * uniform().ln()).sqrt() * (std::f64::consts::TAU * uniform()).cos();
        *px = (*px as f64 + sigma * g).round().clamp(0.0, 255.0) as u8;
    }
    Ok(out)
}

/// The frame times `gain`, clipped at 255 (an exposure change).
fn exposed(img: &Mat, gain: f64) -> anyhow::Result<Mat> {
    let mut out = Mat::default();
    img.convert_to(&mut out, -1, gain, 0.0)?;
    Ok(out)
}

/// The frame blurred by a Gaussian of `sigma` pixels (a lens slightly out of focus).
fn defocused(img: &Mat, sigma: f64) -> anyhow::Result<Mat> {
    let mut out = Mat::default();
    imgproc::gaussian_blur_def(img, &mut out, Size::new(0, 0), sigma)?;
    Ok(out)
}

type Condition = (String, Box<dyn Fn(&Mat) -> anyhow::Result<Mat>>);

fn main() -> anyhow::Result<()> {
    let set = common::image_set_from_args()?;
    let mut conditions: Vec<Condition> = Vec::new();
    for q in [98, 95, 90, 75] {
        conditions.push((format!("JPEG quality {q}"), Box::new(move |m| Ok(jpeg(m, q)?))));
    }
    conditions.push(("sensor noise 4 grey levels".into(), Box::new(|m| noisy(m, 4.0))));
    conditions.push(("exposure x0.7".into(), Box::new(|m| exposed(m, 0.7))));
    conditions.push(("exposure x1.25".into(), Box::new(|m| exposed(m, 1.25))));
    conditions.push(("defocus 0.8 px".into(), Box::new(|m| defocused(m, 0.8))));
    // Each image read once, each condition made from it.
    let images = set
        .iter()
        .map(|gt| camera::read_image(&gt.image))
        .collect::<Result<Vec<_>, _>>()?;
    println!("| condition | meet both targets | misses (IoU / Hausdorff mm, or the error) |");
    println!("|---|---:|---|");
    for (name, make) in &conditions {
        let mut misses = Vec::new();
        for (gt, image) in set.iter().zip(&images) {
            let img = make(image)?;
            let p = Polygonizer::new(shared::PolygonSection::default(), gt.homography)?;
            match p.polygonize_mat(&img) {
                Ok(o) => {
                    let iou = metrics::iou(&o.outline_mm, &gt.outline_mm);
                    let hd = metrics::hausdorff(&o.outline_mm, &gt.outline_mm);
                    if iou < metrics::MIN_IOU || hd > metrics::MAX_HAUSDORFF_MM {
                        misses.push(format!("{} {iou:.3} / {hd:.2}", gt.name));
                    }
                }
                Err(e) => misses.push(format!("{}: {e}", gt.name)),
            }
        }
        println!(
            "| {name} | {} of {} | {} |",
            set.len() - misses.len(),
            set.len(),
            misses.join("; ")
        );
    }
    Ok(())
}
