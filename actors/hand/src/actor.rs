//! The hand driver as a cell actor, as plain data: an [`ExecuteRequest`] in, an
//! [`ExecuteAck`] out ([`HandActor::execute`]); the process is `hand-actor`
//! (`src/main.rs`).
//!
//! The actor keeps no belief of its own between requests: each request carries the
//! configuration and pressed finger the journal believes, which the driver assumes
//! before it moves anything ([`Driver::assume`]). What it does:
//!
//! * `turn` (the hand's only instruction; press, rotate and release are the arm's):
//!   guarded, executed, checked against the encoder; the ack carries the configuration
//!   measured afterwards. Before the line is sent the actor writes a *step record*
//!   (request number, boot id, encoder count before, belief) to its record file, so a
//!   restarted actor can tell what an interrupted turn did.
//! * `measure` (reconciliation after a crash): settles a turn the firmware may still
//!   hold ([`Driver::pending_outcome`]), then reads the encoder. If the step record names
//!   the request and the boot is the same, the thumb's travel since the record is the
//!   turn's travel (every engaged digit moved by it): `executed` when it is not zero.
//!   No record of the request: the turn was never sent. A new boot id: unknown.
//! * `home`: [`homing::home`] with the arm operations given ([`ArmOps`]).

use crate::Belief;
use crate::driver::{Driver, DriverError};
use crate::homing::{self, ArmOps, HomingOptions};
use crate::memory::HandMemory;
use cell_bus::actor::EstopLatch;
use cell_bus::messages::{ConfigMsg, ExecuteAck, ExecuteRequest, exec_command, exec_status, text};
use serde::{Deserialize, Serialize};
use shared::{HandConfig, Instruction};
use std::path::PathBuf;

/// What the actor writes before it sends a turn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// The request's number.
    pub seq: u64,
    /// The firmware's boot id when it was sent.
    pub boot_id: u32,
    /// The encoder count before.
    pub encoder_before: i64,
    /// The belief before.
    pub believed: HandConfig,
    /// Pressed finger before.
    pub pressed: Option<usize>,
}

/// Where step records live: a JSON file, replaced atomically (write, fsync, rename).
pub trait StepLog {
    /// The last record, if any.
    fn last(&self) -> Option<StepRecord>;
    /// Replace it; durable when this returns.
    fn write(&mut self, r: &StepRecord) -> Result<(), String>;
}

/// A [`StepLog`] in a file.
pub struct FileStepLog(pub PathBuf);

impl StepLog for FileStepLog {
    fn last(&self) -> Option<StepRecord> {
        serde_json::from_str(&std::fs::read_to_string(&self.0).ok()?).ok()
    }
    fn write(&mut self, r: &StepRecord) -> Result<(), String> {
        cell_bus::actor::write_atomic(&self.0, &serde_json::to_string(r).map_err(|e| e.to_string())?)
    }
}

/// A [`StepLog`] in memory (tests).
#[derive(Default)]
pub struct MemStepLog(pub Option<StepRecord>);

impl StepLog for MemStepLog {
    fn last(&self) -> Option<StepRecord> {
        self.0.clone()
    }
    fn write(&mut self, r: &StepRecord) -> Result<(), String> {
        self.0 = Some(r.clone());
        Ok(())
    }
}

/// The hand actor: the driver, the step log and the arm operations homing needs.
pub struct HandActor<M: HandMemory, L: StepLog, A: ArmOps> {
    /// The driver (identified).
    pub drv: Driver<M>,
    /// Step records.
    pub log: L,
    /// The arm's operations for homing (`None`: homing is refused).
    pub arm: Option<A>,
    /// Whether the journal's belief may be trusted: the firmware's boot id is the one
    /// the driver's memory persisted ([`Driver::boot_matched`]), or the hand has been
    /// homed since. A reset hand refuses turns until it is homed.
    pub trusted: bool,
    /// The e-stop latch ([`EstopLatch::from_env`]: the hand actor is killed at an e-stop,
    /// and its successor must not carry out a motion sent before it).
    pub estop: EstopLatch,
}

