//! Where an arm pose lies on a motion plan, and the hand's state there: how the arm
//! actor reconciles an instruction that was interrupted (a crash, an e-stop) from the
//! pose the controller reports, and where a grasp phase sent again goes on from.
//!
//! # The path of a plan
//! A plan starts at `start` and its moves go, each in a straight line, from the pose
//! after the step before to the step's pose, with the height and the yaw interpolated
//! linearly and synchronised (`PROTOCOL.md`): a pose of move `i` is
//! `a + t (b − a)`, `t ∈ [0, 1]`, in the four coordinates `(x, y, z, yaw)`, with `a` and
//! `b` the poses before and after it. A controller halted by `stop` ends its move at such
//! a pose (the straight line is the move's whole path, whatever its speed profile).
//!
//! [`locate`] takes the latest place along the path within `tol` in every coordinate:
//! after step `i` (its pose), inside move `i` at a fraction `t` (the least-squares
//! `t = (p − a)·(b − a) / |b − a|²`, then every coordinate checked), or at the start.
//! A path may pass the same pose twice: a whole episode's release retraces its contact
//! move when no rotate turned the wrist between, and a press that starts by backing a
//! knob off its face comes back along the same line. The state at such a pose is the same
//! either way (nothing pressed, the same angles), only the move reported may be the later
//! one; the arm actor locates one instruction's plan at a time, where a press cannot
//! retrace a release.
//!
//! # The hand inside a move
//! An arm move changes no extension. It changes an angle only while a knob is held (a
//! rotate: the body turns about the held finger, whose angle relative to the body
//! changes by minus the wrist's turn), linearly in `t` as the yaw does, so the angles are
//! interpolated between the states before and after the move. Which finger is pressed
//! changes inside the press move (the knob reaches the press depth at its end) and the
//! release move (the knob leaves it at its start); there it is decided by the geometry
//! at the pose, as the hand decides it: the finger is pressed when its knob is pushed
//! into a press face by `press_depth_mm` (within [`DEPTH_TOL_MM`]).

use crate::plan::{Cell, MotionPlan, StepKind};
use crate::validate::{DEPTH_TOL_MM, knob_depths};
use shared::{HandConfig, PoseMm};

/// Where on a plan's path a pose is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Place {
    /// At the plan's start: nothing moved.
    Start,
    /// At the pose after step `.0` (0-based).
    After(usize),
    /// Inside move `step` (0-based), a fraction `fraction` of the way (`0 < t < 1`).
    Inside {
        /// The move.
        step: usize,
        /// How far along it.
        fraction: f64,
    },
}

/// A pose located on a plan, with the hand's state there.
#[derive(Debug, Clone, PartialEq)]
pub struct Located {
    /// Where.
    pub place: Place,
    /// The hand's configuration there.
    pub hand: HandConfig,
    /// The finger pressed there.
    pub pressed: Option<usize>,
}

impl Located {
    /// Whether the whole plan has been carried out.
    pub fn is_end(&self, plan: &MotionPlan) -> bool {
        match self.place {
            Place::After(i) => i + 1 == plan.steps.len(),
            Place::Start => plan.steps.is_empty(),
            Place::Inside { .. } => false,
        }
    }

    /// The index of the first step still to be carried out from here (the one the arm
    /// is inside, or the one after the step it is at).
    pub fn next_step(&self) -> usize {
        match self.place {
            Place::Start => 0,
            Place::After(i) => i + 1,
            Place::Inside { step, .. } => step,
        }
    }
}

/// The pose a fraction `t` of the way along the straight move from `a` to `b`, height and
/// yaw interpolated with the position (the protocol's moves).
pub fn lerp(a: &PoseMm, b: &PoseMm, t: f64) -> PoseMm {
    PoseMm {
        x_mm: a.x_mm + t * (b.x_mm - a.x_mm),
        y_mm: a.y_mm + t * (b.y_mm - a.y_mm),
        z_mm: a.z_mm + t * (b.z_mm - a.z_mm),
        yaw_deg: a.yaw_deg + t * (b.yaw_deg - a.yaw_deg),
    }
}

fn coords(p: &PoseMm) -> [f64; 4] {
    [p.x_mm, p.y_mm, p.z_mm, p.yaw_deg]
}

