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

use cell_tests as common;
use cellctl::soak::{JobCheck, Next, Seen, check_finished};
use std::collections::BTreeMap;
use std::process::Command;
use std::time::Duration;

/// Read the cell's lines until `n` adjustment steps have begun (each line waited for at
/// most `timeout`); a silent or ended cell fails the test with its output.
/// Stop process `pid` (alive, silent: hung).
fn sigstop(pid: u32) {
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(pid as i32),
        nix::sys::signal::Signal::SIGSTOP,
    )
    .unwrap();
}

/// `cellctl journal STATE list` names `what`.
fn assert_journal_lists(state: &std::path::Path, what: &str) {
    let journal = Command::new(common::cellctl())
        .arg("journal")
        .arg(state)
        .arg("list")
        .output()
        .unwrap();
    assert!(
        String::from_utf8_lossy(&journal.stdout).contains(what),
        "no {what} in {journal:?}"
    );
}

/// Replace `from` by `to` in the rig's config (a line of the shipped config, which must be there).
fn edit_config(rig: &cellctl::soak::Rig, from: &str, to: &str) {
    let shipped = std::fs::read_to_string(rig.config()).unwrap();
    assert!(shipped.contains(from), "the rig's config has no {from:?}");
    std::fs::write(rig.config(), shipped.replace(from, to)).unwrap();
}

/// Read the cell's lines until a progress line (job, what) for which `find` says something;
/// that. A cell silent for `timeout`, or one that exits first, fails the test.
fn until_progress<T>(
    cell: &mut cellctl::soak::Cell,
    timeout: Duration,
    mut find: impl FnMut(Option<u64>, &str) -> Option<T>,
) -> T {
    loop {
        match cell.next(timeout).unwrap() {
            Next::Line(l) => {
                if let Some(t) = l.progress().and_then(|(j, w)| find(j, w)) {
                    return t;
                }
            }
            Next::Silent => panic!("the cell is silent:\n{}", cell.output()),
            Next::Exited(st) => panic!("the cell exited {st}:\n{}", cell.output()),
        }
    }
}

/// Wait up to `timeout` for the cell, hung actor and all, to finish: it must exit successfully
/// with every job done and an `actor_hung` fault journaled. Its output and the jobs' end states.
fn finished_past_a_hang(
    rig: &cellctl::soak::Rig,
    state: &std::path::Path,
    cell: cellctl::soak::Cell,
    timeout: Duration,
) -> (String, BTreeMap<u64, JobCheck>) {
    let (st, out) = cell.wait(timeout).unwrap();
    assert!(st.success(), "cellctl run failed:\n{out}");
    let jobs = check_finished(rig, state, &BTreeMap::new()).unwrap();
    assert_journal_lists(state, "actor_hung");
    (out, jobs)
}

/// The wait (seconds) after which the cell said `actor` gave no answer and killed it.
fn no_answer_kill(out: &str, actor: &str) -> f64 {
    let said = format!("cell: actor {actor} gave no answer within ");
    let at = out
        .find(&said)
        .unwrap_or_else(|| panic!("no kill of {actor} for want of an answer:\n{out}"));
    out[at + said.len()..]
        .split_once("s: killed")
        .and_then(|(n, _)| n.parse().ok())
        .unwrap_or_else(|| panic!("no duration after {said:?}:\n{out}"))
}

