//! `cellctl compare` end to end on the bundled objects (a smaller search, so that the test
//! stays fast unoptimised): the JSON printed is re-checked from itself alone — every
//! procedure replayed by `shared::simulate` from its start to its target, the totals the
//! sums — and the text table has a row per object and the totals.

use serde_json::Value;
use shared::{HandConfig, HandFile};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The shipped config with a smaller search, written beside a copy of the hand.
fn small_config() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("compare-cli");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(root().join("config/hand.toml"), dir.join("hand.toml")).unwrap();
    let text = std::fs::read_to_string(root().join("config/cell.toml"))
        .unwrap()
        .replace("grasps = 10000 ", "grasps = 2000 ")
        .replace("spacing_mm = 1.0 ", "spacing_mm = 2.0 ")
        .replace("max_candidates = 256 ", "max_candidates = 12 ");
    assert!(text.contains("grasps = 2000 ") && text.contains("max_candidates = 12 "));
    let p = dir.join("cell.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Run `cellctl compare` to completion (`output` waits, so no child outlives the test).
fn cellctl_compare(extra: &[&str]) -> String {
    let r = root();
    let out = Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .arg("compare")
        .arg("--objects")
        .arg(r.join("config/objects"))
        .arg("--hand")
        .arg(r.join("config/hand.toml"))
        .arg("--config")
        .arg(small_config())
        .args(extra)
        .output()
        .expect("cellctl runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn json_rechecks_from_itself() {
    let v: Value = serde_json::from_str(&cellctl_compare(&["--json"])).unwrap();
    let objects = v["objects"].as_array().unwrap();
    assert_eq!(objects.len(), 4, "{v}");
    for p in ["report", "ours"] {
        let (mut presses, mut time_s) = (0, 0.0);
        for o in objects {
            let hand: HandFile = serde_json::from_value(o["hand"].clone()).unwrap();
            let leg = &o[p];
            let plan: planner::Plan = serde_json::from_value(leg["procedure"].clone()).unwrap();
            let start: HandConfig = serde_json::from_value(leg["start"].clone()).unwrap();
            let target: HandConfig = serde_json::from_value(leg["target"].clone()).unwrap();
            shared::simulate(&hand.to_spec().unwrap(), &start, &plan.instructions, Some(&target))
                .unwrap_or_else(|e| panic!("{} {p}: {e}", o["name"]));
            assert_eq!(leg["presses"].as_u64().unwrap() as usize, plan.presses);
            presses += plan.presses;
            time_s += leg["time_s"].as_f64().unwrap();
        }
        assert_eq!(v["total"][p]["presses"].as_u64().unwrap() as usize, presses);
        assert!((v["total"][p]["time_s"].as_f64().unwrap() - time_s).abs() < 1e-9);
    }
}

#[test]
fn table_has_every_object_and_the_totals() {
    let text = cellctl_compare(&[]);
    for name in [
        "011_banana",
        "012_strawberry",
        "013_apple",
        "051_large_clamp",
        "total (4 objects)",
    ] {
        assert!(text.contains(name), "{name} missing:\n{text}");
    }
    assert!(text.contains("% less"), "{text}");
}

#[test]
fn a_seed_sweep_pools_the_seeds_runs() {
    // The small config's own seed is 1: the sweep's first run is the plain run.
    let plain: Value = serde_json::from_str(&cellctl_compare(&["--json"])).unwrap();
    let v: Value = serde_json::from_str(&cellctl_compare(&["--seeds", "1-2", "--json"])).unwrap();
    let seeds = v["seeds"].as_array().unwrap();
    assert_eq!(seeds.len(), 2, "{v}");
    assert_eq!(seeds[0]["seed"], 1);
    assert_eq!(seeds[0]["total"], plain["total"]);
    for p in ["report", "ours"] {
        let sum: f64 = seeds.iter().map(|s| s["total"][p]["time_s"].as_f64().unwrap()).sum();
        assert!((v["pooled"][p]["time_s"].as_f64().unwrap() - sum).abs() < 1e-9, "{v}");
    }
    let text = cellctl_compare(&["--seeds", "1-2"]);
    assert!(text.contains("pooled over 2 seeds"), "{text}");
}

#[test]
fn a_backward_seed_range_is_refused_by_name() {
    let out = Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .args(["compare", "--seeds", "5-2"])
        .output()
        .expect("cellctl runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--seeds") && err.contains("the first is after the last"),
        "{err}"
    );
}
