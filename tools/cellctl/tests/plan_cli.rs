//! `cellctl plan` on the report's 3-digit example: a target given out of counter-clockwise
//! order is planned as the same placements, and the text output says how it was read.

use std::process::Command;

/// `cellctl plan` on `problem` (the text of a PROBLEM.json): whether it succeeded, its
/// standard output and its standard error.
fn plan(problem: &str) -> (bool, String, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("problem.json");
    std::fs::write(&path, problem).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .args(["plan", path.to_str().unwrap()])
        .output()
        .unwrap();
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    (o.status.success(), text(&o.stdout), text(&o.stderr))
}

#[test]
fn an_out_of_order_target_is_read_counter_clockwise_and_said_so() {
    let shipped = include_str!("../../../config/examples/problem-3d.json");
    let (ok, given, _) = plan(shipped);
    assert!(ok && !given.contains("note:"), "{given}");
    let swapped = shipped.replace(
        r#""target": {"theta_deg": [0, 180, 270], "d_mm": [6, 90, 81]}"#,
        r#""target": {"theta_deg": [0, 270, 180], "d_mm": [6, 81, 90]}"#,
    );
    assert_ne!(swapped, shipped);
    let (ok, out, _) = plan(&swapped);
    assert!(ok, "{out}");
    let (note, rest) = out.split_once('\n').unwrap();
    assert!(
        note.starts_with("note: the target's fingers are taken counter-clockwise"),
        "{out}"
    );
    assert!(
        note.contains("(0.000, 180.000, 270.000) | (6.000, 90.000, 81.000)"),
        "{note}"
    );
    // The same placements, the same plan.
    assert_eq!(rest, given);
}

#[test]
fn a_target_angle_outside_one_turn_is_named_as_given() {
    let shipped = include_str!("../../../config/examples/problem-3d.json");
    let bad = shipped.replace(
        r#""target": {"theta_deg": [0, 180, 270]"#,
        r#""target": {"theta_deg": [0, 180, -90]"#,
    );
    assert_ne!(bad, shipped);
    let (ok, _, err) = plan(&bad);
    assert!(!ok);
    // not "digits 0 and 1 are -90° apart", of the fingers put in order
    assert!(
        err.contains("theta_deg[2] = -90: a finger's angle lies in [0°, 360°)"),
        "{err}"
    );
}
