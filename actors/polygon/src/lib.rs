//! Polygonization of the object on the table (report §V-A) and camera-to-table calibration.
//!
//! A top-down image of one object lying on the table becomes the object's outer outline in
//! table millimetres, counter-clockwise, ready for grasp selection:
//!
//! ```no_run
//! use polygon::{CameraFile, Polygonizer};
//! let h = CameraFile::load("config/objects/011_banana.camera.toml".as_ref()).unwrap().homography().unwrap();
//! let p = Polygonizer::new(shared::PolygonSection::default(), h).unwrap();
//! let img = camera::read_image("config/objects/011_banana.png".as_ref()).unwrap();
//! let out = p.polygonize_mat(&img).unwrap();
//! println!("{} vertices, {:.0} mm²", out.outline_mm.len(), out.area_mm2);
//! ```
//!
//! Stages, one module each: [`TableModel`] (contrast balancing by flat-fielding), [`Features`],
//! [`codec`] (a JPEG grid in the frame), [`segment`] (background-model thresholding and
//! morphology, on the frame reduced 2x),
//! [`blob`] (choice of the object), [`shadow`] (grey parts told from shadows by how shadows look; [`distance`] to the blob),
//! [`tint`] (faintly tinted grey parts told from shadows by the direction of their colour),
//! [`refine`] (sub-pixel edge, at full resolution in a window around the object), [`flank`] (flanks falling away: the edge at the foot of their ramp), [`geometry`] (Douglas–Peucker, orientation), [`Polygonizer`]
//! (the whole), and apart: [`metrics`] (IoU and Hausdorff against ground truth), [`calibrate`]
//! (chessboard → homography), [`svg`] (overlay), [`baseline`] (plain Otsu-and-contour, for the
//! benchmark's ratio).
//!
//! The per-pixel loops (exposure, the feature planes, the chamfer distance, the valley rule, the
//! refinement's contrast planes and half-contrast decision) are compiled twice, for baseline
//! x86-64 (SSE2) and for AVX2, and the CPU picks the clone at run time (`multiversion`): the same
//! integer and IEEE operations in the same order (AVX2 brings no fused multiply-add), so the same
//! outlines to the bit (checked on the 14 shared renderings and their 56 variants), 4–13 %
//! faster on the banana's and the plate's frames (docs/vision.md; the whole crate built for
//! x86-64-v3 gains more, but gives a binary that dies on a CPU without AVX2). The feature
//! `baseline-only` builds the baseline alone, so that an AVX2 machine can test what an older CPU
//! runs (`cargo xtask test` does).
#![deny(missing_docs)]

pub mod actor;
mod background;
pub mod baseline;
pub mod blob;
pub mod calibrate;
pub mod codec;
pub mod dataset;
pub mod distance;
mod error;
mod features;
pub mod flank;
pub mod geometry;
mod homography;
mod image;
pub mod metrics;
mod pipeline;
pub mod refine;
pub mod segment;
pub mod shadow;
pub mod svg;
pub mod tint;

pub use background::TableModel;
pub use blob::Blob;
pub use error::PolygonError;
pub use features::Features;
pub use homography::{CameraFile, Homography};
pub use image::Bgr;
pub use pipeline::{MAX_SATURATED_PERCENT, MIN_SPREAD, ObjectOutline, Polygonizer, check_exposure};
