//! A host process killed (SIGKILL) in the middle of a turn: the firmware's watchdog
//! stops the motor, and the restarted host learns how the turn ended from the
//! firmware's memory, under the same sequence number, without moving again.
//!
//! The host is this test executable run again as a child (`crash_child_host`, which
//! does nothing unless the parent sets `HAND_CRASH_CHILD`); the world lives in the
//! parent, as hardware outlives the cell's processes.
mod common;
use common::*;
use hand::protocol::{Answer, TurnEnd};
use hand::{Belief, Driver, DriverConfig, FileMemory};
use shared::{HandConfig, HandSection};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct KillOnDrop(Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn start() -> HandConfig {
    HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0])
}

/// The child host: open the port named by `HAND_CRASH_CHILD`, turn 30 mm (3 s at real
/// time), and wait to be killed. Not a test on its own (ignored; returns at once when
/// the variable is not set).
#[test]
#[ignore = "run by a_host_killed_mid_turn_is_stopped_by_the_watchdog_and_recovers"]
fn crash_child_host() {
    let Ok(spec) = std::env::var("HAND_CRASH_CHILD") else {
        return;
    };
    let section: HandSection = serde_json::from_str(&spec).unwrap();
    let mut d = Driver::open(
        DriverConfig::from_section(&section),
        common::spec(),
        FileMemory::new(&section.memory_file),
    )
    .unwrap();
    d.assume(Belief::known(&start(), None)).unwrap();
    let _ = d.turn_mm(30.0, false);
    std::thread::sleep(Duration::from_secs(30));
}

#[test]
fn a_host_killed_mid_turn_is_stopped_by_the_watchdog_and_recovers() {
    let r = rig(spec(), start(), "", 40, 1.0); // real time: 10 mm/s
    let mut child = KillOnDrop(
        Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "crash_child_host", "--ignored", "--nocapture"])
            .env("HAND_CRASH_CHILD", serde_json::to_string(&r.section).unwrap())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let deadline = Instant::now() + Duration::from_secs(20);
    while r.world.command_log().is_empty() {
        assert!(Instant::now() < deadline, "the child never started its turn");
        assert!(child.0.try_wait().unwrap().is_none(), "the child host exited");
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(200));
    child.0.kill().unwrap(); // SIGKILL: no goodbye on the line
    child.0.wait().unwrap();
    std::thread::sleep(Duration::from_millis(600)); // > watchdog_ms = 300
    let moved = r.world.truth().d_mm[0] - 80.0;
    assert!(moved > 1.0 && moved < 10.0, "the watchdog stopped it after {moved} mm");
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(r.world.truth().d_mm[0] - 80.0, moved, "nothing moves any more");

    let mut d = r.driver(FileMemory::new(&r.section.memory_file));
    assert!(d.boot_matched());
    let turn_seq = r.world.command_log()[0].seq;
    assert!(d.next_seq() > turn_seq);
    let (seq, answer) = d.pending_outcome().unwrap().expect("the turn was pending");
    assert_eq!(seq, turn_seq);
    let Answer::Done { steps, end, .. } = answer else {
        panic!("{answer:?}")
    };
    assert_eq!(end, TurnEnd::Watchdog);
    assert!((steps as f64 / 100.0 - moved).abs() < 1e-6, "{steps} steps, {moved} mm");
    assert_eq!(r.world.command_log().len(), 1, "executed once");
    assert_eq!(r.world.truth().d_mm[0] - 80.0, moved);
}
