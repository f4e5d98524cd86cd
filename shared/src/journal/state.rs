//! The fold of the journal: [`CellState::apply`] turns records into the cell's state.
//!
//! State is nothing but the fold of the events; nothing else is authoritative. `apply`
//! checks every rule first and mutates only when the record is accepted, so a rejected
//! record leaves the state exactly as it was (the store relies on this to validate an
//! event before making it durable).

use super::event::{Event, FaultKind, GraspPhase, JobId, OperatorCommand};
use super::record::Record;
use crate::{ANGLE_TOL_DEG, DIST_TOL_MM, HandConfig, Instruction};
use serde::Serialize;
use std::collections::{BTreeMap, VecDeque};

/// Where the current job is (the `stage` of `cellctl status`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Stage {
    /// Waiting for a camera frame.
    Observe,
    /// Frame in hand, polygon being made.
    Polygon,
    /// Polygon in hand, grasp being searched.
    Grasp,
    /// Target chosen, procedure being planned.
    Plan,
    /// Executing the adjustment procedure.
    Adjust,
    /// Procedure done: closing, lifting, placing.
    GraspMotion,
    /// Finished.
    Done,
}

/// The `state` of `cellctl status`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RunState {
    /// Nothing running (empty journal, or jobs queued but none started).
    Idle,
    /// A job is current.
    Running,
    /// No job current or queued; the last one finished completed.
    Done,
    /// No job current or queued; the last one finished failed.
    Failed,
    /// Stopped by the operator.
    Stopped,
    /// E-stopped: nothing moves until `resume`.
    Estopped,
}

/// A job waiting in the queue.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QueuedJob {
    /// Job id.
    pub id: JobId,
    /// Object.
    pub object: String,
    /// Fingertip set.
    pub fingertip_set: String,
    /// The object's height, mm, when known.
    pub object_height_mm: Option<f64>,
}

/// The current job.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JobState {
    /// Job id.
    pub id: JobId,
    /// Object.
    pub object: String,
    /// Fingertip set: the job's (`job_accepted`), then the grasp's (`grasp_chosen`).
    pub fingertip_set: String,
    /// Stage.
    pub stage: Stage,
    /// Frame used, if any yet.
    pub frame: Option<String>,
    /// Polygon vertices `[x_mm, y_mm]`.
    pub polygon_mm: Vec<[f64; 2]>,
    /// Target configuration of the grasp.
    pub target: Option<HandConfig>,
    /// The current plan's instructions.
    pub plan: Vec<Instruction>,
    /// Plans made so far in this job (more than one after a replan).
    pub plans: u32,
    /// Steps of the current plan done (`k` of `K`: the next one is `steps_done + 1`).
    pub steps_done: usize,
    /// A step started whose `done` has not been written.
    pub in_flight: Option<usize>,
    /// The rest must be replanned (after a reconciliation) before any step starts.
    pub needs_replan: bool,
    /// Instructions reconciled after a crash in this job.
    pub reconciled: u32,
    /// The object's height, mm, when known.
    pub object_height_mm: Option<f64>,
    /// The grasp's centre over the object, table frame, mm.
    pub grasp_centre_mm: Option<[f64; 2]>,
    /// The grasp's yaw, degrees.
    pub grasp_yaw_deg: Option<f64>,
    /// The last phase of the grasp motion done.
    pub grasp_done: Option<GraspPhase>,
    /// A phase of the grasp motion started whose `grasp_done` has not been written.
    pub grasp_in_flight: Option<GraspPhase>,
}

/// What the journal says about the hand.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct HandBelief {
    /// Believed configuration; `None` when unknown (fresh journal, reset, homing).
    pub config: Option<HandConfig>,
    /// Finger held pressed by the arm.
    pub pressed: Option<usize>,
    /// Homing in progress.
    pub homing: bool,
    /// Last boot id the hand reported.
    pub boot_id: Option<u64>,
    /// Next hand command sequence number to reserve (starts at 1, never reused).
    pub next_seq: u64,
}

/// What the journal says about the arm's command line.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct ArmBelief {
    /// Last boot id the arm controller reported.
    pub boot_id: Option<u64>,
    /// Next arm command sequence number to reserve (starts at 1, never reused).
    pub next_seq: u64,
}

/// How a job ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Completed.
    Done,
    /// Failed, with the reason.
    Failed(String),
}