fn with_measured(mut a: ExecuteAck, q: Option<HandConfig>, pressed: Option<usize>) -> ExecuteAck {
    if let Some(m) = q.as_ref().and_then(|q| ConfigMsg::try_from(q).ok()) {
        a.has_measured = true;
        a.measured = m;
    }
    a.pressed = pressed.unwrap_or(0) as u32;
    a
}

/// An extension measured by the encoder, `d_mm`, on the digit's limits when it lies past
/// one by at most one encoder count (`1 / counts_per_mm`): a turn that ran into a limit
/// (its button) reads up to a count beyond it, and a configuration outside the limits
/// is refused by the planner as a start. Farther out it is returned as measured.
fn within_a_count(d_mm: f64, limits: shared::Limits, counts_per_mm: f64) -> f64 {
    let count = 1.0 / counts_per_mm + 1e-9;
    if d_mm > limits.hi_mm && d_mm - limits.hi_mm <= count {
        limits.hi_mm
    } else if d_mm < limits.lo_mm && limits.lo_mm - d_mm <= count {
        limits.lo_mm
    } else {
        d_mm
    }
}

fn refused(mut a: ExecuteAck, why: String) -> ExecuteAck {
    a.status = exec_status::REFUSED;
    a.detail = text(&why);
    a
}

impl<M: HandMemory, L: StepLog, A: ArmOps> HandActor<M, L, A> {
    /// The ack with the measured configuration, every extension on its digit's limit
    /// when it reads past it by at most one encoder count ([`within_a_count`]): every
    /// measurement the hand reports (a turn's, a reconciliation's, homing's) goes
    /// through here.
    fn report_measured(&self, a: ExecuteAck, q: Option<HandConfig>, pressed: Option<usize>) -> ExecuteAck {
        let (hand, counts_per_mm) = (self.drv.hand(), self.drv.config().counts_per_mm);
        let q = q.map(|mut q| {
            for (k, d) in q.d_mm.iter_mut().enumerate().take(hand.digits()) {
                *d = within_a_count(*d, hand.limits(k), counts_per_mm);
            }
            q
        });
        with_measured(a, q, pressed)
    }

    fn believed(&self, req: &ExecuteRequest) -> Result<(HandConfig, Option<usize>), String> {
        let q = req.believed.to_config();
        if q.d_mm.len() != self.drv.hand().digits() {
            return Err(format!(
                "the believed configuration has {} digits, the hand {}",
                q.d_mm.len(),
                self.drv.hand().digits()
            ));
        }
        Ok((q, (req.pressed != 0).then_some(req.pressed as usize)))
    }

    /// Answer one request; `None` for an instruction this actor has already taken (a
    /// restarted actor is handed the service's history again: nothing runs twice).
    pub fn execute(&mut self, req: &ExecuteRequest) -> Option<ExecuteAck> {
        // a motion runs once: a request number at or below the record's is history
        // redelivered to a restarted actor; a phase sent again resumes its own number
        if req.is_redelivery(self.log.last().map_or(0, |r| r.seq)) {
            return None;
        }
        Some(self.answer(req))
    }

    fn answer(&mut self, req: &ExecuteRequest) -> ExecuteAck {
        let mut ack = ExecuteAck::for_request(req);
        if self.estop.refuses(req) {
            ack.status = exec_status::HALTED;
            ack.detail = text(cell_bus::actor::HALTED_BEFORE);
            return ack;
        }
        match req.command {
            exec_command::HOME => self.home(req, ack),
            exec_command::MEASURE => self.measure(req, ack),
            exec_command::GRASP | exec_command::GRASP_RESUME => self.grasp(req, ack),
            exec_command::INSTRUCTION => match Instruction::try_from(req.instruction) {
                Ok(Instruction::Turn { delta_mm }) => self.turn(req, ack, delta_mm, false),
                Ok(other) => refused(ack, format!("{other:?} is the arm's instruction, the hand only turns")),
                Err(e) => refused(ack, e.to_string()),
            },
            other => refused(
                ack,
                format!("command {other} is not 0 (instruction), 1 (home), 2 (measure) or 3 (grasp)"),
            ),
        }
    }

