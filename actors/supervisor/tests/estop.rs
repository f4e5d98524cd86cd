//! The supervisor's e-stop (`halt_motion`) of device actors that are shell scripts writing
//! what they find:
//!
//! * it kills the hand actor, restarts it by the policy, and the successor finds
//!   `HANDCELL_ESTOP_NS` in its environment (its `EstopLatch::from_env` then refuses a
//!   motion sent before the e-stop);
//! * an arm actor that is not running (dead, its restart pending) has its program run
//!   once with `--halt`, which stops the controller.

use std::time::{Duration, Instant};
use supervisor::{Notice, Options, Supervisor};

/// A cell of the device actors `actors` (`(kind, program)`, kind `hand` or `arm`, each once,
/// named by its kind), restarted by `policy` after `backoff_ms`.
fn cell_toml(cell: &str, actors: &[(&str, String)], policy: &str, backoff_ms: u64) -> String {
    let mut t = format!(
        "[cell]\nname = \"{cell}\"\nhand = \"hand.toml\"\n\n[cell.restart]\npolicy = \"{policy}\"\n\
         max_restarts = 3\nwindow_s = 60.0\nbackoff_initial_ms = {backoff_ms}\nbackoff_max_ms = {backoff_ms}\n"
    );
    for (kind, program) in actors {
        t += &format!("\n[[cell.actors]]\nname = \"{kind}\"\nkind = \"{kind}\"\nprogram = \"{program}\"\n");
        // the hand also reports its measured configuration; the arm publishes acks only
        let services: &[(&str, &str, bool)] = match *kind {
            "hand" => &[
                ("execute", "execute_request", false),
                ("ack", "execute_ack", true),
                ("measured", "measured_config", true),
            ],
            _ => &[("execute", "execute_request", false), ("ack", "execute_ack", true)],
        };
        for (name, ty, from_actor) in services {
            let (from, to) = if *from_actor {
                (*kind, "sequencer")
            } else {
                ("sequencer", *kind)
            };
            t += &format!(
                "\n[[cell.services]]\nname = \"{kind}/{name}\"\ntype = \"{ty}\"\n\n\
                 [[cell.connections]]\nfrom = \"{from}\"\nto = \"{to}\"\nservice = \"{kind}/{name}\"\n"
            );
        }
    }
    t
}

/// A supervisor, not started, of that cell in `dir` (policy `on-failure`), whose actors
/// `(kind, script)` are shell scripts (written to `dir/fake-KIND`).
fn supervisor(dir: &std::path::Path, actors: &[(&str, &str)], backoff_ms: u64) -> Supervisor {
    supervisor_with(dir, actors, "on-failure", backoff_ms)
}

/// [`supervisor`] with the restart `policy`.
fn supervisor_with(dir: &std::path::Path, actors: &[(&str, &str)], policy: &str, backoff_ms: u64) -> Supervisor {
    use std::os::unix::fs::PermissionsExt;
    let mut programs = Vec::new();
    for (kind, script) in actors {
        let program = dir.join(format!("fake-{kind}"));
        std::fs::write(&program, script).unwrap();
        std::fs::set_permissions(&program, std::fs::Permissions::from_mode(0o755)).unwrap();
        programs.push((*kind, program.display().to_string()));
    }
    let tag: String = dir
        .file_name()
        .unwrap()
        .to_string_lossy()
        .chars()
        .filter(char::is_ascii_alphanumeric)
        .collect();
    let cell = format!("estop-{tag}-{}", std::process::id());
    let path = dir.join("cell.toml");
    std::fs::write(&path, cell_toml(&cell, &programs, policy, backoff_ms)).unwrap();
    std::fs::write(
        dir.join("hand.toml"),
        "digits = 2\nthumb_mm = [0.0, 200.0]\nfinger_mm = [20.0, 180.0]\ngamma_deg = 45.0\nfingertip_radius_mm = 8.0\n",
    )
    .unwrap();
    let config = shared::CellConfig::load(&path).unwrap();
    Supervisor::new(
        &config.cell,
        Options {
            config_path: path,
            program_dir: None,
            env: vec![],
            halt_restart_after: Duration::from_millis(300),
        },
    )
    .unwrap()
}

/// The lines a script wrote to `path`.
fn lines_of(path: &std::path::Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect()
}

