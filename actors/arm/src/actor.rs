//! The arm as a cell actor, as plain data: an [`ExecuteRequest`] in, an
//! [`ExecuteAck`] out ([`ArmActor::execute`]); the process is `arm-actor`
//! (`src/main.rs`).
//!
//! A procedure arrives one instruction at a time, each with the configuration and the
//! pressed finger the journal believes before it. The arm plans from its *measured*
//! pose: a `press` with [`Cell::plan_procedure`] (transit, approach, contact, press), a
//! `rotate` or `release` of the held finger with [`Cell::plan_held`]. Before the first
//! move the plan is written to a record file (request number and plan), so that after
//! a crash or an e-stop `measure` can tell from the arm's pose what the interrupted
//! instruction did ([`crate::locate`]): at a step's pose or inside a move (a `stop` ends a
//! move short, on its straight line), the hand's configuration and pressed finger there;
//! `executed` at the last step. A measurement moves nothing: the journal replans from
//! what it reports.

use crate::driver::{ArmDriver, DriverError};
use crate::execute::execute;
use crate::locate::{Place, locate};
use crate::plan::{Cell, MotionPlan};
use cell_bus::actor::EstopLatch;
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
    /// Tripped by the e-stop signal (`arm-actor`'s SIGUSR1): no move of a request sent
    /// before it starts.
    pub estop: EstopLatch,
}

/// The driver as a request's execution sees it: a move refused once an e-stop has come
/// after the request was sent (the controller's `stop` cut the move running; this keeps
/// the next one from starting).
struct Halting<'a, D> {
    driver: &'a mut D,
    estop: &'a EstopLatch,
    sent_ns: u64,
}

impl<D: ArmDriver> ArmDriver for Halting<'_, D> {
    fn move_to(&mut self, pose: &PoseMm, speed: crate::motion::Speed) -> Result<crate::driver::Reached, DriverError> {
        let (estop, sent_ns) = (self.estop, self.sent_ns);
        self.driver.move_unless(pose, speed, &|| estop.halts(sent_ns))
    }
    fn pose(&mut self) -> Result<PoseMm, DriverError> {
        self.driver.pose()
    }
    fn stop(&mut self) -> Result<PoseMm, DriverError> {
        self.driver.stop()
    }
}

fn finish(mut a: ExecuteAck, q: &HandConfig, pressed: Option<usize>) -> ExecuteAck {
    if let Ok(m) = ConfigMsg::try_from(q) {
        a.measured = m;
        a.has_measured = true;
    }
    a.pressed = pressed.unwrap_or(0) as u32;
    a
}

