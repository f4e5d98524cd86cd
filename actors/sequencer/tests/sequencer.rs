//! The sequencer over real iceoryx2 services, the actors played by one thread of this
//! test on the actors' own protocol: the camera and the polygon actor answer an
//! observe request with a square's outline, the grasp search with a fixed target, the
//! planner is the planner actor's own adapter ([`planner::actor::answer`]), and the arm
//! and the hand replay every instruction on the hand model (`shared::simulate`) — the
//! "hardware" — and answer `MEASURE` from it.

use cell_bus::Endpoint;
use cell_bus::messages::{
    ConfigMsg, ExecuteAck, ExecuteRequest, GraspChoice, ObserveRequest, PlanRequest, PolygonMsg, Procedure,
    exec_command, exec_status, method, text,
};
use journal_store::{JournalStore, OpenOptions};
use sequencer::{Options, Ports, Sequencer, Supervision, Unsupervised};
use shared::cell_graph::{CellGraph, SEQUENCER};
use shared::journal::{Event, FaultKind, Stage};
use shared::{CellConfig, HandConfig, HandFile, HandSpec, Instruction, simulate};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::Duration;

fn config_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/cell.toml")
}

/// The shipped graph under a name of its own (tests never cross).
fn graph() -> CellGraph {
    static N: AtomicU32 = AtomicU32::new(0);
    let mut g = CellConfig::load(&config_path()).unwrap().cell;
    g.name = format!("seq-{}-{}", std::process::id(), N.fetch_add(1, Ordering::Relaxed));
    g
}

fn hand() -> HandSpec {
    let cfg = CellConfig::load(&config_path()).unwrap();
    HandFile::load(&cfg.cell.hand).unwrap().to_spec().unwrap()
}

/// Where the simulated hand is before homing.
fn start(h: &HandSpec) -> HandConfig {
    let n = h.digits();
    HandConfig::new(
        (0..n).map(|k| 360.0 * k as f64 / n as f64).collect(),
        (0..n).map(|k| 60.0 + 5.0 * k as f64).collect(),
    )
}

/// The grasp's target.
fn target(h: &HandSpec) -> HandConfig {
    let n = h.digits();
    HandConfig::new(
        (0..n)
            .map(|k| 360.0 * k as f64 / n as f64 + if k == 1 { 10.0 } else { 0.0 })
            .collect(),
        (0..n).map(|k| 75.0 - 4.0 * k as f64).collect(),
    )
}

/// What the test's hardware did.
#[derive(Default)]
struct Truth {
    /// Every instruction executed, in order.
    done: Vec<Instruction>,
    /// The request number of the last instruction executed.
    last_seq: u64,
    /// The grasp motion's phases carried out, in order.
    grasp: Vec<u32>,
    /// The hand's configuration after the last grasp phase (the fingertips stop 3 mm
    /// short of the closing travel: contact).
    grasp_hand: Option<HandConfig>,
}