/// Poll `sup` until a notice `want` accepts, up to 20 s.
fn until(sup: &mut Supervisor, want: impl Fn(&Notice) -> bool) {
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut notices = Vec::new();
    while !notices.iter().any(&want) {
        assert!(Instant::now() < deadline, "not seen: {notices:?}");
        notices.extend(sup.poll());
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn a_hand_actor_restarted_after_an_estop_is_told_its_time() {
    let dir = tempfile::tempdir().unwrap();
    let seen = dir.path().join("seen");
    let script = format!(
        "#!/bin/sh\necho \"${{{}:-none}}\" >> '{}'\necho \"ready $4\"\nexec sleep 60\n",
        cell_bus::actor::ESTOP_ENV,
        seen.display()
    );
    let mut sup = supervisor(dir.path(), &[("hand", &script)], 50);
    sup.start().unwrap();
    sup.wait_ready(Duration::from_secs(20)).unwrap();
    let before = cell_bus::actor::monotonic_ns();
    let done = sup.halt_motion();
    let after = cell_bus::actor::monotonic_ns();
    assert!(done.iter().any(|d| d.starts_with("hand: killed")), "{done:?}");
    until(&mut sup, |n| matches!(n, Notice::Ready { .. }));
    let lines = lines_of(&seen);
    assert_eq!(lines.len(), 2, "{lines:?}");
    assert_eq!(lines[0], "none", "the first hand actor started before any e-stop");
    let t: u64 = lines[1].parse().unwrap();
    assert!((before..=after).contains(&t), "{t} not in {before}..={after}");
    sup.stop(Duration::from_secs(5));
}

/// An arm actor that crashed mid-move cannot take the e-stop's signal, and the controller
/// would finish its move: the supervisor runs the arm's program once with `--halt` (here
/// the script writes its arguments and e-stop time, and says what it stopped), and reports
/// what it said. One that fails is reported as failed.
#[test]
fn an_arm_actor_not_running_at_an_estop_has_its_program_halt_the_controller() {
    let dir = tempfile::tempdir().unwrap();
    let seen = dir.path().join("seen");
    let fail = dir.path().join("fail");
    // serves 300 ms, then crashes; the restart waits 30 s
    let script = format!(
        "#!/bin/sh\ncase \"$*\" in *--halt*) echo \"$* ${{{}:-none}}\" >> '{}'; \
         if [ -e '{}' ]; then echo 'no controller' >&2; exit 1; fi; \
         echo 'arm-actor: halted: the arm controller stopped' >&2; exit 0;; esac\n\
         echo \"ready $4\"\nsleep 0.3\nexit 3\n",
        cell_bus::actor::ESTOP_ENV,
        seen.display(),
        fail.display()
    );
    let mut sup = supervisor(dir.path(), &[("arm", &script)], 30_000);
    sup.start().unwrap();
    sup.wait_ready(Duration::from_secs(20)).unwrap();
    until(&mut sup, |n| matches!(n, Notice::Restarting { .. }));
    let before = cell_bus::actor::monotonic_ns();
    let done = sup.halt_motion();
    let after = cell_bus::actor::monotonic_ns();
    assert_eq!(done.len(), 1, "{done:?}");
    assert!(
        done[0] == "arm: not running, fake-arm --halt: done (arm-actor: halted: the arm controller stopped)",
        "{done:?}"
    );
    let lines = lines_of(&seen);
    assert_eq!(lines.len(), 1, "{lines:?}");
    let (args, t) = lines[0].rsplit_once(' ').unwrap();
    assert!(
        args.starts_with("--config ") && args.ends_with(" --actor arm --halt"),
        "{args}"
    );
    let t: u64 = t.parse().unwrap();
    assert!((before..=after).contains(&t), "{t} not in {before}..={after}");
    std::fs::write(&fail, "").unwrap();
    let done = sup.halt_motion();
    assert!(
        done[0] == "arm: not running, fake-arm --halt: failed, exit status: 1 (no controller)",
        "{done:?}"
    );
    sup.stop(Duration::from_secs(5));
}

/// An arm actor that runs but does not block the e-stop signal (a successor not yet past
/// the first lines of its `main`; here a shell script) would die of it and stop nothing:
/// the supervisor kills it and runs its program once with `--halt`.
#[test]
fn an_arm_actor_not_taking_the_estop_signal_yet_is_killed_and_its_program_halts_the_controller() {
    let dir = tempfile::tempdir().unwrap();
    let seen = dir.path().join("seen");
    let script = format!(
        "#!/bin/sh\ncase \"$*\" in *--halt*) echo halt >> '{}'; echo 'stopped' >&2; exit 0;; esac\n\
         echo \"ready $4\"\nexec sleep 60\n",
        seen.display()
    );
    let mut sup = supervisor(dir.path(), &[("arm", &script)], 30_000);
    sup.start().unwrap();
    sup.wait_ready(Duration::from_secs(20)).unwrap();
    let done = sup.halt_motion();
    assert_eq!(
        done,
        ["arm: not taking the e-stop signal, killed, fake-arm --halt: done (stopped)"]
    );
    assert_eq!(std::fs::read_to_string(&seen).unwrap(), "halt\n");
    until(&mut sup, |n| matches!(n, Notice::Died { .. }));
    sup.stop(Duration::from_secs(5));
}

/// The hand's motor does not wait for an arm's one-shot: with the arm actor dead (declared
/// first) and its `--halt` slow, the hand actor is already killed when the one-shot runs
/// (the one-shot looks at the hand's process: gone or a zombie).
#[test]
fn every_signal_and_kill_comes_before_the_one_shots() {
    let dir = tempfile::tempdir().unwrap();
    let (seen, hand_pid) = (dir.path().join("seen"), dir.path().join("hand.pid"));
    let arm = format!(
        "#!/bin/sh\ncase \"$*\" in *--halt*) st=$(cut -d' ' -f3 /proc/$(cat '{}')/stat 2>/dev/null); \
         echo \"hand ${{st:-gone}}\" >> '{}'; exit 0;; esac\necho \"ready $4\"\nsleep 0.3\nexit 3\n",
        hand_pid.display(),
        seen.display()
    );
    let hand = format!(
        "#!/bin/sh\necho $$ > '{}'\necho \"ready $4\"\nexec sleep 60\n",
        hand_pid.display()
    );
    let mut sup = supervisor(dir.path(), &[("arm", &arm), ("hand", &hand)], 30_000);
    sup.start().unwrap();
    sup.wait_ready(Duration::from_secs(20)).unwrap();
    until(
        &mut sup,
        |n| matches!(n, Notice::Restarting { actor, .. } if actor == "arm"),
    );
    let done = sup.halt_motion();
    assert_eq!(done.len(), 2, "{done:?}");
    assert!(done[0].starts_with("hand: killed"), "{done:?}");
    assert!(
        done[1].starts_with("arm: not running, fake-arm --halt: done"),
        "{done:?}"
    );
    let st = std::fs::read_to_string(&seen).unwrap();
    assert!(
        st == "hand Z\n" || st == "hand gone\n",
        "the hand actor still ran: {st:?}"
    );
    sup.stop(Duration::from_secs(5));
}

/// The e-stop's kill is no fault: a hand actor whose policy is never to restart is restarted
/// after each of three e-stops, after `halt_restart_after` (300 ms here: the firmware's
/// watchdog must fire before the successor talks to the Arduino), not the policy's 30 s
/// backoff, and nothing is given up.
#[test]
fn an_actor_killed_by_an_estop_is_restarted_whatever_its_policy() {
    let dir = tempfile::tempdir().unwrap();
    let script = "#!/bin/sh\necho \"ready $4\"\nexec sleep 60\n";
    let mut sup = supervisor_with(dir.path(), &[("hand", script)], "never", 30_000);
    sup.start().unwrap();
    sup.wait_ready(Duration::from_secs(20)).unwrap();
    for _ in 0..3 {
        let killed = Instant::now();
        let done = sup.halt_motion();
        assert!(done[0].starts_with("hand: killed"), "{done:?}");
        until(&mut sup, |n| matches!(n, Notice::Restarted { .. }));
        assert!(killed.elapsed() >= Duration::from_millis(300), "restarted too soon");
        until(&mut sup, |n| matches!(n, Notice::Ready { .. }));
    }
    // a death of its own is still the policy's
    let _ = sup.kill_hung(&["hand".to_string()]);
    until(&mut sup, |n| matches!(n, Notice::Left { .. }));
    sup.stop(Duration::from_secs(5));
}

/// The cell blocks its operator signals in its own threads (`cellctl run`'s `on_signal`), and
/// std keeps a parent's signal mask in its children: the supervisor clears it, so an actor
/// ends on the stop's SIGTERM (a blocked one was SIGKILLed after the grace) and does not look
/// as if it took the e-stop's SIGUSR1. Here this test's thread blocks both.
#[test]
fn actors_start_with_no_signal_blocked_whatever_the_cell_blocks() {
    use nix::sys::signal::{SigSet, SigmaskHow, Signal, pthread_sigmask};
    let mut set = SigSet::empty();
    set.add(Signal::SIGTERM);
    set.add(Signal::SIGUSR1);
    pthread_sigmask(SigmaskHow::SIG_BLOCK, Some(&set), None).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let seen = dir.path().join("seen");
    // not a shell script: dash and bash clear the mask they start with, a program does not
    let script = format!(
        "#!/usr/bin/env python3\nimport sys, time\n\
         blk = [l for l in open('/proc/self/status') if l.startswith('SigBlk:')]\n\
         open('{}', 'a').write(blk[0])\nprint('ready', sys.argv[4], flush=True)\ntime.sleep(60)\n",
        seen.display()
    );
    let mut sup = supervisor(dir.path(), &[("hand", &script)], 50);
    sup.start().unwrap();
    sup.wait_ready(Duration::from_secs(20)).unwrap();
    let exits = sup.stop(Duration::from_secs(5));
    assert_eq!(
        exits,
        [("hand".to_string(), supervisor::Exit::Signal(15))],
        "the actor did not end on SIGTERM"
    );
    assert_eq!(std::fs::read_to_string(&seen).unwrap(), "SigBlk:\t0000000000000000\n");
}
