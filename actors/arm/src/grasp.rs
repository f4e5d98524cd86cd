//! The final grasp as arm motions (report §V, steps 6-7): `approach | lower | close |
//! lift | place | open | retreat`, each step journaled like an adjustment instruction.
//!
//! ```text
//! z_grasp = max(table + min_gap + h/2 + L,           fingertips' bottom min_gap above the table
//!               table + object_height + min_gap + h/2)  modules' bottom min_gap above the object
//! z_above = table + object_height + lift + h/2 + L     fingertips lift above the object's top
//! approach  straight up to the rest (photo) pose's height, then transit (up, across,
//!           down) to (centre, z_above, yaw)
//! lower     to (centre, z_grasp): every fingertip at the pre-grasp extension min_gap
//!           outside the object's outline (when they reach down beside it)
//! close     motor turn -close_mm (the fingertips retract onto the object)
//! lift      to (centre, z_above)
//! place     transit to the drop-off pose
//! open      motor turn +close_mm
//! retreat   up by lift
//! ```
//!
//! `h` is the module height and `L` the fingertip length of `[arm.hand]`. From the close
//! to the open the object is part of the footprint ([`Carried`]: its outline's convex
//! hull over its own heights), so a tall object hanging below the fingertips is checked
//! against low fixtures on the way; its bottom must not be below the table at the
//! drop-off.

use crate::collision::Carried;
use crate::motion::Speed;
use crate::plan::{Cell, GraspStep, Label, MotionPlan, PlanError, State};
use serde::{Deserialize, Serialize};
use shared::{HandConfig, PoseMm};

/// What the grasp planner hands the arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspRequest {
    /// Hand centre over the object, table frame `[x, y]`, mm.
    pub centre_mm: [f64; 2],
    /// Yaw of the thumb, table frame, degrees.
    pub yaw_deg: f64,
    /// The object's outline on the table (table frame, counter-clockwise or not).
    pub object_mm: Vec<[f64; 2]>,
    /// The object's height above the table, mm.
    pub object_height_mm: f64,
    /// How far the motor retracts the fingertips to close on the object, mm; default
    /// `arm.grasp_open_mm` (the grasp planner opens the target configuration by that).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub close_mm: Option<f64>,
}

/// Distance from `p` to the outline, negative inside.
fn signed_distance(p: [f64; 2], poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    let mut inside = false;
    let mut d = f64::INFINITY;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]) {
            inside = !inside;
        }
        d = d.min(shared::point_segment_distance(p, a, b));
    }
    if inside { -d } else { d }
}

