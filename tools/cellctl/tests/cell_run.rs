//! The cell end to end: `cellctl run` as a process (the sequencer), its six actor
//! processes, and the hardware they drive, hosted by this test process as hardware
//! outlives the host's software (`cellctl::soak::Rig`: the simulated hand behind its
//! pseudo-terminal, its control socket, the simulated arm acting on the same hand).
//!
//! * a fresh state directory: the hand is homed first, then the job runs through
//!   observe → polygon → grasp → plan from the measured configuration → every
//!   instruction (arm press/rotate/release, hand turn); the hand ends at the target, the
//!   journal verifies, every instruction started is done once, every turn number ran
//!   once (`cellctl::soak::check_finished`).
//! * a fresh state directory next to the records of another journal: the actors keep
//!   their records in the state directory, so the new journal's request numbers are
//!   never taken for the old one's.
//!
//! Crashes (whole cell, each actor) are `tests/soak.rs`.

mod common;

use cellctl::soak::{Next, check_finished};
use std::collections::BTreeMap;
use std::process::Command;
use std::time::Duration;

#[test]
fn a_fresh_cell_homes_then_runs_a_job_to_the_target() {
    let rig = common::rig(&["011_banana"], 25.0, 300.0);
    let state = rig.state("state");
    let (st, out) = rig.cell(&state).unwrap().wait(Duration::from_secs(600)).unwrap();
    assert!(st.success(), "cellctl run failed:\n{out}");
    assert!(out.contains("homing the hand"), "{out}");
    let jobs = check_finished(&rig, &state, &BTreeMap::new()).unwrap();
    assert!(jobs[&1].started > 0);
    assert_eq!(jobs[&1].reconciled, 0);
    // `cellctl status --json`: the shape, read from the journal
    let out = Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .args(["status", "--json", "--state"])
        .arg(&state)
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (v["state"].as_str(), v["stage"].as_str()),
        (Some("done"), Some("done")),
        "{v}"
    );
    assert_eq!(v["hand"]["theta_deg"].as_array().map(Vec::len), Some(3), "{v}");
    assert!(
        v["actors"].as_object().is_some_and(|a| a.is_empty()),
        "no cell runs: {v}"
    );
    // `cellctl stop` with no cell running says so
    let out = Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .args(["stop", "--state"])
        .arg(&state)
        .output()
        .unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("no cell runs"));
    // a second run on the finished state has nothing to do and exits 0
    let (st, out) = rig.cell(&state).unwrap().wait(Duration::from_secs(120)).unwrap();
    assert!(st.success() && !out.contains("homing"), "{out}");
}

/// `cargo xtask demo` used to wipe /tmp/handcell because of this: the hand's step record
/// and the arm's motion record of an earlier journal made the actors take the first
/// instructions of a fresh journal (request number 9, say) for ones they had done (the
/// old records' numbers were higher), and the cell waited for answers that never came.
/// The earlier journal's cell is killed in the middle of its procedure (its records are
/// as fresh as can be; the arm stands where a crash leaves it), then a fresh journal runs
/// beside it on the same hardware.
#[test]
fn a_fresh_state_next_to_stale_records_runs_its_job() {
    let rig = common::rig(&["011_banana"], 100.0, 20.0);
    let old = rig.state("old");
    let mut cell = rig.cell(&old).unwrap();
    let mut begun = 0;
    while begun < 6 {
        match cell.next(Duration::from_secs(120)).unwrap() {
            Next::Line(l) => {
                if l.progress().is_some_and(|(_, w)| w.starts_with("adjust step ")) {
                    begun += 1;
                }
            }
            Next::Silent => panic!("the first journal's cell is silent:\n{}", cell.output()),
            Next::Exited(st) => panic!("the first journal's cell exited {st}:\n{}", cell.output()),
        }
    }
    cell.kill_all().unwrap();
    for f in ["hand.steps.json", "arm.record.json"] {
        assert!(old.join(f).is_file(), "no {f} in the state directory");
    }
    // the hardware's files stay (hand memory, arm sequence file); a new journal beside them
    let new = rig.state("new");
    let (st, out) = rig.cell(&new).unwrap().wait(Duration::from_secs(300)).unwrap();
    assert!(st.success(), "the fresh journal next to stale records failed:\n{out}");
    let jobs = check_finished(&rig, &new, &BTreeMap::new()).unwrap();
    assert!(jobs[&1].started > 0 && jobs[&1].reconciled == 0, "{jobs:?}");
    for f in ["hand.steps.json", "arm.record.json"] {
        assert!(new.join(f).is_file(), "no {f} in the new state directory");
    }
}
