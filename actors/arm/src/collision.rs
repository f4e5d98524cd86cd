//! Collision checking of the hand's top-view footprint with parry2d.
//!
//! # The footprint
//! In the hand frame (origin at the hand centre, x along the thumb), digit `k` points
//! along `u_k = (cos θ_k, sin θ_k)`. Its parts, from [`shared::HandGeometry`]:
//!
//! ```text
//! body       disc of radius body_radius at the centre                       (upper layer)
//! module k   box from body_radius to module_length along u_k, module_width wide (upper)
//! knob k     disc of knob_radius centred at (knob_mm - knob_radius) u_k       (upper)
//! tip k      disc of fingertip_radius at d_k u_k; a capsule from d_k to d_k'
//!            while the motor turns                                          (lower layer)
//! ```
//!
//! The upper layer spans heights `z ± module_height/2`, the lower layer the
//! `fingertip_length` below it. A carried object ([`Carried`]) is its outline's convex
//! hull, fixed in the hand frame, over its own height range. A face takes part in a query only when its height range
//! overlaps the layer's during the motion (both end heights counted), so a low base
//! side does not stop a hand passing above it.
//!
//! # The queries
//! Faces are dilated into capsules of radius `min_gap`: a part *touches* a capsule iff it
//! comes closer than `min_gap` to the face. A move is the straight line of the hand
//! centre with the yaw interpolated linearly, which is exactly parry's
//! [`NonlinearRigidMotion`] with the rotation centre at the hand centre:
//! `x(t) = x_a + t (x_b - x_a)`, `ψ(t) = ψ_a + t (ψ_b - ψ_a)`, `t ∈ [0, 1]`.
//! [`query::cast_shapes_nonlinear`] finds the first time of impact of each part with each
//! capsule, so the whole sweep is checked, not samples of it. Measured on parry2d 0.31:
//! over one long interval (a 500 mm move turning 100°+) it *misses* a few contacts (6
//! in 20,000 random ball-past-a-face sweeps, one passing right through the face), so each
//! move is cast over sub-intervals in which no point of the hand travels more than
//! [`SWEEP_STEP_MM`] (0 misses in the same 20,000; the regression test below pins one). During a *rotate* the held finger (its module, knob and
//! tip) stays put in the table frame while the rest turns; its parts get a constant
//! motion. The one allowed contact is [`Sweep::touch`]: that knob with that face (it
//! is checked released, i.e. at its largest, against every other face).

use crate::convert;
use parry2d::math::{Pose, Vector};
use parry2d::query::{self, NonlinearRigidMotion};
use parry2d::shape::SharedShape;
use serde::{Deserialize, Serialize};
use shared::{ArmSection, CellGeometry, HandConfig, PoseMm};

/// Largest travel of any point of the hand within one parry cast, mm (see the module doc).
pub const SWEEP_STEP_MM: f64 = 20.0;

/// First time of impact of `shape` under `motion` with the fixed `obstacle` over
/// `[0, 1]`, cast over `n` equal sub-intervals.
fn first_hit(motion: &NonlinearRigidMotion, shape: &SharedShape, obstacle: &SharedShape, n: usize) -> Option<f64> {
    let fixed = NonlinearRigidMotion::constant_position(Pose::IDENTITY);
    (0..n).find_map(|k| {
        let (t0, t1) = (k as f32 / n as f32, (k + 1) as f32 / n as f32);
        query::cast_shapes_nonlinear(motion, shape.as_ref(), &fixed, obstacle.as_ref(), t0, t1, true)
            .expect("parry supports every pair of ball, cuboid and capsule")
            .map(|h| h.time_of_impact as f64)
    })
}

/// A part of the hand, named in collision reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "part", content = "digit")]
pub enum Part {
    /// The central body.
    Body,
    /// Digit `k`'s module.
    Module(usize),
    /// Digit `k`'s knob (the thumb's encoder housing for `k = 0`).
    Knob(usize),
    /// Digit `k`'s fingertip.
    Fingertip(usize),
    /// The carried object.
    Object,
}

impl std::fmt::Display for Part {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Part::Body => write!(f, "the body"),
            Part::Module(k) => write!(f, "digit {k}'s module"),
            Part::Knob(k) => write!(f, "digit {k}'s knob"),
            Part::Fingertip(k) => write!(f, "digit {k}'s fingertip"),
            Part::Object => write!(f, "the carried object"),
        }
    }
}

