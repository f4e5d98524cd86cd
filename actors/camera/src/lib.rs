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

/// Open the source that `cfg` names.
pub fn open(cfg: &CameraSection) -> Result<Box<dyn FrameSource>, CameraError> {
    Ok(match cfg.source {
        CameraKind::Device => Box::new(DeviceSource::open(&cfg.device, cfg.width, cfg.height)?),
        CameraKind::Image => Box::new(ImageSource::open(&cfg.path)?),
        CameraKind::Directory => Box::new(DirectorySource::open(&cfg.path, cfg.loop_frames)?),
        CameraKind::Video => Box::new(VideoSource::open(&cfg.path, cfg.loop_frames)?),
    })
}
