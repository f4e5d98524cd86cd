//! Frames other sources deliver, made from a rendering: shared by the conditions test and the
//! `camera_conditions` example (which includes this file by its path).

use opencv::core::{Mat, Vector};
use opencv::imgcodecs;

/// The frame as a JPEG of `quality` (OpenCV's encoder: 4:2:0 chroma), decoded again: a JPEG
/// file, or a webcam's MJPEG stream.
pub fn jpeg(img: &Mat, quality: i32) -> opencv::Result<Mat> {
    let mut buf = Vector::<u8>::new();
    let params = Vector::from_slice(&[imgcodecs::IMWRITE_JPEG_QUALITY, quality]);
    imgcodecs::imencode(".jpg", img, &mut buf, &params)?;
    imgcodecs::imdecode(&buf, imgcodecs::IMREAD_COLOR)
}
