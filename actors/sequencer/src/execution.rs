//! One instruction, write-ahead: reserve the device's sequence number, journal
//! `instruction_started`, send, wait for the ack, journal `instruction_done`.

use crate::SequencerError;
use cell_bus::messages::{ExecuteAck, ExecuteRequest, exec_status};
use cell_bus::{Endpoint, Input, Output};
use journal_store::JournalStore;
use shared::Instruction;
use shared::cell_graph::{ActorKind, CellGraph, MessageType, SEQUENCER};
use shared::journal::{Event, FaultKind, NextAction};
use std::time::{Duration, Instant};

struct Device {
    name: &'static str,
    request: Output<ExecuteRequest>,
    ack: Input<ExecuteAck>,
}

/// Sends instructions to the arm and the hand.
pub struct Execution {
    arm: Device,
    hand: Device,
}

/// The full name of the service of type `ty` from the sequencer to the actor of kind
/// `kind` (`to_device`), or from it to the sequencer.
pub(crate) fn device_service(graph: &CellGraph, kind: ActorKind, ty: MessageType, to_device: bool) -> Option<String> {
    graph.connections.iter().find_map(|c| {
        let (ours, theirs) = if to_device { (&c.from, &c.to) } else { (&c.to, &c.from) };
        let svc = graph.services.iter().find(|s| s.name == c.service)?;
        (ours == SEQUENCER && graph.kind_of(theirs) == Some(kind) && svc.ty == ty)
            .then(|| graph.service_name(&svc.name))
    })
}

impl Execution {
    /// Open the request and ack services to the arm and the hand named in `graph`.
    pub fn new(bus: &Endpoint, graph: &CellGraph) -> Result<Self, SequencerError> {
        let device = |name: &'static str, kind| -> Result<Device, SequencerError> {
            let missing = |ty| SequencerError::NoDeviceService { device: name, ty };
            let req = device_service(graph, kind, MessageType::ExecuteRequest, true)
                .ok_or(missing(MessageType::ExecuteRequest))?;
            let ack =
                device_service(graph, kind, MessageType::ExecuteAck, false).ok_or(missing(MessageType::ExecuteAck))?;
            Ok(Device {
                name,
                request: bus.output_on(&req)?,
                ack: bus.input_on(&ack)?,
            })
        };
        Ok(Self {
            arm: device("arm", ActorKind::Arm)?,
            hand: device("hand", ActorKind::Hand)?,
        })
    }

    /// Carry out [`NextAction::Execute`] (see the crate documentation). Returns the
    /// configuration measured after the instruction.
    pub fn dispatch(
        &mut self,
        journal: &mut JournalStore,
        action: &NextAction,
        timeout: Duration,
    ) -> Result<shared::HandConfig, SequencerError> {
        let NextAction::Execute {
            job,
            step,
            instruction,
            believed,
            ..
        } = action
        else {
            return Err(SequencerError::WrongAction(Box::new(action.clone())));
        };
        let (job, step, instruction) = (*job, *step, *instruction);
        let to_hand = matches!(instruction, Instruction::Turn { .. });
        let seq = if to_hand {
            let boot = journal.last_boot_id().ok_or(SequencerError::Unidentified("hand"))?;
            journal.reserve_hand_seq(boot)?
        } else {
            let boot = journal.last_arm_boot_id().ok_or(SequencerError::Unidentified("arm"))?;
            journal.reserve_arm_seq(boot)?
        };
        // Write-ahead: durable before anything moves.
        journal.append(Event::InstructionStarted { job, step, instruction })?;
        let device = if to_hand { &self.hand } else { &self.arm };
        let pressed = journal.state().hand.pressed.unwrap_or(0) as u32;
        device.request.send(ExecuteRequest {
            seq,
            job,
            step: step as u32,
            instruction: instruction.into(),
            command: cell_bus::messages::exec_command::INSTRUCTION,
            believed: cell_bus::messages::ConfigMsg::try_from(believed)?,
            pressed,
        })?;
        let ack = wait(device, seq, timeout)?;
        let status = match ack.status {
            exec_status::DONE if ack.has_measured => {
                let measured = ack.measured.to_config();
                journal.append(Event::InstructionDone {
                    job,
                    step,
                    measured: measured.clone(),
                })?;
                return Ok(measured);
            }
            exec_status::DONE => "done without a measurement",
            exec_status::REFUSED => "refused",
            exec_status::HALTED => "halted",
            _ => "fault",
        };
        let detail = ack.detail.to_string();
        journal.append(Event::Fault {
            fault: if to_hand { FaultKind::Other } else { FaultKind::Arm },
            message: format!("{} step {step} {status}: {detail}", device.name),
            measured: None,
        })?;
        Err(SequencerError::Device {
            device: device.name,
            step,
            status,
            detail,
        })
    }
}

fn wait(device: &Device, seq: u64, timeout: Duration) -> Result<ExecuteAck, SequencerError> {
    let deadline = Instant::now() + timeout;
    loop {
        while let Some(a) = device.ack.take()? {
            if a.seq == seq {
                return Ok(a);
            }
        }
        let now = Instant::now();
        if now >= deadline {
            return Err(SequencerError::Timeout {
                request_id: seq,
                service: device.request.service().to_string(),
                timeout,
            });
        }
        let _ = device
            .ack
            .listener()
            .timed_wait(|_| {}, (deadline - now).min(Duration::from_millis(100)));
    }
}
