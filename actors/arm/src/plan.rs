//! Motion planning of an adjustment procedure against the cell's faces (report §IV, §V-B).
//!
//! The procedure is cut into *episodes*: `press j`, then the `rotate j`/`turn`
//! instructions while `j` is held, then `release j`. For each episode a face is chosen
//! (the configured `press_face`, or every usable face nearest first) and the episode is
//! turned into moves:
//!
//! ```text
//!   transit  (or turn, at the same face)  -> standoff pose, finger j's axis along -n
//!   approach standoff -> knob approach_mm from the face               (travel)
//!   contact  -> knob tip on the face                                  (press speed)
//!   press    -> knob pushed in by press_depth: the finger disengages  (press speed)
//!   rotate   wrist turns by -(to - theta_j), centre fixed, finger j held (rotate speed)
//!   release  -> approach pose: the finger re-engages                  (press speed)
//!   retreat  -> standoff pose                                         (travel)
//! ```
//!
//! With `n` the face's free-side normal and `p` the contact point (the current centre's
//! projection on the face, kept `extent + min_gap` from its ends), the poses of a press
//! lie on the line `c(s) = p + s n`: contact at `s = knob_mm`, press at
//! `s = knob_mm - press_depth`, approach at `s = knob_mm + approach_mm`, standoff at
//! `s = max(extent + 2 min_gap, knob_mm + approach_mm)`, where the whole hand's disc
//! clears the face, so the wrist may turn there. The yaw is `ψ = φ - θ_j` with `φ` the
//! direction of `-n`, taken modulo 360° so that it and every rotate of the episode stay
//! inside `arm.yaw_deg`, nearest the current yaw. The knobs' plane is as low as the face,
//! the table (fingertips `min_gap` above it) and `arm.z_mm` allow.
//!
//! A plan that starts with a knob squarely closer to a press face than the approach
//! distance (an instruction interrupted between contact and release, reconciled where the
//! arm stopped: [`crate::locate`]) first backs that knob straight off the face, along its
//! normal, to the approach distance (`back_off`, press speed): the reverse of the path
//! that brought it there.
//!
//! Every move is checked (workspace, then [`crate::collision::check_sweep`]) while it
//! is planned; a face on which any move fails is abandoned with its reason and the next
//! one is tried. When none works the procedure fails with every face's reason: nothing
//! has moved yet.

use crate::collision::{self, Sweep};
use crate::motion::{self, Speed};
use crate::workspace;
use serde::{Deserialize, Serialize};
use shared::{ArmSection, CellGeometry, HandConfig, HandSpec, Instruction, PoseMm};

/// What the cell looks like to the arm: geometry, arm, hand.
#[derive(Debug, Clone, Copy)]
pub struct Cell<'a> {
    /// `[cell_geometry]`.
    pub geom: &'a CellGeometry,
    /// `[arm]`.
    pub arm: &'a ArmSection,
    /// The hand's digits, limits and gamma.
    pub hand: &'a HandSpec,
}

/// What a move is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Label {
    /// Free motion to a face's standoff pose.
    Transit,
    /// Turning the wrist at the standoff pose, to present another finger.
    Turn,
    /// A knob left near a face by an interrupted motion, backed straight off it to the
    /// approach distance (the first move of a plan that starts there).
    BackOff,
    /// Standoff to approach pose.
    Approach,
    /// Knob to the face.
    Contact,
    /// Knob pushed in: the finger disengages.
    Press,
    /// Wrist turning with the knob held.
    Rotate,
    /// Back to the approach pose: the finger re-engages.
    Release,
    /// Back to the standoff pose.
    Retreat,
    /// A step of the grasp (see [`Step::grasp`]).
    Grasp,
}

/// One step of the final grasp, journaled like the adjustment instructions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspStep {
    /// Above the object at the grasp centre and yaw.
    Approach,
    /// Down to the grasp height.
    Lower,
    /// The motor retracts the fingertips onto the object.
    Close,
    /// Up with the object.
    Lift,
    /// To the drop-off pose.
    Place,
    /// The motor opens the fingertips.
    Open,
    /// Up, away from the object.
    Retreat,
}

/// What a step does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StepKind {
    /// The arm moves to [`Step::pose`].
    Move {
        /// What for.
        label: Label,
        /// Speed class.
        speed: Speed,
        /// The knob `(finger, face index)` allowed to touch that face.
        touch: Option<(usize, usize)>,
        /// The finger held fixed by the face while the rest turns.
        held: Option<usize>,
    },
    /// The hand's motor turns (the hand driver's job; the arm holds still).
    Motor {
        /// Extension change of every engaged digit, mm.
        delta_mm: f64,
    },
}

