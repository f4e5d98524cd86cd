//! What the cell tests share: the actor programs built once, and a rig on the shipped
//! config (`cellctl::soak::Rig`: the hardware hosted by the test process).

use cellctl::soak::{Rig, RigOptions};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Once;

/// The repository's root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// Build the six actor programs (once per test process).
pub fn build_actors() {
    static BUILD: Once = Once::new();
    BUILD.call_once(|| {
        let ok = Command::new(env!("CARGO"))
            .current_dir(repo())
            .args(["build", "-q", "--bins"])
            .args([
                "-p", "camera", "-p", "polygon", "-p", "grasp", "-p", "planner", "-p", "arm", "-p", "hand",
            ])
            .status()
            .unwrap()
            .success();
        assert!(ok, "building the actor programs failed");
    });
}

/// A rig's options on the shipped config with one job per bundled object named
/// (`config/objects/NAME.png`), the world at `time_scale`, the quicker grasp search of
/// the tests, answers waited for `answer_timeout_s`.
pub fn rig_options(jobs: &[&str], time_scale: f64, answer_timeout_s: f64) -> RigOptions {
    build_actors();
    let root = repo();
    let cellctl = PathBuf::from(env!("CARGO_BIN_EXE_cellctl"));
    RigOptions {
        config: root.join("config/cell.toml"),
        jobs: jobs
            .iter()
            .map(|o| root.join(format!("config/objects/{o}.png")))
            .collect(),
        time_scale,
        grasps: Some((2000, 8)),
        fast_restarts: true,
        programs: cellctl.parent().map(Path::to_path_buf),
        cellctl,
        answer_timeout_s,
        verbose: std::env::var_os("CELL_VERBOSE").is_some(),
    }
}

/// That rig, started.
#[allow(dead_code)] // used by cell_run.rs, not soak.rs
pub fn rig(jobs: &[&str], time_scale: f64, answer_timeout_s: f64) -> Rig {
    Rig::new(rig_options(jobs, time_scale, answer_timeout_s)).unwrap()
}
