//! Tests of the fold's transition rules.

use super::*;
use crate::{HandConfig, Instruction};

fn cfg(d: f64) -> HandConfig {
    HandConfig::new(vec![0.0, 180.0], vec![d, d])
}

struct Run {
    s: CellState,
}

impl Run {
    fn new() -> Self {
        Self { s: CellState::new() }
    }
    fn ok(&mut self, e: Event) -> &mut Self {
        let r = Record::new(self.s.next_seq(), 0, e.clone());
        self.s.apply(&r).unwrap_or_else(|err| panic!("{e:?}: {err}"));
        self
    }
    fn err(&mut self, e: Event) -> TransitionError {
        let before = self.s.clone();
        let r = Record::new(self.s.next_seq(), 0, e);
        let err = self.s.apply(&r).unwrap_err();
        assert_eq!(self.s, before, "a refused record must leave the state unchanged");
        err
    }
}

const PLAN: [Instruction; 3] = [
    Instruction::Press { finger: 1 },
    Instruction::Turn { delta_mm: 30.0 },
    Instruction::Release { finger: 1 },
];

fn to_adjust() -> Run {
    let mut r = Run::new();
    r.ok(Event::JobAccepted {
        job: 1,
        object: "003_cracker_box".into(),
        fingertip_set: "soft".into(),
        object_height_mm: None,
    })
    .ok(Event::JobStarted { job: 1 })
    .ok(Event::HomingStarted { reason: "fresh".into() })
    .ok(Event::HomingDone { measured: cfg(50.0) })
    .ok(Event::FrameUsed {
        job: 1,
        frame: "f".into(),
        width_px: 640,
        height_px: 480,
    })
    .ok(Event::PolygonFound {
        job: 1,
        vertices_mm: vec![[0.0, 0.0]],
    })
    .ok(Event::GraspChosen {
        job: 1,
        target: cfg(80.0),
        quality: 0.5,
        centre_mm: None,
        yaw_deg: None,
        fingertip_set: Some("long".into()),
    })
    .ok(Event::PlanMade {
        job: 1,
        method: "exact".into(),
        start: cfg(50.0),
        instructions: PLAN.to_vec(),
    });
    r
}

#[test]
fn a_whole_job_folds_to_done() {
    let mut r = to_adjust();
    assert_eq!(r.s.job.as_ref().unwrap().stage, Stage::Adjust);
    // the grasp's fingertip set replaces the job's
    assert_eq!(r.s.job.as_ref().unwrap().fingertip_set, "long");
    for (k, i) in PLAN.iter().enumerate() {
        r.ok(Event::InstructionStarted {
            job: 1,
            step: k + 1,
            instruction: *i,
        });
        assert_eq!(r.s.job.as_ref().unwrap().in_flight, Some(k + 1));
        r.ok(Event::InstructionDone {
            job: 1,
            step: k + 1,
            measured: cfg(50.0 + k as f64),
        });
        if k == 0 {
            assert_eq!(r.s.hand.pressed, Some(1));
        }
    }
    assert_eq!(r.s.hand.pressed, None);
    assert_eq!(r.s.hand.config, Some(cfg(52.0)));
    assert_eq!(r.s.job.as_ref().unwrap().stage, Stage::GraspMotion);
    assert_eq!(r.s.run_state(), RunState::Running);
    r.ok(Event::JobDone { job: 1 });
    assert_eq!(r.s.run_state(), RunState::Done);
    assert_eq!(r.s.last_seq, 15);
}

#[test]
fn done_for_a_step_never_started_is_refused() {
    let mut r = to_adjust();
    let e = r.err(Event::InstructionDone {
        job: 1,
        step: 1,
        measured: cfg(1.0),
    });
    assert_eq!(
        e,
        TransitionError::NotInFlight {
            kind: "instruction_done",
            step: 1,
            in_flight: None
        }
    );
    r.ok(Event::InstructionStarted {
        job: 1,
        step: 1,
        instruction: PLAN[0],
    });
    let e = r.err(Event::InstructionDone {
        job: 1,
        step: 2,
        measured: cfg(1.0),
    });
    assert!(matches!(
        e,
        TransitionError::NotInFlight {
            step: 2,
            in_flight: Some(1),
            ..
        }
    ));
}

#[test]
fn steps_start_in_order_and_match_the_plan() {
    let mut r = to_adjust();
    assert!(matches!(
        r.err(Event::InstructionStarted {
            job: 1,
            step: 2,
            instruction: PLAN[1]
        }),
        TransitionError::StepOrder { step: 2, .. }
    ));
    assert!(matches!(
        r.err(Event::InstructionStarted {
            job: 1,
            step: 1,
            instruction: PLAN[1]
        }),
        TransitionError::StepOrder { step: 1, .. }
    ));
    r.ok(Event::InstructionStarted {
        job: 1,
        step: 1,
        instruction: PLAN[0],
    });
    assert!(matches!(
        r.err(Event::InstructionStarted {
            job: 1,
            step: 2,
            instruction: PLAN[1]
        }),
        TransitionError::StepOrder { .. }
    ));
    assert!(matches!(
        r.err(Event::JobDone { job: 1 }),
        TransitionError::WrongStage { .. }
    ));
    assert!(matches!(
        r.err(Event::JobFailed {
            job: 1,
            reason: "x".into()
        }),
        TransitionError::EndsInFlight { job: 1, step: 1 }
    ));
}