fn close(a: &PoseMm, b: &PoseMm, tol: f64) -> bool {
    coords(a).iter().zip(coords(b)).all(|(x, y)| (x - y).abs() < tol)
}

/// The fraction `t ∈ (0, 1)` at which `p` lies on the straight move from `a` to `b`
/// (every coordinate within `tol` of `a + t (b − a)`), if it does. Its end points are
/// not inside: a pose within `tol` of `a` or `b` is at that pose.
pub fn on_move(a: &PoseMm, b: &PoseMm, p: &PoseMm, tol: f64) -> Option<f64> {
    let (a, b, p) = (coords(a), coords(b), coords(p));
    let d: Vec<f64> = (0..4).map(|k| b[k] - a[k]).collect();
    let len2: f64 = d.iter().map(|x| x * x).sum();
    if len2 < 1e-18 {
        return None;
    }
    let t = (0..4).map(|k| (p[k] - a[k]) * d[k]).sum::<f64>() / len2;
    let on = (0..4).all(|k| (a[k] + t * d[k] - p[k]).abs() < tol);
    let at_end = (0..4).all(|k| (p[k] - a[k]).abs() < tol) || (0..4).all(|k| (p[k] - b[k]).abs() < tol);
    (on && !at_end && t > 0.0 && t < 1.0).then_some(t)
}

