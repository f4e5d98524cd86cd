//! `cellctl arm` and `cellctl calibrate-time` as processes.

use std::process::Command;

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn cellctl(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cellctl")).args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr),
    )
}

#[test]
fn calibrate_time_rewrites_the_time_model_and_keeps_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("cell.toml");
    let shipped = std::fs::read_to_string(format!("{ROOT}/config/cell.toml")).unwrap();
    let edited = shipped
        .replace("press_s = 0.95", "press_s = 7.0")
        .replace("switch_s = 2.46", "switch_s = 9.0");
    assert_ne!(edited, shipped);
    std::fs::write(&cfg, &edited).unwrap();
    let hand = format!("{ROOT}/config/hand.toml");
    let (ok, text) = cellctl(&["calibrate-time", "--config", cfg.to_str().unwrap(), "--hand", &hand]);
    assert!(ok, "{text}");
    assert!(text.contains("worst"), "{text}");
    let after = std::fs::read_to_string(&cfg).unwrap();
    // the shipped figures are what the command derives; comments and tables kept
    assert_eq!(
        after, shipped,
        "config/cell.toml's [time_model] is stale: run cellctl calibrate-time --config config/cell.toml --hand config/hand.toml"
    );
    // a bad [arm] key is named and the file is left alone
    std::fs::write(&cfg, edited.replace("press_depth_mm = 4.0", "press_depth_mm = -1.0")).unwrap();
    let (ok, text) = cellctl(&["calibrate-time", "--config", cfg.to_str().unwrap(), "--hand", &hand]);
    assert!(!ok && text.contains("arm.hand.press_depth_mm"), "{text}");
    assert!(std::fs::read_to_string(&cfg).unwrap().contains("press_depth_mm = -1.0"));
}

#[test]
fn cellctl_arm_prints_validated_motions() {
    let (ok, text) = cellctl(&["arm", &format!("{ROOT}/config/examples/arm-3.json")]);
    assert!(ok && text.contains("validated") && text.contains("press"), "{text}");
    let (ok, text) = cellctl(&["arm", &format!("{ROOT}/config/examples/problem-3d.json")]);
    assert!(!ok && text.contains("arm.hand.module_length_mm"), "{text}");
}
