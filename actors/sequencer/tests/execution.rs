//! Write-ahead execution over real iceoryx2 services. The arm and the hand are played
//! by a thread of this test that replays every executed instruction on the hand model
//! (`shared::simulate`) and answers with the configuration it yields; it refuses one
//! chosen step to exercise the fault path.

use cell_bus::Endpoint;
use cell_bus::messages::{
    ArmState, ConfigMsg, ExecuteAck, ExecuteRequest, HomeRequest, MeasureRequest, MeasuredConfig, exec_status, text,
};
use journal_store::{JournalStore, OpenOptions};
use sequencer::{Execution, Homing, Reconciler, SequencerError};
use shared::cell_graph::CellGraph;
use shared::journal::{Event, NextAction};
use shared::{HandConfig, HandSpec, Instruction, simulate};
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, mpsc};
use std::time::Duration;

fn graph() -> CellGraph {
    static N: AtomicU32 = AtomicU32::new(0);
    let name = format!("seq-exec-{}-{}", std::process::id(), N.fetch_add(1, Ordering::Relaxed));
    let mut text = format!("name = \"{name}\"\n");
    for (n, k) in [("arm", "arm"), ("hand", "hand")] {
        text += &format!("[[actors]]\nname = \"{n}\"\nkind = \"{k}\"\nprogram = \"{n}-actor\"\n");
        text += &format!("[[services]]\nname = \"{n}/execute\"\ntype = \"execute_request\"\n");
        text += &format!("[[services]]\nname = \"{n}/ack\"\ntype = \"execute_ack\"\n");
        text += &format!("[[connections]]\nfrom = \"sequencer\"\nto = \"{n}\"\nservice = \"{n}/execute\"\n");
        text += &format!("[[connections]]\nfrom = \"{n}\"\nto = \"sequencer\"\nservice = \"{n}/ack\"\n");
        text += &format!("[[services]]\nname = \"{n}/measure\"\ntype = \"measure_request\"\n");
        text += &format!("[[connections]]\nfrom = \"sequencer\"\nto = \"{n}\"\nservice = \"{n}/measure\"\n");
        let state = if n == "arm" { "arm_state" } else { "measured_config" };
        text += &format!("[[services]]\nname = \"{n}/state\"\ntype = \"{state}\"\n");
        text += &format!("[[connections]]\nfrom = \"{n}\"\nto = \"sequencer\"\nservice = \"{n}/state\"\n");
    }
    text += "[[services]]\nname = \"hand/home\"\ntype = \"home_request\"\n";
    text += "[[connections]]\nfrom = \"sequencer\"\nto = \"hand\"\nservice = \"hand/home\"\n";
    let g: CellGraph = toml::from_str(&text).unwrap();
    g.check().unwrap();
    g
}

fn hand() -> HandSpec {
    HandSpec::uniform(2, [0.0, 200.0], [20.0, 180.0], 45.0).unwrap()
}

fn start() -> HandConfig {
    HandConfig::new(vec![0.0, 180.0], vec![50.0, 150.0])
}

fn target() -> HandConfig {
    HandConfig::new(vec![0.0, 180.0], vec![80.0, 60.0])
}

const PLAN: [Instruction; 4] = [
    Instruction::Press { finger: 1 },
    Instruction::Turn { delta_mm: 120.0 },
    Instruction::Release { finger: 1 },
    Instruction::Turn { delta_mm: -90.0 },
];