impl Cell<'_> {
    /// Plan the grasp from `from` with the hand at its pre-grasp configuration `hand`.
    pub fn plan_grasp(
        &self,
        from: &PoseMm,
        hand: &HandConfig,
        req: &GraspRequest,
        motor_mm_s: f64,
    ) -> Result<MotionPlan, PlanError> {
        let blocked = |what: &str, reason: String| PlanError::Blocked {
            what: format!("grasp {what}"),
            reason,
        };
        if req.object_mm.len() < 3 || !req.object_height_mm.is_finite() || req.object_height_mm <= 0.0 {
            return Err(blocked(
                "request",
                "the object needs an outline of 3 or more points and a positive height".into(),
            ));
        }
        let close_mm = req.close_mm.unwrap_or(self.arm.grasp_open_mm);
        if !(close_mm.is_finite() && close_mm >= 0.0) {
            return Err(blocked("close", format!("close_mm = {close_mm}: must be >= 0")));
        }
        for k in 0..hand.d_mm.len() {
            let l = self.hand.limits(k);
            if !l.contains(hand.d_mm[k] - close_mm) {
                return Err(blocked(
                    "close",
                    format!(
                        "digit {k} would close to {:.3} mm, outside its limits [{}, {}]",
                        hand.d_mm[k] - close_mm,
                        l.lo_mm,
                        l.hi_mm
                    ),
                ));
            }
        }
        let g = &self.arm.hand;
        let (h, len, gap) = (g.module_height_mm / 2.0, g.fingertip_length_mm, self.arm.min_gap_mm);
        let table = self.geom.table_height_mm;
        let top = table + req.object_height_mm;
        let z_grasp = (table + gap + h + len).max(top + gap + h).max(self.arm.z_mm[0]);
        let z_above = (top + self.arm.lift_mm + h + len).max(z_grasp + self.arm.lift_mm);
        // the yaw nearest the current one, inside the wrist's range
        let [ylo, yhi] = self.arm.yaw_deg;
        let base = self.geom.base.yaw_deg;
        let k = ((from.yaw_deg - req.yaw_deg) / 360.0).round();
        let yaw = [k, k - 1.0, k + 1.0]
            .iter()
            .map(|k| req.yaw_deg + 360.0 * k)
            .find(|y| (ylo..=yhi).contains(&(y - base)))
            .ok_or_else(|| {
                blocked(
                    "approach",
                    format!("yaw {} is outside arm.yaw_deg {:?}", req.yaw_deg, self.arm.yaw_deg),
                )
            })?;
        let at = |z: f64| PoseMm {
            x_mm: req.centre_mm[0],
            y_mm: req.centre_mm[1],
            z_mm: z,
            yaw_deg: yaw,
        };
        // fingertips beside the object at the grasp height
        if z_grasp - h - len < top {
            for (k, (&th, &d)) in hand.theta_deg.iter().zip(&hand.d_mm).enumerate() {
                let a = (yaw + th).to_radians();
                let p = [req.centre_mm[0] + d * a.cos(), req.centre_mm[1] + d * a.sin()];
                let sd = signed_distance(p, &req.object_mm) - g.fingertip_radius_mm;
                if sd < gap {
                    return Err(blocked(
                        "lower",
                        format!(
                            "digit {k}'s fingertip at the pre-grasp extension {d} mm comes {sd:.3} mm from the object (min_gap {gap})"
                        ),
                    ));
                }
            }
        }
        let mut st = State {
            pose: *from,
            hand: hand.clone(),
            pressed: None,
            site: None,
            carried: None,
        };
        // the object in the hand frame, from the close to the open
        let (sy, cy) = yaw.to_radians().sin_cos();
        let carried = Carried {
            outline_mm: req
                .object_mm
                .iter()
                .map(|p| {
                    let (dx, dy) = (p[0] - req.centre_mm[0], p[1] - req.centre_mm[1]);
                    [cy * dx + sy * dy, -sy * dx + cy * dy]
                })
                .collect(),
            z_rel_mm: [table - z_grasp, top - z_grasp],
        };
        let bottom = self.geom.drop_off.z_mm + carried.z_rel_mm[0];
        if bottom < table - 1e-6 {
            return Err(blocked(
                "place",
                format!(
                    "cell_geometry.drop_off.z_mm = {} would push the object's bottom {:.1} mm below the table: it must be at least {:.1} for this object",
                    self.geom.drop_off.z_mm,
                    table - bottom,
                    table - carried.z_rel_mm[0]
                ),
            ));
        }
        let mut out = Vec::new();
        let err = |step: GraspStep| move |reason: String| blocked(&format!("{step:?}").to_lowercase(), reason);
        let travel = |st: &mut State, out: &mut Vec<_>, to: PoseMm, step: GraspStep| {
            self.push_move(st, out, to, Label::Grasp, Speed::Travel, None, None, None, Some(step))
                .map_err(err(step))
        };
        // from wherever the adjustment left the arm (a face's standoff, low beside the
        // walls; or a knob still near its face, a release halted by an e-stop: backed off
        // first), straight up to the rest pose's height first: the transit across then
        // clears the walls and the base
        self.push_back_off(&mut st, &mut out, None, Some(GraspStep::Approach))
            .map_err(err(GraspStep::Approach))?;
        let off = st.pose;
        let up = PoseMm {
            z_mm: off.z_mm.max(self.geom.photo_pose.z_mm),
            ..off
        };
        if up.z_mm > off.z_mm + 1e-9 {
            travel(&mut st, &mut out, up, GraspStep::Approach)?;
        }
        self.push_transit(&mut st, &mut out, at(z_above), None, Some(GraspStep::Approach))
            .map_err(err(GraspStep::Approach))?;
        travel(&mut st, &mut out, at(z_grasp), GraspStep::Lower)?;
        self.push_motor(
            &mut st,
            &mut out,
            -close_mm,
            motor_mm_s,
            None,
            None,
            Some(GraspStep::Close),
        )
        .map_err(err(GraspStep::Close))?;
        st.carried = Some(carried);
        travel(&mut st, &mut out, at(z_above), GraspStep::Lift)?;
        self.push_transit(&mut st, &mut out, self.geom.drop_off, None, Some(GraspStep::Place))
            .map_err(err(GraspStep::Place))?;
        self.push_motor(
            &mut st,
            &mut out,
            close_mm,
            motor_mm_s,
            None,
            None,
            Some(GraspStep::Open),
        )
        .map_err(err(GraspStep::Open))?;
        st.carried = None;
        let up = PoseMm {
            z_mm: self.geom.drop_off.z_mm + self.arm.lift_mm,
            ..self.geom.drop_off
        };
        travel(&mut st, &mut out, up, GraspStep::Retreat)?;
        let duration_s = out.iter().map(|s| s.duration_s).sum();
        Ok(MotionPlan {
            start: *from,
            start_hand: hand.clone(),
            steps: out,
            duration_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::StepKind;
    use shared::{ArmSection, CellGeometry, HandSpec};

    fn square(c: [f64; 2], half: f64) -> Vec<[f64; 2]> {
        vec![
            [c[0] - half, c[1] - half],
            [c[0] + half, c[1] - half],
            [c[0] + half, c[1] + half],
            [c[0] - half, c[1] + half],
        ]
    }

    #[test]
    fn the_grasp_has_the_seven_steps_and_refuses_tips_over_the_object() {
        let (geom, arm) = (CellGeometry::default(), ArmSection::default());
        let spec = HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap();
        let cell = Cell {
            geom: &geom,
            arm: &arm,
            hand: &spec,
        };
        let hand = HandConfig::new(vec![0.0, 120.0, 240.0], vec![60.0, 60.0, 60.0]);
        let req = GraspRequest {
            centre_mm: [500.0, 0.0],
            yaw_deg: 30.0,
            object_mm: square([500.0, 0.0], 30.0),
            object_height_mm: 80.0,
            close_mm: None, // arm.grasp_open_mm = 15
        };
        let plan = cell.plan_grasp(&geom.photo_pose, &hand, &req, 10.0).unwrap();
        let mut steps: Vec<GraspStep> = plan.steps.iter().filter_map(|s| s.grasp).collect();
        steps.dedup();
        use GraspStep::*;
        assert_eq!(steps, vec![Approach, Lower, Close, Lift, Place, Open, Retreat]);
        let lower = plan.steps.iter().find(|s| s.grasp == Some(Lower)).unwrap();
        // the modules' bottom 2 mm above the 80 mm object: z = 80 + 2 + 20
        assert!((lower.pose.z_mm - 102.0).abs() < 1e-9, "{:?}", lower.pose);
        let close = plan.steps.iter().find(|s| s.grasp == Some(Close)).unwrap();
        assert_eq!(close.kind, StepKind::Motor { delta_mm: -15.0 });
        assert_eq!(close.hand.d_mm, vec![45.0; 3]);
        assert_eq!(plan.end_hand().d_mm, vec![60.0; 3]);
        // a fingertip standing over the object's outline is refused before anything moves
        let e = cell
            .plan_grasp(
                &geom.photo_pose,
                &hand,
                &GraspRequest {
                    object_mm: square([500.0, 0.0], 55.0),
                    ..req.clone()
                },
                10.0,
            )
            .unwrap_err()
            .to_string();
        assert!(e.contains("grasp lower") && e.contains("fingertip"), "{e}");
        // a 150 mm bottle hangs 92 mm below the fingertips: a 150 mm rim across the way
        // to the drop-off stops it where the fingertips alone would pass
        let tall = GraspRequest {
            object_height_mm: 150.0,
            ..req.clone()
        };
        let geom_high_drop = CellGeometry {
            drop_off: shared::PoseMm {
                z_mm: 260.0,
                ..geom.drop_off
            },
            ..geom.clone()
        };
        let cell2 = Cell {
            geom: &geom_high_drop,
            ..cell
        };
        cell2.plan_grasp(&geom.photo_pose, &hand, &tall, 10.0).unwrap();
        let mut rim = geom_high_drop.clone();
        rim.faces.push(shared::Face {
            name: "tray_rim".into(),
            kind: shared::FaceKind::Fixture,
            from_mm: [500.0, 300.0],
            to_mm: [-100.0, 300.0],
            z_mm: [0.0, 150.0],
            press: false,
        });
        let cell3 = Cell { geom: &rim, ..cell };
        let e = cell3
            .plan_grasp(&geom.photo_pose, &hand, &tall, 10.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("the carried object") && e.contains("tray_rim"), "{e}");
        let low_drop = CellGeometry {
            drop_off: shared::PoseMm {
                z_mm: 150.0,
                ..geom.drop_off
            },
            ..geom.clone()
        };
        let cell4 = Cell {
            geom: &low_drop,
            ..cell
        };
        let e = cell4
            .plan_grasp(&geom.photo_pose, &hand, &tall, 10.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("cell_geometry.drop_off.z_mm = 150") && e.contains("172.0"),
            "{e}"
        );
        let e = cell
            .plan_grasp(
                &geom.photo_pose,
                &hand,
                &GraspRequest {
                    close_mm: Some(30.0),
                    ..req
                },
                10.0,
            )
            .unwrap_err()
            .to_string();
        assert!(e.contains("outside its limits"), "{e}");
    }
}
