//! Test helpers: an independent checker of returned centres, and a stand-in planner
//! for tests only (a closed-form cost of the configuration change, not a procedure).

#![allow(dead_code)]

use grasp::Contact;
use grasp::select::{PlanBound, PlanSummary, Reconfigure};
use shared::{HandConfig, HandSpec, Limits};

/// Test-only planner: one press per digit that must change, time from the distances.
pub struct TravelCost;

impl Reconfigure for TravelCost {
    fn plan(&self, hand: &HandSpec, start: &HandConfig, target: &HandConfig) -> Result<PlanSummary, String> {
        target.validate(hand).map_err(|e| e.to_string())?;
        let mut presses = 0;
        let mut time_s = 0.0;
        for i in 0..hand.digits() {
            let dd = (start.d_mm[i] - target.d_mm[i]).abs();
            let dt = (start.theta_deg[i] - target.theta_deg[i]).abs();
            if dd > 1e-6 || dt > 1e-6 {
                presses += 1;
                time_s += 3.5 + dd / 10.0 + dt / 30.0;
            }
        }
        Ok(PlanSummary {
            presses,
            moves: presses,
            time_s,
            procedure: serde_json::json!({"test_planner": true}),
        })
    }

    /// Its own cost, which it meets exactly (a closed form needs no search).
    fn lower_bound(&self, hand: &HandSpec, start: &HandConfig, target: &HandConfig) -> Result<PlanBound, String> {
        let plan = self.plan(hand, start, target)?;
        Ok(PlanBound {
            presses: plan.presses,
            time_s: plan.time_s,
        })
    }
}

/// Everything a returned centre must satisfy, checked without the library's constraint
/// code: `contacts` counter-clockwise around `p`, digit i at contact (thumb + i) mod n.
#[allow(clippy::too_many_arguments)]
pub fn check_independently(
    contacts: &[Contact],
    thumb: usize,
    p: [f64; 2],
    target: &HandConfig,
    yaw_deg: f64,
    limits: &[Limits],
    gamma_deg: f64,
    clearance_mm: f64,
    mu: f64,
) -> Result<(), String> {
    let n = contacts.len();
    let hand = HandSpec::new(limits.to_vec(), gamma_deg).map_err(|e| e.to_string())?;
    // (1) and (3): the target is a valid configuration of the hand (limits, gaps).
    target.validate(&hand).map_err(|e| format!("target invalid: {e}"))?;
    for i in 0..n {
        let f = contacts[(thumb + i) % n];
        let dist = (f.x - p[0]).hypot(f.y - p[1]);
        if (target.d_mm[i] - (dist + clearance_mm)).abs() > 1e-9 {
            return Err(format!(
                "d[{i}] = {} is not |f - P| + c = {}",
                target.d_mm[i],
                dist + clearance_mm
            ));
        }
        if dist + clearance_mm > limits[i].hi_mm + 1e-6 {
            return Err(format!("(1) violated at digit {i}"));
        }
        if dist < limits[i].lo_mm - 1e-6 {
            return Err(format!("(2) violated at digit {i}: {dist} < {}", limits[i].lo_mm));
        }
        // The digit's direction points at its contact.
        let a = (yaw_deg + target.theta_deg[i]).to_radians();
        let (ux, uy) = ((f.x - p[0]) / dist, (f.y - p[1]) / dist);
        if (a.cos() - ux).abs() > 1e-9 || (a.sin() - uy).abs() > 1e-9 {
            return Err(format!("digit {i} does not point at its contact"));
        }
        // Friction cone: the closing direction (towards P) within atan(mu) of -n.
        if -(ux * -f.nx + uy * -f.ny) < mu.atan().cos() - 1e-9 {
            return Err(format!("closing direction of digit {i} outside the friction cone"));
        }
    }
    // Penetrating: P strictly inside the convex hull (monotone chain), or on the open segment.
    let pts: Vec<[f64; 2]> = contacts.iter().map(|c| [c.x, c.y]).collect();
    if n == 2 {
        let (a, b) = (pts[0], pts[1]);
        let cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
        let t = ((p[0] - a[0]) * (b[0] - a[0]) + (p[1] - a[1]) * (b[1] - a[1]))
            / ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2));
        if cross.abs() > 1e-6 || t <= 0.0 || t >= 1.0 {
            return Err("centre not on the open segment".into());
        }
    } else {
        let hull = monotone_chain(&pts);
        for k in 0..hull.len() {
            let (a, b) = (hull[k], hull[(k + 1) % hull.len()]);
            if (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) <= 0.0 {
                return Err("centre not strictly inside the fingertips' hull".into());
            }
        }
    }
    Ok(())
}

fn monotone_chain(p: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut v = p.to_vec();
    v.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut h: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(v.iter())
        } else {
            Box::new(v.iter().rev())
        };
        for &q in iter {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}
