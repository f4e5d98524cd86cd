//! Synthetic, valid event sequences for tests and benchmarks.
//!
//! [`events_from_choices`] drives a small model of the cell: each choice byte picks an
//! action (accept a job, advance the current job one stage or one instruction, crash
//! and reconcile, identify the hand, reserve sequence numbers, faults, e-stops, job
//! failures, homing), and an action that is not legal in the current state emits
//! nothing. Every event emitted is checked with [`CellState::apply`], so the output is
//! always a valid journal (a property test can therefore feed it arbitrary bytes).

use super::{CellState, Event, FaultKind, GraspPhase, OperatorCommand, Record, Stage};
use crate::{HandConfig, Instruction};

/// A valid event sequence chosen by `choices` (any bytes give a valid sequence).
pub fn events_from_choices(choices: &[u8]) -> Vec<Event> {
    let mut s = Synth::default();
    for &c in choices {
        s.step(c);
    }
    s.out
}

/// At least `n` valid events (a few more may end the last action), from a seed.
pub fn seeded(n: usize, seed: u64) -> Vec<Event> {
    let mut s = Synth::default();
    let mut x = seed | 1;
    while s.out.len() < n {
        // xorshift64: deterministic and dependency-free.
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        s.step((x >> 32) as u8);
    }
    s.out
}

#[derive(Default)]
struct Synth {
    state: CellState,
    out: Vec<Event>,
    next_job: u64,
    next_boot: u64,
}

fn config(d: f64) -> HandConfig {
    HandConfig::new(vec![0.0, 120.0, 240.0], vec![d, d + 10.0, d + 20.0])
}

impl Synth {
    fn push(&mut self, e: Event) {
        let r = Record::new(self.state.next_seq(), 0, e);
        if let Err(err) = self.state.apply(&r) {
            panic!("synth emitted an invalid event {:?}: {err}", r.event);
        }
        self.out.push(r.event);
    }

    fn halted(&self) -> bool {
        self.state.estopped || self.state.stopped
    }

    fn believed_d(&self) -> f64 {
        self.state.hand.config.as_ref().map_or(50.0, |c| c.d_mm[0])
    }

    fn home(&mut self, c: u8) -> bool {
        if self.halted() {
            return false;
        }
        self.push(Event::HomingStarted {
            reason: "synthetic".into(),
        });
        self.push(Event::HomingDone {
            measured: config(f64::from(c) * 0.25),
        });
        true
    }

    fn step(&mut self, c: u8) {
        match c % 24 {
            0 if self.state.queue.len() < 4 => {
                self.next_job += 1;
                self.push(Event::JobAccepted {
                    job: self.next_job,
                    object: format!("object_{}", c % 14),
                    fingertip_set: if c & 0x10 == 0 { "soft" } else { "hard" }.into(),
                    object_height_mm: None,
                });
            }
            1 if self.state.job.is_none() => {
                if let Some(q) = self.state.queue.front() {
                    let job = q.id;
                    self.push(Event::JobStarted { job });
                }
            }
            3 => self.crash_and_reconcile(c),
            4 => {
                let boot_id = if c & 0x40 == 0 {
                    self.state.hand.boot_id.unwrap_or(7)
                } else {
                    self.next_boot += 1;
                    1000 + self.next_boot
                };
                self.push(Event::HandIdentified {
                    boot_id,
                    firmware: "hand-fw 1.0".into(),
                });
            }
            5 => {
                if let Some(boot_id) = self.state.hand.boot_id {
                    let seq = self.state.hand.next_seq;
                    self.push(Event::HandSeqReserved { boot_id, seq });
                }
            }
            6 => match self.state.arm.boot_id {
                Some(boot_id) if c & 0x20 == 0 => {
                    let seq = self.state.arm.next_seq;
                    self.push(Event::ArmSeqReserved { boot_id, seq });
                }
                _ => self.push(Event::ArmIdentified {
                    boot_id: u64::from(c),
                    controller: "sim-arm".into(),
                }),
            },
            7 => {
                let fault = [
                    FaultKind::Slip,
                    FaultKind::Stall,
                    FaultKind::HandReset,
                    FaultKind::ActorDead,
                ][c as usize % 4];
                let measured = (fault == FaultKind::Slip).then(|| config(self.believed_d() - 0.5));
                self.push(Event::Fault {
                    fault,
                    message: format!("synthetic fault {c}"),
                    measured,
                });
            }
            8 => {
                let command = if self.halted() {
                    if c & 1 == 0 && !self.state.estopped {
                        OperatorCommand::Run
                    } else {
                        OperatorCommand::Resume
                    }
                } else if c & 1 == 0 {
                    OperatorCommand::Estop
                } else {
                    OperatorCommand::Stop
                };
                self.push(Event::Operator { command });
            }
            9 if c > 200 => {
                let job = match &self.state.job {
                    Some(j) if j.in_flight.is_none() => Some(j.id),
                    Some(_) => None,
                    None => self.state.queue.back().map(|q| q.id),
                };
                if let Some(job) = job {
                    self.push(Event::JobFailed {
                        job,
                        reason: "synthetic failure".into(),
                    });
                }
            }
            10 if c > 128 => {
                self.home(c);
            }
            _ => self.advance(c),
        }
    }

