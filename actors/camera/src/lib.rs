//! Camera sources of the cell: one [`FrameSource`] trait, four sources selected by the
//! `[camera]` table of `config/cell.toml` ([`shared::CameraSection`]):
//!
//! * [`DeviceSource`]: a V4L2 device, by index (`"0"`) or path (`"/dev/video0"`), at a requested resolution;
//! * [`ImageSource`]: one image file, delivered once;
//! * [`DirectorySource`]: the images of a directory in file-name order, optionally looping;
//! * [`VideoSource`]: a video file, optionally looping.
//!
//! Every [`Frame`] carries a sequence number, a timestamp and the name of its source. A missing
//! device or an unreadable file is a [`CameraError`] that names it.
//!
//! ```no_run
//! use camera::{open, FrameSource};
//! let mut cam = open(&shared::CameraSection::default()).unwrap();
//! while let Some(frame) = cam.next_frame().unwrap() {
//!     println!("{} #{} {}x{}", frame.source, frame.seq, frame.width(), frame.height());
//! }
//! ```
#![deny(missing_docs)]

pub mod actor;
pub mod cli;
mod device;
mod directory;
mod error;
mod frame;
mod image;
mod video;

pub use device::DeviceSource;
pub use directory::DirectorySource;
pub use error::CameraError;
pub use frame::{Frame, FrameSource};
pub use image::{ImageSource, read_image};
pub use video::VideoSource;

use shared::{CameraKind, CameraSection};
use std::path::Path;

/// What kind of lossy compression frames read from `path` carry, by the file name's extension:
/// `Some("a JPEG file")`, `Some("a video file")`, or `None` (PNG and other lossless images, and
/// device names: a device's stream is judged by its FOURCC, [`FrameSource::lossy_warning`]).
/// Compression loses colour around the object, and outlines from such frames miss the accuracy
/// targets on some objects (JPEG quality 90: 3 of the 14 renderings; video is not measured:
/// docs/vision.md, "Camera formats"); [`lossy_warning`] says so.
pub fn lossy_format(path: &Path) -> Option<&'static str> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    match ext.as_str() {
        "jpg" | "jpeg" | "jpe" | "jfif" => Some("a JPEG file"),
        "mp4" | "m4v" | "mkv" | "avi" | "mov" | "webm" | "mpg" | "mpeg" | "wmv" | "flv" | "ts" | "mjpg" | "mjpeg" => {
            Some("a video file")
        }
        _ => None,
    }
}

/// The warning to print before polygonizing frames of `source` (a path, as [`Frame::source`]
/// names it), when [`lossy_format`] finds it lossy.
pub fn lossy_warning(source: &str) -> Option<String> {
    lossy_format(Path::new(source)).map(|kind| lossy_text(&format!("{source} is {kind}")))
}

/// The lossy-source warning about `what` ("x.jpg is a JPEG file", "/dev/video0 streams MJPG").
pub(crate) fn lossy_text(what: &str) -> String {
    format!(
        "warning: {what}: lossy compression blurs and rings colour around the object, and outlines from such \
         frames miss the accuracy targets on some objects (JPEG) or are not measured (video); use PNG files or an \
         uncompressed camera stream \
         (docs/vision.md, \"Camera formats\")"
    )
}

/// Open the source that `cfg` names.
pub fn open(cfg: &CameraSection) -> Result<Box<dyn FrameSource>, CameraError> {
    Ok(match cfg.source {
        CameraKind::Device => Box::new(DeviceSource::open(&cfg.device, cfg.width, cfg.height)?),
        CameraKind::Image => Box::new(ImageSource::open(&cfg.path)?),
        CameraKind::Directory => Box::new(DirectorySource::open(&cfg.path, cfg.loop_frames)?),
        CameraKind::Video => Box::new(VideoSource::open(&cfg.path, cfg.loop_frames)?),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lossy_formats_are_named_by_extension() {
        assert_eq!(lossy_format(Path::new("objects/banana.JPG")), Some("a JPEG file"));
        assert_eq!(lossy_format(Path::new("run.mp4")), Some("a video file"));
        assert_eq!(lossy_format(Path::new("objects/011_banana.png")), None);
        assert_eq!(lossy_format(Path::new("/dev/video0")), None);
        assert_eq!(lossy_format(Path::new("0")), None);
        let w = lossy_warning("shot.jpeg").unwrap();
        assert!(
            w.contains("shot.jpeg is a JPEG file") && w.contains("Camera formats"),
            "{w}"
        );
        assert!(lossy_warning("shot.png").is_none());
    }
}
