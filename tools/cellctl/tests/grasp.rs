//! `cellctl grasp` end to end: the JSON conventions of issue 3 recomputed from the
//! output, the non-zero exit with counted reasons, and clear errors for bad input.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Run `cellctl grasp` to completion (`output` waits, so no child outlives the test).
fn cellctl_grasp(object: &Path, hand: &Path, extra: &[&str]) -> Output {
    let r = root();
    Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .arg("grasp")
        .arg(object)
        .arg("--hand")
        .arg(hand)
        .arg("--current")
        .arg(r.join("config/examples/current-3d.json"))
        .arg("--config")
        .arg(r.join("config/cell.toml"))
        .args(["--grasps", "3000", "--spacing-mm", "2"])
        .args(extra)
        .output()
        .expect("cellctl runs")
}

fn scratch(name: &str, text: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn json_output_follows_the_stated_conventions() {
    let r = root();
    let svg = Path::new(env!("CARGO_TARGET_TMPDIR")).join("grasp-box.svg");
    let out = cellctl_grasp(
        &r.join("config/examples/object-box.json"),
        &r.join("config/hand.toml"),
        &["--json", "--svg", svg.to_str().unwrap()],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "contacts",
        "quality",
        "measure",
        "mu",
        "torque_scale_mm",
        "pregrasp_clearance_mm",
        "centre",
        "hand_yaw_deg",
        "thumb_contact",
        "target",
        "procedure",
        "candidates_considered",
        "candidates_skipped",
        "rejections",
        "viable",
        "chosen_because",
    ] {
        assert!(v.get(key).is_some(), "missing {key} in {v}");
    }
    assert_eq!(v["measure"], "epsilon");
    let c = v["pregrasp_clearance_mm"].as_f64().unwrap();
    let (px, py) = (num(&v["centre"]["x"]), num(&v["centre"]["y"]));
    let contacts = v["contacts"].as_array().unwrap();
    let n = contacts.len();
    assert_eq!(n, 3);
    let thumb = v["thumb_contact"].as_u64().unwrap() as usize;
    let yaw = num(&v["hand_yaw_deg"]);
    let theta: Vec<f64> = v["target"]["theta_deg"].as_array().unwrap().iter().map(num).collect();
    let d: Vec<f64> = v["target"]["d_mm"].as_array().unwrap().iter().map(num).collect();
    let ang = |k: &Value| (num(&k["y"]) - py).atan2(num(&k["x"]) - px).to_degrees();
    // The yaw is the direction from the centre to the thumb's contact.
    assert!(((ang(&contacts[thumb]) - yaw + 540.0).rem_euclid(360.0) - 180.0).abs() < 1e-6);
    let mut prev = -1.0;
    for i in 0..n {
        let k = &contacts[(thumb + i) % n];
        // Digit i at contact (thumb + i) mod n, theta counter-clockwise from the yaw,
        // increasing with i (contacts counter-clockwise around the centre).
        let t = (ang(k) - yaw).rem_euclid(360.0);
        let dt = (t - theta[i] + 540.0).rem_euclid(360.0) - 180.0;
        assert!(dt.abs() < 1e-6, "digit {i}: {t} vs {}", theta[i]);
        assert!(theta[i] > prev);
        prev = theta[i];
        // d_i = |f_i - P| + c.
        let dist = (num(&k["x"]) - px).hypot(num(&k["y"]) - py);
        assert!((d[i] - dist - c).abs() < 1e-6, "digit {i}: d {} vs {}", d[i], dist + c);
        // Unit outward normal; the touching point (x, y) - r n lies on the object's
        // outline (the box is [-40, 40] x [-25, 25], r = 8 from hand.toml).
        let (nx, ny) = (num(&k["nx"]), num(&k["ny"]));
        assert!((nx.hypot(ny) - 1.0).abs() < 1e-9);
        let (tx, ty) = (num(&k["x"]) - 8.0 * nx, num(&k["y"]) - 8.0 * ny);
        let on_edge = ((tx.abs() - 40.0).abs() < 0.05 && ty.abs() <= 25.05)
            || ((ty.abs() - 25.0).abs() < 0.05 && tx.abs() <= 40.05);
        assert!(on_edge, "touching point ({tx}, {ty})");
    }
    assert!(num(&v["quality"]) > 0.0);
    assert!(v["procedure"]["instructions"].is_array(), "{}", v["procedure"]);
    let svg = std::fs::read_to_string(svg).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("<path") && svg.contains("<circle"));
}

#[test]
fn an_object_without_grasp_exits_non_zero_with_the_reasons_counted() {
    let r = root();
    let hand = scratch(
        "tiny-hand.toml",
        "digits = 3\nthumb_mm = [0.0, 20.0]\nfinger_mm = [0.0, 20.0]\ngamma_deg = 45.0\nfingertip_radius_mm = 8.0\n",
    );
    // No fingertip sets in this config: the hand's own (too short) limits are used.
    let cfg = scratch("no-sets.toml", "[grasp]\nseed = 3\n");
    let out = Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .arg("grasp")
        .arg(r.join("config/examples/object-box.json"))
        .arg("--hand")
        .arg(&hand)
        .arg("--current")
        .arg(scratch(
            "tiny-current.json",
            r#"{"theta_deg": [0, 120, 240], "d_mm": [10, 10, 10]}"#,
        ))
        .arg("--config")
        .arg(&cfg)
        .args(["--grasps", "2000", "--spacing-mm", "2", "--json"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no valid grasp") && err.contains("unreachable_limits"),
        "{err}"
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["error"], "no_grasp");
    let total: u64 = v["rejections"]
        .as_object()
        .unwrap()
        .values()
        .map(|k| k.as_u64().unwrap())
        .sum();
    assert_eq!(total, 2000, "every placement carries a reason: {v}");
    assert_eq!(v["considered"], 2000);
}

#[test]
fn bad_objects_are_named_errors() {
    let r = root();
    let bow = scratch("bow.json", r#"{"outline_mm": [[0, 0], [40, 40], [40, 0], [0, 40]]}"#);
    let out = cellctl_grasp(&bow, &r.join("config/hand.toml"), &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bow.json") && err.contains("self-intersecting"), "{err}");
    let mu = scratch(
        "bad-mu.json",
        r#"{"outline_mm": [[0, 0], [40, 0], [40, 40]], "mu": -1}"#,
    );
    let out = cellctl_grasp(&mu, &r.join("config/hand.toml"), &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad-mu.json") && err.contains("mu = -1"), "{err}");
    // A misspelt key is refused by name, not ignored.
    let typo = scratch(
        "typo.json",
        r#"{"outline_mm": [[0, 0], [40, 0], [40, 40]], "fingertip_radius": 3}"#,
    );
    let out = cellctl_grasp(&typo, &r.join("config/hand.toml"), &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("typo.json") && err.contains("unknown field `fingertip_radius`"),
        "{err}"
    );
    // A hand that cannot grasp is named as the hand.
    let one = scratch(
        "one-digit.toml",
        "digits = 1\nthumb_mm = [0.0, 100.0]\nfinger_mm = [0.0, 100.0]\ngamma_deg = 45.0\nfingertip_radius_mm = 8.0\n",
    );
    let out = cellctl_grasp(&r.join("config/examples/object-box.json"), &one, &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("with the hand") && err.contains("one-digit.toml") && err.contains("at least 2"),
        "{err}"
    );
}