/// How long [`ArmActor`] waits for a move it did not send (a crashed predecessor's, which
/// the controller finishes) to end before it reads the pose, seconds.
pub const SETTLE_S: f64 = 120.0;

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

    /// The arm's pose once no move runs: after a crash the controller finishes the move
    /// the dead actor began, and a pose read inside it would be taken for where it stopped.
    fn settled_pose(&mut self) -> Result<PoseMm, String> {
        match self.driver.settled_pose(std::time::Duration::from_secs_f64(SETTLE_S)) {
            Ok((pose, false)) => Ok(pose),
            Ok((pose, true)) => Err(format!("the arm is still moving after {SETTLE_S} s, at {pose:?}")),
            Err(e) => Err(e.to_string()),
        }
    }

    /// The status of a request whose execution failed: halted when an e-stop came after
    /// it was sent (its move cut short by the controller's stop, or the next one kept from
    /// starting), a fault otherwise.
    fn failed(&self, req: &ExecuteRequest) -> u32 {
        if self.estop.halts(req.sent_ns) {
            exec_status::HALTED
        } else {
            exec_status::FAULT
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
        if self.estop.refuses(req) {
            return fail(ack, exec_status::HALTED, cell_bus::actor::HALTED_BEFORE.into());
        }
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
        let pose = match self.settled_pose() {
            Ok(p) => p,
            Err(e) => return fail(ack, exec_status::FAULT, e),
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
        let mut driver = Halting {
            driver: &mut self.driver,
            estop: &self.estop,
            sent_ns: req.sent_ns,
        };
        match execute(&plan, &mut driver, &mut no_motor, &mut |_, _| {}) {
            Ok(_) => {
                let last = plan.steps.last();
                finish(ack, plan.end_hand(), last.map_or(pressed, |s| s.pressed))
            }
            Err(e) => fail(ack, self.failed(req), e.to_string()),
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
        let pose = match self.settled_pose() {
            Ok(p) => p,
            Err(e) => return fail(ack, exec_status::FAULT, e),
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
        // the first move still to do: after the last pose of the phase the arm is at, or the
        // move it was halted inside (an e-stop: the rest of that move is part of the move
        // checked when the grasp was planned)
        let phase = plan.slice(a, b);
        let Some(at) = locate(&self.cell(), &phase, None, &pose, POSE_TOL) else {
            return fail(
                ack,
                exec_status::FAULT,
                format!("the arm is at {pose:?}, on no pose and no move of the grasp's phase"),
            );
        };
        let from = a + at.next_step();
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
        let mut driver = Halting {
            driver: &mut self.driver,
            estop: &self.estop,
            sent_ns: req.sent_ns,
        };
        match execute(&sub, &mut driver, &mut no_motor, &mut |_, _| {}) {
            Ok(r) => {
                let end = sub.end_pose();
                let mut a = ack;
                a.detail = text(&format!(
                    "{} move(s), {:.1} s: at ({:.1}, {:.1}, {:.1}) mm, yaw {:.1} deg",
                    r.steps, r.arm_s, end.x_mm, end.y_mm, end.z_mm, end.yaw_deg
                ));
                a
            }
            Err(e) => fail(ack, self.failed(req), e.to_string()),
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
        let pose = match self.settled_pose() {
            Ok(p) => p,
            Err(e) => return fail(ack, exec_status::FAULT, e),
        };
        let Some(r) = self.record.last().filter(|r| r.seq == req.seq) else {
            ack.detail = text("not executed (no motion planned for it)");
            return finish(ack, q, pressed);
        };
        let n = r.plan.steps.len();
        let Some(at) = locate(&self.cell(), &r.plan, r.pressed_before, &pose, POSE_TOL) else {
            return fail(
                ack,
                exec_status::FAULT,
                format!("the arm is at {pose:?}, on no pose and no move of the interrupted instruction's plan"),
            );
        };
        // Measured, never finished here: a measurement moves nothing (the cell measures
        // while e-stopped). The replan starts from this pose and state; a press planned
        // with a knob still near its face backs straight off it first (`plan`).
        ack.detail = text(&match at.place {
            _ if at.is_end(&r.plan) => "executed".to_string(),
            Place::Start => "not executed (the arm never moved)".to_string(),
            Place::After(i) => format!("not executed: stopped after move {} of {n}", i + 1),
            Place::Inside { step, fraction } => format!(
                "not executed: stopped {:.0} % into move {} of {n}",
                100.0 * fraction,
                step + 1
            ),
        });
        finish(ack, &at.hand, at.pressed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::{DriverError, Reached};
    use crate::motion::Speed;

    /// A controller that goes where it is told (the driver trait's contract), with an
    /// optional cut after a number of moves (the host died there), or a stop (an e-stop)
    /// a fraction of the way through a move.
    struct Obedient {
        pose: PoseMm,
        moves: usize,
        cut_after: Option<usize>,
        stop_in: Option<(usize, f64)>,
        /// An e-stop arrives after this many moves (between two moves).
        trip_after: Option<(usize, EstopLatch)>,
        /// A move a crashed predecessor began, still running for this many pose reads.
        finishing: Option<(PoseMm, usize)>,
    }

    impl ArmDriver for Obedient {
        fn move_to(&mut self, pose: &PoseMm, _: Speed) -> Result<Reached, DriverError> {
            if self.cut_after == Some(self.moves) {
                return Err(DriverError::Refused {
                    seq: 0,
                    message: "cut".into(),
                });
            }
            if let Some((m, t)) = self.stop_in.filter(|&(m, _)| m == self.moves) {
                self.pose = crate::locate::lerp(&self.pose, pose, t);
                self.stop_in = None;
                self.moves = m + 1;
                return Ok(Reached {
                    pose: self.pose,
                    duration_s: 0.05,
                    stopped: true,
                });
            }
            self.moves += 1;
            self.pose = *pose;
            if let Some((m, latch)) = &self.trip_after
                && *m == self.moves
            {
                latch.trip();
            }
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
        fn pose_moving(&mut self) -> Result<(PoseMm, bool), DriverError> {
            match self.finishing.take() {
                Some((to, reads)) if reads > 0 => {
                    self.finishing = Some((to, reads - 1));
                    Ok((self.pose, true))
                }
                Some((to, _)) => {
                    self.pose = to;
                    Ok((to, false))
                }
                None => Ok((self.pose, false)),
            }
        }
    }

    fn actor(dir: &std::path::Path, cut_after: Option<usize>) -> ArmActor<Obedient> {
        let geom = CellGeometry::default();
        ArmActor {
            driver: Obedient {
                pose: geom.photo_pose,
                moves: 0,
                cut_after,
                stop_in: None,
                trip_after: None,
                finishing: None,
            },
            geom,
            arm: ArmSection::default(),
            hand: HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap(),
            motor_mm_s: 10.0,
            record: RecordFile(dir.join("arm-record.json")),
            estop: EstopLatch::default(),
        }
    }

    /// The tests' hand: the default cell's three digits.
    fn start() -> HandConfig {
        HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0])
    }

    /// Request 1, a press of finger 2 from `q` with nothing pressed, carried out.
    fn press_2(a: &mut ArmActor<Obedient>, q: &HandConfig) -> ExecuteAck {
        let p = a
            .execute(&req(
                1,
                exec_command::INSTRUCTION,
                Instruction::Press { finger: 2 },
                q,
                0,
            ))
            .unwrap();
        assert_eq!(p.status, exec_status::DONE, "{}", p.detail);
        p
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
        let q = start();
        let p = press_2(&mut a, &q);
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
    fn an_interrupted_press_is_measured_where_it_stopped_and_pressed_again_from_there() {
        let dir = tempfile::tempdir().unwrap();
        let q = start();
        let press = Instruction::Press { finger: 1 };
        // cut after the first move: the press did not happen
        let mut a = actor(dir.path(), Some(1));
        let p = a.execute(&req(7, exec_command::INSTRUCTION, press, &q, 0)).unwrap();
        assert_eq!(p.status, exec_status::FAULT);
        // measured: where it stopped, nothing moves (measured again: the same)
        a.driver.cut_after = None;
        for _ in 0..2 {
            let m = a.execute(&req(7, exec_command::MEASURE, press, &q, 0)).unwrap();
            assert_eq!((m.status, m.pressed), (exec_status::DONE, 0), "{}", m.detail);
            assert_eq!(m.detail.to_string(), "not executed: stopped after move 1 of 4");
            assert_eq!(m.measured.to_config(), q);
            assert_eq!(a.driver.moves, 1, "a measurement moves nothing");
        }
        // the controller still finishing the dead actor's second move: measured once it ends
        let rec = a.record.last().unwrap();
        a.driver.finishing = Some((rec.plan.steps[1].pose, 3));
        let m = a.execute(&req(7, exec_command::MEASURE, press, &q, 0)).unwrap();
        assert_eq!(m.detail.to_string(), "not executed: stopped after move 2 of 4");
        // the replan's press, planned from there, is carried out
        let p = a.execute(&req(8, exec_command::INSTRUCTION, press, &q, 0)).unwrap();
        assert_eq!((p.status, p.pressed), (exec_status::DONE, 1), "{}", p.detail);
        let m = a.execute(&req(8, exec_command::MEASURE, press, &q, 0)).unwrap();
        assert_eq!((m.pressed, m.detail.to_string().as_str()), (1, "executed"));
        // a request the arm never planned: not executed, the belief stands
        let m = a.execute(&req(9, exec_command::MEASURE, press, &q, 0)).unwrap();
        assert_eq!(m.measured.to_config(), q);
        assert!(m.detail.to_string().starts_with("not executed"), "{}", m.detail);
    }

    /// An e-stop inside any move of a press, a rotate or a release: the measurement
    /// (which moves nothing) gives the hand where the arm stopped, the angle a rotate
    /// reached and which knob is pushed in, and the replan's first instruction runs from
    /// there (a knob left near its face backed off first). The whole replan against the
    /// simulated arm's physics: `tests/sim.rs`.
    #[test]
    fn an_estop_inside_any_move_is_measured_and_the_replan_starts_from_there() {
        let q = start();
        let rot = Instruction::Rotate {
            finger: 2,
            to_deg: 200.0,
        };
        let episode = [
            Instruction::Press { finger: 2 },
            rot,
            Instruction::Release { finger: 2 },
        ];
        let mut backed_off = 0;
        for (which, &ins) in episode.iter().enumerate() {
            for m in 0..8 {
                for t in [0.3, 0.97] {
                    let dir = tempfile::tempdir().unwrap();
                    let mut a = actor(dir.path(), None);
                    // the instructions before `which`, uninterrupted
                    let (mut belief, mut pressed) = (q.clone(), 0u32);
                    let mut seq = 1;
                    for &before in &episode[..which] {
                        let r = a
                            .execute(&req(seq, exec_command::INSTRUCTION, before, &belief, pressed))
                            .unwrap();
                        assert_eq!(r.status, exec_status::DONE, "{}", r.detail);
                        (belief, pressed) = (r.measured.to_config(), r.pressed);
                        seq += 1;
                    }
                    let moves_before = a.driver.moves;
                    a.driver.stop_in = Some((moves_before + m, t));
                    let r = a
                        .execute(&req(seq, exec_command::INSTRUCTION, ins, &belief, pressed))
                        .unwrap();
                    if a.driver.stop_in.is_some() {
                        assert_eq!(r.status, exec_status::DONE, "{}", r.detail);
                        continue; // the instruction has fewer moves
                    }
                    assert_eq!(r.status, exec_status::FAULT, "stopped short: {}", r.detail);
                    let stopped_at = a.driver.pose;
                    let moves = a.driver.moves;
                    let mm = a
                        .execute(&req(seq, exec_command::MEASURE, ins, &belief, pressed))
                        .unwrap();
                    assert_eq!(mm.status, exec_status::DONE, "{ins:?} move {m} at {t}: {}", mm.detail);
                    assert_eq!(
                        (a.driver.moves, a.driver.pose),
                        (moves, stopped_at),
                        "measuring moved the arm"
                    );
                    let detail = mm.detail.to_string();
                    assert!(
                        detail.starts_with("not executed: stopped ") || detail == "executed",
                        "{detail}"
                    );
                    (belief, pressed) = (mm.measured.to_config(), mm.pressed);
                    if matches!(ins, Instruction::Rotate { .. }) {
                        let th = belief.theta_deg[2];
                        assert!((200.0..=240.0).contains(&th), "the rotate reached {th}");
                        assert_eq!(pressed, 2);
                    }
                    // the first instruction of the replan (the planner releases a finger
                    // still held first; a press that did not get in is pressed again) runs
                    // from where the arm stopped, a press backing a knob off its face first
                    let next = match (pressed, which) {
                        (0, 0) => Some(Instruction::Press { finger: 2 }),
                        (0, _) => None,
                        (j, _) => Some(Instruction::Release { finger: j as usize }),
                    };
                    if let Some(next) = next {
                        seq += 1;
                        let r = a
                            .execute(&req(seq, exec_command::INSTRUCTION, next, &belief, pressed))
                            .unwrap();
                        assert_eq!(
                            r.status,
                            exec_status::DONE,
                            "{next:?} after {ins:?} stopped in move {m} at {t}: {}",
                            r.detail
                        );
                        let first = a.record.last().map(|r| r.plan.steps[0].kind.clone());
                        if let Some(crate::plan::StepKind::Move { label, .. }) = first {
                            backed_off += usize::from(label == crate::plan::Label::BackOff);
                        }
                    }
                }
            }
        }
        assert!(backed_off > 0, "no case left a knob near its face");
    }

    /// A grasp phase halted inside any of its moves (an e-stop) and sent again goes on
    /// from where the arm stopped and ends at the phase's last pose.
    /// The approach of a grasp of a 60 mm square at (500, 0), the hand at `q`.
    fn approach(seq: u64, command: u32, q: &HandConfig) -> ExecuteRequest {
        use cell_bus::messages::{GraspMsg, grasp_phase};
        use iceoryx2_bb_container::vector::Vector;
        let mut g = GraspMsg {
            phase: grasp_phase::APPROACH,
            centre_mm: [500.0, 0.0],
            yaw_deg: 10.0,
            object_height_mm: 80.0,
            close_mm: 10.0,
            target: ConfigMsg::try_from(q).unwrap(),
            ..GraspMsg::default()
        };
        for v in [[470.0, -30.0], [530.0, -30.0], [530.0, 30.0], [470.0, 30.0]] {
            assert!(g.outline_mm.push(v).is_ok());
        }
        ExecuteRequest {
            seq,
            job: 1,
            command,
            believed: ConfigMsg::try_from(q).unwrap(),
            grasp: g,
            ..ExecuteRequest::default()
        }
    }

    /// The last release of a procedure halted inside its release move leaves the knob
    /// near its face with nothing pressed, and the replan is empty: the grasp's approach
    /// backs the knob straight off first.
    #[test]
    fn a_grasp_after_a_release_halted_near_the_face_backs_off_first() {
        let dir = tempfile::tempdir().unwrap();
        let mut a = actor(dir.path(), None);
        let q = start();
        press_2(&mut a, &q);
        let release = Instruction::Release { finger: 2 };
        a.driver.stop_in = Some((a.driver.moves, 0.3));
        let r = a.execute(&req(2, exec_command::INSTRUCTION, release, &q, 2)).unwrap();
        assert_eq!(r.status, exec_status::FAULT, "{}", r.detail);
        let m = a.execute(&req(2, exec_command::MEASURE, release, &q, 2)).unwrap();
        assert_eq!((m.status, m.pressed), (exec_status::DONE, 0), "{}", m.detail);
        assert!(m.detail.to_string().contains("% into move 1 of"), "{}", m.detail);
        let g = a.execute(&approach(3, exec_command::GRASP, &q)).unwrap();
        assert_eq!(g.status, exec_status::DONE, "{}", g.detail);
        let plan = a.record.grasp(1, [500.0, 0.0, 10.0]).unwrap().plan;
        assert!(
            matches!(
                plan.steps[0].kind,
                crate::plan::StepKind::Move {
                    label: crate::plan::Label::BackOff,
                    ..
                }
            ),
            "{:?}",
            plan.steps[0].kind
        );
    }

    #[test]
    fn a_grasp_phase_halted_inside_a_move_resumes_from_there() {
        let q = start();
        let grasp = |command| approach(5, command, &q);
        // uninterrupted: where the approach ends
        let dir = tempfile::tempdir().unwrap();
        let mut a = actor(dir.path(), None);
        let whole = a.execute(&grasp(exec_command::GRASP)).unwrap();
        assert_eq!(whole.status, exec_status::DONE, "{}", whole.detail);
        let (end, moves) = (a.driver.pose, a.driver.moves);
        assert!(moves >= 2, "{moves} moves");
        for m in 0..moves {
            let dir = tempfile::tempdir().unwrap();
            let mut a = actor(dir.path(), None);
            a.driver.stop_in = Some((m, 0.5));
            let r = a.execute(&grasp(exec_command::GRASP)).unwrap();
            assert_eq!(r.status, exec_status::FAULT, "halted in move {m}: {}", r.detail);
            let r = a.execute(&grasp(exec_command::GRASP_RESUME)).unwrap();
            assert_eq!(
                r.status,
                exec_status::DONE,
                "resumed after move {m} was halted: {}",
                r.detail
            );
            assert_eq!(a.driver.pose, end);
            assert_eq!(
                a.driver.moves,
                moves + 1,
                "the halted move's rest, then the others once"
            );
        }
    }

    /// The e-stop's latch: a request sent before an e-stop moves nothing, and an e-stop
    /// arriving between two moves (where the controller's `stop` has no move to cut)
    /// keeps the next from starting; a request sent after it (after the resume) runs.
    #[test]
    fn no_move_of_a_request_sent_before_an_estop_starts() {
        let dir = tempfile::tempdir().unwrap();
        let q = start();
        let press = Instruction::Press { finger: 1 };
        let mut a = actor(dir.path(), None);
        // sent, then the e-stop, then taken
        let sent = req(1, exec_command::INSTRUCTION, press, &q, 0).stamped();
        std::thread::sleep(std::time::Duration::from_millis(1));
        a.estop.trip();
        let r = a.execute(&sent).unwrap();
        assert_eq!(r.status, exec_status::HALTED, "{}", r.detail);
        assert_eq!(a.driver.moves, 0);
        // the e-stop between the first and second moves
        let latch = EstopLatch::default();
        let mut a = actor(dir.path(), None);
        a.estop = latch.clone();
        a.driver.trip_after = Some((1, latch));
        let sent = req(2, exec_command::INSTRUCTION, press, &q, 0).stamped();
        let r = a.execute(&sent).unwrap();
        assert_eq!(r.status, exec_status::HALTED, "{}", r.detail);
        assert_eq!(a.driver.moves, 1, "the second move did not start");
        let m = a.execute(&req(2, exec_command::MEASURE, press, &q, 0)).unwrap();
        assert_eq!(m.detail.to_string(), "not executed: stopped after move 1 of 4");
        // after the resume: a request sent now runs
        std::thread::sleep(std::time::Duration::from_millis(1));
        let r = a
            .execute(&req(3, exec_command::INSTRUCTION, press, &q, 0).stamped())
            .unwrap();
        assert_eq!((r.status, r.pressed), (exec_status::DONE, 1), "{}", r.detail);
    }
}
