//! One image file, delivered once.

use crate::{CameraError, Frame, FrameSource};
use opencv::core::{Mat, MatTraitConst};
use opencv::imgcodecs;
use std::path::Path;
use std::time::SystemTime;

/// Read an image file as 8-bit BGR; a missing, unreadable or undecodable file is an error
/// naming it and why (OpenCV's `imread` says only that it decoded nothing, so what the file
/// system knows is asked first).
pub fn read_image(path: &Path) -> Result<Mat, CameraError> {
    match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(CameraError::file(path, "no such image file"));
        }
        Err(e) => return Err(CameraError::file(path, format!("cannot be read: {e}"))),
        Ok(m) if m.is_dir() => {
            return Err(CameraError::file(
                path,
                "is a directory, not an image file (for a directory of images, [camera] source = \"directory\")",
            ));
        }
        Ok(m) if !m.is_file() => {
            return Err(CameraError::file(
                path,
                "is not a regular file (a device, a pipe or a socket), not an image file",
            ));
        }
        Ok(_) => {}
    }
    if let Err(e) = std::fs::File::open(path) {
        return Err(CameraError::file(path, format!("cannot be read: {e}")));
    }
    let name = path.display().to_string();
    let img = imgcodecs::imread(&name, imgcodecs::IMREAD_COLOR).map_err(|e| CameraError::cv(&name, e))?;
    if img.empty() {
        return Err(CameraError::file(
            path,
            "not a readable image (OpenCV could not decode it)",
        ));
    }
    Ok(img)
}

/// A source that delivers one image file once.
#[derive(Debug)]
pub struct ImageSource {
    name: String,
    image: Option<Mat>,
}

impl ImageSource {
    /// Open (and read) the image at `path`.
    pub fn open(path: &Path) -> Result<Self, CameraError> {
        Ok(Self {
            name: path.display().to_string(),
            image: Some(read_image(path)?),
        })
    }
}

impl FrameSource for ImageSource {
    fn next_frame(&mut self) -> Result<Option<Frame>, CameraError> {
        Ok(self.image.take().map(|image| Frame {
            seq: 0,
            timestamp: SystemTime::now(),
            source: self.name.clone(),
            image,
        }))
    }

    fn name(&self) -> &str {
        &self.name
    }
}
