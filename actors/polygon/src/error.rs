//! Typed errors of polygonization and calibration.

/// Why no outline could be extracted. Never a garbage polygon: each case is an error.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PolygonError {
    /// The image is empty or not 8-bit with 1, 3 or 4 channels.
    #[error("image: {0}")]
    BadImage(String),
    /// The image is (nearly) uniform: lens cap, dead sensor, blank frame.
    #[error(
        "image is blank: grey-level spread {spread:.1} (of 255) is below {min:.1}: a covered or unlit lens, or an evenly lit table with nothing on it"
    )]
    Blank {
        /// Standard deviation of the grey levels.
        spread: f64,
        /// Smallest spread accepted.
        min: f64,
    },
    /// Too many pixels are saturated to see the table.
    #[error(
        "image is saturated: {percent:.0} % of the pixels are at 255 (at most {max:.0} % allowed); reduce exposure"
    )]
    Saturated {
        /// Percentage of saturated pixels.
        percent: f64,
        /// Largest percentage accepted.
        max: f64,
    },
    /// No blob larger than a speck: nothing on the table.
    #[error(
        "empty table: no blob larger than polygon.min_blob_mm2 = {min_blob_mm2} mm² (largest seen {largest_mm2:.0} mm²)"
    )]
    EmptyTable {
        /// The speck threshold.
        min_blob_mm2: f64,
        /// The largest blob seen.
        largest_mm2: f64,
    },
    /// The chosen object touches the image border, so part of it is not seen.
    #[error(
        "object cut by the image border (blob of {area_mm2:.0} mm² touches the {side} edge); move the object or the camera"
    )]
    CutByBorder {
        /// Blob area.
        area_mm2: f64,
        /// Which edge.
        side: &'static str,
    },
    /// The table could not be told apart from the object.
    #[error("no table visible: {0}")]
    NoTable(String),
    /// The extracted outline is degenerate (too few vertices, zero area or self-intersecting).
    #[error("degenerate outline: {0}")]
    Degenerate(String),
    /// The chessboard's description (`COLSxROWS`, the square size) is not one a calibration
    /// can use.
    #[error("chessboard: {0}")]
    BadBoard(String),
    /// The homography is singular or maps the image to infinity.
    #[error("homography: {0}")]
    Homography(String),
    /// A file (camera TOML, image) cannot be read or written.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// OpenCV failed.
    #[error("OpenCV in {stage}: {message}")]
    OpenCv {
        /// Pipeline stage.
        stage: &'static str,
        /// OpenCV's message.
        message: String,
    },
}

/// Map an OpenCV error, naming the stage.
pub(crate) fn cv(stage: &'static str) -> impl FnOnce(opencv::Error) -> PolygonError {
    move |e| PolygonError::OpenCv {
        stage,
        message: e.message,
    }
}