/// A contact found by a query.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{part} comes within arm.min_gap_mm of face {face} at t = {t:.3} of the move")]
pub struct Collision {
    /// The part.
    pub part: Part,
    /// The face's name.
    pub face: String,
    /// Fraction of the move at which it happens (0 = start).
    pub t: f64,
}

/// One motion of the hand to check.
#[derive(Debug, Clone)]
pub struct Sweep<'a> {
    /// Start pose (table frame).
    pub from: &'a PoseMm,
    /// End pose.
    pub to: &'a PoseMm,
    /// The hand's configuration at the start.
    pub hand: &'a HandConfig,
    /// Extensions at the end (a motor turn), if they change.
    pub d_to: Option<&'a [f64]>,
    /// The finger whose body stays fixed in the table frame while the rest turns (a
    /// rotate: the knob is held by the face).
    pub held: Option<usize>,
    /// The knob `(finger, face index)` that may touch (and be pushed into) that face.
    pub touch: Option<(usize, usize)>,
    /// The object held by the fingertips, if any.
    pub carried: Option<&'a Carried>,
}

/// An object carried by the hand: its outline in the hand frame (x along the thumb) and
/// its height range relative to the hand's `z`. Checked as its convex hull.
#[derive(Debug, Clone, PartialEq)]
pub struct Carried {
    /// Outline, hand frame, mm.
    pub outline_mm: Vec<[f64; 2]>,
    /// `[bottom, top]` relative to the knobs' plane, mm (negative: below).
    pub z_rel_mm: [f64; 2],
}

struct PartShape {
    part: Part,
    digit: Option<usize>,
    /// Height range relative to the knobs' plane.
    z_rel: [f64; 2],
    local: Pose,
    shape: SharedShape,
}

fn parts(arm: &ArmSection, hand: &HandConfig, d_to: Option<&[f64]>, carried: Option<&Carried>) -> Vec<PartShape> {
    let g = &arm.hand;
    let h = g.module_height_mm / 2.0;
    let (upper, lower) = ([-h, h], [-h - g.fingertip_length_mm, -h]);
    let mut out = vec![PartShape {
        part: Part::Body,
        digit: None,
        z_rel: upper,
        local: Pose::IDENTITY,
        shape: SharedShape::ball(g.body_radius_mm as f32),
    }];
    for (k, &theta) in hand.theta_deg.iter().enumerate() {
        let rot = Pose::rotation(theta.to_radians() as f32);
        let along = |r: f64| rot * Pose::translation(r as f32, 0.0);
        let half = (g.module_length_mm - g.body_radius_mm) / 2.0;
        out.push(PartShape {
            part: Part::Module(k),
            digit: Some(k),
            z_rel: upper,
            local: along(g.body_radius_mm + half),
            shape: SharedShape::cuboid(half as f32, (g.module_width_mm / 2.0) as f32),
        });
        out.push(PartShape {
            part: Part::Knob(k),
            digit: Some(k),
            z_rel: upper,
            local: along(g.knob_mm - g.knob_radius_mm),
            shape: SharedShape::ball(g.knob_radius_mm as f32),
        });
        let d0 = hand.d_mm[k];
        let d1 = d_to.map_or(d0, |d| d[k]);
        out.push(PartShape {
            part: Part::Fingertip(k),
            digit: Some(k),
            z_rel: lower,
            local: rot,
            shape: SharedShape::capsule(
                convert::vec([d0.min(d1), 0.0]),
                convert::vec([d0.max(d1), 0.0]),
                g.fingertip_radius_mm as f32,
            ),
        });
    }
    if let Some(c) = carried {
        let pts: Vec<_> = c.outline_mm.iter().map(|&p| convert::vec(p)).collect();
        if let Some(shape) = SharedShape::convex_hull(&pts) {
            out.push(PartShape {
                part: Part::Object,
                digit: None,
                z_rel: c.z_rel_mm,
                local: Pose::IDENTITY,
                shape,
            });
        }
    }
    out
}