    fn fault(&self, mut a: ExecuteAck, e: &DriverError) -> ExecuteAck {
        a.status = match e {
            DriverError::Guard(_) => exec_status::REFUSED,
            _ => exec_status::FAULT,
        };
        a.detail = text(&e.to_string());
        let b = self.drv.belief();
        self.report_measured(a, b.config(), b.pressed)
    }

    /// The hand's phases of the grasp motion, to absolute extensions (a phase
    /// interrupted by a crash is sent again from the measured configuration): `close`
    /// turns the thumb to the target's extension minus `close_mm`, stopping at contact;
    /// `open` turns it back to the target's.
    fn grasp(&mut self, req: &ExecuteRequest, ack: ExecuteAck) -> ExecuteAck {
        use cell_bus::messages::grasp_phase;
        let g = &req.grasp;
        let (q, target) = (req.believed.to_config(), g.target.to_config());
        let (Some(now), Some(t)) = (q.d_mm.first(), target.d_mm.first()) else {
            return refused(ack, "the grasp needs the believed and the target configurations".into());
        };
        match g.phase {
            grasp_phase::CLOSE => {
                let mut a = self.turn(req, ack, t - g.close_mm - now, true);
                if a.status == exec_status::DONE
                    && let Some(d) = self.drv.belief().config().and_then(|c| c.d_mm.first().copied())
                {
                    let short = d - (t - g.close_mm);
                    a.detail = text(&if short > self.drv.resolution_mm() {
                        format!("contact: the fingertips stopped {short:.2} mm short of the closing travel")
                    } else {
                        "closed the full travel: no contact".to_string()
                    });
                }
                a
            }
            grasp_phase::OPEN => self.turn(req, ack, t - now, false),
            p => refused(
                ack,
                format!("grasp phase {p} is the arm's; the hand closes (2) and opens (4)"),
            ),
        }
    }

    fn turn(&mut self, req: &ExecuteRequest, mut ack: ExecuteAck, delta_mm: f64, closing: bool) -> ExecuteAck {
        if !self.trusted {
            ack.status = exec_status::FAULT;
            ack.detail = text("the hand was reset (a new boot id): its configuration is unknown, home it");
            return ack;
        }
        let (q, pressed) = match self.believed(req) {
            Ok(b) => b,
            Err(e) => return refused(ack, e),
        };
        if let Err(e) = self.drv.assume(Belief::known(&q, pressed)) {
            return self.fault(ack, &e);
        }
        let record = StepRecord {
            seq: req.seq,
            boot_id: self.drv.identity().map_or(0, |i| i.boot_id),
            encoder_before: match self.drv.read_encoder() {
                Ok(c) => c,
                Err(e) => return self.fault(ack, &e),
            },
            believed: q,
            pressed,
        };
        if let Err(e) = self.log.write(&record) {
            return refused(ack, format!("step record: {e}"));
        }
        match self.drv.turn_mm(delta_mm, closing) {
            Ok(_) => {
                let b = self.drv.belief();
                self.report_measured(ack, b.config(), b.pressed)
            }
            Err(e) => self.fault(ack, &e),
        }
    }

