//! What the measuring examples share: the image set they run on, and the frames other sources
//! deliver ([`frames`], the conditions test's own file).

// Not every example uses it.
#[allow(dead_code)]
#[path = "../../tests/common/frames.rs"]
pub mod frames;

use polygon::dataset::{self, GroundTruth};
use std::path::PathBuf;

/// The image set named by the first command-line argument (a directory holding an
/// `objects.json`), by default `../shared/objects` beside the workspace.
pub fn image_set_from_args() -> anyhow::Result<Vec<GroundTruth>> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or(root.join("../shared/objects"));
    Ok(dataset::load(&dir)?)
}