/// The actors, on one thread.
struct Actors {
    stop: Arc<AtomicBool>,
    truth: Arc<Mutex<Truth>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Actors {
    /// `mute`: a step whose instruction is executed but never acknowledged (an actor
    /// that dies right after the motion).
    /// `estop`: raised when the muted step arrives (the operator's e-stop while it moves).
    fn start(g: &CellGraph, mute: Option<u32>) -> Self {
        Self::start_with(g, mute, None)
    }

    fn start_with(g: &CellGraph, mute: Option<u32>, estop: Option<Arc<AtomicBool>>) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let truth = Arc::new(Mutex::new(Truth::default()));
        let (ready_tx, ready_rx) = mpsc::channel();
        let (g, flag, t) = (g.clone(), stop.clone(), truth.clone());
        let thread = std::thread::spawn(move || {
            let h = hand();
            let ep = |a: &str| Endpoint::new(&g, a).unwrap();
            let (camera, polygon, grasp, planner, arm, hand_ep) = (
                ep("camera"),
                ep("polygon"),
                ep("grasp"),
                ep("planner"),
                ep("arm"),
                ep("hand"),
            );
            let observe = camera.input::<ObserveRequest>().unwrap();
            let outline = polygon.output::<PolygonMsg>().unwrap();
            let grasp_in = grasp.input::<PolygonMsg>().unwrap();
            let grasp_out = grasp.output::<GraspChoice>().unwrap();
            let plan_in = planner.input::<PlanRequest>().unwrap();
            let plan_out = planner.output::<Procedure>().unwrap();
            let devices = [
                (
                    arm.input::<ExecuteRequest>().unwrap(),
                    arm.output::<ExecuteAck>().unwrap(),
                ),
                (
                    hand_ep.input::<ExecuteRequest>().unwrap(),
                    hand_ep.output::<ExecuteAck>().unwrap(),
                ),
            ];
            ready_tx.send(()).unwrap();
            let mut muted = false;
            while !flag.load(Ordering::Relaxed) {
                while let Some(r) = observe.take().unwrap() {
                    let mut p = PolygonMsg {
                        request_id: r.request_id,
                        job: r.job,
                        frame_id: 1,
                        ..PolygonMsg::default()
                    };
                    use iceoryx2_bb_container::vector::Vector;
                    for v in [[480.0, -20.0], [520.0, -20.0], [520.0, 20.0], [480.0, 20.0]] {
                        p.vertices_mm.push(v).unwrap();
                    }
                    outline.send(p).unwrap();
                }
                while let Some(r) = grasp_in.take().unwrap() {
                    grasp_out
                        .send(GraspChoice {
                            request_id: r.request_id,
                            job: r.job,
                            quality: 0.25,
                            fingertip_set: text("standard"),
                            target: ConfigMsg::try_from(&target(&h)).unwrap(),
                            centre_mm: [500.0, 0.0],
                            yaw_deg: 15.0,
                            ..GraspChoice::default()
                        })
                        .unwrap();
                }
                while let Some(r) = plan_in.take().unwrap() {
                    plan_out
                        .send(planner::actor::answer(&h, &planner::PlanOptions::default(), &r))
                        .unwrap();
                }
                for (input, output) in &devices {
                    while let Some(r) = input.take().unwrap() {
                        let mut t = t.lock().unwrap();
                        let now = |done: &[Instruction]| {
                            simulate(&h, &start(&h), done, None)
                                .unwrap()
                                .pop()
                                .unwrap_or_else(|| start(&h))
                        };
                        let mut ack = ExecuteAck {
                            status: exec_status::DONE,
                            has_measured: true,
                            ..ExecuteAck::for_request(&r)
                        };
                        if matches!(r.command, exec_command::GRASP | exec_command::GRASP_RESUME) {
                            use cell_bus::messages::grasp_phase;
                            t.grasp.push(r.grasp.phase);
                            let q = r.believed.to_config();
                            let moved =
                                |by: f64| HandConfig::new(q.theta_deg.clone(), q.d_mm.iter().map(|d| d + by).collect());
                            match r.grasp.phase {
                                grasp_phase::CLOSE => t.grasp_hand = Some(moved(3.0 - r.grasp.close_mm)),
                                grasp_phase::OPEN => t.grasp_hand = Some(r.grasp.target.to_config()),
                                _ => {}
                            }
                            let hand_phase = matches!(r.grasp.phase, grasp_phase::CLOSE | grasp_phase::OPEN);
                            ack.has_measured = hand_phase;
                            if let Some(m) = t.grasp_hand.as_ref().filter(|_| hand_phase) {
                                ack.measured = ConfigMsg::try_from(m).unwrap();
                            }
                            // `mute` above 100: the grasp phase `mute - 100` is carried out
                            // and never acknowledged (the cell is killed meanwhile)
                            if Some(100 + r.grasp.phase) == mute && !muted {
                                muted = true;
                                continue;
                            }
                            output.send(ack).unwrap();
                            continue;
                        }
                        match r.command {
                            exec_command::HOME => {}
                            exec_command::MEASURE => {
                                ack.detail = text(if t.last_seq == r.seq {
                                    "executed"
                                } else {
                                    "not executed"
                                });
                            }
                            _ => {
                                if r.seq <= t.last_seq {
                                    continue; // a redelivered instruction runs once
                                }
                                t.done.push(Instruction::try_from(r.instruction).unwrap());
                                t.last_seq = r.seq;
                                if Some(r.step) == mute && !muted {
                                    muted = true;
                                    if let Some(e) = &estop {
                                        e.store(true, Ordering::Relaxed);
                                    }
                                    continue;
                                }
                            }
                        }
                        let q = t.grasp_hand.clone().unwrap_or_else(|| now(&t.done));
                        ack.measured = ConfigMsg::try_from(&q).unwrap();
                        ack.pressed = t
                            .done
                            .iter()
                            .rev()
                            .find_map(|i| match i {
                                Instruction::Press { finger } => Some(*finger as u32),
                                Instruction::Release { .. } => Some(0),
                                _ => None,
                            })
                            .unwrap_or(0);
                        output.send(ack).unwrap();
                    }
                }
                let _ = devices[0].0.listener().timed_wait(|_| {}, Duration::from_millis(1));
            }
        });
        ready_rx.recv_timeout(Duration::from_secs(10)).unwrap();
        Self {
            stop,
            truth,
            thread: Some(thread),
        }
    }
}