#[test]
fn reconciliation_forces_a_replan() {
    let mut r = to_adjust();
    r.ok(Event::InstructionStarted {
        job: 1,
        step: 1,
        instruction: PLAN[0],
    });
    r.ok(Event::InstructionReconciled {
        job: 1,
        step: 1,
        executed: true,
        measured: cfg(50.0),
        pressed: Some(1),
    });
    assert_eq!(r.s.hand.pressed, Some(1));
    assert!(matches!(
        r.err(Event::InstructionStarted {
            job: 1,
            step: 2,
            instruction: PLAN[1]
        }),
        TransitionError::StepOrder { .. }
    ));
    let rest = vec![PLAN[1], PLAN[2]];
    r.ok(Event::PlanMade {
        job: 1,
        method: "exact".into(),
        start: cfg(50.0),
        instructions: rest.clone(),
    });
    assert_eq!(r.s.job.as_ref().unwrap().plans, 2);
    r.ok(Event::InstructionStarted {
        job: 1,
        step: 1,
        instruction: rest[0],
    });
    assert_eq!(r.s.job.as_ref().unwrap().reconciled, 1);
}

#[test]
fn press_rules_and_unknown_hand_and_estop() {
    let mut r = to_adjust();
    r.ok(Event::Operator {
        command: OperatorCommand::Estop,
    });
    assert_eq!(r.s.run_state(), RunState::Estopped);
    assert!(matches!(
        r.err(Event::InstructionStarted {
            job: 1,
            step: 1,
            instruction: PLAN[0]
        }),
        TransitionError::Halted { why: "e-stopped", .. }
    ));
    assert!(matches!(
        r.err(Event::HomingStarted { reason: "x".into() }),
        TransitionError::Halted { .. }
    ));
    r.ok(Event::Operator {
        command: OperatorCommand::Run,
    });
    assert!(r.s.estopped, "run does not clear an e-stop");
    r.ok(Event::Operator {
        command: OperatorCommand::Resume,
    });
    assert_eq!(
        r.err(Event::Operator {
            command: OperatorCommand::Resume
        }),
        TransitionError::NothingToResume
    );

    r.ok(Event::HandIdentified {
        boot_id: 5,
        firmware: "1".into(),
    });
    assert_eq!(r.s.hand.config, None, "a new boot id makes the configuration unknown");
    assert!(matches!(
        r.err(Event::InstructionStarted {
            job: 1,
            step: 1,
            instruction: PLAN[0]
        }),
        TransitionError::HandUnknown { .. }
    ));
    assert_eq!(
        r.err(Event::HomingDone { measured: cfg(1.0) }),
        TransitionError::NotHoming
    );
    r.ok(Event::HomingStarted { reason: "reset".into() })
        .ok(Event::HomingDone { measured: cfg(40.0) });
    r.ok(Event::HandIdentified {
        boot_id: 5,
        firmware: "1".into(),
    });
    assert_eq!(r.s.hand.config, Some(cfg(40.0)), "the same boot id keeps the belief");

    let bad = vec![Instruction::Release { finger: 1 }];
    r.ok(Event::PlanMade {
        job: 1,
        method: "paper".into(),
        start: cfg(40.0),
        instructions: bad.clone(),
    });
    assert!(matches!(
        r.err(Event::InstructionStarted {
            job: 1,
            step: 1,
            instruction: bad[0]
        }),
        TransitionError::PressRule { pressed: None, .. }
    ));
}

#[test]
fn device_sequence_numbers_are_gapless_per_identified_boot() {
    let mut r = Run::new();
    assert!(matches!(
        r.err(Event::HandSeqReserved { boot_id: 9, seq: 1 }),
        TransitionError::DeviceSeq { .. }
    ));
    r.ok(Event::HandIdentified {
        boot_id: 9,
        firmware: "1".into(),
    });
    r.ok(Event::HandSeqReserved { boot_id: 9, seq: 1 })
        .ok(Event::HandSeqReserved { boot_id: 9, seq: 2 });
    assert!(matches!(
        r.err(Event::HandSeqReserved { boot_id: 9, seq: 2 }),
        TransitionError::DeviceSeq { .. }
    ));
    assert!(matches!(
        r.err(Event::HandSeqReserved { boot_id: 9, seq: 4 }),
        TransitionError::DeviceSeq { .. }
    ));
    r.ok(Event::HandIdentified {
        boot_id: 10,
        firmware: "1".into(),
    });
    assert!(matches!(
        r.err(Event::HandSeqReserved { boot_id: 9, seq: 3 }),
        TransitionError::DeviceSeq { .. }
    ));
    r.ok(Event::HandSeqReserved { boot_id: 10, seq: 3 });
    assert_eq!(r.s.hand.next_seq, 4, "numbers never restart, even under a new boot id");
    r.ok(Event::ArmIdentified {
        boot_id: 1,
        controller: "sim".into(),
    })
    .ok(Event::ArmSeqReserved { boot_id: 1, seq: 1 });
    assert_eq!(r.s.arm.next_seq, 2);
}