    fn measure(&mut self, req: &ExecuteRequest, mut ack: ExecuteAck) -> ExecuteAck {
        let (q, pressed) = match self.believed(req) {
            Ok(b) => b,
            Err(e) => return refused(ack, e),
        };
        // a turn the firmware may still hold runs (or is answered) now, once
        if let Err(e) = self.drv.pending_outcome() {
            return self.fault(ack, &e);
        }
        let boot = self.drv.identity().map_or(0, |i| i.boot_id);
        let now = match self.drv.read_encoder() {
            Ok(c) => c,
            Err(e) => return self.fault(ack, &e),
        };
        let measured = match self.log.last() {
            Some(r) if r.seq == req.seq && r.boot_id == boot => {
                let counts_per_mm = self.drv.config().counts_per_mm;
                let travel = (now - r.encoder_before) as f64 / counts_per_mm;
                let mut m = r.believed.clone();
                for (k, d) in m.d_mm.iter_mut().enumerate() {
                    if r.pressed != Some(k) {
                        *d += travel; // put on a limit it passes by a count in `report_measured`
                    }
                }
                // executed: the thumb moved (by at least one count)
                ack.status = exec_status::DONE;
                ack.detail = text(if now != r.encoder_before {
                    "executed"
                } else {
                    "not executed"
                });
                (m, r.pressed)
            }
            Some(r) if r.seq == req.seq => {
                ack.status = exec_status::FAULT;
                ack.detail = text("the hand was reset since the step was sent: configuration unknown");
                return ack;
            }
            _ => {
                ack.detail = text("not executed");
                (q, pressed)
            }
        };
        if let Err(e) = self.drv.assume(Belief::known(&measured.0, measured.1)) {
            return self.fault(ack, &e);
        }
        self.report_measured(ack, Some(measured.0), measured.1)
    }

    fn home(&mut self, req: &ExecuteRequest, ack: ExecuteAck) -> ExecuteAck {
        let Some(arm) = self.arm.as_mut() else {
            return refused(ack, "homing needs the arm's operations, none configured".into());
        };
        // the request's number is recorded first, like a turn's: the same homing handed
        // again to a restarted actor (the service's history) is ignored
        let record = StepRecord {
            seq: req.seq,
            boot_id: self.drv.identity().map_or(0, |i| i.boot_id),
            encoder_before: self.drv.read_encoder().unwrap_or(0),
            believed: req.believed.to_config(),
            pressed: None,
        };
        if let Err(e) = self.log.write(&record) {
            return refused(ack, format!("step record: {e}"));
        }
        match homing::home(&mut self.drv, arm, &HomingOptions::default()) {
            Ok(_) => {
                self.trusted = true;
                let b = self.drv.belief();
                self.report_measured(ack, b.config(), b.pressed)
            }
            Err(e) => {
                let mut a = ack;
                a.status = exec_status::FAULT;
                a.detail = text(&e.to_string());
                a
            }
        }
    }
}

/// The arm's operations for homing done through the simulated world's control socket
/// (`[world] control_socket`): the only way the cell homes the simulated hand until the
/// simulated arm shares the world's hand (then homing goes through the arm actor). A
/// real cell has no such socket.
pub struct WorldSocketArm(pub PathBuf);

impl WorldSocketArm {
    fn ask(&self, req: serde_json::Value) -> Result<serde_json::Value, String> {
        cell_bus::sim::ask(&self.0, &req)
    }
}

impl ArmOps for WorldSocketArm {
    fn press(&mut self, finger: usize) -> Result<(), String> {
        self.ask(serde_json::json!({"op": "press", "finger": finger}))
            .map(|_| ())
    }
    fn release(&mut self) -> Result<(), String> {
        self.ask(serde_json::json!({"op": "release"})).map(|_| ())
    }
    fn nudge(&mut self, finger: usize) -> Result<bool, String> {
        let v = self.ask(serde_json::json!({"op": "nudge", "finger": finger}))?;
        v["engaged"].as_bool().ok_or_else(|| format!("nudge: {v}"))
    }
    fn rotate_pressed(&mut self, delta_deg: f64) -> Result<f64, String> {
        // the finger turns by delta when the body turns by -delta
        let v = self.ask(serde_json::json!({"op": "turn_body", "deg": -delta_deg}))?;
        v["achieved_deg"]
            .as_f64()
            .map(|a| -a)
            .ok_or_else(|| format!("turn_body: {v}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reading_one_count_past_a_limit_is_the_limit() {
        let l = shared::Limits {
            lo_mm: 40.0,
            hi_mm: 120.0,
        };
        assert_eq!(within_a_count(120.02, l, 50.0), 120.0);
        assert_eq!(within_a_count(39.98, l, 50.0), 40.0);
        assert_eq!(within_a_count(119.5, l, 50.0), 119.5);
        assert_eq!(within_a_count(120.05, l, 50.0), 120.05, "farther out: as measured");
    }
}
