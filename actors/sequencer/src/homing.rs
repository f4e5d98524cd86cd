//! Homing: a fresh journal, a reset hand or an interrupted homing leaves the hand's
//! configuration unknown; the hand drives to its limit buttons and reports where it is.

use crate::SequencerError;
use cell_bus::messages::{HomeRequest, MeasuredConfig};
use cell_bus::{Endpoint, Input, Output};
use journal_store::JournalStore;
use shared::HandConfig;
use shared::cell_graph::{ActorKind, CellGraph, MessageType};
use shared::journal::{Event, NextAction};
use std::time::{Duration, Instant};

/// Sends home requests to the hand.
pub struct Homing {
    request: Output<HomeRequest>,
    answer: Input<MeasuredConfig>,
    next_id: u64,
}

impl Homing {
    /// Open the hand's `home_request` and `measured_config` services of the graph.
    pub fn new(bus: &Endpoint, graph: &CellGraph) -> Result<Self, SequencerError> {
        let find = |ty, to| {
            crate::execution::device_service(graph, ActorKind::Hand, ty, to)
                .ok_or(SequencerError::NoDeviceService { device: "hand", ty })
        };
        Ok(Self {
            request: bus.output_on(&find(MessageType::HomeRequest, true)?)?,
            answer: bus.input_on(&find(MessageType::MeasuredConfig, false)?)?,
            next_id: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(1, |d| d.as_nanos() as u64),
        })
    }

    /// Carry out [`NextAction::Home`]: journal `homing_started`, ask the hand to home,
    /// wait for its measured configuration, journal `homing_done`. Without an answer the
    /// journal says homing is under way, and the next action is homing again.
    pub fn dispatch(
        &mut self,
        journal: &mut JournalStore,
        action: &NextAction,
        timeout: Duration,
    ) -> Result<HandConfig, SequencerError> {
        let NextAction::Home { reason } = action else {
            return Err(SequencerError::WrongAction(Box::new(action.clone())));
        };
        journal.append(Event::HomingStarted {
            reason: (*reason).to_string(),
        })?;
        self.next_id += 1;
        let id = self.next_id;
        self.request.send(HomeRequest { request_id: id })?;
        let deadline = Instant::now() + timeout;
        loop {
            while let Some(m) = self.answer.take()? {
                if m.request_id == id && m.known {
                    let measured = m.measured.to_config();
                    journal.append(Event::HomingDone {
                        measured: measured.clone(),
                    })?;
                    return Ok(measured);
                }
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(SequencerError::Timeout {
                    request_id: id,
                    service: self.request.service().to_string(),
                    timeout,
                });
            }
            let _ = self
                .answer
                .listener()
                .timed_wait(|_| {}, (deadline - now).min(Duration::from_millis(100)));
        }
    }
}
