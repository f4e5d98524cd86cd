//! `cellctl polygon` end to end on a fixture: the JSON is the OBJECT.json format `cellctl grasp`
//! reads, with the C-space outline 8 mm (the hand's fingertip radius) outside the outline.

use std::process::Command;

fn cellctl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .expect("run cellctl")
}

#[test]
fn json_outline_and_cspace_outline() {
    let out = cellctl(&[
        "polygon",
        "config/objects/011_banana.png",
        "--camera",
        "config/objects/011_banana.camera.toml",
        "--hand",
        "config/hand.toml",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let ring = |k: &str| -> Vec<[f64; 2]> { serde_json::from_value(v[k].clone()).unwrap() };
    let (outline, cspace) = (ring("outline_mm"), ring("cspace_outline_mm"));
    assert!(outline.len() >= 10);
    let area = v["area_mm2"].as_f64().unwrap();
    assert!((area - 7345.0).abs() < 0.05 * 7345.0, "banana area {area} mm²");
    assert!(v["pixels"].as_u64().unwrap() > 5000);
    // `cellctl grasp` reads it as OBJECT.json, every key known.
    let obj: grasp::ObjectFile = serde_json::from_value(v.clone()).unwrap();
    assert_eq!(obj.outline_mm, outline);
    // Every C-space vertex lies one fingertip radius (config/hand.toml: 8 mm) from the outline.
    let o = shared::Outline::new(outline).unwrap();
    for p in &cspace {
        let d = o.boundary_distance(*p);
        assert!(
            (d - 8.0).abs() < 0.05,
            "C-space vertex {p:?} is {d:.3} mm from the outline"
        );
    }
}

#[test]
fn inline_homography_and_errors_name_the_problem() {
    let h = "0.8333333333,0,-52.0833333419,0,-0.8333333333,109.5833333369,0,0,1";
    let out = cellctl(&["polygon", "config/objects/011_banana.png", "--homography", h]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).contains("vertices"));
    let out = cellctl(&["polygon", "no/such.png", "--homography", h]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such.png"));
    let out = cellctl(&["polygon", "config/objects/011_banana.png", "--homography", "1,2,3"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("3 numbers"));
    // A negative tolerance reaches the check that names it (not clap's "unexpected argument").
    let out = cellctl(&[
        "polygon",
        "config/objects/011_banana.png",
        "--homography",
        h,
        "--tolerance-mm",
        "-1",
    ]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--tolerance-mm -1: must be a positive number of millimetres"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
