//! One image file, delivered once.

use crate::{CameraError, Frame, FrameSource};
use opencv::core::{Mat, MatTraitConst};
use opencv::imgcodecs;
use std::path::Path;
use std::time::SystemTime;

/// Read an image file as 8-bit BGR; a missing, unreadable or undecodable file is an error
/// naming it and why ([`check_file`]).
pub fn read_image(path: &Path) -> Result<Mat, CameraError> {
    check_file(path, "image")?;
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

/// Whether `path` is a regular file this process can open, as an error naming it and why
/// otherwise: missing, a directory, a device or a pipe, empty (a file being written, or a
/// failed copy), or refused by the file system (its reason: "Permission denied"). OpenCV's readers say only that they decoded nothing, so what
/// the file system knows is asked first. `noun` is the kind of file wanted ("image", "video").
pub(crate) fn check_file(path: &Path, noun: &str) -> Result<(), CameraError> {
    let article = if noun.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    };
    match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(CameraError::file(path, format!("no such {noun} file")));
        }
        Err(e) => return Err(CameraError::file(path, format!("cannot be read: {e}"))),
        Ok(m) if m.is_dir() => {
            return Err(CameraError::file(
                path,
                format!(
                    "is a directory, not {article} {noun} file (for a directory of images, [camera] source = \"directory\")"
                ),
            ));
        }
        Ok(m) if !m.is_file() => {
            return Err(CameraError::file(
                path,
                format!("is not a regular file (a device, a pipe or a socket), not {article} {noun} file"),
            ));
        }
        Ok(m) if m.len() == 0 => {
            return Err(CameraError::file(
                path,
                format!("is empty (0 bytes), not {article} {noun} file"),
            ));
        }
        Ok(_) => {}
    }
    std::fs::File::open(path)
        .map(drop)
        .map_err(|e| CameraError::file(path, format!("cannot be read: {e}")))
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