    fn crash_and_reconcile(&mut self, c: u8) {
        let Some(j) = &self.state.job else { return };
        let Some(step) = j.in_flight else { return };
        let (job, instruction) = (j.id, j.plan[step - 1]);
        let executed = c & 1 == 1;
        let pressed = match (executed, instruction) {
            (true, Instruction::Press { finger }) => Some(finger),
            (true, Instruction::Release { .. }) => None,
            _ => self.state.hand.pressed,
        };
        if self.state.hand.config.is_none() && !self.home(c) {
            return;
        }
        self.push(Event::InstructionReconciled {
            job,
            step,
            executed,
            measured: config(self.believed_d()),
            pressed,
        });
    }

    fn plan(&mut self, job: u64) {
        let mut instructions = Vec::new();
        if let Some(p) = self.state.hand.pressed {
            instructions.push(Instruction::Release { finger: p });
        }
        instructions.extend([
            Instruction::Press { finger: 1 },
            Instruction::Rotate {
                finger: 1,
                to_deg: 100.0 + f64::from(self.out.len() as u32 % 40),
            },
            Instruction::Turn { delta_mm: 12.5 },
            Instruction::Release { finger: 1 },
            Instruction::Turn { delta_mm: -7.25 },
        ]);
        self.push(Event::PlanMade {
            job,
            method: "exact".into(),
            start: config(self.believed_d()),
            instructions,
        });
    }

    fn advance(&mut self, c: u8) {
        let Some(j) = &self.state.job else { return };
        let job = j.id;
        match j.stage {
            Stage::Observe | Stage::Polygon if j.frame.is_none() || c & 1 == 0 => self.push(Event::FrameUsed {
                job,
                frame: format!("frame-{}", self.out.len()),
                width_px: 640,
                height_px: 480,
            }),
            Stage::Observe => {}
            Stage::Polygon => self.push(Event::PolygonFound {
                job,
                vertices_mm: vec![[0.0, 0.0], [40.0, 0.0], [f64::from(c), 30.0]],
            }),
            Stage::Grasp => self.push(Event::GraspChosen {
                job,
                target: config(60.0),
                quality: f64::from(c) / 255.0,
                centre_mm: None,
                yaw_deg: None,
                fingertip_set: None,
            }),
            Stage::Plan if self.state.hand.config.is_none() => {
                self.home(c);
            }
            Stage::Plan => self.plan(job),
            Stage::Adjust => {
                if let Some(step) = j.in_flight {
                    let d = self.believed_d() + 0.125;
                    self.push(Event::InstructionDone {
                        job,
                        step,
                        measured: config(d),
                    });
                } else if self.state.hand.config.is_none() {
                    self.home(c);
                } else if j.needs_replan {
                    self.plan(job);
                } else if !self.halted() {
                    let step = j.steps_done + 1;
                    let instruction = j.plan[step - 1];
                    self.push(Event::InstructionStarted { job, step, instruction });
                }
            }
            Stage::GraspMotion => {
                if let Some(phase) = j.grasp_in_flight {
                    // the hand's phases move the digits: their done carries the measurement
                    let measured = phase.is_hand().then(|| config(self.believed_d() - 1.0));
                    self.push(Event::GraspDone {
                        job,
                        phase,
                        measured,
                        detail: String::new(),
                    });
                } else if self.state.hand.config.is_none() {
                    self.home(c);
                } else {
                    match j.grasp_done.map_or(Some(GraspPhase::Approach), GraspPhase::next) {
                        Some(phase) if !self.halted() => self.push(Event::GraspStarted { job, phase }),
                        Some(_) => {}
                        None => {
                            // a measurement after the grasp motion, before the job ends
                            if c & 1 == 0 {
                                self.push(Event::HandMeasured {
                                    measured: config(self.believed_d() + 1.0),
                                    pressed: None,
                                });
                            }
                            self.push(Event::JobDone { job });
                        }
                    }
                }
            }
            Stage::Done => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeded_runs_complete_jobs_and_fold() {
        let events = seeded(5000, 42);
        assert!(events.len() >= 5000);
        let records: Vec<Record> = events
            .into_iter()
            .enumerate()
            .map(|(i, e)| Record::new(i as u64 + 1, 0, e))
            .collect();
        let s = CellState::fold(&records).unwrap();
        let done = s
            .finished
            .values()
            .filter(|o| **o == super::super::Outcome::Done)
            .count();
        assert!(done > 10, "only {done} jobs done");
        assert!(s.hand.next_seq > 10);
        let kinds: std::collections::BTreeSet<_> = records.iter().map(|r| r.event.kind()).collect();
        for k in [
            "instruction_reconciled",
            "fault",
            "homing_done",
            "job_failed",
            "operator",
            "arm_seq_reserved",
            "hand_measured",
            "grasp_started",
            "grasp_done",
        ] {
            assert!(kinds.contains(k), "no {k} in {kinds:?}");
        }
    }
}