fn until_steps_begun(cell: &mut cellctl::soak::Cell, n: usize, timeout: Duration) {
    for _ in 0..n {
        until_progress(cell, timeout, |_, w| w.starts_with("adjust step ").then_some(()));
    }
}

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
    // the frame's size, as the camera sent it (the bundled 320x240 rendering)
    assert_journal_lists(&state, r#""height_px":240,"job":1,"width_px":320"#);
    // `cellctl status --json`: the issue's shape, read from the journal
    let out = Command::new(common::cellctl())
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
    let out = Command::new(common::cellctl())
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
    until_steps_begun(&mut cell, 6, Duration::from_secs(120));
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

/// An actor SIGKILLed while it was creating a service leaves the service's static config
/// half created (mode 0600, iceoryx2 0.10): every later open waited 1 s and failed
/// `HangsInCreation`, so the hand actor died at every restart and the cell never became
/// ready (the soak's hand-kill flake). That state is made here for the hand's first
/// output before the cell starts; the supervisor removes it and the job completes.
#[test]
fn a_service_a_killed_actor_left_half_created_is_removed_and_the_job_completes() {
    let rig = common::rig(&["011_banana"], 25.0, 60.0);
    let cell = shared::CellConfig::load(rig.config()).unwrap().cell;
    let service = cell.service_name("hand/measured");
    supervisor::stale::make_half_created(&service).unwrap();

    let state = rig.state("state");
    let (st, out) = rig.cell(&state).unwrap().wait(Duration::from_secs(600)).unwrap();
    assert!(st.success(), "cellctl run failed:\n{out}");
    assert!(
        out.contains(&format!("{} {service} removed", supervisor::ABANDONED_MARK)),
        "{out}"
    );
    let jobs = check_finished(&rig, &state, &BTreeMap::new()).unwrap();
    assert!(jobs[&1].started > 0);
}

/// A hung actor (alive, silent: SIGSTOPped here) is found by the answer timeout: the
/// sequencer kills it (journaled as an `actor_hung` fault), the supervisor restarts it,
/// the step it left is reconciled and the job completes. Before, the cell asked the
/// same stopped process again and waited for ever.
#[test]
fn a_hung_actor_is_killed_at_the_answer_timeout_and_the_job_completes() {
    let rig = common::rig(&["011_banana"], 100.0, 15.0);
    let state = rig.state("state");
    let mut cell = rig.cell(&state).unwrap();
    until_steps_begun(&mut cell, 3, Duration::from_secs(120));
    let pid = cell.actor_pid("hand").expect("the hand actor runs");
    sigstop(pid);
    let (out, jobs) = finished_past_a_hang(&rig, &state, cell, Duration::from_secs(300));
    assert_eq!(no_answer_kill(&out, "hand"), 15.0, "{out}");
    assert!(jobs[&1].reconciled >= 1, "{jobs:?}");
}

/// An actor hung *inside* an adjustment step (the one carrying out the job's first step,
/// SIGSTOPped as the step begins) is found at the step's deadline, three times its
/// modelled duration plus `[cell] step_timeout_margin_s` (3 s here), not at the answer
/// timeout (300 s): killed (journaled as `actor_hung`), restarted, the step reconciled and
/// the job delivered. Its missing heartbeat says nothing here: the cell waits on it.
#[test]
fn an_actor_hung_inside_a_step_is_found_at_the_step_deadline() {
    let rig = common::rig(&["011_banana"], 2.0, 300.0);
    edit_config(&rig, "step_timeout_margin_s = 30.0", "step_timeout_margin_s = 3.0");
    let state = rig.state("state");
    let mut cell = rig.cell(&state).unwrap();
    // a turn is the hand's, every other step the arm's
    let actor = until_progress(&mut cell, Duration::from_secs(120), |j, w| {
        (j == Some(1) && w.starts_with("adjust step 1 of ")).then(|| if w.contains("Turn") { "hand" } else { "arm" })
    });
    sigstop(cell.actor_pid(actor).expect("the actor runs"));
    let (out, jobs) = finished_past_a_hang(&rig, &state, cell, Duration::from_secs(200));
    let waited = no_answer_kill(&out, actor);
    assert!(
        waited < 60.0,
        "killed after {waited} s, not at the step deadline:\n{out}"
    );
    assert!(jobs[&1].reconciled >= 1, "{jobs:?}");
}

/// An actor hung inside a computation (the grasp actor, SIGSTOPped as the job's object is
/// observed, before its grasp search is asked for) is found at `[cell] compute_timeout_s`
/// (3 s here), not at the answer timeout (300 s): killed (journaled as `actor_hung`),
/// restarted, the search asked again, the job delivered.
#[test]
fn an_actor_hung_inside_a_computation_is_found_at_the_compute_deadline() {
    let rig = common::rig(&["011_banana"], 25.0, 300.0);
    edit_config(&rig, "compute_timeout_s = 30.0", "compute_timeout_s = 3.0");
    let state = rig.state("state");
    let mut cell = rig.cell(&state).unwrap();
    until_progress(&mut cell, Duration::from_secs(120), |j, w| {
        (j == Some(1) && w == "observe").then_some(())
    });
    sigstop(cell.actor_pid("grasp").expect("the grasp actor runs"));
    let (out, _) = finished_past_a_hang(&rig, &state, cell, Duration::from_secs(200));
    assert_eq!(no_answer_kill(&out, "grasp"), 3.0, "{out}");
}

/// An actor hung while the cell asks it nothing (the camera, SIGSTOPped as the first of
/// two jobs begins its grasp search) is found by its missing heartbeat, not when
/// it is next asked: the sequencer kills it within `[cell] heartbeat_timeout_s` (5 s)
/// of silence, journals an `actor_hung` fault, the supervisor restarts it, and the second
/// job's photograph is taken by its successor. With the answer timeout at 300 s, a cell
/// without heartbeats would wait that long for the second photograph.
#[test]
fn an_actor_hung_while_idle_is_found_by_its_missing_heartbeat() {
    let rig = common::rig(&["011_banana", "013_apple"], 2.0, 300.0);
    let state = rig.state("state");
    let mut cell = rig.cell(&state).unwrap();
    // the first job's photograph is taken: the grasp search, the plan, the procedure and
    // the grasp motion (about 10 s at time scale 2) come before the camera is asked again
    until_progress(&mut cell, Duration::from_secs(120), |j, w| {
        (j == Some(1) && w.starts_with("grasp search")).then_some(())
    });
    let pid = cell.actor_pid("camera").expect("the camera actor runs");
    let stopped = std::time::Instant::now();
    sigstop(pid);
    // the world as each job is delivered (the end checks follow each object from there)
    let mut seen = BTreeMap::new();
    let st = loop {
        match cell.next(Duration::from_secs(240)).unwrap() {
            Next::Line(l) => {
                if let Some((Some(job), what)) = l.progress()
                    && what.starts_with("delivered at the drop-off")
                {
                    seen.insert(job, Seen::now(&rig.world));
                }
            }
            Next::Silent => panic!("the cell is silent:\n{}", cell.output()),
            Next::Exited(st) => break st,
        }
    };
    let out = cell.output();
    assert!(st.success(), "cellctl run failed:\n{out}");
    assert!(
        out.contains("cell: actor camera sent no heartbeat for 5s while the cell was not waiting on it: killed"),
        "{out}"
    );
    assert!(!out.contains("gave no answer within"), "{out}");
    assert!(stopped.elapsed() < Duration::from_secs(200), "{:?}", stopped.elapsed());
    let jobs = check_finished(&rig, &state, &seen).unwrap();
    assert_eq!(jobs.len(), 2, "{jobs:?}");
    assert_journal_lists(&state, "actor_hung");
}

/// `cellctl WHAT --state STATE` (estop, resume), which must succeed.
fn operator(what: &str, state: &std::path::Path) {
    let out = Command::new(common::cellctl())
        .args([what, "--state"])
        .arg(state)
        .output()
        .unwrap();
    assert!(out.status.success(), "cellctl {what}: {out:?}");
}

/// The number of homings the journal at `state` records.
fn homings(state: &std::path::Path) -> usize {
    journal_store::ReadView::open(state)
        .unwrap()
        .records
        .iter()
        .filter(|r| matches!(r.event, shared::journal::Event::HomingStarted { .. }))
        .count()
}

/// Whether `cond` holds within `timeout`, polled every millisecond.
fn holds_within(timeout: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let deadline = std::time::Instant::now() + timeout;
    while !cond() {
        if std::time::Instant::now() >= deadline {
            return false;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    true
}

/// The operator's commands the journal at `state` records, in order (`Estop`, `Resume`, …).
fn operator_commands(state: &std::path::Path) -> Vec<String> {
    journal_store::ReadView::open(state)
        .unwrap()
        .records
        .iter()
        .filter_map(|r| match &r.event {
            shared::journal::Event::Operator { command } => Some(format!("{command:?}")),
            _ => None,
        })
        .collect()
}

/// Make the planner's program the shell script `body` (in the returned folder, which must live
/// as long as the cell), with `extra` config lines after it.
fn script_planner(rig: &cellctl::soak::Rig, body: &str, extra: &str) -> tempfile::TempDir {
    use std::os::unix::fs::PermissionsExt;
    let scripts = tempfile::tempdir().unwrap();
    let program = scripts.path().join("planner");
    std::fs::write(&program, format!("#!/bin/sh\n{body}\n")).unwrap();
    std::fs::set_permissions(&program, std::fs::Permissions::from_mode(0o755)).unwrap();
    edit_config(
        rig,
        "program = \"planner-actor\"",
        &format!("program = {:?}{extra}", program.display().to_string()),
    );
    scripts
}

/// The faults of `kind` the journal at `state` records.
fn faults(state: &std::path::Path, kind: shared::journal::FaultKind) -> usize {
    journal_store::ReadView::open(state)
        .unwrap()
        .records
        .iter()
        .filter(|r| matches!(&r.event, shared::journal::Event::Fault { fault, .. } if *fault == kind))
        .count()
}

/// `cellctl estop` while the cell adjusts: the e-stop is journaled, the arm stops
/// through its controller, the hand actor is killed (the firmware's watchdog stops the
/// motor) and restarted, and no instruction starts until `cellctl resume`; then the job
/// completes, the interrupted step reconciled where it stopped (no homing), every end
/// check holding.
#[test]
fn an_estop_halts_the_cell_until_resume_and_the_job_then_completes() {
    let rig = common::rig(&["011_banana"], 25.0, 30.0);
    let state = rig.state("state");
    let mut cell = rig.cell(&state).unwrap();
    let ctl = |what: &str| operator(what, &state);
    // wait for the third instruction to begin, then e-stop
    until_steps_begun(&mut cell, 3, Duration::from_secs(300));
    ctl("estop");
    until_progress(&mut cell, Duration::from_secs(30), |_, w| {
        w.starts_with("E-STOP").then_some(())
    });
    // e-stopped: for two seconds nothing may start (the step under way is only measured)
    let quiet = std::time::Instant::now() + Duration::from_secs(2);
    while std::time::Instant::now() < quiet {
        match cell.next(Duration::from_millis(200)).unwrap() {
            Next::Line(l) => assert!(
                !l.progress().is_some_and(|(_, w)| w.starts_with("adjust step ")),
                "an instruction started while e-stopped: {}\n{}",
                l.text,
                cell.output()
            ),
            Next::Silent => {}
            Next::Exited(st) => panic!("the cell exited {st} while e-stopped:\n{}", cell.output()),
        }
    }
    let status = Command::new(common::cellctl())
        .args(["status", "--json", "--state"])
        .arg(&state)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&status.stdout).unwrap();
    assert_eq!(v["state"].as_str(), Some("estopped"), "{v}");
    ctl("resume");
    let (st, out) = cell.wait(Duration::from_secs(300)).unwrap();
    assert!(st.success(), "cellctl run after the resume:\n{out}");
    let jobs = check_finished(&rig, &state, &BTreeMap::new()).unwrap();
    assert!(jobs[&1].started > 0, "{jobs:?}");
    assert_eq!(
        operator_commands(&state),
        ["Estop", "Resume"],
        "the journal says what happened"
    );
    // the hand was not lost: the step under way (an arm move halted inside, or a turn the
    // watchdog stopped) is measured where it stopped, so the only homing is the fresh
    // journal's
    assert_eq!(homings(&state), 1, "an e-stop lost the hand's configuration");
}

/// `cellctl estop` as the arm begins a press (world and arm at time scale 5, so the
/// e-stop lands inside one of its moves): the arm controller stops the move short, the
/// arm actor measures the hand where the arm stopped without moving it, and after
/// `cellctl resume` the job is replanned from there and completes, with no homing (the
/// fresh journal's only).
#[test]
fn an_estop_inside_an_arm_move_is_measured_where_the_arm_stopped_and_the_job_completes() {
    let rig = common::rig(&["011_banana"], 5.0, 60.0);
    let state = rig.state("state");
    let mut cell = rig.cell(&state).unwrap();
    let ctl = |what: &str| operator(what, &state);
    until_progress(&mut cell, Duration::from_secs(300), |_, w| {
        (w.starts_with("adjust step ") && w.contains("Press")).then_some(())
    });
    ctl("estop");
    until_progress(&mut cell, Duration::from_secs(30), |_, w| {
        w.starts_with("E-STOP").then_some(())
    });
    let reconciled = until_progress(&mut cell, Duration::from_secs(30), |_, w| {
        (w.starts_with("step ") && w.contains(": measured ")).then(|| w.to_string())
    });
    // inside a move nearly always; between two moves when the e-stop lands in the gap
    assert!(
        reconciled.contains("not executed: stopped "),
        "the press was not halted: {reconciled}\n{}",
        cell.output()
    );
    assert!(
        cell.output().contains("arm: stop sent (Ok(()))"),
        "the running arm actor was not signalled:\n{}",
        cell.output()
    );
    ctl("resume");
    let (st, out) = cell.wait(Duration::from_secs(300)).unwrap();
    assert!(st.success(), "cellctl run after the resume:\n{out}");
    let jobs = check_finished(&rig, &state, &BTreeMap::new()).unwrap();
    assert_eq!(jobs[&1].reconciled, 1, "{jobs:?}");
    assert_eq!(homings(&state), 1, "the e-stop lost the hand's configuration:\n{out}");
}

/// `cellctl estop` just after the arm actor crashed in the middle of a move, its restart
/// pending (a 3 s backoff): no actor can take the e-stop's signal, and the controller
/// would finish the dead actor's move. The supervisor runs `arm-actor --halt`, which stops
/// it: the move is cut short, the restarted arm actor measures the hand inside it, and after
/// `cellctl resume` the job completes with no homing.
#[test]
fn an_estop_while_the_arm_actor_is_dead_stops_the_move_it_began() {
    // real time: the move must outlast `cellctl estop` and the one-shot's start on a busy machine
    let rig = common::rig(&["011_banana"], 1.0, 60.0);
    // the arm actor's own restart policy: slow, so that the e-stop finds it dead
    edit_config(
        &rig,
        "name = \"arm\"\n",
        "name = \"arm\"\nrestart = { policy = \"on-failure\", max_restarts = 5, window_s = 60.0, \
         backoff_initial_ms = 3000, backoff_max_ms = 3000 }\n",
    );
    let state = rig.state("state");
    let mut cell = rig.cell(&state).unwrap();
    let ctl = |what: &str| operator(what, &state);
    until_progress(&mut cell, Duration::from_secs(300), |_, w| {
        (w.starts_with("adjust step ") && w.contains("Press")).then_some(())
    });
    assert!(
        holds_within(Duration::from_secs(30), || rig.arm.moving()),
        "the press never moved the arm"
    );
    let stopped_before = rig.arm.stats().stopped;
    assert!(cell.kill_actor("arm").is_some(), "no arm actor to kill");
    ctl("estop");
    let reconciled = until_progress(&mut cell, Duration::from_secs(30), |_, w| {
        (w.starts_with("step ") && w.contains(": measured ")).then(|| w.to_string())
    });
    assert_eq!(
        rig.arm.stats().stopped,
        stopped_before + 1,
        "the controller finished the dead actor's move:\n{}",
        cell.output()
    );
    assert!(
        reconciled.contains("% into move "),
        "not measured inside the move: {reconciled}\n{}",
        cell.output()
    );
    ctl("resume");
    let (st, out) = cell.wait(Duration::from_secs(300)).unwrap();
    assert!(st.success(), "cellctl run after the resume:\n{out}");
    assert!(
        out.contains("arm: not running, arm-actor --halt: done (arm-actor: halted: "),
        "{out}"
    );
    let jobs = check_finished(&rig, &state, &BTreeMap::new()).unwrap();
    assert_eq!(jobs[&1].reconciled, 1, "{jobs:?}");
    assert_eq!(homings(&state), 1, "the e-stop lost the hand's configuration:\n{out}");
}

/// The `delta_mm` of an `adjust step k of n: Turn { delta_mm: X }` progress line.
fn turn_delta_mm(what: &str) -> Option<f64> {
    let rest = what.strip_prefix("adjust step ")?;
    let (_, turn) = rest.split_once(": Turn { delta_mm: ")?;
    turn.strip_suffix(" }")?.parse().ok()
}

/// `cellctl estop` while the motor turns (real time: a turn of 30 mm or more lasts 3 s at
/// the fingertips' 10 mm/s): the hand actor is killed, nothing feeds the firmware's watchdog
/// and it ends the turn short; the hand actor's successor is not running yet when it does
/// (it starts after twice `[hand] watchdog_ms`: a successor that opened the port at once would
/// feed the watchdog and the motor would finish the turn while e-stopped). After `cellctl
/// resume` the turn is reconciled where the watchdog stopped it and the job completes, with
/// no homing.
#[test]
fn an_estop_inside_a_motor_turn_is_ended_by_the_firmware_watchdog_and_reconciled() {
    let rig = common::rig(&["011_banana"], 1.0, 60.0);
    let state = rig.state("state");
    let mut cell = rig.cell(&state).unwrap();
    let ctl = |what: &str| operator(what, &state);
    let delta = until_progress(&mut cell, Duration::from_secs(300), |_, w| {
        turn_delta_mm(w).filter(|d| d.abs() >= 30.0)
    });
    assert!(
        holds_within(Duration::from_secs(30), || rig.world.turning()),
        "the turn of {delta} mm never ran the motor"
    );
    let before = rig.world.stats().watchdog_stops;
    ctl("estop");
    assert!(
        holds_within(Duration::from_secs(10), || !rig.world.turning()),
        "the motor still turns:\n{}",
        cell.output()
    );
    assert_eq!(
        cell.actor_pid("hand"),
        None,
        "a hand actor ran when the motor stopped:\n{}",
        cell.output()
    );
    assert_eq!(
        rig.world.stats().watchdog_stops,
        before + 1,
        "the turn of {delta} mm was not ended by the firmware's watchdog:\n{}",
        cell.output()
    );
    ctl("resume");
    let (st, out) = cell.wait(Duration::from_secs(300)).unwrap();
    assert!(st.success(), "cellctl run after the resume:\n{out}");
    assert!(out.contains("reconcile step ") && out.contains("(Turn {"), "{out}");
    let jobs = check_finished(&rig, &state, &BTreeMap::new()).unwrap();
    assert_eq!(jobs[&1].reconciled, 1, "{jobs:?}");
    assert_eq!(homings(&state), 1, "the e-stop lost the hand's configuration:\n{out}");
    assert!(out.contains("died (Signal(9), killed by the e-stop)"), "{out}");
    assert_eq!(
        faults(&state, shared::journal::FaultKind::ActorDead),
        0,
        "the e-stop's kill of the hand actor journaled as a fault"
    );
}

/// While the actors start (here the planner never gets ready: its program only sleeps), the
/// operator is answered at once, not after `--ready-timeout-s` (60 s): `cellctl estop` is
/// journaled and halts the motions (an arm controller may still finish a move a crashed cell
/// began), and `cellctl stop` ends the start-up, journaled, with every actor stopped.
#[test]
fn an_estop_and_a_stop_during_the_start_up_are_answered_at_once() {
    let rig = common::rig(&["011_banana"], 25.0, 30.0);
    let _scripts = script_planner(&rig, "exec sleep 600", "");
    let state = rig.state("state");
    let mut cell = rig.cell(&state).unwrap();
    // the cell's pid file is written before the supervisor starts the actors
    assert!(
        holds_within(Duration::from_secs(30), || state.join("cell.pid").is_file()),
        "no cell.pid"
    );
    std::thread::sleep(Duration::from_millis(500));
    operator("estop", &state);
    let estop = until_progress(&mut cell, Duration::from_secs(15), |_, w| {
        w.starts_with("E-STOP").then(|| w.to_string())
    });
    assert!(estop.contains("hand: killed"), "{estop}");
    let asked = std::time::Instant::now();
    operator("stop", &state);
    let (st, out) = cell.wait(Duration::from_secs(30)).unwrap();
    assert!(
        asked.elapsed() < Duration::from_secs(20),
        "the stop waited {:?}",
        asked.elapsed()
    );
    assert!(st.success(), "{out}");
    assert!(!out.contains("every actor is ready"), "{out}");
    assert!(out.contains("stopped by the operator (journaled)"), "{out}");
    assert_eq!(operator_commands(&state), ["Estop", "Stop"]);
    assert!(!state.join("cell.pid").exists(), "the pid file outlived the cell");
}

/// An actor that dies while the cell starts and that its restart policy leaves down (here the
/// planner's program fails at once, `policy = "never"`) ends the start-up at once, with an
/// error naming it and its death journaled, not after `--ready-timeout-s`.
#[test]
fn an_actor_down_for_good_during_the_start_up_ends_it_at_once() {
    let rig = common::rig(&["011_banana"], 25.0, 30.0);
    let _scripts = script_planner(&rig, "exit 3", "\nrestart = { policy = \"never\" }");
    let state = rig.state("state");
    let started = std::time::Instant::now();
    let (st, out) = rig.cell(&state).unwrap().wait(Duration::from_secs(50)).unwrap();
    assert!(started.elapsed() < Duration::from_secs(30), "{:?}", started.elapsed());
    assert!(!st.success(), "{out}");
    assert!(out.contains("actor(s) [\"planner\"] down"), "{out}");
    assert_eq!(faults(&state, shared::journal::FaultKind::ActorDead), 1, "{out}");
    assert!(!state.join("cell.pid").exists(), "the pid file outlived the cell");
}

/// Started by hand as their doc comments show, with a `--config` given relative to the
/// working directory and in a folder of its own, the actors that read the hand file find it
/// where the loaded config names it (resolved once, against the config's folder), and open
/// their ports: `ready <actor>`.
#[test]
fn an_actor_started_by_hand_with_a_relative_config_finds_its_hand_file() {
    use std::io::{BufRead, BufReader};
    let parent = tempfile::tempdir().unwrap();
    let folder = parent.path().join("cellcfg");
    std::fs::create_dir(&folder).unwrap();
    let shipped = std::fs::read_to_string(common::repo().join("config/cell.toml")).unwrap();
    let name = format!("relcfg{}", std::process::id());
    let text = shipped.replacen("name = \"cell\"", &format!("name = \"{name}\""), 1);
    assert_ne!(text, shipped, "the shipped config names its cell \"cell\"");
    std::fs::write(folder.join("cell.toml"), text).unwrap();
    std::fs::copy(common::repo().join("config/hand.toml"), folder.join("hand.toml")).unwrap();
    common::build_programs();
    for (program, actor) in [("grasp-actor", "grasp"), ("planner-actor", "planner")] {
        let mut child = Command::new(common::programs().join(program))
            .current_dir(parent.path())
            .args(["--config", "cellcfg/cell.toml", "--actor", actor])
            .env("IOX2_LOG_LEVEL", "Error")
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let first = BufReader::new(child.stdout.take().unwrap()).lines().next();
        let _ = child.kill();
        let out = child.wait_with_output().unwrap();
        let first = first.and_then(Result::ok).unwrap_or_default();
        assert_eq!(
            first,
            format!("ready {actor}"),
            "{program}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
