//! Helpers of the polygon integration tests: the fixture and shared image sets, and scoring.
#![allow(dead_code)]

pub mod frames;

use opencv::core::Mat;
use polygon::dataset::{self, GroundTruth};
use polygon::{Homography, ObjectOutline, Polygonizer, metrics};
use std::path::PathBuf;

/// The accuracy targets (issue 4), for the tests that score against them.
#[allow(unused_imports)]
pub use polygon::metrics::{MAX_HAUSDORFF_MM, MIN_IOU};

/// The repository's fixtures: the cell's bundled images, `config/objects/`, and this crate's
/// own, `actors/polygon/tests/fixtures/` (crops the cell does not run jobs on: the Rubik's cube,
/// whose hard-shadow variant tests two lights close together). With `CELL_CONDITIONS_ON_SHARED`
/// set, the shared YCB renderings instead (to score the harder conditions on all 14; not every
/// variant meets the targets there, docs/vision.md).
pub fn fixtures() -> Vec<GroundTruth> {
    if std::env::var_os("CELL_CONDITIONS_ON_SHARED").is_some() {
        return shared_set().expect("CELL_CONDITIONS_ON_SHARED is set but ../shared/objects is not present");
    }
    let mut set = dataset::load(&workspace().join("config/objects")).expect("config/objects/objects.json");
    set.extend(
        dataset::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures"))
            .expect("tests/fixtures/objects.json"),
    );
    set
}

/// The shared YCB renderings, when this machine has them (`../shared/objects` next to the
/// workspace, or `$CELL_SHARED_OBJECTS`).
pub fn shared_set() -> Option<Vec<GroundTruth>> {
    let dir = std::env::var_os("CELL_SHARED_OBJECTS")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join("../shared/objects"));
    dir.join("objects.json")
        .is_file()
        .then(|| dataset::load(&dir).expect("shared objects.json"))
}

/// The workspace root.
pub fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Read an image of a set.
pub fn image(gt: &GroundTruth) -> Mat {
    camera::read_image(&gt.image).expect("image")
}

/// Polygonize with the default settings.
pub fn run(img: &Mat, h: Homography) -> Result<ObjectOutline, polygon::PolygonError> {
    Polygonizer::new(shared::PolygonSection::default(), h)
        .unwrap()
        .polygonize_mat(img)
}

/// `(IoU, Hausdorff mm)` of an outline against a ground-truth ring.
pub fn score(out: &ObjectOutline, truth: &[[f64; 2]]) -> (f64, f64) {
    (
        metrics::iou(&out.outline_mm, truth),
        metrics::hausdorff(&out.outline_mm, truth),
    )
}