/// Locate `pose` on `plan` (see the module doc); `pressed_before` is the finger pressed
/// at its start. `None` when the pose is on no step and no move of the plan.
pub fn locate(
    cell: &Cell<'_>,
    plan: &MotionPlan,
    pressed_before: Option<usize>,
    pose: &PoseMm,
    tol: f64,
) -> Option<Located> {
    let state = |i: Option<usize>| match i {
        None => (&plan.start_hand, pressed_before),
        Some(i) => (&plan.steps[i].hand, plan.steps[i].pressed),
    };
    let pose_after = |i: Option<usize>| i.map_or(plan.start, |i| plan.steps[i].pose);
    for i in (0..plan.steps.len()).rev() {
        if close(&pose_after(Some(i)), pose, tol) {
            let (hand, pressed) = state(Some(i));
            return Some(Located {
                place: Place::After(i),
                hand: hand.clone(),
                pressed,
            });
        }
        if !matches!(plan.steps[i].kind, StepKind::Move { .. }) {
            continue;
        }
        let before = i.checked_sub(1);
        let Some(t) = on_move(&pose_after(before), &plan.steps[i].pose, pose, tol) else {
            continue;
        };
        let ((h0, p0), (h1, p1)) = (state(before), state(Some(i)));
        let theta: Vec<f64> = h0
            .theta_deg
            .iter()
            .zip(&h1.theta_deg)
            .map(|(a, b)| a + t * (b - a))
            .collect();
        let pressed = if p0 == p1 {
            p0
        } else {
            let j = p0.or(p1)?;
            let depth = cell.arm.hand.press_depth_mm;
            knob_depths(cell, pose, &theta)
                .iter()
                .any(|&(k, _, d)| k == j && d >= depth - DEPTH_TOL_MM)
                .then_some(j)
        };
        return Some(Located {
            place: Place::Inside { step: i, fraction: t },
            hand: HandConfig::new(theta, h0.d_mm.clone()),
            pressed,
        });
    }
    close(&plan.start, pose, tol).then(|| Located {
        place: Place::Start,
        hand: plan.start_hand.clone(),
        pressed: pressed_before,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::{ArmSection, CellGeometry, HandSpec, Instruction};

    fn pose(x: f64, y: f64, z: f64, yaw: f64) -> PoseMm {
        PoseMm {
            x_mm: x,
            y_mm: y,
            z_mm: z,
            yaw_deg: yaw,
        }
    }

    #[test]
    fn a_pose_on_a_move_has_its_fraction_and_the_ends_are_not_inside() {
        let (a, b) = (pose(0.0, 0.0, 100.0, 0.0), pose(100.0, 0.0, 50.0, 90.0));
        let t = on_move(&a, &b, &pose(25.0, 0.0, 87.5, 22.5), 0.05).unwrap();
        assert!((t - 0.25).abs() < 1e-12, "{t}");
        assert_eq!(on_move(&a, &b, &a, 0.05), None);
        assert_eq!(on_move(&a, &b, &b, 0.05), None);
        assert_eq!(
            on_move(&a, &b, &pose(25.0, 0.0, 87.5, 30.0), 0.05),
            None,
            "yaw off the line"
        );
        assert_eq!(on_move(&a, &b, &pose(25.0, 1.0, 87.5, 22.5), 0.05), None, "beside it");
        assert_eq!(on_move(&a, &b, &pose(125.0, 0.0, 37.5, 112.5), 0.05), None, "beyond it");
        // a rotate: the centre fixed, the yaw alone gives the fraction
        let (r0, r1) = (pose(10.0, 20.0, 80.0, 60.0), pose(10.0, 20.0, 80.0, 20.0));
        let t = on_move(&r0, &r1, &pose(10.0, 20.0, 80.0, 50.0), 0.05).unwrap();
        assert!((t - 0.25).abs() < 1e-12, "{t}");
    }

    /// Every step's pose and points inside every move of a press, rotate and release,
    /// located: the hand's state there is the plan's after each step, and inside a move
    /// the angles lie between the states around it and the pressed finger is the one
    /// whose knob the face pushes in by the press depth.
    #[test]
    fn the_hand_inside_each_move_of_an_episode() {
        let (geom, arm) = (CellGeometry::default(), ArmSection::default());
        let hand = HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap();
        let cell = Cell {
            geom: &geom,
            arm: &arm,
            hand: &hand,
        };
        let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
        let procedure = [
            Instruction::Press { finger: 2 },
            Instruction::Rotate {
                finger: 2,
                to_deg: 200.0,
            },
            Instruction::Release { finger: 2 },
        ];
        let plan = cell.plan_procedure(&geom.photo_pose, &q, &procedure, 10.0).unwrap();
        let tol = 0.05;
        assert_eq!(
            locate(&cell, &plan, None, &plan.start, tol).unwrap().place,
            Place::Start
        );
        let mut labels = Vec::new();
        for (i, s) in plan.steps.iter().enumerate() {
            let l = locate(&cell, &plan, None, &s.pose, tol).unwrap();
            assert_eq!((l.place, &l.hand, l.pressed), (Place::After(i), &s.hand, s.pressed));
            let StepKind::Move { label, .. } = s.kind else { continue };
            labels.push(label);
            let a = if i == 0 { plan.start } else { plan.steps[i - 1].pose };
            let (h0, p0) = if i == 0 {
                (&plan.start_hand, None)
            } else {
                (&plan.steps[i - 1].hand, plan.steps[i - 1].pressed)
            };
            for t in [0.1, 0.5, 0.9] {
                let p = lerp(&a, &s.pose, t);
                let l = locate(&cell, &plan, None, &p, tol).unwrap();
                let Place::Inside { step, fraction } = l.place else {
                    panic!("{label:?} at {t}: {:?}", l.place)
                };
                assert_eq!(step, i);
                assert!((fraction - t).abs() < 1e-9);
                assert_eq!(l.hand.d_mm, s.hand.d_mm, "no arm move changes an extension");
                let th = h0.theta_deg[2] + t * (s.hand.theta_deg[2] - h0.theta_deg[2]);
                assert!((l.hand.theta_deg[2] - th).abs() < 1e-9, "{label:?}");
                let expect = match label {
                    // the knob is pushed in by the press depth only at the press's end
                    crate::plan::Label::Press => None,
                    // it leaves the press depth as soon as the release begins
                    crate::plan::Label::Release => None,
                    _ => p0,
                };
                assert_eq!(l.pressed, expect, "{label:?} at {t}");
            }
        }
        use crate::plan::Label::*;
        // (the approach and retreat moves are empty on this cell: its standoff is the approach pose)
        for want in [Contact, Press, Rotate, Release] {
            assert!(labels.contains(&want), "{want:?} in {labels:?}");
        }
        // off the path
        let off = pose(
            plan.start.x_mm + 3.0,
            plan.start.y_mm,
            plan.start.z_mm,
            plan.start.yaw_deg,
        );
        assert_eq!(locate(&cell, &plan, None, &off, tol), None);
    }
}
