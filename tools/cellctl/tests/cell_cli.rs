//! `cellctl cell`: the shipped graph checks and lists ports; a bad graph is refused
//! naming the culprit, with a non-zero exit.

use std::process::Command;

fn cellctl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cellctl"))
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