/// One step of a motion plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// Index of the procedure instruction this step belongs to (0-based).
    pub instruction: Option<usize>,
    /// The grasp step it belongs to.
    pub grasp: Option<GraspStep>,
    /// What it does.
    pub kind: StepKind,
    /// The arm's pose after it (table frame).
    pub pose: PoseMm,
    /// The hand's configuration after it.
    pub hand: HandConfig,
    /// The finger pressed after it.
    pub pressed: Option<usize>,
    /// Modelled duration, seconds (motor turns at the time model's `motor_mm_s`).
    pub duration_s: f64,
}

/// A motion plan: steps from a start pose and hand configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionPlan {
    /// Where the arm starts.
    pub start: PoseMm,
    /// The hand's configuration at the start.
    pub start_hand: HandConfig,
    /// The steps.
    pub steps: Vec<Step>,
    /// Sum of the steps' durations, seconds.
    pub duration_s: f64,
}

impl MotionPlan {
    /// The arm's pose at the end.
    pub fn end_pose(&self) -> PoseMm {
        self.steps.last().map_or(self.start, |s| s.pose)
    }

    /// The hand's configuration at the end.
    pub fn end_hand(&self) -> &HandConfig {
        self.steps.last().map_or(&self.start_hand, |s| &s.hand)
    }

    /// Steps `first..=last` as a plan of their own, starting where step `first - 1` left
    /// the arm and the hand (or where this plan starts). `first` may be `last + 1`: an
    /// empty plan at that point.
    pub fn slice(&self, first: usize, last: usize) -> MotionPlan {
        let before = first.checked_sub(1).map(|i| &self.steps[i]);
        let steps = self.steps[first..=last].to_vec();
        MotionPlan {
            start: before.map_or(self.start, |s| s.pose),
            start_hand: before.map_or_else(|| self.start_hand.clone(), |s| s.hand.clone()),
            duration_s: steps.iter().map(|s| s.duration_s).sum(),
            steps,
        }
    }

    /// Modelled duration of the arm's moves alone (motor turns left out), seconds.
    pub fn arm_duration_s(&self) -> f64 {
        self.steps
            .iter()
            .filter(|s| matches!(s.kind, StepKind::Move { .. }))
            .map(|s| s.duration_s)
            .sum()
    }
}

/// Why a plan cannot be made; nothing has moved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// The procedure itself is impossible for the hand.
    #[error("the procedure is not valid for the hand: {0}")]
    Procedure(String),
    /// The cell's configuration does not fit the hand.
    #[error("{0}")]
    Config(String),
    /// No face can take the press.
    #[error("instruction {instruction} (press finger {finger}): no usable face: {}", reasons.join("; "))]
    PressImpossible {
        /// 1-based index of the press instruction.
        instruction: usize,
        /// The finger.
        finger: usize,
        /// One `face: reason` per face tried.
        reasons: Vec<String>,
    },
    /// A move outside a press episode is impossible (a motor turn, a grasp move).
    #[error("{what}: {reason}")]
    Blocked {
        /// Which move.
        what: String,
        /// Why.
        reason: String,
    },
}

/// The planner's running state.
#[derive(Debug, Clone)]
pub(crate) struct State {
    pub pose: PoseMm,
    pub hand: HandConfig,
    pub pressed: Option<usize>,
    /// The face and contact point of the standoff pose the arm is at, if any.
    pub site: Option<(usize, [f64; 2], f64)>,
    /// The object in the hand, if any.
    pub carried: Option<collision::Carried>,
}

/// Where a press happens on a face.
#[derive(Debug, Clone, Copy)]
struct Site {
    p: [f64; 2],
    n: [f64; 2],
    z: f64,
}

impl Site {
    fn at(&self, s: f64, yaw_deg: f64) -> PoseMm {
        PoseMm {
            x_mm: self.p[0] + s * self.n[0],
            y_mm: self.p[1] + s * self.n[1],
            z_mm: self.z,
            yaw_deg,
        }
    }
}

impl<'a> Cell<'a> {
    /// Distance from the face to the hand centre at the standoff pose, mm.
    pub fn standoff_mm(&self) -> f64 {
        (self.arm.hand_extent_mm() + 2.0 * self.arm.min_gap_mm).max(self.arm.hand.knob_mm + self.arm.approach_mm)
    }

