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
    /// The pixel format the device streams (its FOURCC, such as `YUYV` or `MJPG`), when the
    /// driver reports one.
    format: Option<String>,
}

/// The four characters of a FOURCC code as OpenCV reports it (`CAP_PROP_FOURCC`, a number);
/// `None` for 0 or a code that is not four printable characters.
fn fourcc_text(code: f64) -> Option<String> {
    let c = code as u32;
    let text: String = c.to_le_bytes().iter().map(|&b| b as char).collect();
    (c != 0 && text.chars().all(|ch| ch.is_ascii_graphic() || ch == ' ')).then(|| text.trim_end().to_string())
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
            format: None,
        };
        src.cap
            .set(videoio::CAP_PROP_FRAME_WIDTH, f64::from(width))
            .map_err(|e| err(e.message))?;
        src.cap
            .set(videoio::CAP_PROP_FRAME_HEIGHT, f64::from(height))
            .map_err(|e| err(e.message))?;
        src.format = src.cap.get(videoio::CAP_PROP_FOURCC).ok().and_then(fourcc_text);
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

    fn lossy_warning(&self) -> Option<String> {
        let format = self.format.as_deref()?;
        matches!(format, "MJPG" | "JPEG" | "H264" | "HEVC")
            .then(|| crate::lossy_text(&format!("{} streams {format}", self.name)))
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
    fn fourcc_codes_read_as_text() {
        let code = |s: &[u8; 4]| u32::from_le_bytes(*s) as f64;
        assert_eq!(fourcc_text(code(b"YUYV")).as_deref(), Some("YUYV"));
        assert_eq!(fourcc_text(code(b"MJPG")).as_deref(), Some("MJPG"));
        assert_eq!(fourcc_text(0.0), None);
        assert_eq!(fourcc_text(code(&[1, 2, 3, 4])), None);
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