/// The arm and the hand, on one thread; `refuse` is a step number to refuse.
struct Devices {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Devices {
    fn start(g: &CellGraph, refuse: Option<u32>) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = mpsc::channel();
        let (g, flag) = (g.clone(), stop.clone());
        let thread = std::thread::spawn(move || {
            let arm = Endpoint::new(&g, "arm").unwrap();
            let hand_ep = Endpoint::new(&g, "hand").unwrap();
            let ports = [
                (
                    arm.input::<ExecuteRequest>().unwrap(),
                    arm.output::<ExecuteAck>().unwrap(),
                ),
                (
                    hand_ep.input::<ExecuteRequest>().unwrap(),
                    hand_ep.output::<ExecuteAck>().unwrap(),
                ),
            ];
            let arm_measure = arm.input::<MeasureRequest>().unwrap();
            let arm_state = arm.output::<ArmState>().unwrap();
            let hand_measure = hand_ep.input::<MeasureRequest>().unwrap();
            let hand_state = hand_ep.output::<MeasuredConfig>().unwrap();
            let home = hand_ep.input::<HomeRequest>().unwrap();
            ready_tx.send(()).unwrap();
            let mut done: Vec<Instruction> = Vec::new();
            while !flag.load(Ordering::Relaxed) {
                let now = simulate(&hand(), &start(), &done, None)
                    .unwrap()
                    .pop()
                    .unwrap_or_else(start);
                let pressed = done.iter().rev().find_map(|i| match i {
                    Instruction::Press { finger } => Some(*finger as u32),
                    Instruction::Release { .. } => Some(0),
                    _ => None,
                });
                while let Some(m) = arm_measure.take().unwrap() {
                    arm_state
                        .send(ArmState {
                            request_id: m.request_id,
                            pressed: pressed.unwrap_or(0),
                            ..ArmState::default()
                        })
                        .unwrap();
                }
                while let Some(h) = home.take().unwrap() {
                    // Homing finds the configuration the simulated hand is in.
                    hand_state
                        .send(MeasuredConfig {
                            request_id: h.request_id,
                            known: true,
                            measured: ConfigMsg::try_from(&now).unwrap(),
                            ..MeasuredConfig::default()
                        })
                        .unwrap();
                }
                while let Some(m) = hand_measure.take().unwrap() {
                    hand_state
                        .send(MeasuredConfig {
                            request_id: m.request_id,
                            known: true,
                            measured: ConfigMsg::try_from(&now).unwrap(),
                            ..MeasuredConfig::default()
                        })
                        .unwrap();
                }
                for (input, output) in &ports {
                    let _ = input.drain_events();
                    while let Some(r) = input.take().unwrap() {
                        let mut ack = ExecuteAck {
                            seq: r.seq,
                            job: r.job,
                            step: r.step,
                            ..ExecuteAck::default()
                        };
                        if Some(r.step) == refuse {
                            ack.status = exec_status::REFUSED;
                            ack.detail = text("guard: test refusal");
                        } else {
                            done.push(Instruction::try_from(r.instruction).unwrap());
                            let trace = simulate(&hand(), &start(), &done, None).unwrap();
                            ack.status = exec_status::DONE;
                            ack.has_measured = true;
                            ack.measured = ConfigMsg::try_from(trace.last().unwrap()).unwrap();
                        }
                        output.send(ack).unwrap();
                    }
                }
                let _ = ports[0].0.listener().timed_wait(|_| {}, Duration::from_millis(1));
            }
        });
        ready_rx.recv_timeout(Duration::from_secs(10)).unwrap();
        Self {
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for Devices {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn journal_at_adjust(dir: &std::path::Path) -> JournalStore {
    let (mut j, _) = JournalStore::open(dir, OpenOptions::default()).unwrap();
    j.record_hand_boot(0xB007, "test-hand").unwrap();
    j.record_arm_boot(0xA2, "test-arm").unwrap();
    for e in [
        Event::JobAccepted {
            job: 1,
            object: "o".into(),
            fingertip_set: "soft".into(),
        },
        Event::JobStarted { job: 1 },
        Event::HomingStarted { reason: "fresh".into() },
        Event::HomingDone { measured: start() },
        Event::FrameUsed {
            job: 1,
            frame: "f".into(),
            width_px: 640,
            height_px: 480,
        },
        Event::PolygonFound {
            job: 1,
            vertices_mm: vec![],
        },
        Event::GraspChosen {
            job: 1,
            target: target(),
            quality: 1.0,
        },
        Event::PlanMade {
            job: 1,
            method: "exact".into(),
            start: start(),
            instructions: PLAN.to_vec(),
        },
    ] {
        j.append(e).unwrap();
    }
    j
}

#[test]
fn a_procedure_runs_write_ahead_to_the_target() {
    let g = graph();
    let _devices = Devices::start(&g, None);
    let dir = tempfile::tempdir().unwrap();
    let mut j = journal_at_adjust(dir.path());
    let bus = Endpoint::new(&g, "sequencer").unwrap();
    let mut exec = Execution::new(&bus, &g).unwrap();
    while let a @ NextAction::Execute { .. } = j.state().next_action() {
        exec.dispatch(&mut j, &a, Duration::from_secs(10)).unwrap();
    }
    assert_eq!(j.state().next_action(), NextAction::GraspMotion { job: 1 });
    let measured = j.state().hand.config.clone().unwrap();
    simulate(&hand(), &measured, &[], Some(&target())).unwrap();
    // Two turns numbered for the hand, a press and a release for the arm.
    assert_eq!((j.next_hand_seq(), j.next_arm_seq()), (3, 3));
    // Every `instruction_started` precedes its `done` in the journal.
    let kinds: Vec<_> = (1..=j.state().last_seq)
        .map(|s| j.get(s).unwrap().unwrap().event.kind())
        .filter(|k| k.starts_with("instruction"))
        .collect();
    assert_eq!(kinds, ["instruction_started", "instruction_done"].repeat(4));
}

#[test]
fn a_refused_step_stays_in_flight_for_reconciliation() {
    let g = graph();
    let _devices = Devices::start(&g, Some(3));
    let dir = tempfile::tempdir().unwrap();
    let mut j = journal_at_adjust(dir.path());
    let bus = Endpoint::new(&g, "sequencer").unwrap();
    let mut exec = Execution::new(&bus, &g).unwrap();
    for _ in 0..2 {
        let a = j.state().next_action();
        exec.dispatch(&mut j, &a, Duration::from_secs(10)).unwrap();
    }
    let a = j.state().next_action();
    let e = exec.dispatch(&mut j, &a, Duration::from_secs(10)).unwrap_err();
    assert!(
        matches!(
            &e,
            SequencerError::Device {
                device: "arm",
                step: 3,
                status: "refused",
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(j.state().faults, 1);
    let a = j.state().next_action();
    assert!(
        matches!(
            a,
            NextAction::Reconcile {
                step: 3,
                pressed: Some(1),
                ..
            }
        ),
        "{a:?}"
    );
    // Reconciled against the measurement: the release did not happen, finger 1 is held.
    let mut rec = Reconciler::new(&bus, &g, 0.5, 0.5).unwrap();
    assert!(!rec.dispatch(&mut j, &a, Duration::from_secs(10)).unwrap());
    let after_turn = simulate(&hand(), &start(), &PLAN[..2], None).unwrap().pop().unwrap();
    match j.state().next_action() {
        NextAction::Plan {
            replan: true,
            pressed: Some(1),
            from,
            ..
        } => assert_eq!(from, after_turn),
        other => panic!("{other:?}"),
    }
}

#[test]
fn an_unidentified_device_gets_no_command() {
    let g = graph();
    let dir = tempfile::tempdir().unwrap();
    let (mut j, _) = JournalStore::open(dir.path(), OpenOptions::default()).unwrap();
    let bus = Endpoint::new(&g, "sequencer").unwrap();
    let mut exec = Execution::new(&bus, &g).unwrap();
    let action = NextAction::Execute {
        job: 1,
        step: 1,
        steps: 1,
        instruction: Instruction::Turn { delta_mm: 1.0 },
        believed: start(),
    };
    let e = exec.dispatch(&mut j, &action, Duration::from_millis(10)).unwrap_err();
    assert!(matches!(e, SequencerError::Unidentified("hand")), "{e}");
    assert_eq!(j.state().last_seq, 0, "nothing journalled");
}

#[test]
fn a_fresh_journal_homes_the_hand_first() {
    let g = graph();
    let _devices = Devices::start(&g, None);
    let dir = tempfile::tempdir().unwrap();
    let (mut j, _) = JournalStore::open(dir.path(), OpenOptions::default()).unwrap();
    j.append(Event::JobAccepted {
        job: 1,
        object: "o".into(),
        fingertip_set: "soft".into(),
    })
    .unwrap();
    let a = j.state().next_action();
    assert!(matches!(a, NextAction::Home { .. }), "{a:?}");
    let bus = Endpoint::new(&g, "sequencer").unwrap();
    let mut homing = Homing::new(&bus, &g).unwrap();
    assert_eq!(homing.dispatch(&mut j, &a, Duration::from_secs(10)).unwrap(), start());
    assert_eq!(j.state().hand.config, Some(start()));
    assert_eq!(j.state().next_action(), NextAction::StartJob { job: 1 });
}
