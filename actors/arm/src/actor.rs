//! The arm as a cell actor, as plain data: an [`ExecuteRequest`] in, an
//! [`ExecuteAck`] out ([`ArmActor::execute`]); the process is `arm-actor`
//! (`src/main.rs`).
//!
//! A procedure arrives one instruction at a time, each with the configuration and the
//! pressed finger the journal believes before it. The arm plans from its *measured*
//! pose: a `press` with [`Cell::plan_procedure`] (transit, approach, contact, press), a
//! `rotate` or `release` of the held finger with [`Cell::plan_held`]. Before the first
//! move the plan is written to a record file (request number and plan), so that after
//! a crash `measure` can tell from the arm's pose what the interrupted instruction did:
//! the pose of the last plan step reached gives the hand's configuration and pressed
//! finger (a controller finishes a move it has started, so the pose is a step's).
//! `executed` when it is the last step.

use crate::driver::ArmDriver;
use crate::execute::execute;
use crate::plan::{Cell, MotionPlan};
use cell_bus::messages::{ConfigMsg, ExecuteAck, ExecuteRequest, exec_command, exec_status, text};
use serde::{Deserialize, Serialize};
use shared::{ArmSection, CellGeometry, HandConfig, HandSpec, Instruction, PoseMm};
use std::path::PathBuf;

/// Pose agreement for reconciliation, mm and degrees.
pub const POSE_TOL: f64 = 0.05;

/// What the actor writes before the first move of an instruction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArmRecord {
    /// The request's number.
    pub seq: u64,
    /// The motion plan of the instruction.
    pub plan: MotionPlan,
    /// The finger pressed before it.
    pub pressed_before: Option<usize>,
}

/// The grasp motion's plan, written before its first move (the later phases and a
/// resumed phase take their moves from it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspRecord {
    /// The job.
    pub job: u64,
    /// The grasp's centre and yaw (a record of another journal's job of the same
    /// number does not match).
    pub centre_yaw: [f64; 3],
    /// The whole grasp (`Cell::plan_grasp`).
    pub plan: MotionPlan,
}

/// Where the record lives: a JSON file replaced atomically. The grasp's record is the
/// file with the extension `grasp.json` beside it.
pub struct RecordFile(pub PathBuf);

impl RecordFile {
    fn last(&self) -> Option<ArmRecord> {
        serde_json::from_str(&std::fs::read_to_string(&self.0).ok()?).ok()
    }
    fn grasp_path(&self) -> PathBuf {
        self.0.with_extension("grasp.json")
    }
    fn grasp(&self, job: u64, centre_yaw: [f64; 3]) -> Option<GraspRecord> {
        let r: GraspRecord = serde_json::from_str(&std::fs::read_to_string(self.grasp_path()).ok()?).ok()?;
        (r.job == job && r.centre_yaw == centre_yaw).then_some(r)
    }
    fn write_grasp(&self, r: &GraspRecord) -> Result<(), String> {
        write_atomic(
            &self.grasp_path(),
            &serde_json::to_string(r).map_err(|e| e.to_string())?,
        )
    }
    fn write(&self, r: &ArmRecord) -> Result<(), String> {
        write_atomic(&self.0, &serde_json::to_string(r).map_err(|e| e.to_string())?)
    }
}

use cell_bus::actor::write_atomic;

/// The arm actor: the cell's geometry, the driver, the record file.
pub struct ArmActor<D: ArmDriver> {
    /// `[cell_geometry]`.
    pub geom: CellGeometry,
    /// `[arm]`.
    pub arm: ArmSection,
    /// The hand.
    pub hand: HandSpec,
    /// `[time_model] motor_mm_s`.
    pub motor_mm_s: f64,
    /// The controller's driver (identified: `hello` answered).
    pub driver: D,
    /// The record file.
    pub record: RecordFile,
}

fn close(a: &PoseMm, b: &PoseMm) -> bool {
    (a.x_mm - b.x_mm).abs() < POSE_TOL
        && (a.y_mm - b.y_mm).abs() < POSE_TOL
        && (a.z_mm - b.z_mm).abs() < POSE_TOL
        && (a.yaw_deg - b.yaw_deg).abs() < POSE_TOL
}

