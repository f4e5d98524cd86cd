//! The cell's sequencer: the supervisor's own node ([`SEQUENCER`](shared::cell_graph::SEQUENCER)),
//! the only writer of the journal. It reads the next action off the fold
//! ([`CellState::next_action`](shared::journal::CellState::next_action)), carries it
//! out over the bus, and journals the outcome.
//!
//! Carried out here so far:
//!
//! * procedure dispatch ([`Planning`]): the plan request carries the *measured*
//!   configuration the fold holds (never a stale belief), the answer is checked by the
//!   independent validator before it is journalled as `plan_made`, and an answer to
//!   another request (a restarted planner replays its history) is ignored;
//! * one instruction ([`Execution`]): a device sequence number is reserved in the
//!   journal, `instruction_started` is made durable *before* the request goes to the
//!   arm (press, rotate, release) or the hand (turn), and `instruction_done` carries
//!   the configuration measured afterwards. A fault, a refusal or no answer leaves the
//!   step in flight (journalled as a fault when the device said why), so the next
//!   action is its reconciliation.
//!
//! * reconciliation ([`Reconciler`]): measure the hand and the arm, decide whether the
//!   step in flight took effect ([`took_effect`]), journal `instruction_reconciled`; the
//!   fold then asks for a replan from the measured configuration.
//!
//! * homing ([`Homing`]): `homing_started`, a home request to the hand, `homing_done`
//!   with the configuration it reports.
//!
//! The other actions (observe, polygon, grasp, grasp motion) need the other actors and
//! are not here yet.
#![deny(missing_docs)]

mod execution;
mod homing;
mod reconcile;

pub use execution::Execution;
pub use homing::Homing;
pub use reconcile::{Reconciler, took_effect};

use cell_bus::messages::{ConfigMsg, PlanRequest, Procedure, method, plan_status};
use cell_bus::{BusError, Endpoint, Input, MessageError, Output};
use journal_store::{JournalStore, StoreError};
use shared::journal::{Event, NextAction};
use shared::{HandSpec, Instruction, ProcedureError, simulate};
use std::time::{Duration, Instant};

/// Why an action could not be carried out. Nothing is journalled then.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SequencerError {
    /// The bus failed.
    #[error(transparent)]
    Bus(#[from] BusError),
    /// The journal refused or failed.
    #[error(transparent)]
    Journal(#[from] StoreError),
    /// A message did not convert.
    #[error("message: {0}")]
    Message(#[from] MessageError),
    /// The action given is not the one this part carries out.
    #[error("{0:?} is not an action of this part of the sequencer")]
    WrongAction(Box<NextAction>),
    /// No answer in time (the planner is down or restarting).
    #[error("no answer to request {request_id} on {service} within {timeout:?}")]
    Timeout {
        /// The request.
        request_id: u64,
        /// The service it was sent on.
        service: String,
        /// The wait.
        timeout: Duration,
    },
    /// The planner answered without a plan.
    #[error("the planner found no plan (status {status}): {error}")]
    NoPlan {
        /// [`plan_status`].
        status: u32,
        /// The planner's message.
        error: String,
    },
    /// A device (arm or hand) answered with a fault or a refusal; the step stays in
    /// flight, to be reconciled.
    #[error("{device}: step {step} {status}: {detail}")]
    Device {
        /// `arm` or `hand`.
        device: &'static str,
        /// The step.
        step: usize,
        /// `refused`, `fault` or `halted`.
        status: &'static str,
        /// The device's detail.
        detail: String,
    },
    /// The device is not identified in the journal (no boot id): no command may be
    /// numbered for it.
    #[error("the {0} is not identified (no boot id in the journal)")]
    Unidentified(&'static str),
    /// The graph has no service from the sequencer to a device, or back.
    #[error("the cell graph has no {ty} service between the sequencer and the {device}")]
    NoDeviceService {
        /// `arm` or `hand`.
        device: &'static str,
        /// The message type.
        ty: shared::cell_graph::MessageType,
    },
    /// The procedure does not validate from the measured configuration.
    #[error("the planner's procedure does not validate: {0}")]
    Invalid(#[from] ProcedureError),
}

/// The method's name as journalled.
fn method_name(m: u32) -> &'static str {
    match m {
        method::PAPER => "paper",
        method::TIME => "time",
        _ => "exact",
    }
}

/// Procedure dispatch: plan requests out, procedures in.
pub struct Planning {
    request: Output<PlanRequest>,
    answer: Input<Procedure>,
    hand: HandSpec,
    method: u32,
    next_id: u64,
}

impl Planning {
    /// Open the sequencer's `plan_request` output and `procedure` input from the graph.
    /// `method` is one of [`method`].
    pub fn new(bus: &Endpoint, hand: HandSpec, method: u32) -> Result<Self, SequencerError> {
        Ok(Self {
            request: bus.output::<PlanRequest>()?,
            answer: bus.input::<Procedure>()?,
            hand,
            method,
            // Request ids of earlier runs must not match: start from the clock.
            next_id: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(1, |d| d.as_nanos() as u64),
        })
    }

    /// Carry out [`NextAction::Plan`]: ask the planner for a procedure from the fold's
    /// measured configuration to the target, wait up to `timeout`, validate the answer
    /// from that configuration, and append `plan_made`. Returns the instructions.
    pub fn dispatch(
        &mut self,
        journal: &mut JournalStore,
        action: &NextAction,
        timeout: Duration,
    ) -> Result<Vec<Instruction>, SequencerError> {
        let NextAction::Plan {
            job,
            from,
            pressed,
            target,
            ..
        } = action
        else {
            return Err(SequencerError::WrongAction(Box::new(action.clone())));
        };
        self.next_id += 1;
        let request_id = self.next_id;
        self.request.send(PlanRequest {
            request_id,
            job: *job,
            method: self.method,
            pressed: pressed.unwrap_or(0) as u32,
            start: ConfigMsg::try_from(from)?,
            target: ConfigMsg::try_from(target)?,
        })?;
        let answer = self.wait(request_id, timeout)?;
        if answer.status != plan_status::OK {
            return Err(SequencerError::NoPlan {
                status: answer.status,
                error: answer.error.to_string(),
            });
        }
        let steps = answer.to_instructions()?;
        // A finger still pressed is released first; the validator starts unpressed.
        let rest = match (pressed, steps.first()) {
            (Some(f), Some(Instruction::Release { finger })) if finger == f => &steps[1..],
            _ => &steps[..],
        };
        simulate(&self.hand, from, rest, Some(target))?;
        journal.append(Event::PlanMade {
            job: *job,
            method: method_name(self.method).into(),
            start: from.clone(),
            instructions: steps.clone(),
        })?;
        Ok(steps)
    }

    fn wait(&self, request_id: u64, timeout: Duration) -> Result<Procedure, SequencerError> {
        let deadline = Instant::now() + timeout;
        loop {
            while let Some(p) = self.answer.take()? {
                if p.request_id == request_id {
                    return Ok(p);
                }
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(SequencerError::Timeout {
                    request_id,
                    service: self.request.service().to_string(),
                    timeout,
                });
            }
            // Wakes on the planner's notification (or its death).
            let _ = self
                .answer
                .listener()
                .timed_wait(|_| {}, (deadline - now).min(Duration::from_millis(100)));
        }
    }
}