#[test]
fn jobs_are_unique_and_start_in_queue_order() {
    let mut r = Run::new();
    r.ok(Event::JobAccepted {
        job: 1,
        object: "a".into(),
        fingertip_set: "s".into(),
        object_height_mm: None,
    })
    .ok(Event::JobAccepted {
        job: 2,
        object: "b".into(),
        fingertip_set: "s".into(),
        object_height_mm: None,
    });
    assert_eq!(
        r.err(Event::JobAccepted {
            job: 1,
            object: "c".into(),
            fingertip_set: "s".into(),
            object_height_mm: None,
        }),
        TransitionError::DuplicateJob(1)
    );
    assert!(matches!(
        r.err(Event::JobStarted { job: 2 }),
        TransitionError::CannotStart { job: 2, .. }
    ));
    assert!(matches!(
        r.err(Event::FrameUsed {
            job: 1,
            frame: "f".into(),
            width_px: 1,
            height_px: 1
        }),
        TransitionError::NotCurrentJob { .. }
    ));
    r.ok(Event::JobStarted { job: 1 });
    assert!(matches!(
        r.err(Event::JobStarted { job: 2 }),
        TransitionError::CannotStart { .. }
    ));
    r.ok(Event::JobFailed {
        job: 2,
        reason: "cancelled".into(),
    });
    assert_eq!(r.s.queue.len(), 0);
    assert_eq!(
        r.err(Event::JobFailed {
            job: 3,
            reason: "x".into()
        }),
        TransitionError::UnknownJob(3)
    );
    let rec = Record::new(99, 0, Event::JobDone { job: 1 });
    assert_eq!(r.s.apply(&rec), Err(TransitionError::Sequence { expected: 5, got: 99 }));
}

#[test]
fn a_measurement_between_steps_forces_a_replan_and_is_refused_in_flight() {
    let mut r = to_adjust();
    r.ok(Event::InstructionStarted {
        job: 1,
        step: 1,
        instruction: PLAN[0],
    });
    let e = r.err(Event::HandMeasured {
        measured: cfg(51.0),
        pressed: Some(1),
    });
    assert!(matches!(e, TransitionError::Measurement { .. }), "{e}");
    r.ok(Event::InstructionDone {
        job: 1,
        step: 1,
        measured: cfg(50.0),
    })
    .ok(Event::HandMeasured {
        measured: cfg(51.0),
        pressed: Some(1),
    });
    assert!(r.s.job.as_ref().unwrap().needs_replan);
    assert_eq!(r.s.hand.config, Some(cfg(51.0)));
    let e = r.err(Event::PlanMade {
        job: 1,
        method: "exact".into(),
        start: cfg(50.0),
        instructions: vec![],
    });
    assert!(matches!(e, TransitionError::StaleStart { .. }), "{e}");
    r.ok(Event::PlanMade {
        job: 1,
        method: "exact".into(),
        start: cfg(51.0),
        instructions: vec![Instruction::Release { finger: 1 }],
    });
    assert_eq!(r.s.job.as_ref().unwrap().plans, 2);
}

#[test]
fn a_truncation_of_the_journal_makes_the_hand_unknown_homed_then_replanned() {
    let mut r = to_adjust();
    r.ok(Event::InstructionStarted {
        job: 1,
        step: 1,
        instruction: PLAN[0],
    })
    .ok(Event::InstructionDone {
        job: 1,
        step: 1,
        measured: cfg(50.0),
    });
    assert_eq!(r.s.hand.pressed, Some(1));
    // what came after step 1 was lost and truncated away: the hand may have moved since
    r.ok(Event::JournalTruncated {
        last_good_seq: r.s.last_seq,
        first_bad_seq: r.s.last_seq + 1,
        dropped: 3,
        reason: "bad checksum".into(),
    });
    assert_eq!((r.s.hand.config.clone(), r.s.hand.pressed), (None, None));
    r.s.hand.boot_id = Some(7); // as a hand identified (this run's records name none)
    assert!(
        matches!(r.s.next_action(), NextAction::Home { reason } if reason.contains("truncation")),
        "{:?}",
        r.s.next_action()
    );
    assert!(matches!(
        r.err(Event::InstructionStarted {
            job: 1,
            step: 2,
            instruction: PLAN[1]
        }),
        TransitionError::HandUnknown { .. }
    ));
    r.ok(Event::HomingStarted {
        reason: "truncated".into(),
    })
    .ok(Event::HomingDone { measured: cfg(60.0) });
    assert!(
        matches!(r.s.next_action(), NextAction::Plan { ref from, replan: true, .. } if *from == cfg(60.0)),
        "{:?}",
        r.s.next_action()
    );
}
