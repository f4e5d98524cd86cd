//! Crash-resume read off the fold: [`CellState::next_action`] says what the cell must
//! do next, from nothing but the journal.
//!
//! After any crash the supervisor folds the journal and asks for the next action. The
//! answer is the same whether the cell stopped cleanly or was killed between any two
//! records, because every action is recorded by the event that ends it:
//!
//! | the fold shows                                     | next action            |
//! |----------------------------------------------------|------------------------|
//! | a step started, no `done` (hand known)             | [`NextAction::Reconcile`] |
//! | e-stopped / stopped                                | [`NextAction::AwaitResume`] / [`NextAction::AwaitRun`] |
//! | hand unknown (fresh, reset, homing cut) and work   | [`NextAction::Home`]   |
//! | no current job, queue not empty                    | [`NextAction::StartJob`] |
//! | stage `observe` / `polygon` / `grasp`              | [`NextAction::Observe`] / [`NextAction::Polygonize`] / [`NextAction::ChooseGrasp`] |
//! | stage `plan`, or `adjust` after a reconciliation or a replaced belief | [`NextAction::Plan`] |
//! | stage `adjust`                                     | [`NextAction::Execute`] step `steps_done + 1` |
//! | stage `grasp-motion`, a phase in flight or to do   | [`NextAction::GraspMotion`] (`resume` when in flight) |
//! | stage `grasp-motion`, every phase done             | [`NextAction::FinishJob`] |
//! | nothing current or queued                          | [`NextAction::Idle`]   |
//!
//! Every action proposed is a legal transition of the fold (a property test checks this
//! on random journals), and every one that moves the hand carries the last known
//! configuration, so the cell plans from the measured state, never a stale one.

use super::event::{GraspPhase, JobId};
use super::state::{CellState, Stage};
use crate::{HandConfig, Instruction};
use serde::Serialize;

/// What the cell does next (see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "action", rename_all = "snake_case")]
pub enum NextAction {
    /// Step `step` was started and its `done` never written: measure the hand (thumb
    /// encoder, limit buttons) and the arm's pose, then write `instruction_reconciled`.
    /// Reconciliation moves nothing, so it comes before the halt checks.
    Reconcile {
        /// The job.
        job: JobId,
        /// The step in flight, 1-based.
        step: usize,
        /// Its instruction.
        instruction: Instruction,
        /// The configuration believed before the step.
        believed: HandConfig,
        /// The finger believed pressed before the step.
        pressed: Option<usize>,
    },
    /// E-stopped: nothing moves until `cellctl resume`.
    AwaitResume,
    /// Stopped by the operator: nothing moves until `cellctl run` or `resume`.
    AwaitRun,
    /// The hand's configuration is unknown and there is work: home it.
    Home {
        /// Why the configuration is unknown.
        reason: &'static str,
    },
    /// Start the job at the front of the queue.
    StartJob {
        /// The job.
        job: JobId,
    },
    /// Take a camera frame for the job.
    Observe {
        /// The job.
        job: JobId,
    },
    /// Make the object's polygon from the frame used.
    Polygonize {
        /// The job.
        job: JobId,
        /// The frame recorded by `frame_used`.
        frame: String,
    },
    /// Search a grasp on the polygon.
    ChooseGrasp {
        /// The job.
        job: JobId,
        /// The polygon, `[x_mm, y_mm]` counter-clockwise.
        polygon_mm: Vec<[f64; 2]>,
    },
    /// Plan (or replan) the adjustment procedure from the last known configuration.
    Plan {
        /// The job.
        job: JobId,
        /// The configuration to plan from: the last measured one.
        from: HandConfig,
        /// The finger pressed now (a replan after a crash may start pressed).
        pressed: Option<usize>,
        /// The grasp's target configuration.
        target: HandConfig,
        /// A replan of the rest of a procedure (after a reconciliation, a fault's
        /// measurement, a reset or a homing).
        replan: bool,
    },
    /// Send step `step` of the current plan (write `instruction_started` first).
    Execute {
        /// The job.
        job: JobId,
        /// The step, 1-based.
        step: usize,
        /// Steps in the plan.
        steps: usize,
        /// The instruction.
        instruction: Instruction,
        /// The configuration believed before it.
        believed: HandConfig,
    },
    /// The procedure is done: the next phase of the grasp motion (`grasp_started`,
    /// then `grasp_done`), or the phase a crash or an e-stop interrupted (`resume`):
    /// carried out again from where the devices are.
    GraspMotion {
        /// The job.
        job: JobId,
        /// The phase.
        phase: GraspPhase,
        /// It was started and never done.
        resume: bool,
    },
    /// Every phase of the grasp motion is done: write `job_done`.
    FinishJob {
        /// The job.
        job: JobId,
    },
    /// Nothing current or queued.
    Idle,
}