impl Drop for Actors {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn sequencer(g: &CellGraph, dir: &Path, timeout: Duration) -> Sequencer<Unsupervised> {
    sequencer_with(g, dir, timeout, Arc::default(), Arc::default())
}

fn sequencer_with(
    g: &CellGraph,
    dir: &Path,
    timeout: Duration,
    estop: Arc<AtomicBool>,
    resume: Arc<AtomicBool>,
) -> Sequencer<Unsupervised> {
    supervised_sequencer(g, dir, timeout, estop, resume, Unsupervised)
}

fn supervised_sequencer<S: Supervision>(
    g: &CellGraph,
    dir: &Path,
    timeout: Duration,
    estop: Arc<AtomicBool>,
    resume: Arc<AtomicBool>,
    sup: S,
) -> Sequencer<S> {
    let (mut journal, report) = JournalStore::open(dir, OpenOptions::default()).unwrap();
    if report.records == 0 {
        journal
            .append(Event::JobAccepted {
                job: 1,
                object: "square".into(),
                fingertip_set: "standard".into(),
                object_height_mm: Some(40.0),
            })
            .unwrap();
    }
    let bus = Endpoint::new(g, SEQUENCER).unwrap();
    let ports = Ports::open(&bus, g).unwrap();
    std::mem::forget(bus); // the ports outlive this function; the node lives as long as the test
    Sequencer::new(
        journal,
        sup,
        Box::new(move || Ok(ports)),
        Options {
            hand: hand(),
            method: method::EXACT,
            ready_timeout: Duration::from_secs(20),
            answer_timeout: timeout,
            deadlines: sequencer::Deadlines::of_config(g, &shared::TimeModel::default()),
            stop: Arc::new(AtomicBool::new(false)),
            estop,
            resume,
            grasp_close_mm: 10.0,
            snap_mm: 0.005,
            actors_file: None,
        },
        Box::new(|_| {}),
    )
}

fn records(j: &JournalStore) -> Vec<Event> {
    (1..=j.state().last_seq)
        .map(|k| j.get(k).unwrap().unwrap().event)
        .collect()
}

/// Every `instruction_started` is followed by its `done` or `reconciled` before anything
/// else is started (write-ahead, one step in flight at most).
fn check_write_ahead(events: &[Event]) {
    let mut in_flight = None;
    for e in events {
        match e {
            Event::InstructionStarted { step, .. } => {
                assert_eq!(in_flight, None, "step {step} started with another in flight");
                in_flight = Some(*step);
            }
            Event::InstructionDone { step, .. } | Event::InstructionReconciled { step, .. } => {
                assert_eq!(in_flight.take(), Some(*step));
            }
            _ => {}
        }
    }
    assert_eq!(in_flight, None);
}

#[test]
fn a_fresh_journal_homes_then_runs_the_job_write_ahead_to_the_target() {
    let g = graph();
    let actors = Actors::start(&g, None);
    let dir = tempfile::tempdir().unwrap();
    let mut seq = sequencer(&g, dir.path(), Duration::from_secs(20));
    seq.run().unwrap();
    let h = hand();
    let events = records(seq.journal());
    assert!(matches!(events[1], Event::HomingStarted { .. }), "{events:?}");
    let Event::HomingDone { measured } = &events[2] else {
        panic!("{events:?}")
    };
    assert_eq!(measured, &start(&h));
    check_write_ahead(&events);
    let Some(Event::PlanMade {
        start: from,
        instructions,
        ..
    }) = events.iter().find(|e| matches!(e, Event::PlanMade { .. }))
    else {
        panic!("no plan: {events:?}")
    };
    assert_eq!(from, &start(&h), "planned from the measured configuration");
    let truth = actors.truth.lock().unwrap();
    assert_eq!(&truth.done, instructions, "every instruction executed once, in order");
    simulate(&h, &start(&h), &truth.done, Some(&target(&h))).unwrap();
    // opened back to the target after the grasp
    assert_eq!(seq.journal().state().hand.config.as_ref(), Some(&target(&h)));
    assert!(matches!(events.last(), Some(Event::JobDone { job: 1 })), "{events:?}");
    assert!(seq.journal().state().job.is_none() && seq.journal().state().queue.is_empty());
    // the grasp motion, each phase write-ahead, to the right device, in order
    assert_eq!(truth.grasp, [1, 2, 3, 4, 5], "approach, close, carry, open, retreat");
    let phases: Vec<_> = events
        .iter()
        .filter_map(|e| match e {
            Event::GraspStarted { phase, .. } => Some(format!("started {phase:?}")),
            Event::GraspDone { phase, measured, .. } => Some(format!("done {phase:?} {}", measured.is_some())),
            _ => None,
        })
        .collect();
    assert_eq!(
        phases,
        [
            "started Approach",
            "done Approach false",
            "started Close",
            "done Close true",
            "started Carry",
            "done Carry false",
            "started Open",
            "done Open true",
            "started Retreat",
            "done Retreat false"
        ]
    );
}

#[test]
fn an_unacknowledged_step_is_reconciled_from_the_measurement_and_the_rest_replanned() {
    let g = graph();
    let actors = Actors::start(&g, Some(1));
    let dir = tempfile::tempdir().unwrap();
    let mut seq = sequencer(&g, dir.path(), Duration::from_secs(2));
    seq.run().unwrap();
    let events = records(seq.journal());
    check_write_ahead(&events);
    let rec = events
        .iter()
        .find_map(|e| match e {
            Event::InstructionReconciled { step, executed, .. } => Some((*step, *executed)),
            _ => None,
        })
        .expect("a reconciliation");
    assert_eq!(
        rec,
        (1, true),
        "the muted step was executed, and the measurement says so"
    );
    let plans = events.iter().filter(|e| matches!(e, Event::PlanMade { .. })).count();
    assert_eq!(plans, 2, "the rest replanned from the measured configuration");
    let h = hand();
    let truth = actors.truth.lock().unwrap();
    simulate(&h, &start(&h), &truth.done, Some(&target(&h))).expect("the hardware ends at the target");
    assert!(matches!(events.last(), Some(Event::JobDone { job: 1 })), "{events:?}");
}

#[test]
fn a_stop_before_the_job_is_journaled_and_a_second_run_resumes() {
    let g = graph();
    let _actors = Actors::start(&g, None);
    let dir = tempfile::tempdir().unwrap();
    {
        let seq = sequencer(&g, dir.path(), Duration::from_secs(20));
        let mut seq = seq;
        // a stop asked before anything: nothing moves, the stop is journaled
        seq.stop_flag().store(true, Ordering::Relaxed);
        seq.run().unwrap();
        let events = records(seq.journal());
        assert!(matches!(events.last(), Some(Event::Operator { .. })), "{events:?}");
        assert!(!events.iter().any(|e| matches!(e, Event::InstructionStarted { .. })));
        assert_eq!(seq.journal().state().job.as_ref().map(|j| j.stage), None);
    }
    let mut seq = sequencer(&g, dir.path(), Duration::from_secs(20));
    seq.run().unwrap();
    let s = seq.journal().state();
    assert!(s.job.is_none() && s.queue.is_empty(), "the queue is done");
    assert!(!matches!(s.job.as_ref().map(|j| j.stage), Some(Stage::Adjust)));
}

#[test]
fn an_estop_during_a_motion_is_journaled_the_step_reconciled_and_nothing_moves_until_resume() {
    let g = graph();
    let (estop, resume) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicBool::new(false)));
    let actors = Actors::start_with(&g, Some(2), Some(estop.clone()));
    let dir = tempfile::tempdir().unwrap();
    let mut seq = sequencer_with(&g, dir.path(), Duration::from_secs(20), estop, resume.clone());
    // the operator resumes 0.5 s after the e-stop; meanwhile nothing may be sent
    let executed_at_estop = Arc::new(Mutex::new(None));
    let (t, at) = (actors.truth.clone(), executed_at_estop.clone());
    let operator = std::thread::spawn(move || {
        for _ in 0..400 {
            if t.lock().unwrap().done.len() >= 2 {
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        std::thread::sleep(Duration::from_millis(500));
        *at.lock().unwrap() = Some(t.lock().unwrap().done.len());
        resume.store(true, Ordering::Relaxed);
    });
    seq.run().unwrap();
    operator.join().unwrap();
    assert_eq!(
        *executed_at_estop.lock().unwrap(),
        Some(2),
        "nothing moved while e-stopped"
    );
    let events = records(seq.journal());
    check_write_ahead(&events);
    let kinds: Vec<String> = events
        .iter()
        .map(|e| match e {
            Event::Operator { command } => format!("{command:?}"),
            Event::InstructionStarted { step, .. } => format!("started {step}"),
            Event::InstructionReconciled { step, executed, .. } => format!("reconciled {step} {executed}"),
            e => e.kind().to_string(),
        })
        .collect();
    let at = |k: &str| {
        kinds
            .iter()
            .position(|x| x == k)
            .unwrap_or_else(|| panic!("{k}: {kinds:?}"))
    };
    assert!(at("started 2") < at("Estop") && at("Estop") < at("Resume"), "{kinds:?}");
    // the step under way is measured (nothing moves) while e-stopped; no motion until the resume
    assert!(
        at("Estop") < at("reconciled 2 true") && at("reconciled 2 true") < at("Resume"),
        "{kinds:?}"
    );
    assert!(
        !kinds[at("Estop")..at("Resume")]
            .iter()
            .any(|k| k.starts_with("started")),
        "{kinds:?}"
    );
    assert!(matches!(events.last(), Some(Event::JobDone { job: 1 })), "{kinds:?}");
    let h = hand();
    simulate(&h, &start(&h), &actors.truth.lock().unwrap().done, Some(&target(&h))).unwrap();
}

#[test]
fn a_grasp_phase_never_acknowledged_is_carried_out_again_from_the_measured_hand() {
    let g = graph();
    let actors = Actors::start(&g, Some(100 + cell_bus::messages::grasp_phase::CLOSE));
    let dir = tempfile::tempdir().unwrap();
    let mut seq = sequencer(&g, dir.path(), Duration::from_secs(2));
    seq.run().unwrap();
    let events = records(seq.journal());
    assert!(matches!(events.last(), Some(Event::JobDone { job: 1 })), "{events:?}");
    // the close went out twice (the second time to resume), journaled once
    assert_eq!(actors.truth.lock().unwrap().grasp, [1, 2, 2, 3, 4, 5]);
    let closes = events
        .iter()
        .filter(|e| {
            matches!(
                e,
                Event::GraspStarted {
                    phase: shared::journal::GraspPhase::Close,
                    ..
                }
            )
        })
        .count();
    assert_eq!(closes, 1);
    assert_eq!(seq.journal().state().hand.config.as_ref(), Some(&target(&hand())));
}

/// Supervision whose actors are always running and never answer: it "kills" whatever it is
/// asked to kill (and so says), and records each call.
struct KillsHung(Arc<Mutex<Vec<Vec<String>>>>);

impl Supervision for KillsHung {
    fn poll(&mut self) -> Vec<supervisor::Notice> {
        Vec::new()
    }
    fn states(&self) -> Vec<(String, supervisor::ActorState)> {
        Vec::new()
    }
    fn halt(&mut self) -> Vec<String> {
        Vec::new()
    }
    fn kill_hung(&mut self, actors: &[String]) -> Vec<String> {
        self.0.lock().unwrap().push(actors.to_vec());
        actors.to_vec()
    }
}

#[test]
fn an_actor_hung_again_after_every_restart_stops_the_cell_after_three_kills() {
    // No actor answers anything: the first request (homing's measurement) times out, its
    // answerers are killed, asked again, and so on; the third kill in a row stops the cell
    // with an error naming the actors, every kill journaled as an `actor_hung` fault.
    let g = graph();
    let dir = tempfile::tempdir().unwrap();
    let kills = Arc::new(Mutex::new(Vec::new()));
    let mut seq = supervised_sequencer(
        &g,
        dir.path(),
        Duration::from_millis(300),
        Arc::default(),
        Arc::default(),
        KillsHung(kills.clone()),
    );
    // Step by step, a bounded number of times: without the limit the cell would ask for ever.
    let err = (0..10)
        .find_map(|_| seq.step().err())
        .map(|e| format!("{e:#}"))
        .expect("the cell stops with an error within ten steps");
    let kills = kills.lock().unwrap().clone();
    assert_eq!(kills.len(), sequencer::MAX_HANGS_IN_A_ROW as usize, "{kills:?}");
    assert!(
        kills.iter().all(|k| !k.is_empty() && *k == kills[0]),
        "the same actors each time: {kills:?}"
    );
    assert!(err.contains("3 times in a row"), "{err}");
    for actor in &kills[0] {
        assert!(err.contains(actor.as_str()), "the error names {actor}: {err}");
    }
    let hung = records(seq.journal())
        .iter()
        .filter(|e| {
            matches!(
                e,
                Event::Fault {
                    fault: FaultKind::ActorHung,
                    ..
                }
            )
        })
        .count();
    assert_eq!(hung, 3 * kills[0].len(), "every kill journaled");
}