/// Height range of a part over a motion between heights `z0` and `z1`.
fn layer_range(z_rel: [f64; 2], z0: f64, z1: f64) -> [f64; 2] {
    [z0.min(z1) + z_rel[0], z0.max(z1) + z_rel[1]]
}

/// Check one motion against every face of the cell; the first contact found, if any.
///
/// Faces farther from the centre's path than the hand's extent plus `min_gap` are
/// skipped before parry is asked (a bound, not an approximation).
pub fn check_sweep(arm: &ArmSection, geom: &CellGeometry, s: &Sweep<'_>) -> Result<(), Collision> {
    let start = convert::parry_hand_pose(s.from);
    let linvel = Vector::new((s.to.x_mm - s.from.x_mm) as f32, (s.to.y_mm - s.from.y_mm) as f32);
    let angvel = (s.to.yaw_deg - s.from.yaw_deg).to_radians() as f32;
    let moving = NonlinearRigidMotion::new(start, Vector::ZERO, linvel, angvel);
    let object_extent = s.carried.map_or(0.0, |c| {
        c.outline_mm.iter().map(|p| p[0].hypot(p[1])).fold(0.0, f64::max)
    });
    let reach = arm.hand_extent_mm().max(object_extent) + arm.min_gap_mm + 1.0;
    let travel = (s.to.x_mm - s.from.x_mm).hypot(s.to.y_mm - s.from.y_mm)
        + arm.hand_extent_mm().max(object_extent) * (s.to.yaw_deg - s.from.yaw_deg).to_radians().abs();
    let pieces = (travel / SWEEP_STEP_MM).ceil().max(1.0) as usize;
    let path = ([s.from.x_mm, s.from.y_mm], [s.to.x_mm, s.to.y_mm]);
    let shapes = parts(arm, s.hand, s.d_to, s.carried);
    for (fi, face) in geom.faces.iter().enumerate() {
        if segment_distance(path.0, path.1, face.from_mm, face.to_mm) > reach {
            continue;
        }
        let capsule = SharedShape::capsule(
            convert::vec(face.from_mm),
            convert::vec(face.to_mm),
            arm.min_gap_mm as f32,
        );
        for p in &shapes {
            if s.touch == Some((p.digit.unwrap_or(usize::MAX), fi)) && matches!(p.part, Part::Knob(_)) {
                continue;
            }
            let [lo, hi] = layer_range(p.z_rel, s.from.z_mm, s.to.z_mm);
            if hi <= face.z_mm[0] || lo >= face.z_mm[1] {
                continue;
            }
            let motion = if s.held.is_some() && p.digit == s.held {
                NonlinearRigidMotion::constant_position(start * p.local)
            } else {
                NonlinearRigidMotion {
                    start: start * p.local,
                    local_center: p.local.inverse().translation,
                    ..moving
                }
            };
            if let Some(t) = first_hit(&motion, &p.shape, &capsule, pieces) {
                return Err(Collision {
                    part: p.part,
                    face: face.name.clone(),
                    t,
                });
            }
        }
    }
    Ok(())
}

