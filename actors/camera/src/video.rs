//! A video file, optionally looping.

use crate::{CameraError, Frame, FrameSource};
use opencv::core::{Mat, MatTraitConst};
use opencv::prelude::{VideoCaptureTrait, VideoCaptureTraitConst};
use opencv::videoio::{self, VideoCapture};
use std::path::Path;
use std::time::SystemTime;

/// A source that decodes a video file frame by frame.
pub struct VideoSource {
    name: String,
    cap: VideoCapture,
    seq: u64,
    looping: bool,
}

impl VideoSource {
    /// Open the video at `path`; a missing or unreadable file ([`crate::image::check_file`]) or
    /// one no backend can decode is an error naming it.
    pub fn open(path: &Path, looping: bool) -> Result<Self, CameraError> {
        crate::image::check_file(path, "video")?;
        let name = path.display().to_string();
        let cap = VideoCapture::from_file(&name, videoio::CAP_ANY).map_err(|e| CameraError::cv(&name, e))?;
        if !cap.is_opened().map_err(|e| CameraError::cv(&name, e))? {
            return Err(CameraError::file(path, "no OpenCV video backend can open it"));
        }
        Ok(Self {
            name,
            cap,
            seq: 0,
            looping,
        })
    }

    fn read(&mut self) -> Result<Option<Mat>, CameraError> {
        let mut m = Mat::default();
        let ok = self.cap.read(&mut m).map_err(|e| CameraError::cv(&self.name, e))?;
        Ok((ok && !m.empty()).then_some(m))
    }
}

impl FrameSource for VideoSource {
    fn next_frame(&mut self) -> Result<Option<Frame>, CameraError> {
        let mut img = self.read()?;
        if img.is_none() && self.looping && self.seq > 0 {
            self.cap
                .set(videoio::CAP_PROP_POS_FRAMES, 0.0)
                .map_err(|e| CameraError::cv(&self.name, e))?;
            img = self.read()?;
        }
        Ok(img.map(|image| {
            let seq = self.seq;
            self.seq += 1;
            Frame {
                seq,
                timestamp: SystemTime::now(),
                source: self.name.clone(),
                image,
            }
        }))
    }

    fn name(&self) -> &str {
        &self.name
    }
}
