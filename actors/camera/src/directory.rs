//! The images of a directory, in file-name order, optionally looping.

use crate::{CameraError, Frame, FrameSource, read_image};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// File extensions taken as images.
const EXTENSIONS: &[&str] = &["png", "jpg", "jpeg", "bmp", "tif", "tiff", "pgm", "ppm"];

/// A source that delivers the images of a directory in name order.
#[derive(Debug)]
pub struct DirectorySource {
    name: String,
    files: Vec<PathBuf>,
    next: usize,
    seq: u64,
    looping: bool,
}

impl DirectorySource {
    /// List the images of `dir` (by extension, sorted by file name). An empty directory is an error.
    pub fn open(dir: &Path, looping: bool) -> Result<Self, CameraError> {
        let entries = std::fs::read_dir(dir).map_err(|e| CameraError::file(dir, format!("cannot list: {e}")))?;
        let mut files: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.is_file()
                    && p.extension()
                        .and_then(|e| e.to_str())
                        .is_some_and(|e| EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
            })
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(CameraError::file(dir, "directory holds no image files"));
        }
        Ok(Self {
            name: dir.display().to_string(),
            files,
            next: 0,
            seq: 0,
            looping,
        })
    }

    /// The files, in delivery order.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }
}

impl FrameSource for DirectorySource {
    fn next_frame(&mut self) -> Result<Option<Frame>, CameraError> {
        if self.next == self.files.len() {
            if !self.looping {
                return Ok(None);
            }
            self.next = 0;
        }
        let path = &self.files[self.next];
        let image = read_image(path)?;
        self.next += 1;
        let seq = self.seq;
        self.seq += 1;
        Ok(Some(Frame {
            seq,
            timestamp: SystemTime::now(),
            source: path.display().to_string(),
            image,
        }))
    }

    fn name(&self) -> &str {
        &self.name
    }
}
