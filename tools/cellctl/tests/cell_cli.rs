//! `cellctl cell`: the shipped graph checks and lists ports; a bad graph is refused
//! naming the culprit, with a non-zero exit.

use std::path::Path;
use std::process::Command;

/// `cellctl cell ARGS`, run from the repository's root as the README's commands are (without
/// `--config`, the embedded config reads its paths from the working directory's `config/`).
fn cellctl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .arg("cell")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn the_shipped_graph_checks_and_lists_ports() {
    let o = cellctl(&["--json"]);
    assert!(o.status.success(), "{o:?}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["cell"], "cell");
    let planner = v["actors"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == "planner")
        .unwrap();
    assert_eq!(planner["inputs"][0]["service"], "cell/planner/request");
    assert_eq!(planner["outputs"][0]["type"], "procedure");
}

#[test]
fn a_type_mismatch_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let text = include_str!("../../../config/cell.toml").replace(
        "name = \"planner/procedure\"\ntype = \"procedure\"",
        "name = \"planner/procedure\"\ntype = \"frame\"",
    );
    let path = dir.path().join("cell.toml");
    std::fs::write(&path, text).unwrap();
    let o = cellctl(&["--config", path.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("type mismatch") && err.contains("\"planner/procedure\""),
        "{err}"
    );
}

/// The deployment overrides of the environment (a systemd unit's `EnvironmentFile`) reach
/// the loaded config: `[hand] port` and the arm actor's `--controller`; a bad value is
/// refused naming the variable.
#[test]
fn environment_overrides_the_hand_port_and_the_arm_bridge() {
    let run = |vars: &[(&str, &str)]| {
        Command::new(env!("CARGO_BIN_EXE_cellctl"))
            .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
            .args(["cell", "--json", "--config", "config/cell.toml"])
            .env_remove("HANDCELL_HAND_PORT")
            .env_remove("HANDCELL_ARM_CONTROLLER")
            .envs(vars.iter().copied())
            .output()
            .unwrap()
    };
    let arm_args = |v: &serde_json::Value| {
        v["actors"]
            .as_array()
            .unwrap()
            .iter()
            .find(|a| a["kind"] == "arm")
            .unwrap()["args"]
            .clone()
    };
    let o = run(&[]);
    assert!(o.status.success(), "{o:?}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["hand_port"], "/tmp/handcell/ttyHAND");
    assert_eq!(arm_args(&v), serde_json::json!([]));

    let o = run(&[
        ("HANDCELL_HAND_PORT", "/dev/handcell"),
        ("HANDCELL_ARM_CONTROLLER", "192.168.1.20:7301"),
    ]);
    assert!(o.status.success(), "{o:?}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["hand_port"], "/dev/handcell");
    assert_eq!(arm_args(&v), serde_json::json!(["--controller", "192.168.1.20:7301"]));

    let o = run(&[("HANDCELL_ARM_CONTROLLER", "192.168.1.20")]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("HANDCELL_ARM_CONTROLLER") && err.contains("HOST:PORT"),
        "{err}"
    );
}

/// A folder holding the shipped hand file and camera calibration where the shipped cell config
/// names them (relative to its folder), and the path that config is to be written to.
fn cell_folder() -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("hand.toml"), SHIPPED_HAND).unwrap();
    std::fs::create_dir(dir.path().join("objects")).unwrap();
    std::fs::write(dir.path().join("objects/011_banana.camera.toml"), SHIPPED_CALIBRATION).unwrap();
    let path = dir.path().join("cell.toml");
    (dir, path)
}

const SHIPPED_CELL: &str = include_str!("../../../config/cell.toml");
const SHIPPED_HAND: &str = include_str!("../../../config/hand.toml");
const SHIPPED_CALIBRATION: &str = include_str!("../../../config/objects/011_banana.camera.toml");

/// `cellctl cell --config CONFIG` with `text` written to it first: exit 0.
fn accepted(config: &Path, text: &str) {
    std::fs::write(config, text).unwrap();
    let o = cellctl(&["--config", config.to_str().unwrap()]);
    assert!(o.status.success(), "{o:?}");
}

/// `cellctl cell --config CONFIG` with `text` written to it first: a non-zero exit, and its stderr.
fn refused(config: &Path, text: &str) -> String {
    std::fs::write(config, text).unwrap();
    let o = cellctl(&["--config", config.to_str().unwrap()]);
    assert!(!o.status.success(), "{o:?}");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_missing_or_invalid_hand_file_is_refused_naming_its_key() {
    let (dir, path) = cell_folder();
    accepted(&path, SHIPPED_CELL);
    let err = refused(
        &path,
        &SHIPPED_CELL.replace("hand = \"hand.toml\"", "hand = \"no-such-hand.toml\""),
    );
    assert!(
        err.contains(&format!(
            "[cell] hand = {:?}",
            dir.path().join("no-such-hand.toml").display().to_string()
        )) && err.contains("No such file"),
        "{err}"
    );
    // A radius the arm's geometry does not repeat.
    let other = SHIPPED_HAND.replace("fingertip_radius_mm = 8.0", "fingertip_radius_mm = 5.0");
    assert_ne!(other, SHIPPED_HAND);
    std::fs::write(dir.path().join("hand.toml"), other).unwrap();
    let err = refused(&path, SHIPPED_CELL);
    assert!(
        err.contains("[arm.hand] fingertip_radius_mm = 8 differs from the hand file's fingertip_radius_mm = 5"),
        "{err}"
    );
    std::fs::write(dir.path().join("hand.toml"), "digits = 99\n").unwrap();
    let err = refused(&path, SHIPPED_CELL);
    let resolved = dir.path().join("hand.toml").display().to_string();
    assert!(err.contains(&format!("[cell] hand = {resolved:?}")), "{err}");
}

#[test]
fn a_missing_or_invalid_camera_calibration_is_refused_naming_its_key() {
    let (dir, path) = cell_folder();
    let key = "calibration = \"objects/011_banana.camera.toml\"";
    assert!(SHIPPED_CELL.contains(key));
    let with = |calibration: &Path| {
        SHIPPED_CELL.replace(key, &format!("calibration = {:?}", calibration.display().to_string()))
    };
    let err = refused(&path, &with(&dir.path().join("no-such.camera.toml")));
    assert!(
        err.contains("[camera] calibration =") && err.contains("no-such.camera.toml") && err.contains("No such file"),
        "{err}"
    );
    // A singular homography.
    let bad = dir.path().join("bad.camera.toml");
    std::fs::write(&bad, "homography_px_to_table_mm = [1, 0, 0, 2, 0, 0, 0, 0, 1]\n").unwrap();
    let err = refused(&path, &with(&bad));
    assert!(
        err.contains("[camera] calibration =") && err.contains("bad.camera.toml"),
        "{err}"
    );
    // The shipped one, relative to the config's folder: found there, although the working
    // directory (the repository's root) has no `objects/`.
    accepted(&path, SHIPPED_CELL);
    std::fs::remove_file(dir.path().join("objects/011_banana.camera.toml")).unwrap();
    let err = refused(&path, SHIPPED_CELL);
    assert!(
        err.contains(&format!(
            "{}",
            dir.path().join("objects/011_banana.camera.toml").display()
        )),
        "{err}"
    );
}

#[test]
fn a_drop_off_out_of_the_arm_s_reach_is_refused_naming_its_key() {
    let (_dir, path) = cell_folder();
    let key = "drop_off = { x_mm = 0.0, y_mm = 550.0,";
    assert!(SHIPPED_CELL.contains(key));
    let err = refused(
        &path,
        &SHIPPED_CELL.replace(key, "drop_off = { x_mm = 0.0, y_mm = 5500.0,"),
    );
    assert!(
        err.contains("cell_geometry.drop_off (x 0.0 y 5500.0") && err.contains("outside arm.reach_mm"),
        "{err}"
    );
}
