//! Measure the pipeline on frames as other cameras and sources deliver them, made from an image
//! set in the `objects.json` format (default `../shared/objects`): JPEG at several qualities (a
//! JPEG file, a webcam's MJPEG stream), sensor noise, a darker and a brighter exposure, a slight
//! defocus, and video files (H.264, MPEG-4 part 2 and Motion JPEG, written by OpenCV's FFmpeg
//! writer at its default quality and read back through the camera crate's video source). Prints,
//! per condition, how many images meet IoU ≥ 0.95 and Hausdorff ≤ 3 mm, how many frames the
//! pipeline takes as block-coded ([`polygon::codec`]) with the range of their blockiness, and
//! the misses (docs/vision.md, "Camera formats").
//! A measurement, not a test: these are known gaps. The uncompressed YUYV frame of a webcam and
//! JPEG quality 95 and 90 on the fixtures are enforced by `tests/conditions.rs`.
//!
//! Usage: `cargo run -p polygon --release --example camera_conditions [DIR]`; with
//! `CONDITIONS_DUMP=OUT` each condition's frames are also written, as PNG under the set's names,
//! to a folder of `OUT` named after the condition (copy the set's `objects.json` beside them to
//! run the `accuracy` example on it).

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

/// The frame as a video file delivers it: `FRAMES` copies written by OpenCV's FFmpeg writer
/// with the codec `fourcc` into a file of extension `ext` (the writer's default quality), read
/// back through the camera crate's [`camera::VideoSource`] (the pipeline's own video path), and
/// frame `pick` of them returned (0, the intra-coded first frame; the later ones are predicted
/// from it).
fn video(img: &Mat, fourcc: &str, ext: &str, pick: usize) -> anyhow::Result<Mat> {
    use camera::FrameSource;
    use opencv::videoio::{VideoWriter, VideoWriterTrait, VideoWriterTraitConst};
    const FRAMES: usize = 5;
    let path = std::env::temp_dir().join(format!("camera_conditions_{}.{ext}", std::process::id()));
    let c: Vec<char> = fourcc.chars().collect();
    let code = VideoWriter::fourcc(c[0], c[1], c[2], c[3])?;
    let size = Size::new(img.cols(), img.rows());
    let mut writer = VideoWriter::new(path.to_str().expect("a UTF-8 temp path"), code, 15.0, size, true)?;
    anyhow::ensure!(writer.is_opened()?, "OpenCV cannot write {fourcc} into .{ext}");
    for _ in 0..FRAMES {
        writer.write(img)?;
    }
    writer.release()?;
    let mut source = camera::VideoSource::open(&path, false)?;
    let mut frames = Vec::new();
    while let Some(f) = source.next_frame()? {
        frames.push(f.image);
    }
    std::fs::remove_file(&path)?;
    anyhow::ensure!(
        frames.len() == FRAMES,
        "{fourcc}: {} frames of {FRAMES} read back",
        frames.len()
    );
    Ok(frames.swap_remove(pick))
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
    for (fourcc, ext, name) in [
        ("avc1", "mp4", "H.264"),
        ("mp4v", "mp4", "MPEG-4 part 2"),
        ("MJPG", "avi", "Motion JPEG"),
    ] {
        for pick in [0, 4] {
            conditions.push((
                format!("video {name} ({fourcc}), frame {pick}"),
                Box::new(move |m| video(m, fourcc, ext, pick)),
            ));
        }
    }
    // Each image read once, each condition made from it.
    let images = set
        .iter()
        .map(|gt| camera::read_image(&gt.image))
        .collect::<Result<Vec<_>, _>>()?;
    let dump = std::env::var_os("CONDITIONS_DUMP").map(std::path::PathBuf::from);
    println!(
        "| condition | meet both targets | taken as block-coded (luma; chroma blockiness) | misses (IoU / Hausdorff mm, or the error) |"
    );
    println!("|---|---:|---|---|");
    for (name, make) in &conditions {
        let mut misses = Vec::new();
        let (mut coded, mut luma, mut chroma) = (0, (f64::INFINITY, 0f64), (f64::INFINITY, 0f64));
        for (gt, image) in set.iter().zip(&images) {
            let img = make(image)?;
            if let Some(dir) = &dump {
                // The frame, named as the set's, in a folder of the condition's.
                let slug: String = name
                    .chars()
                    .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
                    .collect();
                let folder = dir.join(slug);
                std::fs::create_dir_all(&folder)?;
                let file = folder.join(gt.image.file_name().expect("an image file"));
                anyhow::ensure!(
                    opencv::imgcodecs::imwrite_def(file.to_str().expect("a UTF-8 path"), &img)?,
                    "cannot write {file:?}"
                );
            }
            let bgr = polygon::Bgr::from_mat(&img)?;
            let b = polygon::codec::blockiness(&bgr.data, bgr.width);
            coded += usize::from(b.is_block_coded());
            (luma, chroma) = (
                (luma.0.min(b.luma), luma.1.max(b.luma)),
                (chroma.0.min(b.chroma), chroma.1.max(b.chroma)),
            );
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
            "| {name} | {} of {} | {coded} of {} ({:.2}–{:.2}; {:.2}–{:.2}) | {} |",
            set.len() - misses.len(),
            set.len(),
            set.len(),
            luma.0,
            luma.1,
            chroma.0,
            chroma.1,
            misses.join("; ")
        );
    }
    Ok(())
}