fn finish(mut a: ExecuteAck, q: &HandConfig, pressed: Option<usize>) -> ExecuteAck {
    if let Ok(m) = ConfigMsg::try_from(q) {
        a.measured = m;
        a.has_measured = true;
    }
    a.pressed = pressed.unwrap_or(0) as u32;
    a
}

fn fail(mut a: ExecuteAck, status: u32, why: String) -> ExecuteAck {
    a.status = status;
    a.detail = text(&why);
    a
}

impl<D: ArmDriver> ArmActor<D> {
    fn cell(&self) -> Cell<'_> {
        Cell {
            geom: &self.geom,
            arm: &self.arm,
            hand: &self.hand,
        }
    }

    /// Answer one request; `None` for an instruction this actor has already taken (a
    /// restarted actor is handed the service's history again: nothing runs twice).
    pub fn execute(&mut self, req: &ExecuteRequest) -> Option<ExecuteAck> {
        // a motion runs once: a request number at or below the record's is history
        // redelivered to a restarted actor; a phase sent again resumes its own number
        if req.is_redelivery(self.record.last().map_or(0, |r| r.seq)) {
            return None;
        }
        Some(self.answer(req))
    }

    fn answer(&mut self, req: &ExecuteRequest) -> ExecuteAck {
        let ack = ExecuteAck::for_request(req);
        let q = req.believed.to_config();
        if q.d_mm.len() != self.hand.digits() {
            let why = format!(
                "the believed configuration has {} digits, the hand {}",
                q.d_mm.len(),
                self.hand.digits()
            );
            return fail(ack, exec_status::REFUSED, why);
        }
        let pressed = (req.pressed != 0).then_some(req.pressed as usize);
        match req.command {
            exec_command::INSTRUCTION => {}
            exec_command::MEASURE => return self.measure(req, ack, &q, pressed),
            exec_command::GRASP | exec_command::GRASP_RESUME => return self.grasp(req, ack),
            other => {
                return fail(
                    ack,
                    exec_status::REFUSED,
                    format!("command {other}: the arm executes (0), measures (2) or grasps (3)"),
                );
            }
        }
        let ins = match Instruction::try_from(req.instruction) {
            Ok(i) => i,
            Err(e) => return fail(ack, exec_status::REFUSED, e.to_string()),
        };
        let pose = match self.driver.pose() {
            Ok(p) => p,
            Err(e) => return fail(ack, exec_status::FAULT, e.to_string()),
        };
        let plan = match (ins, pressed) {
            (Instruction::Press { .. }, None) => self.cell().plan_procedure(&pose, &q, &[ins], self.motor_mm_s),
            (Instruction::Rotate { .. } | Instruction::Release { .. }, Some(j)) => {
                self.cell().plan_held(&pose, &q, j, &ins, self.motor_mm_s)
            }
            (Instruction::Turn { .. }, _) => {
                return fail(ack, exec_status::REFUSED, "a turn is the hand's instruction".into());
            }
            (i, p) => return fail(ack, exec_status::REFUSED, format!("{i:?} with finger {p:?} pressed")),
        };
        let plan = match plan {
            Ok(p) => p,
            Err(e) => return fail(ack, exec_status::REFUSED, e.to_string()),
        };
        let record = ArmRecord {
            seq: req.seq,
            plan: plan.clone(),
            pressed_before: pressed,
        };
        if let Err(e) = self.record.write(&record) {
            return fail(ack, exec_status::REFUSED, format!("record: {e}"));
        }
        let mut no_motor = |_: f64| Err("a motor turn inside an arm instruction".to_string());
        match execute(&plan, &mut self.driver, &mut no_motor, &mut |_, _| {}) {
            Ok(_) => {
                let last = plan.steps.last();
                finish(ack, plan.end_hand(), last.map_or(pressed, |s| s.pressed))
            }
            Err(e) => fail(ack, exec_status::FAULT, e.to_string()),
        }
    }

    /// The arm's phases of the grasp motion (approach, carry, retreat). The approach
    /// plans the whole grasp (`Cell::plan_grasp` from the arm's pose, the hand at the
    /// target configuration) and records it; every phase carries out its moves of that
    /// plan from the one the arm is at, so a phase sent again after a crash goes on
    /// where the arm stopped (and does nothing when it is done).
    fn grasp(&mut self, req: &ExecuteRequest, ack: ExecuteAck) -> ExecuteAck {
        use crate::grasp::GraspRequest;
        use crate::plan::GraspStep as S;
        use cell_bus::messages::grasp_phase;
        let g = &req.grasp;
        let steps: &[S] = match g.phase {
            grasp_phase::APPROACH => &[S::Approach, S::Lower],
            grasp_phase::CARRY => &[S::Lift, S::Place],
            grasp_phase::RETREAT => &[S::Retreat],
            p => return fail(ack, exec_status::REFUSED, format!("grasp phase {p} is the hand's")),
        };
        let pose = match self.driver.pose() {
            Ok(p) => p,
            Err(e) => return fail(ack, exec_status::FAULT, e.to_string()),
        };
        let centre_yaw = [g.centre_mm[0], g.centre_mm[1], g.yaw_deg];
        let plan = match self.record.grasp(req.job, centre_yaw) {
            Some(r) => r.plan,
            None if g.phase == grasp_phase::APPROACH => {
                let request = GraspRequest {
                    centre_mm: g.centre_mm,
                    yaw_deg: g.yaw_deg,
                    object_mm: g.outline_mm.iter().copied().collect(),
                    object_height_mm: g.object_height_mm,
                    close_mm: Some(g.close_mm),
                };
                let plan = match self
                    .cell()
                    .plan_grasp(&pose, &g.target.to_config(), &request, self.motor_mm_s)
                {
                    Ok(p) => p,
                    Err(e) => return fail(ack, exec_status::REFUSED, e.to_string()),
                };
                let record = GraspRecord {
                    job: req.job,
                    centre_yaw,
                    plan,
                };
                if let Err(e) = self.record.write_grasp(&record) {
                    return fail(ack, exec_status::REFUSED, format!("grasp record: {e}"));
                }
                record.plan
            }
            None => {
                return fail(
                    ack,
                    exec_status::REFUSED,
                    format!("no grasp planned for job {} (the approach plans it)", req.job),
                );
            }
        };
        let idx: Vec<usize> = (0..plan.steps.len())
            .filter(|&i| plan.steps[i].grasp.is_some_and(|s| steps.contains(&s)))
            .collect();
        let (Some(&a), Some(&b)) = (idx.first(), idx.last()) else {
            return fail(
                ack,
                exec_status::REFUSED,
                "the grasp plan has no moves for this phase".into(),
            );
        };
        let pose_after = |i: Option<usize>| i.map_or(plan.start, |i| plan.steps[i].pose);
        // the last pose of the phase (or the one before it) the arm is at
        let Some(from) = (a..=b + 1).rev().find(|&i| close(&pose_after(i.checked_sub(1)), &pose)) else {
            return fail(
                ack,
                exec_status::FAULT,
                format!("the arm is at {pose:?}, on no pose of the grasp's phase"),
            );
        };
        let sub = MotionPlan {
            start: pose,
            start_hand: match from {
                0 => plan.start_hand.clone(),
                k => plan.steps[k - 1].hand.clone(),
            },
            steps: plan.steps[from..=b].to_vec(),
            duration_s: plan.steps[from..=b].iter().map(|s| s.duration_s).sum(),
        };
        let record = ArmRecord {
            seq: req.seq,
            plan: sub.clone(),
            pressed_before: None,
        };
        if let Err(e) = self.record.write(&record) {
            return fail(ack, exec_status::REFUSED, format!("record: {e}"));
        }
        let mut no_motor = |_: f64| Err("the motor is the hand's phase of the grasp".to_string());
        match execute(&sub, &mut self.driver, &mut no_motor, &mut |_, _| {}) {
            Ok(r) => {
                let end = sub.end_pose();
                let mut a = ack;
                a.detail = text(&format!(
                    "{} move(s), {:.1} s: at ({:.1}, {:.1}, {:.1}) mm, yaw {:.1} deg",
                    r.steps, r.arm_s, end.x_mm, end.y_mm, end.z_mm, end.yaw_deg
                ));
                a
            }
            Err(e) => fail(ack, exec_status::FAULT, e.to_string()),
        }
    }

    /// Reconcile request `req` (whose `done` was never journaled) with the arm's pose.
    fn measure(
        &mut self,
        req: &ExecuteRequest,
        mut ack: ExecuteAck,
        q: &HandConfig,
        pressed: Option<usize>,
    ) -> ExecuteAck {
        let pose = match self.driver.pose() {
            Ok(p) => p,
            Err(e) => return fail(ack, exec_status::FAULT, e.to_string()),
        };
        let Some(r) = self.record.last().filter(|r| r.seq == req.seq) else {
            ack.detail = text("not executed (no motion planned for it)");
            return finish(ack, q, pressed);
        };
        let reached = r.plan.steps.iter().rposition(|s| close(&s.pose, &pose));
        match reached {
            Some(k) if k + 1 == r.plan.steps.len() => {
                ack.detail = text("executed");
                let s = &r.plan.steps[k];
                finish(ack, &s.hand, s.pressed)
            }
            Some(k) => {
                // Stopped between two steps of its plan (the host died mid-instruction): the
                // arm may stand where no new plan may start (a knob at its contact pose,
                // within `min_gap_mm` of the face). The rest of the plan was checked with
                // the whole and starts exactly here: finish it, once (a second `measure`
                // finds the arm at the last step: executed).
                let n = r.plan.steps.len();
                let rest = MotionPlan {
                    start: r.plan.steps[k].pose,
                    start_hand: r.plan.steps[k].hand.clone(),
                    steps: r.plan.steps[k + 1..].to_vec(),
                    duration_s: r.plan.steps[k + 1..].iter().map(|s| s.duration_s).sum(),
                };
                let mut no_motor = |_: f64| Err("a motor turn inside an arm instruction".to_string());
                match execute(&rest, &mut self.driver, &mut no_motor, &mut |_, _| {}) {
                    Ok(_) => {
                        ack.detail = text(&format!(
                            "executed: the interrupted motion finished from move {} of {n}",
                            k + 2
                        ));
                        finish(ack, rest.end_hand(), rest.steps.last().and_then(|s| s.pressed))
                    }
                    Err(e) => fail(
                        ack,
                        exec_status::FAULT,
                        format!("stopped after move {} of {n}; finishing it failed: {e}", k + 1),
                    ),
                }
            }
            None if close(&r.plan.start, &pose) => {
                ack.detail = text("not executed (the arm never moved)");
                finish(ack, &r.plan.start_hand, r.pressed_before)
            }
            None => fail(
                ack,
                exec_status::FAULT,
                format!("the arm is at {pose:?}, on no pose of the interrupted instruction's plan"),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::{DriverError, Reached};
    use crate::motion::Speed;

    /// A controller that goes where it is told (the driver trait's contract), with an
    /// optional cut after a number of moves (the host died there).
    struct Obedient {
        pose: PoseMm,
        moves: usize,
        cut_after: Option<usize>,
    }

    impl ArmDriver for Obedient {
        fn move_to(&mut self, pose: &PoseMm, _: Speed) -> Result<Reached, DriverError> {
            if self.cut_after == Some(self.moves) {
                return Err(DriverError::Refused {
                    seq: 0,
                    message: "cut".into(),
                });
            }
            self.moves += 1;
            self.pose = *pose;
            Ok(Reached {
                pose: *pose,
                duration_s: 0.1,
                stopped: false,
            })
        }
        fn pose(&mut self) -> Result<PoseMm, DriverError> {
            Ok(self.pose)
        }
        fn stop(&mut self) -> Result<PoseMm, DriverError> {
            Ok(self.pose)
        }
    }

    fn actor(dir: &std::path::Path, cut_after: Option<usize>) -> ArmActor<Obedient> {
        let geom = CellGeometry::default();
        ArmActor {
            driver: Obedient {
                pose: geom.photo_pose,
                moves: 0,
                cut_after,
            },
            geom,
            arm: ArmSection::default(),
            hand: HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap(),
            motor_mm_s: 10.0,
            record: RecordFile(dir.join("arm-record.json")),
        }
    }

    fn req(seq: u64, command: u32, ins: Instruction, q: &HandConfig, pressed: u32) -> ExecuteRequest {
        ExecuteRequest {
            seq,
            job: 1,
            step: seq as u32,
            instruction: ins.into(),
            command,
            believed: ConfigMsg::try_from(q).unwrap(),
            pressed,
            ..ExecuteRequest::default()
        }
    }

    #[test]
    fn press_rotate_release_one_at_a_time() {
        let dir = tempfile::tempdir().unwrap();
        let mut a = actor(dir.path(), None);
        let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
        let p = a
            .execute(&req(
                1,
                exec_command::INSTRUCTION,
                Instruction::Press { finger: 2 },
                &q,
                0,
            ))
            .unwrap();
        assert_eq!((p.status, p.pressed), (exec_status::DONE, 2), "{}", p.detail);
        let rot = Instruction::Rotate {
            finger: 2,
            to_deg: 200.0,
        };
        let r = a
            .execute(&req(2, exec_command::INSTRUCTION, rot, &p.measured.to_config(), 2))
            .unwrap();
        assert_eq!(r.status, exec_status::DONE, "{}", r.detail);
        assert_eq!(r.measured.to_config().theta_deg, vec![0.0, 120.0, 200.0]);
        let rel = a
            .execute(&req(
                3,
                exec_command::INSTRUCTION,
                Instruction::Release { finger: 2 },
                &r.measured.to_config(),
                2,
            ))
            .unwrap();
        assert_eq!((rel.status, rel.pressed), (exec_status::DONE, 0), "{}", rel.detail);
        // a measure of the last request after the fact: executed
        let m = a
            .execute(&req(
                3,
                exec_command::MEASURE,
                Instruction::Release { finger: 2 },
                &r.measured.to_config(),
                2,
            ))
            .unwrap();
        assert_eq!(
            (m.status, m.pressed, m.detail.to_string().as_str()),
            (exec_status::DONE, 0, "executed")
        );
        // a turn or a rotate with nothing held is refused, nothing moves
        let t = a
            .execute(&req(
                4,
                exec_command::INSTRUCTION,
                Instruction::Turn { delta_mm: 1.0 },
                &q,
                0,
            ))
            .unwrap();
        assert_eq!(t.status, exec_status::REFUSED);
        let t = a.execute(&req(5, exec_command::INSTRUCTION, rot, &q, 0)).unwrap();
        assert_eq!(t.status, exec_status::REFUSED);
        // an instruction handed again (a restarted actor sees the service's history): ignored
        assert!(a.execute(&req(2, exec_command::INSTRUCTION, rot, &q, 2)).is_none());
    }

    #[test]
    fn an_interrupted_press_is_reconciled_from_the_pose() {
        let dir = tempfile::tempdir().unwrap();
        let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
        let press = Instruction::Press { finger: 1 };
        // cut after the first move: the press did not happen
        let mut a = actor(dir.path(), Some(1));
        let p = a.execute(&req(7, exec_command::INSTRUCTION, press, &q, 0)).unwrap();
        assert_eq!(p.status, exec_status::FAULT);
        // the controller still refuses: the interrupted motion cannot be finished
        let m = a.execute(&req(7, exec_command::MEASURE, press, &q, 0)).unwrap();
        assert_eq!(m.status, exec_status::FAULT);
        assert!(m.detail.to_string().contains("stopped after move 1"), "{}", m.detail);
        // it obeys again: the rest of the plan runs from where the arm stopped, once
        a.driver.cut_after = None;
        let m = a.execute(&req(7, exec_command::MEASURE, press, &q, 0)).unwrap();
        assert_eq!((m.status, m.pressed), (exec_status::DONE, 1), "{}", m.detail);
        assert!(m.detail.to_string().starts_with("executed"), "{}", m.detail);
        let moves = a.driver.moves;
        let m = a.execute(&req(7, exec_command::MEASURE, press, &q, 0)).unwrap();
        assert_eq!((m.pressed, m.detail.to_string().as_str()), (1, "executed"));
        assert_eq!(a.driver.moves, moves, "measured again: nothing moves");
        // a request the arm never planned: not executed, the belief stands
        let m = a.execute(&req(8, exec_command::MEASURE, press, &q, 0)).unwrap();
        assert_eq!(m.measured.to_config(), q);
        assert!(m.detail.to_string().starts_with("not executed"), "{}", m.detail);
    }
}
