//! What the cell's integration and fault-injection tests share: the programs built once
//! (`cellctl` and the six actors), and a rig on the shipped config (`cellctl::soak::Rig`:
//! the hardware hosted by the test process).
//!
//! The tests themselves are this crate's `[[test]]` targets: `cell_run.rs` (fresh and
//! stale state directories, stop, e-stop, half-created services), `end_to_end.rs` (a
//! four-job queue through the whole cell, plain and with a whole-cell crash), `soak.rs`
//! (SIGKILLs at seeded instants). The per-command tests of the CLI stay beside it
//! (`tools/cellctl/tests`).

use cellctl::soak::{Rig, RigOptions};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Once;

/// The repository's root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").canonicalize().unwrap()
}

/// Build `cellctl` and the six actor programs (once per test process), into the target
/// directory this test runs from.
pub fn build_programs() {
    static BUILD: Once = Once::new();
    BUILD.call_once(|| {
        let ok = Command::new(env!("CARGO"))
            .current_dir(repo())
            .args(["build", "-q", "--bins"])
            .args([
                "-p", "cellctl", "-p", "camera", "-p", "polygon", "-p", "grasp", "-p", "planner", "-p", "arm", "-p",
                "hand",
            ])
            .status()
            .unwrap()
            .success();
        assert!(ok, "building the cell's programs failed");
    });
}

/// The folder of the programs [`build_programs`] builds: the profile directory of the
/// target directory this test binary lives in (`target/debug/deps/NAME-HASH` →
/// `target/debug`).
pub fn programs() -> PathBuf {
    let exe = std::env::current_exe().expect("the test binary's path");
    let deps = exe.parent().expect("the test binary's folder");
    deps.parent().expect("the profile directory").to_path_buf()
}

/// The `cellctl` program, built.
pub fn cellctl() -> PathBuf {
    build_programs();
    programs().join("cellctl")
}

/// A rig's options on the shipped config with one job per bundled object named
/// (`config/objects/NAME.png`), the world at `time_scale`, the quicker grasp search of
/// the tests, answers waited for `answer_timeout_s`.
pub fn rig_options(jobs: &[&str], time_scale: f64, answer_timeout_s: f64) -> RigOptions {
    let root = repo();
    let cellctl = cellctl();
    RigOptions {
        config: root.join("config/cell.toml"),
        jobs: jobs
            .iter()
            .map(|o| root.join(format!("config/objects/{o}.png")))
            .collect(),
        time_scale,
        grasps: Some((2000, 8)),
        fast_restarts: true,
        programs: Some(programs()),
        cellctl,
        answer_timeout_s,
        verbose: std::env::var_os("CELL_VERBOSE").is_some(),
    }
}

/// That rig, started.
pub fn rig(jobs: &[&str], time_scale: f64, answer_timeout_s: f64) -> Rig {
    Rig::new(rig_options(jobs, time_scale, answer_timeout_s)).unwrap()
}