    /// Check a move (workspace and collisions) and append it to `out`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn push_move(
        &self,
        st: &mut State,
        out: &mut Vec<Step>,
        to: PoseMm,
        label: Label,
        speed: Speed,
        touch: Option<(usize, usize)>,
        held: Option<usize>,
        instruction: Option<usize>,
        grasp: Option<GraspStep>,
    ) -> Result<(), String> {
        let from = st.pose;
        if (from.x_mm - to.x_mm).abs()
            + (from.y_mm - to.y_mm).abs()
            + (from.z_mm - to.z_mm).abs()
            + (from.yaw_deg - to.yaw_deg).abs()
            < 1e-9
        {
            return Ok(());
        }
        workspace::check_move(self.arm, self.geom, &from, &to).map_err(|e| format!("{label:?} move: {e}"))?;
        collision::check_sweep(
            self.arm,
            self.geom,
            &Sweep {
                from: &from,
                to: &to,
                hand: &st.hand,
                d_to: None,
                held,
                touch,
                carried: st.carried.as_ref(),
            },
        )
        .map_err(|e| format!("{label:?} move: {e}"))?;
        if let Some(j) = held {
            // the held finger keeps its direction in the table frame
            st.hand.theta_deg[j] -= to.yaw_deg - from.yaw_deg;
        }
        st.pose = to;
        out.push(Step {
            instruction,
            grasp,
            kind: StepKind::Move {
                label,
                speed,
                touch,
                held,
            },
            pose: to,
            hand: st.hand.clone(),
            pressed: st.pressed,
            duration_s: motion::duration_s(self.arm, &from, &to, speed),
        });
        Ok(())
    }

    /// A free move to `to`: up to the higher of the two heights, across (around the base
    /// axis when the straight line would pass inside the reach annulus's hole: radially
    /// to the smaller of the two radii, on arcs of at most 30° whose chords stay outside
    /// the hole, radially out), down. The yaw turns on the way across.
    pub(crate) fn push_transit(
        &self,
        st: &mut State,
        out: &mut Vec<Step>,
        to: PoseMm,
        instruction: Option<usize>,
        grasp: Option<GraspStep>,
    ) -> Result<(), String> {
        let from = st.pose;
        let z = from.z_mm.max(to.z_mm);
        let mut way = vec![PoseMm { z_mm: z, ..from }];
        let (a, b) = (
            workspace::to_base(self.geom, &PoseMm { z_mm: z, ..from }),
            workspace::to_base(self.geom, &PoseMm { z_mm: z, ..to }),
        );
        let r_min = self.arm.reach_mm[0];
        if shared::point_segment_distance([0.0, 0.0], [a.x_mm, a.y_mm], [b.x_mm, b.y_mm]) < r_min {
            // the smaller of the two radii (walls stand outside), kept so that every
            // 30° chord stays outside the inner radius
            let r = a
                .x_mm
                .hypot(a.y_mm)
                .min(b.x_mm.hypot(b.y_mm))
                .max(r_min / 15f64.to_radians().cos() + 1.0);
            let (pa, pb) = (a.y_mm.atan2(a.x_mm), b.y_mm.atan2(b.x_mm));
            let dphi = crate::convert::wrap_deg((pb - pa).to_degrees());
            let arcs = (dphi.abs() / 30.0).ceil().max(1.0) as usize;
            let total = arcs + 2;
            for i in 0..=arcs {
                let phi = pa + (dphi * i as f64 / arcs as f64).to_radians();
                let f = (i + 1) as f64 / total as f64;
                let q = PoseMm {
                    x_mm: r * phi.cos(),
                    y_mm: r * phi.sin(),
                    z_mm: z,
                    yaw_deg: a.yaw_deg + f * (b.yaw_deg - a.yaw_deg),
                };
                way.push(workspace::to_table(self.geom, &q));
            }
        }
        way.push(PoseMm { z_mm: z, ..to });
        way.push(to);
        for w in way {
            self.push_move(
                st,
                out,
                w,
                Label::Transit,
                Speed::Travel,
                None,
                None,
                instruction,
                grasp,
            )?;
        }
        Ok(())
    }

    /// Check a motor turn at the current pose and append it.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn push_motor(
        &self,
        st: &mut State,
        out: &mut Vec<Step>,
        delta_mm: f64,
        motor_mm_s: f64,
        touch: Option<(usize, usize)>,
        instruction: Option<usize>,
        grasp: Option<GraspStep>,
    ) -> Result<(), String> {
        let mut d = st.hand.d_mm.clone();
        for (k, x) in d.iter_mut().enumerate() {
            if st.pressed != Some(k) {
                *x += delta_mm;
            }
        }
        collision::check_sweep(
            self.arm,
            self.geom,
            &Sweep {
                from: &st.pose,
                to: &st.pose,
                hand: &st.hand,
                d_to: Some(&d),
                held: None,
                touch,
                carried: st.carried.as_ref(),
            },
        )
        .map_err(|e| format!("motor turn {delta_mm:+.3} mm: {e}"))?;
        st.hand.d_mm = d;
        out.push(Step {
            instruction,
            grasp,
            kind: StepKind::Motor { delta_mm },
            pose: st.pose,
            hand: st.hand.clone(),
            pressed: st.pressed,
            duration_s: delta_mm.abs() / motor_mm_s,
        });
        Ok(())
    }

    /// Plan the arm's motions for an adjustment procedure.
    ///
    /// `motor_mm_s` (the time model's) gives the motor turns their modelled duration.
    /// The plan ends at the last standoff pose (or `start` if nothing is pressed).
    pub fn plan_procedure(
        &self,
        start: &PoseMm,
        hand: &HandConfig,
        procedure: &[Instruction],
        motor_mm_s: f64,
    ) -> Result<MotionPlan, PlanError> {
        shared::simulate(self.hand, hand, procedure, None).map_err(|e| PlanError::Procedure(e.to_string()))?;
        if procedure.iter().any(|i| matches!(i, Instruction::Press { .. })) {
            self.check_hand_fits()?;
        }
        let mut st = State {
            pose: *start,
            hand: hand.clone(),
            pressed: None,
            site: None,
            carried: None,
        };
        let mut out = Vec::new();
        if !procedure.is_empty() {
            self.push_back_off(&mut st, &mut out, Some(0), None)
                .map_err(|reason| PlanError::Blocked {
                    what: "backing a knob off its face".into(),
                    reason,
                })?;
        }
        let mut i = 0;
        while i < procedure.len() {
            match procedure[i] {
                Instruction::Turn { delta_mm } => {
                    self.push_motor(&mut st, &mut out, delta_mm, motor_mm_s, None, Some(i), None)
                        .map_err(|reason| PlanError::Blocked {
                            what: format!("instruction {}", i + 1),
                            reason,
                        })?;
                    i += 1;
                }
                Instruction::Press { finger } => {
                    let end = procedure[i..]
                        .iter()
                        .position(|x| matches!(x, Instruction::Release { .. }))
                        .map_or(procedure.len(), |k| i + k + 1);
                    self.plan_episode(&mut st, &mut out, i, &procedure[i..end], motor_mm_s)
                        .map_err(|reasons| PlanError::PressImpossible {
                            instruction: i + 1,
                            finger,
                            reasons,
                        })?;
                    i = end;
                }
                // simulate() accepted the procedure: rotate/release only occur in episodes
                Instruction::Rotate { .. } | Instruction::Release { .. } => unreachable!("validated procedure"),
            }
        }
        let duration_s = out.iter().map(|s| s.duration_s).sum();
        Ok(MotionPlan {
            start: *start,
            start_hand: hand.clone(),
            steps: out,
            duration_s,
        })
    }

    /// Plan one instruction of a press episode that is under way: finger `j` is held
    /// pressed against a face at `start` (the press pose, or after rotates), and the
    /// instruction is a `rotate` of it or its `release` (then the retreat to the
    /// standoff). The face is found from the pose: the held knob points along `-n` of a
    /// press face at `knob_mm - press_depth_mm` from the centre. Used by the arm actor,
    /// which executes a procedure one instruction at a time from the measured pose.
    pub fn plan_held(
        &self,
        start: &PoseMm,
        hand: &HandConfig,
        j: usize,
        instruction: &Instruction,
        motor_mm_s: f64,
    ) -> Result<MotionPlan, PlanError> {
        let g = &self.arm.hand;
        let press_s = g.knob_mm - g.press_depth_mm;
        let phi = (start.yaw_deg + hand.theta_deg[j]).to_radians();
        let n = [-phi.cos(), -phi.sin()];
        let face = self
            .geom
            .faces
            .iter()
            .enumerate()
            .filter(|(_, f)| f.press)
            .find(|(_, f)| {
                let (a, b) = (f.from_mm, f.to_mm);
                let len = (b[0] - a[0]).hypot(b[1] - a[1]);
                let nf = [-(b[1] - a[1]) / len, (b[0] - a[0]) / len];
                let dist = (start.x_mm - a[0]) * nf[0] + (start.y_mm - a[1]) * nf[1];
                nf[0] * n[0] + nf[1] * n[1] > 0.9999 && (dist - press_s).abs() < 0.5
            })
            .map(|(i, _)| i)
            .ok_or_else(|| PlanError::Blocked {
                what: format!("{instruction:?}"),
                reason: format!("finger {j}'s knob is not held against a press face at {start:?}"),
            })?;
        let site = Site {
            p: [start.x_mm - press_s * n[0], start.y_mm - press_s * n[1]],
            n,
            z: start.z_mm,
        };
        let mut st = State {
            pose: *start,
            hand: hand.clone(),
            pressed: Some(j),
            site: None,
            carried: None,
        };
        let mut out = Vec::new();
        let touch = Some((j, face));
        let blocked = |reason: String| PlanError::Blocked {
            what: format!("{instruction:?}"),
            reason,
        };
        match *instruction {
            Instruction::Rotate { finger, to_deg } if finger == j => {
                let yaw = start.yaw_deg - (to_deg - hand.theta_deg[j]);
                self.push_move(
                    &mut st,
                    &mut out,
                    site.at(press_s, yaw),
                    Label::Rotate,
                    Speed::Rotate,
                    touch,
                    Some(j),
                    Some(0),
                    None,
                )
                .map_err(blocked)?;
                st.hand.theta_deg[j] = to_deg;
                if let Some(last) = out.last_mut() {
                    last.hand.theta_deg[j] = to_deg;
                }
            }
            Instruction::Turn { delta_mm } => {
                self.push_motor(&mut st, &mut out, delta_mm, motor_mm_s, touch, Some(0), None)
                    .map_err(blocked)?;
            }
            Instruction::Release { finger } if finger == j => {
                st.pressed = None;
                let yaw = start.yaw_deg;
                let approach = g.knob_mm + self.arm.approach_mm;
                self.push_move(
                    &mut st,
                    &mut out,
                    site.at(approach, yaw),
                    Label::Release,
                    Speed::Press,
                    touch,
                    None,
                    Some(0),
                    None,
                )
                .map_err(&blocked)?;
                self.push_move(
                    &mut st,
                    &mut out,
                    site.at(self.standoff_mm(), yaw),
                    Label::Retreat,
                    Speed::Travel,
                    None,
                    None,
                    Some(0),
                    None,
                )
                .map_err(blocked)?;
            }
            other => {
                return Err(PlanError::Procedure(format!("{other:?} while finger {j} is held")));
            }
        }
        let duration_s = out.iter().map(|s| s.duration_s).sum();
        Ok(MotionPlan {
            start: *start,
            start_hand: hand.clone(),
            steps: out,
            duration_s,
        })
    }

    fn check_hand_fits(&self) -> Result<(), PlanError> {
        let g = &self.arm.hand;
        if self.hand.gamma_deg() < g.wedge_deg - 1e-9 {
            return Err(PlanError::Config(format!(
                "the hand's gamma_deg = {} is smaller than arm.hand.wedge_deg = {}: neighbouring modules would overlap",
                self.hand.gamma_deg(),
                g.wedge_deg
            )));
        }
        let d_hi = self.hand.all_limits().iter().map(|l| l.hi_mm).fold(0.0, f64::max);
        if d_hi + g.fingertip_radius_mm > g.module_length_mm + 1e-9 {
            return Err(PlanError::Config(format!(
                "a fingertip at its largest extension {d_hi} mm (+ radius {}) reaches beyond arm.hand.module_length_mm = {}",
                g.fingertip_radius_mm, g.module_length_mm
            )));
        }
        Ok(())
    }

    /// Faces to try for a press from `pose`: the configured one, or every usable face
    /// nearest first.
    fn candidate_faces(&self, pose: &PoseMm) -> Vec<usize> {
        let g = self.geom;
        if !g.press_face.is_empty() {
            return g
                .faces
                .iter()
                .position(|f| f.name == g.press_face)
                .into_iter()
                .collect();
        }
        let c = [pose.x_mm, pose.y_mm];
        let mut v: Vec<(f64, usize)> = g
            .faces
            .iter()
            .enumerate()
            .filter(|(_, f)| f.press)
            .map(|(i, f)| (shared::point_segment_distance(c, f.from_mm, f.to_mm), i))
            .collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        v.into_iter().map(|(_, i)| i).collect()
    }

    /// Face `face`'s unit tangent (from `from_mm` to `to_mm`), free-side normal and length.
    fn face_frame(&self, face: usize) -> ([f64; 2], [f64; 2], f64) {
        let f = &self.geom.faces[face];
        let (a, b) = (f.from_mm, f.to_mm);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let t = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
        (t, [-t[1], t[0]], len)
    }

    /// With nothing held, back the knob nearest a press face straight off it when it is
    /// closer than `approach_mm` (see the module doc). A knob meets a face squarely when
    /// its axis `u` is along the inward normal (`-u·n > 0.9999`) and meets the face inside
    /// its segment, the knob within the face's heights; its tip's gap is then `c·n / (-u·n) - knob_mm`
    /// (negative: pushed in), with `c·n` the centre's distance from the face's line. The
    /// centre moves by `(knob_mm + approach_mm - c·n) n`, yaw and height kept.
    pub(crate) fn push_back_off(
        &self,
        st: &mut State,
        out: &mut Vec<Step>,
        instruction: Option<usize>,
        grasp: Option<GraspStep>,
    ) -> Result<(), String> {
        if st.pressed.is_some() {
            return Ok(());
        }
        let g = &self.arm.hand;
        let c = [st.pose.x_mm, st.pose.y_mm];
        let mut nearest: Option<(f64, usize, usize, [f64; 2], f64)> = None; // (gap, digit, face, n, c·n)
        for (fi, f) in self.geom.faces.iter().enumerate() {
            let kz = [st.pose.z_mm - g.knob_radius_mm, st.pose.z_mm + g.knob_radius_mm];
            if !f.press || kz[0] < f.z_mm[0] || kz[1] > f.z_mm[1] {
                continue; // a knob meets a press face only within its heights
            }
            let (t, n, len) = self.face_frame(fi);
            let dist_c = (c[0] - f.from_mm[0]) * n[0] + (c[1] - f.from_mm[1]) * n[1];
            for (k, th) in st.hand.theta_deg.iter().enumerate() {
                let a = (st.pose.yaw_deg + th).to_radians();
                let u = [a.cos(), a.sin()];
                let along = -(u[0] * n[0] + u[1] * n[1]);
                if along < 0.9999 || dist_c <= 0.0 {
                    continue;
                }
                let hit = [c[0] + u[0] * dist_c / along, c[1] + u[1] * dist_c / along];
                let s = (hit[0] - f.from_mm[0]) * t[0] + (hit[1] - f.from_mm[1]) * t[1];
                if !(0.0..=len).contains(&s) {
                    continue;
                }
                let gap = dist_c / along - g.knob_mm;
                if gap < self.arm.approach_mm - 1e-6 && nearest.is_none_or(|x| gap < x.0) {
                    nearest = Some((gap, k, fi, n, dist_c));
                }
            }
        }
        let Some((_, k, fi, n, dist_c)) = nearest else {
            return Ok(());
        };
        let out_by = g.knob_mm + self.arm.approach_mm - dist_c;
        let to = PoseMm {
            x_mm: st.pose.x_mm + out_by * n[0],
            y_mm: st.pose.y_mm + out_by * n[1],
            ..st.pose
        };
        self.push_move(
            st,
            out,
            to,
            Label::BackOff,
            Speed::Press,
            Some((k, fi)),
            None,
            instruction,
            grasp,
        )
    }

    fn site(&self, face: usize, pose: &PoseMm) -> Result<Site, String> {
        let f = &self.geom.faces[face];
        let g = &self.arm.hand;
        let a = f.from_mm;
        let (t, n, len) = self.face_frame(face);
        let margin = (self.arm.hand_extent_mm() + self.arm.min_gap_mm).min(len / 2.0);
        let s = ((pose.x_mm - a[0]) * t[0] + (pose.y_mm - a[1]) * t[1]).clamp(margin, len - margin);
        let p = [a[0] + s * t[0], a[1] + s * t[1]];
        let h = g.module_height_mm / 2.0;
        let lo = (f.z_mm[0] + g.knob_radius_mm)
            .max(self.geom.table_height_mm + h + g.fingertip_length_mm + self.arm.min_gap_mm)
            .max(self.arm.z_mm[0]);
        let hi = (f.z_mm[1] - g.knob_radius_mm).min(self.arm.z_mm[1]);
        if lo > hi + 1e-9 {
            return Err(format!(
                "no press height: the knob must be in [{lo:.1}, {hi:.1}] mm (face z_mm {:?}, fingertips clear of the table, arm.z_mm)",
                f.z_mm
            ));
        }
        Ok(Site { p, n, z: lo })
    }

    fn plan_episode(
        &self,
        st: &mut State,
        out: &mut Vec<Step>,
        first: usize,
        episode: &[Instruction],
        motor_mm_s: f64,
    ) -> Result<(), Vec<String>> {
        let Instruction::Press { finger: j } = episode[0] else {
            unreachable!("an episode starts with a press")
        };
        // yaw offsets of the rotates, relative to the press yaw
        let mut offsets = vec![0.0];
        let mut theta = st.hand.theta_deg[j];
        for ins in episode {
            if let Instruction::Rotate { to_deg, .. } = *ins {
                let last = *offsets.last().unwrap_or(&0.0);
                offsets.push(last - (to_deg - theta));
                theta = to_deg;
            }
        }
        let mut reasons = Vec::new();
        for face in self.candidate_faces(&st.pose) {
            let name = &self.geom.faces[face].name;
            let mut trial_state = st.clone();
            let mut trial = Vec::new();
            match self.try_episode(
                &mut trial_state,
                &mut trial,
                face,
                j,
                first,
                episode,
                &offsets,
                motor_mm_s,
            ) {
                Ok(()) => {
                    *st = trial_state;
                    out.extend(trial);
                    return Ok(());
                }
                Err(e) => reasons.push(format!("{name}: {e}")),
            }
        }
        if reasons.is_empty() {
            reasons.push("the cell has no face with press = true".into());
        }
        Err(reasons)
    }

    #[allow(clippy::too_many_arguments)]
    fn try_episode(
        &self,
        st: &mut State,
        out: &mut Vec<Step>,
        face: usize,
        j: usize,
        first: usize,
        episode: &[Instruction],
        offsets: &[f64],
        motor_mm_s: f64,
    ) -> Result<(), String> {
        let site = self.site(face, &st.pose)?;
        let phi = (-site.n[1]).atan2(-site.n[0]).to_degrees();
        let psi0 = phi - st.hand.theta_deg[j];
        let base_yaw = self.geom.base.yaw_deg;
        let [ylo, yhi] = self.arm.yaw_deg;
        let (omin, omax) = offsets.iter().fold((0.0f64, 0.0f64), |(a, b), &o| (a.min(o), b.max(o)));
        // psi = psi0 + 360 k with every psi + offset - base_yaw inside [ylo, yhi]
        let kmin = ((ylo + base_yaw - omin - psi0) / 360.0).ceil() as i64;
        let kmax = ((yhi + base_yaw - omax - psi0) / 360.0).floor() as i64;
        if kmin > kmax {
            return Err(format!(
                "the wrist cannot present finger {j} and turn through {:.1}° within arm.yaw_deg {:?}",
                omax - omin,
                self.arm.yaw_deg
            ));
        }
        let k = ((st.pose.yaw_deg - psi0) / 360.0)
            .round()
            .clamp(kmin as f64, kmax as f64);
        let psi = psi0 + 360.0 * k;
        let g = &self.arm.hand;
        let standoff = self.standoff_mm();
        let touch = Some((j, face));
        let same_site = st.site.is_some_and(|(f, p, z)| {
            f == face && (p[0] - site.p[0]).abs() < 1e-6 && (p[1] - site.p[1]).abs() < 1e-6 && (z - site.z).abs() < 1e-6
        });
        let lead = if same_site { Label::Turn } else { Label::Transit };
        let ins = Some(first);
        #[allow(clippy::too_many_arguments)]
        let mv = |st: &mut State,
                  out: &mut Vec<Step>,
                  s: f64,
                  yaw: f64,
                  label: Label,
                  speed: Speed,
                  touch: Option<(usize, usize)>,
                  held: Option<usize>,
                  ins: Option<usize>| {
            self.push_move(st, out, site.at(s, yaw), label, speed, touch, held, ins, None)
        };
        if lead == Label::Transit {
            self.push_transit(st, out, site.at(standoff, psi), ins, None)?;
        } else {
            mv(st, out, standoff, psi, lead, Speed::Travel, None, None, ins)?;
        }
        mv(
            st,
            out,
            g.knob_mm + self.arm.approach_mm,
            psi,
            Label::Approach,
            Speed::Travel,
            None,
            None,
            ins,
        )?;
        mv(st, out, g.knob_mm, psi, Label::Contact, Speed::Press, touch, None, ins)?;
        let press_s = g.knob_mm - g.press_depth_mm;
        mv(st, out, press_s, psi, Label::Press, Speed::Press, touch, None, ins)?;
        st.pressed = Some(j);
        if let Some(last) = out.last_mut() {
            last.pressed = Some(j);
        }
        let mut yaw = psi;
        for (k, ins) in episode.iter().enumerate().skip(1) {
            let idx = Some(first + k);
            match *ins {
                Instruction::Rotate { to_deg, .. } => {
                    yaw -= to_deg - st.hand.theta_deg[j];
                    mv(st, out, press_s, yaw, Label::Rotate, Speed::Rotate, touch, Some(j), idx)?;
                    st.hand.theta_deg[j] = to_deg; // exact, not accumulated rounding
                    if let Some(last) = out.last_mut() {
                        last.hand.theta_deg[j] = to_deg;
                    }
                }
                Instruction::Turn { delta_mm } => self.push_motor(st, out, delta_mm, motor_mm_s, touch, idx, None)?,
                Instruction::Release { .. } => {
                    st.pressed = None;
                    mv(
                        st,
                        out,
                        g.knob_mm + self.arm.approach_mm,
                        yaw,
                        Label::Release,
                        Speed::Press,
                        touch,
                        None,
                        idx,
                    )?;
                    mv(st, out, standoff, yaw, Label::Retreat, Speed::Travel, None, None, idx)?;
                }
                Instruction::Press { .. } => unreachable!("validated procedure"),
            }
        }
        st.site = Some((face, site.p, site.z));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Instruction::*;

    pub(crate) fn hand3() -> HandSpec {
        HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap()
    }

    #[test]
    fn an_episode_one_instruction_at_a_time_ends_where_the_whole_plan_does() {
        let (geom, arm, hand) = (CellGeometry::default(), ArmSection::default(), hand3());
        let cell = Cell {
            geom: &geom,
            arm: &arm,
            hand: &hand,
        };
        let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
        let rotate = Rotate {
            finger: 2,
            to_deg: 200.0,
        };
        let whole = cell
            .plan_procedure(
                &geom.photo_pose,
                &q,
                &[Press { finger: 2 }, rotate, Release { finger: 2 }],
                10.0,
            )
            .unwrap();
        let press = cell
            .plan_procedure(&geom.photo_pose, &q, &[Press { finger: 2 }], 10.0)
            .unwrap();
        let rot = cell
            .plan_held(&press.end_pose(), press.end_hand(), 2, &rotate, 10.0)
            .unwrap();
        assert_eq!(rot.end_hand().theta_deg, vec![0.0, 120.0, 200.0]);
        let rel = cell
            .plan_held(&rot.end_pose(), rot.end_hand(), 2, &Release { finger: 2 }, 10.0)
            .unwrap();
        let (a, b) = (rel.end_pose(), whole.end_pose());
        assert!(
            (a.x_mm - b.x_mm).abs() + (a.y_mm - b.y_mm).abs() + (a.yaw_deg - b.yaw_deg).abs() < 1e-6,
            "{a:?} {b:?}"
        );
        assert_eq!(rel.steps.last().unwrap().pressed, None);
        // not held against a face: refused, naming the finger
        let e = cell.plan_held(&geom.photo_pose, &q, 2, &rotate, 10.0).unwrap_err();
        assert!(e.to_string().contains("finger 2"), "{e}");
    }

    #[test]
    fn a_press_rotate_release_episode_on_the_default_cell() {
        let (geom, arm, hand) = (CellGeometry::default(), ArmSection::default(), hand3());
        let cell = Cell {
            geom: &geom,
            arm: &arm,
            hand: &hand,
        };
        let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
        let proc = [
            Press { finger: 2 },
            Rotate {
                finger: 2,
                to_deg: 200.0,
            },
            Turn { delta_mm: -10.0 },
            Release { finger: 2 },
            Press { finger: 1 },
            Rotate {
                finger: 1,
                to_deg: 100.0,
            },
            Release { finger: 1 },
        ];
        let plan = cell.plan_procedure(&geom.photo_pose, &q, &proc, 10.0).unwrap();
        let labels: Vec<String> = plan
            .steps
            .iter()
            .map(|s| match &s.kind {
                StepKind::Move { label, .. } => format!("{label:?}"),
                StepKind::Motor { .. } => "Motor".into(),
            })
            .collect();
        assert_eq!(
            labels.join(" "),
            "Transit Transit Contact Press Rotate Motor Release Turn Contact Press Rotate Release"
        );
        // (across at the photo height, then down; with the default geometry the approach pose already clears the whole hand's
        // disc, so approach and retreat are the same pose and those moves vanish)
        assert_eq!(cell.standoff_mm(), arm.hand.knob_mm + arm.approach_mm);
        assert_eq!(plan.end_hand().theta_deg, vec![0.0, 100.0, 200.0]);
        assert_eq!(plan.end_hand().d_mm, vec![70.0, 60.0, 90.0]);
        // a slice starts where the step before left the arm and the hand
        let n = plan.steps.len();
        assert_eq!(plan.slice(0, n - 1), plan);
        let tail = plan.slice(5, n - 1);
        assert_eq!(
            (tail.start, &tail.start_hand),
            (plan.steps[4].pose, &plan.steps[4].hand)
        );
        assert_eq!(tail.steps, plan.steps[5..]);
        let sum: f64 = plan.steps[5..].iter().map(|s| s.duration_s).sum();
        assert!((tail.duration_s - sum).abs() < 1e-12);
        let empty = plan.slice(n, n - 1);
        assert!(empty.steps.is_empty() && empty.start == plan.end_pose());
        // the nearest usable face of the photo pose (500, 0) is the base's east side
        let press = &plan.steps[3];
        assert!((press.pose.x_mm - (120.0 + 146.0)).abs() < 1e-9, "{:?}", press.pose);
    }
}
