//! The frame and the source trait.

use crate::CameraError;
use opencv::core::{Mat, MatTraitConst};
use std::time::SystemTime;

/// One image from a source.
#[derive(Debug)]
pub struct Frame {
    /// Sequence number, from 0, counted by the source.
    pub seq: u64,
    /// When the frame was captured (devices) or read (files).
    pub timestamp: SystemTime,
    /// The source: device path/index or file path.
    pub source: String,
    /// The pixels, 8-bit BGR (OpenCV's order).
    pub image: Mat,
}

impl Frame {
    /// Width in pixels.
    pub fn width(&self) -> i32 {
        self.image.cols()
    }

    /// Height in pixels.
    pub fn height(&self) -> i32 {
        self.image.rows()
    }

    /// Milliseconds since the Unix epoch of [`Frame::timestamp`].
    pub fn timestamp_ms(&self) -> u128 {
        self.timestamp
            .duration_since(SystemTime::UNIX_EPOCH)
            .map(|d| d.as_millis())
            .unwrap_or(0)
    }
}

/// A source of frames.
pub trait FrameSource {
    /// The next frame; `Ok(None)` when a finite source (image, directory or video without
    /// looping) is exhausted.
    fn next_frame(&mut self) -> Result<Option<Frame>, CameraError>;

    /// A human-readable name of the source (device or path), as carried by its frames.
    fn name(&self) -> &str;

    /// The warning to print before polygonizing this source's frames when the source itself
    /// delivers them compressed (a device streaming MJPEG); `None` otherwise. Frames read from
    /// files are named by [`crate::lossy_warning`] on their path.
    fn lossy_warning(&self) -> Option<String> {
        None
    }
}