/// The cell's state: the fold of the journal.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellState {
    /// Sequence number of the last record applied (0: none).
    pub last_seq: u64,
    /// Jobs accepted and not started, in order.
    pub queue: VecDeque<QueuedJob>,
    /// The current job.
    pub job: Option<JobState>,
    /// Finished jobs.
    pub finished: BTreeMap<JobId, Outcome>,
    /// The hand.
    pub hand: HandBelief,
    /// The arm.
    pub arm: ArmBelief,
    /// E-stopped (cleared only by `resume`).
    pub estopped: bool,
    /// Stopped by the operator (cleared by `run` or `resume`).
    pub stopped: bool,
    /// Faults recorded.
    pub faults: u64,
    /// The last fault.
    pub last_fault: Option<(FaultKind, String)>,
    /// Explicit truncations of the journal.
    pub truncations: u64,
}

impl Default for CellState {
    fn default() -> Self {
        Self {
            last_seq: 0,
            queue: VecDeque::new(),
            job: None,
            finished: BTreeMap::new(),
            hand: HandBelief {
                next_seq: 1,
                ..HandBelief::default()
            },
            arm: ArmBelief {
                next_seq: 1,
                ..ArmBelief::default()
            },
            estopped: false,
            stopped: false,
            faults: 0,
            last_fault: None,
            truncations: 0,
        }
    }
}

/// A record the fold refuses: an impossible transition. Each names what it expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TransitionError {
    /// The record's sequence number is not the next one.
    #[error("sequence number {got} where {expected} was expected")]
    Sequence {
        /// Expected `last_seq + 1`.
        expected: u64,
        /// Found.
        got: u64,
    },
    /// A job id accepted twice.
    #[error("job {0} was already accepted")]
    DuplicateJob(JobId),
    /// A job starts while another is current, or it is not at the queue's front.
    #[error("job {job} cannot start: {why}")]
    CannotStart {
        /// The job.
        job: JobId,
        /// Why.
        why: String,
    },
    /// An event names a job that is not the current one.
    #[error("{kind} for job {job}, but the current job is {current:?}")]
    NotCurrentJob {
        /// Event kind.
        kind: &'static str,
        /// Job named.
        job: JobId,
        /// The current job.
        current: Option<JobId>,
    },
    /// An event arrives in the wrong stage.
    #[error("{kind} in stage {stage:?}")]
    WrongStage {
        /// Event kind.
        kind: &'static str,
        /// The current job's stage.
        stage: Stage,
    },
    /// A step that is not the next one starts, or one starts while another is in flight.
    #[error("step {step} cannot start: {why}")]
    StepOrder {
        /// Step named.
        step: usize,
        /// Why.
        why: String,
    },
    /// `done` or `reconciled` for a step that is not in flight.
    #[error("{kind} for step {step}, but the step in flight is {in_flight:?}")]
    NotInFlight {
        /// Event kind.
        kind: &'static str,
        /// Step named.
        step: usize,
        /// Step in flight.
        in_flight: Option<usize>,
    },
    /// Motion (an instruction or homing) while e-stopped or stopped.
    #[error("{kind} while {why}")]
    Halted {
        /// Event kind.
        kind: &'static str,
        /// `e-stopped` or `stopped`.
        why: &'static str,
    },
    /// Motion while the hand's configuration is unknown (it must be homed first).
    #[error("{kind} while the hand's configuration is unknown (home it first)")]
    HandUnknown {
        /// Event kind.
        kind: &'static str,
    },
    /// An instruction that breaks the press rules under the believed state.
    #[error("{instruction:?} while finger {pressed:?} is pressed")]
    PressRule {
        /// The instruction.
        instruction: Instruction,
        /// Finger pressed.
        pressed: Option<usize>,
    },
    /// A procedure planned from a configuration other than the believed one (the
    /// planner must plan from the measured configuration, never a stale belief).
    #[error("plan_made starts from {start:?}, but the believed configuration is {believed:?}")]
    StaleStart {
        /// The plan's start.
        start: Box<HandConfig>,
        /// The believed (last measured) configuration.
        believed: Box<HandConfig>,
    },
    /// A measurement while an instruction is in flight or while homing: those end
    /// with their own event (`instruction_done`/`instruction_reconciled`, `homing_done`).
    #[error("{kind} while {why}")]
    Measurement {
        /// Event kind.
        kind: &'static str,
        /// What is under way.
        why: String,
    },
    /// `homing_done` without `homing_started`.
    #[error("homing_done without homing_started")]
    NotHoming,
    /// A sequence number reserved out of order or for a boot id that is not the last one.
    #[error("{device} sequence number {seq} for boot id {boot_id}: {why}")]
    DeviceSeq {
        /// `hand` or `arm`.
        device: &'static str,
        /// Boot id named.
        boot_id: u64,
        /// Sequence number named.
        seq: u64,
        /// Why.
        why: String,
    },
    /// `resume` with nothing to resume.
    #[error("resume while neither stopped nor e-stopped")]
    NothingToResume,
    /// A phase of the grasp motion out of order.
    #[error("grasp phase {phase:?} out of order: {why}")]
    GraspOrder {
        /// The phase.
        phase: GraspPhase,
        /// Why.
        why: String,
    },
    /// A job ends with an instruction still in flight (neither done nor reconciled).
    #[error("job {job} ends with step {step} in flight")]
    EndsInFlight {
        /// The job.
        job: JobId,
        /// The step in flight.
        step: usize,
    },
    /// A job fails that is neither current nor queued.
    #[error("job {0} is neither current nor queued")]
    UnknownJob(JobId),
}

