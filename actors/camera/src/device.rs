//! A V4L2 camera device.

use crate::{CameraError, Frame, FrameSource};
use opencv::core::{Mat, MatTraitConst};
use opencv::prelude::{VideoCaptureTrait, VideoCaptureTraitConst};
use opencv::videoio::{self, VideoCapture};
use std::time::SystemTime;

/// A live V4L2 device.
pub struct DeviceSource {
    name: String,
    cap: VideoCapture,
    seq: u64,
}

/// `"0"` → index 0; anything else is a device path.
fn parse_device(device: &str) -> Result<Option<i32>, String> {
    let d = device.trim();
    if d.is_empty() {
        return Err("empty device: give an index such as \"0\" or a path such as \"/dev/video0\"".into());
    }
    Ok(d.parse::<i32>().ok())
}

impl DeviceSource {
    /// Open `device` (index or path) with V4L2 and request `width` x `height`.
    pub fn open(device: &str, width: u32, height: u32) -> Result<Self, CameraError> {
        let err = |message: String| CameraError::Device {
            device: device.to_string(),
            message,
        };
        let index = parse_device(device).map_err(err)?;
        if index.is_none() && !std::path::Path::new(device).exists() {
            return Err(err("no such device".into()));
        }
        let cap = match index {
            Some(i) => VideoCapture::new(i, videoio::CAP_V4L2),
            None => VideoCapture::from_file(device, videoio::CAP_V4L2),
        }
        .map_err(|e| err(e.message))?;
        if !cap.is_opened().map_err(|e| err(e.message))? {
            return Err(err(
                "cannot be opened (missing, busy or not a V4L2 capture device)".into()
            ));
        }
        let mut src = Self {
            name: device.to_string(),
            cap,
            seq: 0,
        };
        src.cap
            .set(videoio::CAP_PROP_FRAME_WIDTH, f64::from(width))
            .map_err(|e| err(e.message))?;
        src.cap
            .set(videoio::CAP_PROP_FRAME_HEIGHT, f64::from(height))
            .map_err(|e| err(e.message))?;
        Ok(src)
    }
}

impl FrameSource for DeviceSource {
    fn next_frame(&mut self) -> Result<Option<Frame>, CameraError> {
        let mut image = Mat::default();
        let ok = self.cap.read(&mut image).map_err(|e| CameraError::Device {
            device: self.name.clone(),
            message: e.message,
        })?;
        if !ok || image.empty() {
            return Err(CameraError::Device {
                device: self.name.clone(),
                message: "delivered no frame".into(),
            });
        }
        let seq = self.seq;
        self.seq += 1;
        Ok(Some(Frame {
            seq,
            timestamp: SystemTime::now(),
            source: self.name.clone(),
            image,
        }))
    }

    fn name(&self) -> &str {
        &self.name
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_or_path() {
        assert_eq!(parse_device("0"), Ok(Some(0)));
        assert_eq!(parse_device("/dev/video3"), Ok(None));
        assert!(parse_device("  ").is_err());
    }

    #[test]
    fn missing_device_is_named() {
        let e = DeviceSource::open("/dev/video-does-not-exist", 640, 480)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("/dev/video-does-not-exist"), "{e}");
    }
}
