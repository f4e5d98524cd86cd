//! The independent validator of motion plans.
//!
//! It shares no code with the planner or with [`crate::collision`] on purpose (as
//! `shared::simulate` does for the planners): the footprint is built again here from
//! [`shared::HandGeometry`] as circles and quadrilaterals in plain `f64`, every move is
//! *sampled* (at most 0.5 mm of travel of any point of the hand between samples) instead
//! of swept, and distances are computed by hand-written point/segment geometry, not
//! parry. It checks, for every step of a plan:
//!
//! * every sampled pose inside the workspace (reach annulus, heights, wrist yaw);
//! * no part closer than `min_gap - 0.5 mm` (the sampling's allowance) to a face whose
//!   height range overlaps the part's, except the knob of the finger being pressed in the
//!   current episode against a press face, which may be pushed in by no more than the
//!   press depth, and the knobs square at a face when a back-off move starts, which
//!   may stay near it as long as the move goes straight off that face and pushes none of
//!   them in deeper;
//! * the knobs pushed in by at least the press depth (the fingers disengaged) are exactly
//!   the finger pressed at that point of the procedure; at a press, finger `j`'s axis is
//!   along the face's inward normal and its knob's axis meets the face inside the segment;
//! * during a rotate the centre stays put and the held knob stays pushed in at every
//!   sample, and the angles after it are those of the procedure;
//! * the hand's configuration after each instruction's last step equals
//!   `shared::simulate`'s.
//!
//! Steps of the grasp (no instruction) get the workspace and face-clearance checks; the
//! object itself is not known here.

use crate::plan::{Cell, Label, MotionPlan, StepKind};
use shared::{HandConfig, Instruction, PoseMm};

/// Sampling allowance on clearances, mm.
pub const SAMPLE_TOL_MM: f64 = 0.5;
/// Allowance on the press depth and on contact, mm.
pub const DEPTH_TOL_MM: f64 = 0.05;

/// Where and why a plan is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("step {step}: {what}")]
pub struct Violation {
    /// 1-based index of the step (0: the plan as a whole).
    pub step: usize,
    /// What is wrong.
    pub what: String,
}

#[derive(Debug, Clone, Copy)]
enum Prim {
    Circle([f64; 2], f64),
    Quad([[f64; 2]; 4]),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Body,
    Module,
    Knob,
    Tip,
}

fn rot(a_deg: f64, v: [f64; 2]) -> [f64; 2] {
    let (s, c) = a_deg.to_radians().sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}

fn psd(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0);
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