impl CellState {
    /// The empty state (an empty journal).
    pub fn new() -> Self {
        Self::default()
    }

    /// Sequence number the next record must carry.
    pub fn next_seq(&self) -> u64 {
        self.last_seq + 1
    }

    /// The `state` of `cellctl status`.
    pub fn run_state(&self) -> RunState {
        if self.estopped {
            RunState::Estopped
        } else if self.stopped {
            RunState::Stopped
        } else if self.job.is_some() {
            RunState::Running
        } else if !self.queue.is_empty() {
            RunState::Idle
        } else {
            match self.finished.values().next_back() {
                None => RunState::Idle,
                Some(Outcome::Done) => RunState::Done,
                Some(Outcome::Failed(_)) => RunState::Failed,
            }
        }
    }

    /// Fold a whole sequence of records from the empty state; the error names the
    /// sequence number of the first record refused.
    pub fn fold<'a>(records: impl IntoIterator<Item = &'a Record>) -> Result<Self, (u64, TransitionError)> {
        let mut s = Self::new();
        for r in records {
            s.apply(r).map_err(|e| (r.seq, e))?;
        }
        Ok(s)
    }

    fn current(&self, kind: &'static str, job: JobId) -> Result<&JobState, TransitionError> {
        match &self.job {
            Some(j) if j.id == job => Ok(j),
            other => Err(TransitionError::NotCurrentJob {
                kind,
                job,
                current: other.as_ref().map(|j| j.id),
            }),
        }
    }

    fn stage_in(kind: &'static str, j: &JobState, ok: &[Stage]) -> Result<(), TransitionError> {
        if ok.contains(&j.stage) {
            Ok(())
        } else {
            Err(TransitionError::WrongStage { kind, stage: j.stage })
        }
    }

    fn moving(&self, kind: &'static str) -> Result<(), TransitionError> {
        if self.estopped {
            Err(TransitionError::Halted { kind, why: "e-stopped" })
        } else if self.stopped {
            Err(TransitionError::Halted { kind, why: "stopped" })
        } else {
            Ok(())
        }
    }

    /// The believed configuration was replaced outside the plan (fault, reset,
    /// homing): a job in `adjust` must replan from it before its next step.
    fn belief_replaced(&mut self) {
        if let Some(j) = self.job.as_mut().filter(|j| j.stage == Stage::Adjust) {
            j.needs_replan = true;
        }
    }

    fn job_mut(&mut self) -> &mut JobState {
        self.job.as_mut().expect("checked before mutation")
    }

    /// Apply one record. Refuses (with the state unchanged) a record whose sequence
    /// number is not the next one or whose event is an impossible transition.
    pub fn apply(&mut self, record: &Record) -> Result<(), TransitionError> {
        if record.seq != self.next_seq() {
            return Err(TransitionError::Sequence {
                expected: self.next_seq(),
                got: record.seq,
            });
        }
        self.apply_event(&record.event)?;
        self.last_seq = record.seq;
        Ok(())
    }

    fn apply_event(&mut self, event: &Event) -> Result<(), TransitionError> {
        let kind = event.kind();
        match event {
            Event::JobAccepted {
                job,
                object,
                fingertip_set,
                object_height_mm,
            } => {
                let known = self.finished.contains_key(job)
                    || self.queue.iter().any(|q| q.id == *job)
                    || self.job.as_ref().is_some_and(|j| j.id == *job);
                if known {
                    return Err(TransitionError::DuplicateJob(*job));
                }
                self.queue.push_back(QueuedJob {
                    id: *job,
                    object: object.clone(),
                    fingertip_set: fingertip_set.clone(),
                    object_height_mm: *object_height_mm,
                });
            }
            Event::JobStarted { job } => {
                let why = if let Some(j) = &self.job {
                    Some(format!("job {} is current", j.id))
                } else {
                    match self.queue.front() {
                        None => Some("the queue is empty".to_string()),
                        Some(q) if q.id != *job => Some(format!("job {} is first in the queue", q.id)),
                        Some(_) => None,
                    }
                };
                if let Some(why) = why {
                    return Err(TransitionError::CannotStart { job: *job, why });
                }
                let q = self.queue.pop_front().expect("checked");
                self.job = Some(JobState {
                    id: q.id,
                    object: q.object,
                    fingertip_set: q.fingertip_set,
                    stage: Stage::Observe,
                    frame: None,
                    polygon_mm: Vec::new(),
                    target: None,
                    plan: Vec::new(),
                    plans: 0,
                    steps_done: 0,
                    in_flight: None,
                    needs_replan: false,
                    reconciled: 0,
                    object_height_mm: q.object_height_mm,
                    grasp_centre_mm: None,
                    grasp_yaw_deg: None,
                    grasp_done: None,
                    grasp_in_flight: None,
                });
            }
            Event::FrameUsed { job, frame, .. } => {
                Self::stage_in(kind, self.current(kind, *job)?, &[Stage::Observe, Stage::Polygon])?;
                let j = self.job_mut();
                j.frame = Some(frame.clone());
                j.stage = Stage::Polygon;
            }
            Event::PolygonFound { job, vertices_mm } => {
                Self::stage_in(kind, self.current(kind, *job)?, &[Stage::Polygon])?;
                let j = self.job_mut();
                j.polygon_mm = vertices_mm.clone();
                j.stage = Stage::Grasp;
            }
            Event::GraspChosen {
                job,
                target,
                centre_mm,
                yaw_deg,
                fingertip_set,
                ..
            } => {
                Self::stage_in(kind, self.current(kind, *job)?, &[Stage::Grasp])?;
                let j = self.job_mut();
                j.target = Some(target.clone());
                if let Some(set) = fingertip_set {
                    j.fingertip_set = set.clone();
                }
                j.grasp_centre_mm = *centre_mm;
                j.grasp_yaw_deg = *yaw_deg;
                j.stage = Stage::Plan;
            }
            Event::PlanMade {
                job,
                start,
                instructions,
                ..
            } => {
                let j = self.current(kind, *job)?;
                Self::stage_in(kind, j, &[Stage::Plan, Stage::Adjust])?;
                if let Some(step) = j.in_flight {
                    return Err(TransitionError::EndsInFlight { job: *job, step });
                }
                let believed = match &self.hand.config {
                    Some(c) if !self.hand.homing => c,
                    _ => return Err(TransitionError::HandUnknown { kind }),
                };
                if !same_config(start, believed) {
                    return Err(TransitionError::StaleStart {
                        start: Box::new(start.clone()),
                        believed: Box::new(believed.clone()),
                    });
                }
                let j = self.job_mut();
                j.plan = instructions.clone();
                j.plans += 1;
                j.steps_done = 0;
                j.needs_replan = false;
                j.stage = if instructions.is_empty() {
                    Stage::GraspMotion
                } else {
                    Stage::Adjust
                };
            }
            Event::InstructionStarted { job, step, instruction } => {
                let j = self.current(kind, *job)?;
                Self::stage_in(kind, j, &[Stage::Adjust])?;
                self.moving(kind)?;
                if self.hand.config.is_none() || self.hand.homing {
                    return Err(TransitionError::HandUnknown { kind });
                }
                let order = |why: String| Err(TransitionError::StepOrder { step: *step, why });
                if let Some(k) = j.in_flight {
                    return order(format!("step {k} is in flight"));
                }
                if j.needs_replan {
                    return order("the procedure must be replanned first".into());
                }
                if *step != j.steps_done + 1 {
                    return order(format!("the next step is {}", j.steps_done + 1));
                }
                if j.plan.get(step - 1) != Some(instruction) {
                    return order(format!("the plan's step is {:?}", j.plan.get(step - 1)));
                }
                let p = self.hand.pressed;
                let legal = match *instruction {
                    Instruction::Press { .. } => p.is_none(),
                    Instruction::Release { finger } | Instruction::Rotate { finger, .. } => p == Some(finger),
                    Instruction::Turn { .. } => true,
                };
                if !legal {
                    return Err(TransitionError::PressRule {
                        instruction: *instruction,
                        pressed: p,
                    });
                }
                self.job_mut().in_flight = Some(*step);
            }
            Event::InstructionDone { job, step, measured } => {
                let j = self.current(kind, *job)?;
                if j.in_flight != Some(*step) {
                    return Err(TransitionError::NotInFlight {
                        kind,
                        step: *step,
                        in_flight: j.in_flight,
                    });
                }
                let instruction = j.plan[step - 1];
                match instruction {
                    Instruction::Press { finger } => self.hand.pressed = Some(finger),
                    Instruction::Release { .. } => self.hand.pressed = None,
                    Instruction::Turn { .. } | Instruction::Rotate { .. } => {}
                }
                self.hand.config = Some(measured.clone());
                let j = self.job_mut();
                j.in_flight = None;
                j.steps_done = *step;
                if j.steps_done == j.plan.len() {
                    j.stage = Stage::GraspMotion;
                }
            }
            Event::InstructionReconciled {
                job,
                step,
                measured,
                pressed,
                ..
            } => {
                let j = self.current(kind, *job)?;
                if j.in_flight != Some(*step) {
                    return Err(TransitionError::NotInFlight {
                        kind,
                        step: *step,
                        in_flight: j.in_flight,
                    });
                }
                self.hand.config = Some(measured.clone());
                self.hand.pressed = *pressed;
                let j = self.job_mut();
                j.in_flight = None;
                j.needs_replan = true;
                j.reconciled += 1;
            }
            Event::Fault {
                fault,
                message,
                measured,
            } => {
                self.faults += 1;
                self.last_fault = Some((*fault, message.clone()));
                if *fault == FaultKind::HandReset {
                    self.hand.config = None;
                    self.belief_replaced();
                } else if let Some(m) = measured {
                    self.hand.config = Some(m.clone());
                    self.belief_replaced();
                }
            }
            Event::HandMeasured { measured, pressed } => {
                if self.hand.homing || self.hand.config.is_none() {
                    // An unknown configuration is established only by homing (the
                    // encoder's count is relative).
                    return Err(TransitionError::HandUnknown { kind });
                }
                if let Some(step) = self.job.as_ref().and_then(|j| j.in_flight) {
                    return Err(TransitionError::Measurement {
                        kind,
                        why: format!("step {step} is in flight (reconcile it)"),
                    });
                }
                self.hand.config = Some(measured.clone());
                self.hand.pressed = *pressed;
                self.belief_replaced();
            }
            Event::HomingStarted { .. } => {
                self.moving(kind)?;
                self.hand.homing = true;
                self.hand.config = None;
            }
            Event::HomingDone { measured } => {
                if !self.hand.homing {
                    return Err(TransitionError::NotHoming);
                }
                self.hand.homing = false;
                self.hand.config = Some(measured.clone());
                self.hand.pressed = None;
                self.belief_replaced();
            }
            Event::HandIdentified { boot_id, .. } => {
                if self.hand.boot_id != Some(*boot_id) {
                    self.hand.config = None;
                    self.belief_replaced();
                }
                self.hand.boot_id = Some(*boot_id);
            }
            Event::HandSeqReserved { boot_id, seq } => {
                Self::check_seq("hand", self.hand.boot_id, self.hand.next_seq, *boot_id, *seq)?;
                self.hand.next_seq = seq + 1;
            }
            Event::ArmIdentified { boot_id, .. } => {
                self.arm.boot_id = Some(*boot_id);
            }
            Event::ArmSeqReserved { boot_id, seq } => {
                Self::check_seq("arm", self.arm.boot_id, self.arm.next_seq, *boot_id, *seq)?;
                self.arm.next_seq = seq + 1;
            }
            Event::Operator { command } => match command {
                OperatorCommand::Run => self.stopped = false,
                OperatorCommand::Stop => self.stopped = true,
                OperatorCommand::Estop => self.estopped = true,
                OperatorCommand::Resume => {
                    if !self.estopped && !self.stopped {
                        return Err(TransitionError::NothingToResume);
                    }
                    self.estopped = false;
                    self.stopped = false;
                }
            },
            Event::GraspStarted { job, phase } => {
                let j = self.current(kind, *job)?;
                Self::stage_in(kind, j, &[Stage::GraspMotion])?;
                self.moving(kind)?;
                if self.hand.config.is_none() || self.hand.homing {
                    return Err(TransitionError::HandUnknown { kind });
                }
                let next = j.grasp_done.map_or(Some(GraspPhase::Approach), GraspPhase::next);
                if j.grasp_in_flight.is_some() || next != Some(*phase) {
                    return Err(TransitionError::GraspOrder {
                        phase: *phase,
                        why: match j.grasp_in_flight {
                            Some(p) => format!("{p:?} is in flight"),
                            None => format!("the next phase is {next:?}"),
                        },
                    });
                }
                self.job_mut().grasp_in_flight = Some(*phase);
            }
            Event::GraspDone {
                job, phase, measured, ..
            } => {
                let j = self.current(kind, *job)?;
                if j.grasp_in_flight != Some(*phase) {
                    return Err(TransitionError::GraspOrder {
                        phase: *phase,
                        why: format!("in flight: {:?}", j.grasp_in_flight),
                    });
                }
                if let Some(m) = measured {
                    self.hand.config = Some(m.clone());
                }
                let j = self.job_mut();
                j.grasp_in_flight = None;
                j.grasp_done = Some(*phase);
            }
            Event::JobDone { job } => {
                let j = self.current(kind, *job)?;
                Self::stage_in(kind, j, &[Stage::GraspMotion])?;
                if let Some(phase) = j.grasp_in_flight {
                    return Err(TransitionError::GraspOrder {
                        phase,
                        why: "the job ends with it in flight".into(),
                    });
                }
                self.job = None;
                self.finished.insert(*job, Outcome::Done);
            }
            Event::JobFailed { job, reason } => {
                if let Some(j) = self.job.as_ref().filter(|j| j.id == *job) {
                    if let Some(step) = j.in_flight {
                        return Err(TransitionError::EndsInFlight { job: *job, step });
                    }
                    self.job = None;
                } else if let Some(i) = self.queue.iter().position(|q| q.id == *job) {
                    self.queue.remove(i);
                } else {
                    return Err(TransitionError::UnknownJob(*job));
                }
                self.finished.insert(*job, Outcome::Failed(reason.clone()));
            }
            Event::JournalTruncated { .. } => {
                // The records dropped may have moved the hand: what the journal kept is no
                // longer vouched for, and only homing establishes the configuration again.
                self.truncations += 1;
                self.hand.config = None;
                self.hand.pressed = None;
                self.belief_replaced();
            }
        }
        Ok(())
    }

    fn check_seq(
        device: &'static str,
        last_boot: Option<u64>,
        next: u64,
        boot_id: u64,
        seq: u64,
    ) -> Result<(), TransitionError> {
        let why = if last_boot != Some(boot_id) {
            format!("the last identified boot id is {last_boot:?}")
        } else if seq != next {
            format!("the next number is {next}")
        } else {
            return Ok(());
        };
        Err(TransitionError::DeviceSeq {
            device,
            boot_id,
            seq,
            why,
        })
    }
}

/// Whether two configurations agree within [`DIST_TOL_MM`] and [`ANGLE_TOL_DEG`].
fn same_config(a: &HandConfig, b: &HandConfig) -> bool {
    let close =
        |x: &[f64], y: &[f64], tol: f64| x.len() == y.len() && x.iter().zip(y).all(|(p, q)| (p - q).abs() <= tol);
    close(&a.d_mm, &b.d_mm, DIST_TOL_MM) && close(&a.theta_deg, &b.theta_deg, ANGLE_TOL_DEG)
}
