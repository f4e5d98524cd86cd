//! Reconciliation of a step that was started and never acknowledged (after a crash, a
//! lost answer, a refusal): measure the hand and the arm, decide whether the step took
//! effect, journal `instruction_reconciled`. The fold then asks for a replan from the
//! measured configuration.

use crate::SequencerError;
use cell_bus::messages::{ArmState, MeasureRequest, MeasuredConfig};
use cell_bus::{Endpoint, Input, Output};
use journal_store::JournalStore;
use shared::cell_graph::{ActorKind, CellGraph, MessageType};
use shared::journal::{Event, FaultKind, NextAction};
use shared::{HandConfig, Instruction};
use std::time::{Duration, Instant};

/// Whether `instruction`, started from `believed` with `pressed_before`, shows in the
/// measurement: a press or a release by the finger the arm holds; a turn by every
/// engaged digit's extension within `tol_mm` of `believed + delta`; a rotation by the
/// finger's angle within `tol_deg` of its target.
pub fn took_effect(
    instruction: Instruction,
    believed: &HandConfig,
    pressed_before: Option<usize>,
    measured: &HandConfig,
    pressed_after: Option<usize>,
    tol_mm: f64,
    tol_deg: f64,
) -> bool {
    match instruction {
        Instruction::Press { finger } => pressed_after == Some(finger),
        Instruction::Release { finger } => pressed_after != Some(finger),
        Instruction::Turn { delta_mm } => believed
            .d_mm
            .iter()
            .zip(&measured.d_mm)
            .enumerate()
            .filter(|(k, _)| Some(*k) != pressed_before)
            .all(|(_, (b, m))| (m - (b + delta_mm)).abs() <= tol_mm),
        Instruction::Rotate { finger, to_deg } => measured
            .theta_deg
            .get(finger)
            .is_some_and(|t| (t - to_deg).abs() <= tol_deg),
    }
}

/// Measures the arm and the hand for a reconciliation.
pub struct Reconciler {
    arm: Output<MeasureRequest>,
    hand: Output<MeasureRequest>,
    arm_state: Input<ArmState>,
    hand_state: Input<MeasuredConfig>,
    tol_mm: f64,
    tol_deg: f64,
    next_id: u64,
}

impl Reconciler {
    /// Open the measure services of the graph; `tol_mm` and `tol_deg` are the
    /// measurement's resolution (the thumb encoder's, the arm's).
    pub fn new(bus: &Endpoint, graph: &CellGraph, tol_mm: f64, tol_deg: f64) -> Result<Self, SequencerError> {
        let find = |device: &'static str, kind, ty, to| {
            crate::execution::device_service(graph, kind, ty, to).ok_or(SequencerError::NoDeviceService { device, ty })
        };
        Ok(Self {
            arm: bus.output_on(&find("arm", ActorKind::Arm, MessageType::MeasureRequest, true)?)?,
            hand: bus.output_on(&find("hand", ActorKind::Hand, MessageType::MeasureRequest, true)?)?,
            arm_state: bus.input_on(&find("arm", ActorKind::Arm, MessageType::ArmState, false)?)?,
            hand_state: bus.input_on(&find("hand", ActorKind::Hand, MessageType::MeasuredConfig, false)?)?,
            tol_mm,
            tol_deg,
            next_id: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(1, |d| d.as_nanos() as u64),
        })
    }

    /// Carry out [`NextAction::Reconcile`]; returns whether the step took effect. A hand
    /// that reports its configuration unknown (it was reset) is journalled as a
    /// `hand_reset` fault: the next action is then homing, and the reconciliation after.
    pub fn dispatch(
        &mut self,
        journal: &mut JournalStore,
        action: &NextAction,
        timeout: Duration,
    ) -> Result<bool, SequencerError> {
        let NextAction::Reconcile {
            job,
            step,
            instruction,
            believed,
            pressed,
        } = action
        else {
            return Err(SequencerError::WrongAction(Box::new(action.clone())));
        };
        self.next_id += 1;
        let id = self.next_id;
        self.arm.send(MeasureRequest { request_id: id })?;
        self.hand.send(MeasureRequest { request_id: id })?;
        let deadline = Instant::now() + timeout;
        let (mut arm, mut hand) = (None, None);
        while arm.is_none() || hand.is_none() {
            while let Some(a) = self.arm_state.take()? {
                if a.request_id == id {
                    arm = Some(a);
                }
            }
            while let Some(h) = self.hand_state.take()? {
                if h.request_id == id {
                    hand = Some(h);
                }
            }
            if arm.is_some() && hand.is_some() {
                break;
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(SequencerError::Timeout {
                    request_id: id,
                    service: if arm.is_none() {
                        self.arm.service()
                    } else {
                        self.hand.service()
                    }
                    .to_string(),
                    timeout,
                });
            }
            let wait = (deadline - now).min(Duration::from_millis(20));
            let _ = self.hand_state.listener().timed_wait(|_| {}, wait);
        }
        let (arm, hand) = (arm.expect("received"), hand.expect("received"));
        if !hand.known {
            journal.append(Event::Fault {
                fault: FaultKind::HandReset,
                message: format!("reconciling step {step}: the hand reports its configuration unknown"),
                measured: None,
            })?;
            return Err(SequencerError::Device {
                device: "hand",
                step: *step,
                status: "unknown configuration",
                detail: "home it, then reconcile".into(),
            });
        }
        let measured = hand.measured.to_config();
        let pressed_after = (arm.pressed != 0).then_some(arm.pressed as usize);
        let executed = took_effect(
            *instruction,
            believed,
            *pressed,
            &measured,
            pressed_after,
            self.tol_mm,
            self.tol_deg,
        );
        journal.append(Event::InstructionReconciled {
            job: *job,
            step: *step,
            executed,
            measured,
            pressed: pressed_after,
        })?;
        Ok(executed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(theta1: f64, d: [f64; 2]) -> HandConfig {
        HandConfig::new(vec![0.0, theta1], d.to_vec())
    }

    #[test]
    fn effect_of_each_instruction_is_read_off_the_measurement() {
        let b = q(180.0, [50.0, 150.0]);
        let eff = |i, before, m: &HandConfig, after| took_effect(i, &b, before, m, after, 0.5, 0.5);
        assert!(eff(Instruction::Press { finger: 1 }, None, &b, Some(1)));
        assert!(!eff(Instruction::Press { finger: 1 }, None, &b, None));
        assert!(eff(Instruction::Release { finger: 1 }, Some(1), &b, None));
        assert!(!eff(Instruction::Release { finger: 1 }, Some(1), &b, Some(1)));
        // Finger 1 pressed: only the thumb extends.
        let turned = q(180.0, [70.2, 150.0]);
        assert!(eff(Instruction::Turn { delta_mm: 20.0 }, Some(1), &turned, Some(1)));
        assert!(
            !eff(Instruction::Turn { delta_mm: 20.0 }, None, &turned, None),
            "finger 1 did not move"
        );
        let half = q(180.0, [60.0, 150.0]);
        assert!(
            !eff(Instruction::Turn { delta_mm: 20.0 }, Some(1), &half, Some(1)),
            "cut midway"
        );
        let rotated = q(90.3, [50.0, 150.0]);
        assert!(eff(
            Instruction::Rotate {
                finger: 1,
                to_deg: 90.0
            },
            Some(1),
            &rotated,
            Some(1)
        ));
        assert!(!eff(
            Instruction::Rotate {
                finger: 1,
                to_deg: 90.0
            },
            Some(1),
            &b,
            Some(1)
        ));
    }
}
