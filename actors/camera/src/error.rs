//! The camera's typed errors; each names the device or file.

/// A source that cannot be opened or read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CameraError {
    /// The V4L2 device does not exist or cannot be opened.
    #[error("camera device {device:?}: {message}")]
    Device {
        /// The device as configured (index or path).
        device: String,
        /// What went wrong.
        message: String,
    },
    /// A file or directory is missing or not readable as an image or video.
    #[error("frame source {path}: {message}")]
    File {
        /// The file or directory.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// An OpenCV call failed while reading a frame.
    #[error("camera source {source_name}: OpenCV: {message}")]
    OpenCv {
        /// The source being read.
        source_name: String,
        /// OpenCV's message.
        message: String,
    },
}

impl CameraError {
    pub(crate) fn file(path: &std::path::Path, message: impl Into<String>) -> Self {
        Self::File {
            path: path.display().to_string(),
            message: message.into(),
        }
    }

    pub(crate) fn cv(source_name: &str, e: opencv::Error) -> Self {
        Self::OpenCv {
            source_name: source_name.to_string(),
            message: e.message,
        }
    }
}
