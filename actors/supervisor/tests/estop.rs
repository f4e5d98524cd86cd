//! The e-stop's time handed to the actors spawned after it: the supervisor kills the hand
//! actor at an e-stop (`halt_motion`), restarts it by the policy, and the successor finds
//! `HANDCELL_ESTOP_NS` in its environment (its `EstopLatch::from_env` then refuses a
//! motion sent before the e-stop). The actor here is a shell script that writes what it
//! finds and says it is ready.

use std::time::{Duration, Instant};
use supervisor::{Notice, Options, Supervisor};

fn cell_toml(cell: &str, program: &str) -> String {
    format!(
        r#"
[cell]
name = "{cell}"
hand = "hand.toml"

[cell.restart]
policy = "on-failure"
max_restarts = 3
window_s = 60.0
backoff_initial_ms = 50
backoff_max_ms = 200

[[cell.actors]]
name = "hand"
kind = "hand"
program = "{program}"

[[cell.services]]
name = "hand/execute"
type = "execute_request"

[[cell.services]]
name = "hand/ack"
type = "execute_ack"

[[cell.services]]
name = "hand/measured"
type = "measured_config"

[[cell.connections]]
from = "sequencer"
to = "hand"
service = "hand/execute"

[[cell.connections]]
from = "hand"
to = "sequencer"
service = "hand/ack"

[[cell.connections]]
from = "hand"
to = "sequencer"
service = "hand/measured"
"#
    )
}

#[test]
fn a_hand_actor_restarted_after_an_estop_is_told_its_time() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let seen = dir.path().join("seen");
    let script = dir.path().join("fake-hand");
    std::fs::write(
        &script,
        format!(
            "#!/bin/sh\necho \"${{{}:-none}}\" >> '{}'\necho \"ready $4\"\nexec sleep 60\n",
            cell_bus::actor::ESTOP_ENV,
            seen.display()
        ),
    )
    .unwrap();
    std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755)).unwrap();
    let cell = format!("estop-it-{}", std::process::id());
    let path = dir.path().join("cell.toml");
    std::fs::write(&path, cell_toml(&cell, &script.display().to_string())).unwrap();
    std::fs::write(
        dir.path().join("hand.toml"),
        "digits = 2\nthumb_mm = [0.0, 200.0]\nfinger_mm = [20.0, 180.0]\ngamma_deg = 45.0\nfingertip_radius_mm = 8.0\n",
    )
    .unwrap();
    let config = shared::CellConfig::load(&path).unwrap();
    let mut sup = Supervisor::new(
        &config.cell,
        Options {
            config_path: path,
            program_dir: None,
            env: vec![],
        },
    )
    .unwrap();
    sup.start().unwrap();
    sup.wait_ready(Duration::from_secs(20)).unwrap();
    let before = cell_bus::actor::monotonic_ns();
    let done = sup.halt_motion();
    let after = cell_bus::actor::monotonic_ns();
    assert!(done.iter().any(|d| d.starts_with("hand: killed")), "{done:?}");
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut notices = Vec::new();
    while !notices.iter().any(|n| matches!(n, Notice::Ready { .. })) {
        assert!(Instant::now() < deadline, "no restart: {notices:?}");
        notices.extend(sup.poll());
        std::thread::sleep(Duration::from_millis(10));
    }
    let lines: Vec<String> = std::fs::read_to_string(&seen)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect();
    assert_eq!(lines.len(), 2, "{lines:?}");
    assert_eq!(lines[0], "none", "the first hand actor started before any e-stop");
    let t: u64 = lines[1].parse().unwrap();
    assert!((before..=after).contains(&t), "{t} not in {before}..={after}");
    sup.stop(Duration::from_secs(5));
}