impl CellState {
    /// What the cell must do next, from the fold alone (see the module documentation).
    ///
    /// ```
    /// use shared::journal::{CellState, Event, NextAction, Record};
    /// use shared::{HandConfig, Instruction};
    /// let c = HandConfig::new(vec![0.0, 180.0], vec![50.0, 150.0]);
    /// let events = [
    ///     Event::JobAccepted { job: 1, object: "o".into(), fingertip_set: "soft".into(), object_height_mm: None },
    ///     Event::JobStarted { job: 1 },
    ///     Event::HomingStarted { reason: "fresh".into() },
    ///     Event::HomingDone { measured: c.clone() },
    ///     Event::FrameUsed { job: 1, frame: "f".into(), width_px: 640, height_px: 480 },
    ///     Event::PolygonFound { job: 1, vertices_mm: vec![] },
    ///     Event::GraspChosen { job: 1, target: c.clone(), quality: 1.0, centre_mm: None, yaw_deg: None,
    ///                          fingertip_set: None },
    ///     Event::PlanMade { job: 1, method: "exact".into(), start: c.clone(),
    ///                       instructions: vec![Instruction::Press { finger: 1 }] },
    ///     Event::InstructionStarted { job: 1, step: 1, instruction: Instruction::Press { finger: 1 } },
    /// ];
    /// let records: Vec<_> =
    ///     events.into_iter().enumerate().map(|(i, e)| Record::new(i as u64 + 1, 0, e)).collect();
    /// // Killed after `instruction_started`: the step is reconciled before anything else.
    /// let s = CellState::fold(&records).unwrap();
    /// assert!(matches!(s.next_action(), NextAction::Reconcile { step: 1, .. }));
    /// ```
    pub fn next_action(&self) -> NextAction {
        let hand = self.hand.config.as_ref().filter(|_| !self.hand.homing);
        if let (Some(j), Some(believed)) = (&self.job, hand)
            && let Some(step) = j.in_flight
        {
            return NextAction::Reconcile {
                job: j.id,
                step,
                instruction: j.plan[step - 1],
                believed: believed.clone(),
                pressed: self.hand.pressed,
            };
        }
        if self.estopped {
            return NextAction::AwaitResume;
        }
        if self.stopped {
            return NextAction::AwaitRun;
        }
        let Some(believed) = hand else {
            if self.job.is_none() && self.queue.is_empty() {
                return NextAction::Idle;
            }
            let reason = if self.hand.homing {
                "homing was interrupted"
            } else if self.last_seq == 0 || self.hand.boot_id.is_none() {
                "the journal knows nothing about the hand"
            } else {
                "the hand's configuration was lost (reset, fault or a truncation of the journal)"
            };
            return NextAction::Home { reason };
        };
        let Some(j) = &self.job else {
            return match self.queue.front() {
                Some(q) => NextAction::StartJob { job: q.id },
                None => NextAction::Idle,
            };
        };
        let job = j.id;
        match j.stage {
            Stage::Observe => NextAction::Observe { job },
            Stage::Polygon => NextAction::Polygonize {
                job,
                frame: j.frame.clone().unwrap_or_default(),
            },
            Stage::Grasp => NextAction::ChooseGrasp {
                job,
                polygon_mm: j.polygon_mm.clone(),
            },
            Stage::Plan | Stage::Adjust if j.plans == 0 || j.needs_replan => NextAction::Plan {
                job,
                from: believed.clone(),
                pressed: self.hand.pressed,
                target: j.target.clone().expect("a job in plan or adjust has a target"),
                replan: j.plans > 0,
            },
            Stage::Plan | Stage::Adjust => {
                let step = j.steps_done + 1;
                NextAction::Execute {
                    job,
                    step,
                    steps: j.plan.len(),
                    instruction: j.plan[step - 1],
                    believed: believed.clone(),
                }
            }
            Stage::GraspMotion => match (j.grasp_in_flight, j.grasp_done) {
                (Some(phase), _) => NextAction::GraspMotion {
                    job,
                    phase,
                    resume: true,
                },
                (None, done) => match done.map_or(Some(GraspPhase::Approach), GraspPhase::next) {
                    Some(phase) => NextAction::GraspMotion {
                        job,
                        phase,
                        resume: false,
                    },
                    None => NextAction::FinishJob { job },
                },
            },
            Stage::Done => NextAction::Idle,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::journal::{Event, OperatorCommand, Record, TransitionError, synth};
    use proptest::prelude::*;

    fn cfg(d: f64) -> HandConfig {
        HandConfig::new(vec![0.0, 180.0], vec![d, d])
    }

    const PLAN: [Instruction; 3] = [
        Instruction::Press { finger: 1 },
        Instruction::Turn { delta_mm: 30.0 },
        Instruction::Release { finger: 1 },
    ];

    fn apply(s: &mut CellState, e: Event) -> Result<(), TransitionError> {
        s.apply(&Record::new(s.next_seq(), 0, e))
    }

    fn ok(s: &mut CellState, e: Event) {
        apply(s, e.clone()).unwrap_or_else(|err| panic!("{e:?}: {err}"));
    }

    /// The event that carries out `action` (with made-up measurements), or `None` for
    /// the actions that wait.
    fn carry_out(_state: &CellState, action: &NextAction) -> Vec<Event> {
        match action.clone() {
            NextAction::Reconcile {
                job,
                step,
                believed,
                pressed,
                ..
            } => vec![Event::InstructionReconciled {
                job,
                step,
                executed: false,
                measured: believed,
                pressed,
            }],
            NextAction::AwaitResume | NextAction::AwaitRun | NextAction::Idle => vec![],
            NextAction::Home { reason } => vec![
                Event::HomingStarted { reason: reason.into() },
                Event::HomingDone { measured: cfg(20.0) },
            ],
            NextAction::StartJob { job } => vec![Event::JobStarted { job }],
            NextAction::Observe { job } => vec![Event::FrameUsed {
                job,
                frame: "f".into(),
                width_px: 640,
                height_px: 480,
            }],
            NextAction::Polygonize { job, .. } => vec![Event::PolygonFound {
                job,
                vertices_mm: vec![],
            }],
            NextAction::ChooseGrasp { job, .. } => vec![Event::GraspChosen {
                job,
                target: cfg(80.0),
                quality: 1.0,
                centre_mm: None,
                yaw_deg: None,
                fingertip_set: None,
            }],
            NextAction::Plan { job, from, pressed, .. } => {
                let mut instructions: Vec<_> = pressed
                    .map(|f| Instruction::Release { finger: f })
                    .into_iter()
                    .collect();
                instructions.extend(PLAN);
                vec![Event::PlanMade {
                    job,
                    method: "exact".into(),
                    start: from,
                    instructions,
                }]
            }
            NextAction::Execute {
                job,
                step,
                instruction,
                believed,
                ..
            } => vec![
                Event::InstructionStarted { job, step, instruction },
                Event::InstructionDone {
                    job,
                    step,
                    measured: believed,
                },
            ],
            NextAction::GraspMotion { job, phase, resume } => {
                let mut v = vec![];
                if !resume {
                    v.push(Event::GraspStarted { job, phase });
                }
                v.push(Event::GraspDone {
                    job,
                    phase,
                    measured: phase.is_hand().then(|| cfg(70.0)),
                    detail: String::new(),
                });
                v
            }
            NextAction::FinishJob { job } => vec![Event::JobDone { job }],
        }
    }

    /// Follow `next_action` from `s` until it waits or is idle; every proposed action
    /// must be accepted by the fold.
    fn drive(s: &mut CellState, limit: usize) -> NextAction {
        for _ in 0..limit {
            let a = s.next_action();
            let events = carry_out(s, &a);
            if events.is_empty() {
                return a;
            }
            for e in events {
                apply(s, e.clone()).unwrap_or_else(|err| panic!("action {a:?}: {e:?} refused: {err}"));
            }
        }
        panic!("no end after {limit} actions: {:?}", s.next_action());
    }

    #[test]
    fn a_fresh_journal_homes_then_runs_the_job_through() {
        let mut s = CellState::new();
        assert_eq!(s.next_action(), NextAction::Idle);
        ok(
            &mut s,
            Event::JobAccepted {
                job: 1,
                object: "003_cracker_box".into(),
                fingertip_set: "soft".into(),
                object_height_mm: None,
            },
        );
        assert!(matches!(s.next_action(), NextAction::Home { .. }));
        assert_eq!(drive(&mut s, 50), NextAction::Idle);
        assert_eq!(s.finished.len(), 1);
        assert_eq!(
            s.hand.config,
            Some(cfg(70.0)),
            "the grasp motion's measurement is the belief"
        );
    }

    #[test]
    fn an_interrupted_procedure_resumes_at_the_next_instruction() {
        let mut s = CellState::new();
        for e in [
            Event::JobAccepted {
                job: 1,
                object: "o".into(),
                fingertip_set: "soft".into(),
                object_height_mm: None,
            },
            Event::JobStarted { job: 1 },
            Event::HomingStarted { reason: "fresh".into() },
            Event::HomingDone { measured: cfg(50.0) },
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
                target: cfg(80.0),
                quality: 1.0,
                centre_mm: None,
                yaw_deg: None,
                fingertip_set: None,
            },
        ] {
            ok(&mut s, e);
        }
        assert_eq!(
            s.next_action(),
            NextAction::Plan {
                job: 1,
                from: cfg(50.0),
                pressed: None,
                target: cfg(80.0),
                replan: false
            }
        );
        ok(
            &mut s,
            Event::PlanMade {
                job: 1,
                method: "exact".into(),
                start: cfg(50.0),
                instructions: PLAN.to_vec(),
            },
        );
        ok(
            &mut s,
            Event::InstructionStarted {
                job: 1,
                step: 1,
                instruction: PLAN[0],
            },
        );
        ok(
            &mut s,
            Event::InstructionDone {
                job: 1,
                step: 1,
                measured: cfg(50.0),
            },
        );
        // Killed between two steps: the next one is step 2, from the last measurement.
        assert_eq!(
            s.next_action(),
            NextAction::Execute {
                job: 1,
                step: 2,
                steps: 3,
                instruction: PLAN[1],
                believed: cfg(50.0)
            }
        );
        ok(
            &mut s,
            Event::InstructionStarted {
                job: 1,
                step: 2,
                instruction: PLAN[1],
            },
        );
        // Killed with step 2 in flight: reconcile it, even when e-stopped (it moves nothing).
        ok(
            &mut s,
            Event::Operator {
                command: OperatorCommand::Estop,
            },
        );
        assert!(matches!(
            s.next_action(),
            NextAction::Reconcile {
                step: 2,
                pressed: Some(1),
                ..
            }
        ));
        ok(
            &mut s,
            Event::InstructionReconciled {
                job: 1,
                step: 2,
                executed: true,
                measured: cfg(65.5),
                pressed: Some(1),
            },
        );
        assert_eq!(s.next_action(), NextAction::AwaitResume);
        ok(
            &mut s,
            Event::Operator {
                command: OperatorCommand::Resume,
            },
        );
        // The rest is replanned from the measured configuration, still pressed.
        assert_eq!(
            s.next_action(),
            NextAction::Plan {
                job: 1,
                from: cfg(65.5),
                pressed: Some(1),
                target: cfg(80.0),
                replan: true
            }
        );
        // A plan from a stale configuration is refused.
        let stale = apply(
            &mut s,
            Event::PlanMade {
                job: 1,
                method: "exact".into(),
                start: cfg(50.0),
                instructions: vec![Instruction::Release { finger: 1 }],
            },
        );
        assert!(matches!(stale, Err(TransitionError::StaleStart { .. })), "{stale:?}");
        assert_eq!(drive(&mut s, 50), NextAction::Idle);
    }

    #[test]
    fn a_reset_with_a_step_in_flight_homes_before_reconciling() {
        let mut s = CellState::new();
        ok(
            &mut s,
            Event::JobAccepted {
                job: 1,
                object: "o".into(),
                fingertip_set: "soft".into(),
                object_height_mm: None,
            },
        );
        drive_until(&mut s, |a| matches!(a, NextAction::Execute { step: 2, .. }));
        let NextAction::Execute { step, instruction, .. } = s.next_action() else {
            unreachable!()
        };
        ok(
            &mut s,
            Event::InstructionStarted {
                job: 1,
                step,
                instruction,
            },
        );
        ok(
            &mut s,
            Event::HandIdentified {
                boot_id: 9,
                firmware: "fw".into(),
            },
        );
        assert!(matches!(s.next_action(), NextAction::Home { .. }));
        let e = apply(
            &mut s,
            Event::HandMeasured {
                measured: cfg(1.0),
                pressed: None,
            },
        );
        assert!(matches!(e, Err(TransitionError::HandUnknown { .. })), "{e:?}");
        ok(&mut s, Event::HomingStarted { reason: "reset".into() });
        ok(&mut s, Event::HomingDone { measured: cfg(20.0) });
        assert!(matches!(s.next_action(), NextAction::Reconcile { step: 2, .. }));
        assert_eq!(drive(&mut s, 50), NextAction::Idle);
    }

    fn drive_until(s: &mut CellState, stop: impl Fn(&NextAction) -> bool) {
        for _ in 0..50 {
            let a = s.next_action();
            if stop(&a) {
                return;
            }
            for e in carry_out(s, &a) {
                ok(s, e);
            }
        }
        panic!("never reached");
    }

    proptest! {
        /// On any valid journal (cut anywhere), the action proposed is accepted by the
        /// fold, and following the actions finishes every job.
        #[test]
        fn every_proposed_action_is_legal(choices in proptest::collection::vec(any::<u8>(), 0..400)) {
            let mut s = CellState::new();
            for e in synth::events_from_choices(&choices) {
                ok(&mut s, e);
            }
            let hand_before = s.hand.config.clone();
            match s.next_action() {
                NextAction::Execute { believed, .. } | NextAction::Reconcile { believed, .. } => {
                    prop_assert_eq!(Some(believed), hand_before);
                }
                NextAction::Plan { from, .. } => prop_assert_eq!(Some(from), hand_before),
                _ => {}
            }
            if s.estopped {
                ok(&mut s, Event::Operator { command: OperatorCommand::Resume });
            } else if s.stopped {
                ok(&mut s, Event::Operator { command: OperatorCommand::Run });
            }
            let end = drive(&mut s, 500);
            prop_assert_eq!(end, NextAction::Idle);
            prop_assert!(s.job.is_none() && s.queue.is_empty());
        }
    }
}