/// Smallest distance between segments `a b` and `c d`, mm.
pub fn segment_distance(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> f64 {
    use shared::point_segment_distance as psd;
    let cross = |o: [f64; 2], p: [f64; 2], q: [f64; 2]| (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0]);
    let (d1, d2) = (cross(a, b, c), cross(a, b, d));
    let (d3, d4) = (cross(c, d, a), cross(c, d, b));
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        return 0.0;
    }
    psd(a, c, d).min(psd(b, c, d)).min(psd(c, a, b)).min(psd(d, a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall_at_y(y: f64) -> CellGeometry {
        CellGeometry {
            faces: vec![shared::Face {
                name: "w".into(),
                kind: shared::FaceKind::Wall,
                from_mm: [-1000.0, y],
                to_mm: [1000.0, y],
                z_mm: [0.0, 1000.0],
                press: true,
            }],
            ..CellGeometry::default()
        }
    }

    fn pose(x: f64, y: f64, yaw: f64) -> PoseMm {
        PoseMm {
            x_mm: x,
            y_mm: y,
            z_mm: 300.0,
            yaw_deg: yaw,
        }
    }

    #[test]
    fn a_knob_reaching_the_wall_is_reported_unless_allowed() {
        let arm = ArmSection::default();
        let geom = wall_at_y(-500.0);
        let hand = HandConfig::new(vec![0.0, 90.0, 270.0], vec![60.0; 3]);
        // finger 2 points along -y when yaw = 0; its knob tip is at 150 mm.
        let far = pose(0.0, -300.0, 0.0);
        let near = pose(0.0, -500.0 + 150.0, 0.0);
        let mut s = Sweep {
            from: &far,
            to: &near,
            hand: &hand,
            d_to: None,
            held: None,
            touch: None,
            carried: None,
        };
        let e = check_sweep(&arm, &geom, &s).unwrap_err();
        assert_eq!(e.part, Part::Knob(2), "{e}");
        // the knob tip comes within min_gap (2 mm) of the wall when the centre is 48 of
        // the 50 mm along
        assert!((e.t - 48.0 / 50.0).abs() < 0.01, "{}", e.t);
        s.touch = Some((2, 0));
        check_sweep(&arm, &geom, &s).unwrap();
        // turning at the contact pose by -90° swings the thumb's knob into the wall
        let turned = pose(0.0, -350.0, -90.0);
        let s = Sweep {
            from: &near,
            to: &turned,
            touch: Some((2, 0)),
            ..s
        };
        assert_eq!(check_sweep(&arm, &geom, &s).unwrap_err().part, Part::Knob(0));
    }

    #[test]
    fn a_rotation_with_the_finger_held_only_moves_the_others() {
        let arm = ArmSection::default();
        let geom = wall_at_y(-500.0);
        let hand = HandConfig::new(vec![0.0, 120.0, 270.0], vec![60.0; 3]);
        let press = pose(0.0, -500.0 + 146.0, 0.0);
        let rotated = pose(0.0, -500.0 + 146.0, -40.0);
        let s = Sweep {
            from: &press,
            to: &rotated,
            hand: &hand,
            d_to: None,
            held: Some(2),
            touch: Some((2, 0)),
            carried: None,
        };
        check_sweep(&arm, &geom, &s).unwrap();
        // the held knob is pushed 4 mm into the wall: only the allowance lets it pass
        let s = Sweep { touch: None, ..s };
        let e = check_sweep(&arm, &geom, &s).unwrap_err();
        assert_eq!((e.part, e.t), (Part::Knob(2), 0.0), "{e}");
    }

    /// Regression: parry2d 0.31 cast this knob-sized ball over one interval and reported
    /// no contact, though the ball's centre crosses the face (found by a random search).
    #[test]
    fn a_long_turning_sweep_across_a_face_is_caught() {
        // the case as found, in f64, then handed to parry as f32
        let a = [-279.13250949642196f64, 49.97359401500644].map(|x| x as f32);
        let b = [-233.03175502488284f64, -445.69036147109534].map(|x| x as f32);
        let (yaw0, dyaw, th) = (
            2.4591246870774843f64 as f32,
            1.827206264176786f64 as f32,
            3.3792244370405236f64 as f32,
        );
        let local = Pose::rotation(th) * Pose::translation(144.0, 0.0);
        let start = Pose::new(Vector::new(a[0], a[1]), yaw0);
        let motion = NonlinearRigidMotion {
            start: start * local,
            local_center: local.inverse().translation,
            linvel: Vector::new(b[0] - a[0], b[1] - a[1]),
            angvel: dyaw,
        };
        let face = SharedShape::capsule(Vector::new(-120.0, -120.0), Vector::new(-120.0, 120.0), 2.0);
        let ball = SharedShape::ball(6.0);
        let travel = (b[0] - a[0]).hypot(b[1] - a[1]) as f64 + 150.0 * dyaw.abs() as f64;
        let n = (travel / SWEEP_STEP_MM).ceil() as usize;
        assert!(first_hit(&motion, &ball, &face, n).is_some());
    }

    #[test]
    fn segments_distance() {
        assert_eq!(segment_distance([0.0, 0.0], [2.0, 2.0], [0.0, 2.0], [2.0, 0.0]), 0.0);
        assert!((segment_distance([0.0, 0.0], [1.0, 0.0], [2.0, 1.0], [2.0, 5.0]) - 2f64.sqrt()).abs() < 1e-12);
    }
}