fn ssd(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> f64 {
    if orient(a, b, c) * orient(a, b, d) < 0.0 && orient(c, d, a) * orient(c, d, b) < 0.0 {
        return 0.0;
    }
    psd(a, c, d).min(psd(b, c, d)).min(psd(c, a, b)).min(psd(d, a, b))
}

/// Distance between a primitive and a segment (0 when they overlap).
fn prim_distance(p: &Prim, a: [f64; 2], b: [f64; 2]) -> f64 {
    match *p {
        Prim::Circle(c, r) => psd(c, a, b) - r,
        Prim::Quad(q) => {
            let inside = |x: [f64; 2]| (0..4).all(|i| orient(q[i], q[(i + 1) % 4], x) >= 0.0);
            if inside(a) || inside(b) {
                return 0.0;
            }
            (0..4)
                .map(|i| ssd(q[i], q[(i + 1) % 4], a, b))
                .fold(f64::INFINITY, f64::min)
        }
    }
}

/// The footprint at a pose: `(kind, digit, primitive)`; the digits' angles given in the
/// table frame.
fn footprint(cell: &Cell<'_>, centre: [f64; 2], dir_deg: &[f64], d_mm: &[f64]) -> Vec<(Kind, usize, Prim)> {
    let g = &cell.arm.hand;
    let mut v = vec![(Kind::Body, 0, Prim::Circle(centre, g.body_radius_mm))];
    for (k, &a) in dir_deg.iter().enumerate() {
        let w = g.module_width_mm / 2.0;
        let corners = [
            [g.body_radius_mm, -w],
            [g.module_length_mm, -w],
            [g.module_length_mm, w],
            [g.body_radius_mm, w],
        ]
        .map(|p| add(centre, rot(a, p)));
        v.push((Kind::Module, k, Prim::Quad(corners)));
        v.push((
            Kind::Knob,
            k,
            Prim::Circle(
                add(centre, rot(a, [g.knob_mm - g.knob_radius_mm, 0.0])),
                g.knob_radius_mm,
            ),
        ));
        v.push((
            Kind::Tip,
            k,
            Prim::Circle(add(centre, rot(a, [d_mm[k], 0.0])), g.fingertip_radius_mm),
        ));
    }
    v
}

fn lerp(a: &PoseMm, b: &PoseMm, t: f64) -> PoseMm {
    PoseMm {
        x_mm: a.x_mm + t * (b.x_mm - a.x_mm),
        y_mm: a.y_mm + t * (b.y_mm - a.y_mm),
        z_mm: a.z_mm + t * (b.z_mm - a.z_mm),
        yaw_deg: a.yaw_deg + t * (b.yaw_deg - a.yaw_deg),
    }
}

/// Outward normal (free side) of face `f`.
fn face_normal(cell: &Cell<'_>, f: usize) -> [f64; 2] {
    let face = &cell.geom.faces[f];
    let (dx, dy) = (face.to_mm[0] - face.from_mm[0], face.to_mm[1] - face.from_mm[1]);
    let l = dx.hypot(dy);
    [-dy / l, dx / l]
}

/// Whether the move `from → to` backs straight off face `f`: the centre moves along the
/// face's outward normal, away from it, with yaw and height kept (the validator's rule
/// for a back-off, and the simulated arm's for letting a knob touch the face at a move's
/// start).
pub fn backs_straight_off(cell: &Cell<'_>, f: usize, from: &PoseMm, to: &PoseMm) -> bool {
    let n = face_normal(cell, f);
    let (dx, dy) = (to.x_mm - from.x_mm, to.y_mm - from.y_mm);
    (dx * n[1] - dy * n[0]).abs() <= 1e-6
        && dx * n[0] + dy * n[1] > 0.0
        && to.yaw_deg == from.yaw_deg
        && to.z_mm == from.z_mm
}

/// Every knob that faces a press face squarely (axis within 0.8° of the inward normal,
/// meeting the face inside its segment, the knob within the face's heights), as
/// `(digit, face, depth)`: depth > 0 is how far the face pushes the knob in, depth < 0
/// the gap. Used by the validator and by the simulated arm.
pub fn knob_depths(cell: &Cell<'_>, pose: &PoseMm, theta_deg: &[f64]) -> Vec<(usize, usize, f64)> {
    let g = &cell.arm.hand;
    let c = [pose.x_mm, pose.y_mm];
    let mut out = Vec::new();
    for (f, face) in cell.geom.faces.iter().enumerate() {
        let kz = [pose.z_mm - g.knob_radius_mm, pose.z_mm + g.knob_radius_mm];
        if !face.press || kz[0] < face.z_mm[0] || kz[1] > face.z_mm[1] {
            continue;
        }
        let n = face_normal(cell, f);
        let dist_c = (c[0] - face.from_mm[0]) * n[0] + (c[1] - face.from_mm[1]) * n[1];
        for (k, &th) in theta_deg.iter().enumerate() {
            let u = rot(pose.yaw_deg + th, [1.0, 0.0]);
            let along = -(u[0] * n[0] + u[1] * n[1]); // cos of the angle to the inward normal
            if along < 0.9999 || dist_c <= 0.0 {
                continue; // a knob meets a face squarely or not at all
            }
            // the knob's axis meets the face's line here; inside the segment?
            let hit = add(c, [u[0] * dist_c / along, u[1] * dist_c / along]);
            if psd(hit, face.from_mm, face.to_mm) <= 1e-6 {
                out.push((k, f, g.knob_mm - dist_c / along));
            }
        }
    }
    out
}

/// Validate `plan` for `procedure` (see the module doc); the first violation.
pub fn validate_plan(cell: &Cell<'_>, plan: &MotionPlan, procedure: &[Instruction]) -> Result<(), Violation> {
    let trace = shared::simulate(cell.hand, &plan.start_hand, procedure, None).map_err(|e| Violation {
        step: 0,
        what: format!("the procedure itself: {e}"),
    })?;
    // who is pressed after each instruction
    let mut pressed_after = Vec::with_capacity(procedure.len());
    let mut held = None;
    for ins in procedure {
        match *ins {
            Instruction::Press { finger } => held = Some(finger),
            Instruction::Release { .. } => held = None,
            _ => {}
        }
        pressed_after.push(held);
    }
    let arm = cell.arm;
    let g = &arm.hand;
    let fail = |step: usize, what: String| Err(Violation { step: step + 1, what });
    let mut pose = plan.start;
    let mut hand: HandConfig = plan.start_hand.clone();
    let mut episode_finger: Option<usize> = None;
    for (si, step) in plan.steps.iter().enumerate() {
        // grasp steps (no instruction) get the workspace and clearance checks only
        let ins = step.instruction;
        match ins.map(|i| procedure[i]) {
            Some(Instruction::Press { finger }) => episode_finger = Some(finger),
            None => episode_finger = None,
            _ => {}
        }
        let before_pressed = match ins {
            Some(i) if i > 0 => pressed_after[i - 1],
            _ => None,
        };
        let (label, held_finger) = match &step.kind {
            StepKind::Move { label, held, .. } => (Some(*label), *held),
            StepKind::Motor { .. } => (None, None),
        };
        if held_finger.is_some() && held_finger != before_pressed {
            return fail(
                si,
                format!("holds finger {held_finger:?} while {before_pressed:?} is pressed"),
            );
        }
        let to = step.pose;
        if label.is_none() && to != pose {
            return fail(si, format!("a motor turn moves the arm from {pose:?} to {to:?}"));
        }
        let travel = (to.x_mm - pose.x_mm).hypot(to.y_mm - pose.y_mm)
            + (to.z_mm - pose.z_mm).abs()
            + arm.hand_extent_mm() * (to.yaw_deg - pose.yaw_deg).to_radians().abs()
            + step
                .hand
                .d_mm
                .iter()
                .zip(&hand.d_mm)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
        // a back-off: the centre moves along the normal of the face nearest a square knob,
        // away from it, yaw and height kept; the knobs square at that face at its start may
        // stay closer than min_gap to it as long as none is pushed in deeper than it was
        let backing: Vec<(usize, usize, f64)> = if label == Some(Label::BackOff) {
            if si > 0 || before_pressed.is_some() {
                return fail(si, "a back-off that is not the first move, with nothing held".into());
            }
            let square0 = knob_depths(cell, &pose, &hand.theta_deg);
            let Some(&(_, f, _)) = square0.iter().max_by(|a, b| a.2.total_cmp(&b.2)) else {
                return fail(si, "a back-off with no knob at a face".into());
            };
            if !backs_straight_off(cell, f, &pose, &to) {
                return fail(
                    si,
                    format!("a back-off that is not straight off face {}", cell.geom.faces[f].name),
                );
            }
            square0.into_iter().filter(|&(_, ff, _)| ff == f).collect()
        } else {
            Vec::new()
        };
        let n = (travel / SAMPLE_TOL_MM).ceil().max(1.0) as usize;
        for s in 0..=n {
            let t = s as f64 / n as f64;
            let p = lerp(&pose, &to, t);
            if let Err(e) = crate::workspace::check_pose(arm, cell.geom, &p) {
                return fail(si, format!("sample t = {t:.3}: {e}"));
            }
            let mut dirs: Vec<f64> = hand.theta_deg.iter().map(|th| th + p.yaw_deg).collect();
            if let Some(j) = held_finger {
                dirs[j] = hand.theta_deg[j] + pose.yaw_deg; // fixed in the table frame
            }
            let d: Vec<f64> = hand
                .d_mm
                .iter()
                .zip(&step.hand.d_mm)
                .map(|(a, b)| a + t * (b - a))
                .collect();
            let h = g.module_height_mm / 2.0;
            let upper = [p.z_mm - h, p.z_mm + h];
            let lower = [p.z_mm - h - g.fingertip_length_mm, p.z_mm - h];
            let thetas: Vec<f64> = dirs.iter().map(|a| a - p.yaw_deg).collect();
            let square = knob_depths(cell, &p, &thetas);
            for (kind, k, prim) in footprint(cell, [p.x_mm, p.y_mm], &dirs, &d) {
                let z = if kind == Kind::Tip { lower } else { upper };
                for (f, face) in cell.geom.faces.iter().enumerate() {
                    if z[1] <= face.z_mm[0] || z[0] >= face.z_mm[1] {
                        continue;
                    }
                    let dist = prim_distance(&prim, face.from_mm, face.to_mm);
                    let held_square = square.iter().any(|&(kk, ff, _)| kk == k && ff == f);
                    if kind == Kind::Knob && Some(k) == episode_finger && held_square {
                        continue; // its depth is checked below
                    }
                    let backs_out = backing.iter().any(|&(kk, ff, d0)| {
                        kk == k
                            && ff == f
                            && square
                                .iter()
                                .any(|&(k2, f2, d)| k2 == k && f2 == f && d <= d0 + DEPTH_TOL_MM)
                    });
                    if kind == Kind::Knob && backs_out {
                        continue; // backing straight out: no deeper than it started
                    }
                    if dist < arm.min_gap_mm - SAMPLE_TOL_MM {
                        return fail(
                            si,
                            format!(
                                "{kind:?} of digit {k} is {dist:.3} mm from face {} at t = {t:.3}",
                                face.name
                            ),
                        );
                    }
                }
            }
            for &(k, f, depth) in &square {
                if depth > g.press_depth_mm + DEPTH_TOL_MM {
                    return fail(
                        si,
                        format!(
                            "digit {k}'s knob is pushed {depth:.3} mm into face {}, beyond press_depth_mm",
                            cell.geom.faces[f].name
                        ),
                    );
                }
            }
            if label == Some(Label::Rotate) {
                let j = held_finger.unwrap_or(usize::MAX);
                let ok = square
                    .iter()
                    .any(|&(k, _, depth)| k == j && depth >= g.press_depth_mm - DEPTH_TOL_MM);
                if !ok || (p.x_mm - pose.x_mm).abs() > 1e-6 || (p.y_mm - pose.y_mm).abs() > 1e-6 {
                    return fail(si, format!("finger {j} loses its face at t = {t:.3} of the rotate"));
                }
            }
        }
        // the hand after the step: angles follow the held finger
        let mut after = hand.clone();
        if let Some(j) = held_finger {
            after.theta_deg[j] = hand.theta_deg[j] - (to.yaw_deg - pose.yaw_deg);
        }
        after.d_mm.clone_from(&step.hand.d_mm);
        let (dd, dt) = after.max_difference(&step.hand);
        if dt > 1e-6 || dd > 0.0 {
            return fail(
                si,
                format!(
                    "the plan records the hand as {:?}, the motion gives {:?}",
                    step.hand, after
                ),
            );
        }
        let Some(ins_idx) = ins else {
            pose = to;
            hand = step.hand.clone();
            continue;
        };
        // disengaged fingers: knobs pushed in by the press depth
        let engaged_out: Vec<usize> = knob_depths(cell, &to, &step.hand.theta_deg)
            .into_iter()
            .filter(|&(_, _, depth)| depth >= g.press_depth_mm - DEPTH_TOL_MM)
            .map(|(k, _, _)| k)
            .collect();
        let last_of_instruction = plan.steps.get(si + 1).is_none_or(|s| s.instruction != Some(ins_idx));
        let press_now = label == Some(Label::Press);
        let expect = if press_now || label == Some(Label::Release) || last_of_instruction {
            pressed_after[ins_idx]
        } else {
            before_pressed
        };
        if engaged_out != expect.into_iter().collect::<Vec<_>>() {
            return fail(
                si,
                format!("knobs pushed in after the step: {engaged_out:?}, the procedure has {expect:?} pressed"),
            );
        }
        if last_of_instruction {
            let (dd, dt) = step.hand.max_difference(&trace[ins_idx]);
            if dd > 1e-6 || dt > 1e-6 {
                return fail(
                    si,
                    format!(
                        "after instruction {} the hand is {:?}, the procedure gives {:?}",
                        ins_idx + 1,
                        step.hand,
                        trace[ins_idx]
                    ),
                );
            }
        }
        if press_now {
            let j = episode_finger.unwrap_or(usize::MAX);
            let dir = to.yaw_deg + step.hand.theta_deg[j];
            let square = knob_depths(cell, &to, &step.hand.theta_deg).iter().any(|&(k, f, _)| {
                let n = face_normal(cell, f);
                let u = rot(dir, [1.0, 0.0]);
                k == j && (u[0] * n[0] + u[1] * n[1] + 1.0).abs() < 1e-6
            });
            if !square {
                return fail(
                    si,
                    format!("finger {j}'s axis is not along a press face's inward normal"),
                );
            }
        }
        pose = to;
        hand = step.hand.clone();
    }
    // every instruction is represented by its last step, in order
    let mut seen = plan.steps.iter().filter_map(|s| s.instruction).collect::<Vec<_>>();
    seen.dedup();
    let motionless = |i: usize| matches!(procedure[i], Instruction::Turn { delta_mm } if delta_mm == 0.0);
    let want: Vec<usize> = (0..procedure.len()).filter(|&i| !motionless(i)).collect();
    seen.retain(|&i| !motionless(i));
    if seen != want {
        return Err(Violation {
            step: 0,
            what: format!("the plan's steps cover instructions {seen:?}, expected {want:?}"),
        });
    }
    Ok(())
}
