//! The hand centre (report §III-B, eq. 1–7): which centres P let the hand take a grasp,
//! the special centre tried first, and the target configuration a centre gives.
//!
//! A grasp's fingertips are listed counter-clockwise around their vertex centroid (the
//! cyclic order σ); a centre must see them in this order. Digit `i` sits at contact
//! `(thumb + i) mod n`, so each of the `n` thumb assignments is its own problem (thumb
//! and finger limits differ).
//!
//! Constraints on P, checked exactly by [`constraints::check_centre`] and approximated
//! by polygons in [`region::feasible_region`]:
//! * (1) `|f_i − P| + c ≤ L_max(i)`: the pre-grasp configuration, every fingertip a
//!   clearance c farther out than at contact, is reachable;
//! * (2) `|f_i − P| − s ≥ L_min(i)`: the contact configuration is reachable, and from it
//!   every fingertip can close a squeeze `s` farther (the grasp closes past the contact it
//!   planned on: the outline a camera sees is a perspective silhouette, larger than the
//!   object's footprint, and the fingertips must still reach the footprint; `s = 0` is the
//!   report's constraint);
//! * (3)–(6) `∠ f_i P f_{i+1} ≥ γ` for neighbouring digits: the locus of P seeing the
//!   chord `f_i f_{i+1}` under at least γ from its left is a disc through `f_i`, `f_{i+1}`
//!   of radius `|f_i f_{i+1}| / (2 sin γ)` (inscribed-angle theorem);
//! * penetrating grasp (our definition of the report's informal term): the fingertips
//!   close radially toward P, so P lies in the relative interior of the fingertips'
//!   convex hull (n ≥ 3: strictly left of every chord `f_i → f_{i+1}`; n = 2: on the open
//!   segment) and every closing direction `P − f_i` lies inside the friction cone at
//!   contact i (within `atan(mu)` of the inward normal).
//!
//! The feasible region A of eq. (7) is the intersection of all of these. Besides the special
//! centre and random points of A, the centres at which one finger keeps its current angle and
//! relative extension ([`keep`]) need one press fewer.

pub mod constraints;
pub mod keep;
pub mod penetration;
pub mod region;

use crate::Contact;
use shared::{HandConfig, Limits};

/// One centre problem: a grasp's fingertips in cyclic order, a thumb assignment and
/// the hand's limits.
#[derive(Debug, Clone, Copy)]
pub struct CentreProblem<'a> {
    /// Fingertips in counter-clockwise cyclic order (see [`cyclic_order`]).
    pub fingertips: &'a [Contact],
    /// Index (into `fingertips`) of the thumb's contact.
    pub thumb: usize,
    /// Extension limits per digit, thumb first.
    pub limits: &'a [Limits],
    /// Minimum angle between neighbouring digits, degrees.
    pub gamma_deg: f64,
    /// Pre-grasp clearance c, mm.
    pub clearance_mm: f64,
    /// Squeeze s: how far past the planned contact every fingertip must be able to close, mm.
    pub squeeze_mm: f64,
    /// Friction coefficient.
    pub mu: f64,
}

impl CentreProblem<'_> {
    /// The limits of the digit at contact `j` (digit `(j − thumb) mod n`).
    pub fn limits_at(&self, j: usize) -> Limits {
        let n = self.fingertips.len();
        self.limits[(j + n - self.thumb) % n]
    }
}

/// The contacts sorted counter-clockwise by angle around their vertex centroid.
pub fn cyclic_order(contacts: &[Contact]) -> Vec<Contact> {
    let n = contacts.len() as f64;
    let mx = contacts.iter().map(|c| c.x).sum::<f64>() / n;
    let my = contacts.iter().map(|c| c.y).sum::<f64>() / n;
    let mut v = contacts.to_vec();
    v.sort_by(|a, b| (a.y - my).atan2(a.x - mx).total_cmp(&(b.y - my).atan2(b.x - mx)));
    v
}

/// The special centre tried first: for 2 digits the midpoint of the fingertips; for 3
/// the circumcentre (all extensions equal); for 4 or more the least-squares (Kåsa)
/// circle centre of the fingertips, which is the circumcentre when they are concyclic
/// and otherwise keeps the extensions as equal as a single centre can. `None` when the
/// fingertips are collinear.
pub fn special_centre(f: &[Contact]) -> Option<[f64; 2]> {
    match f.len() {
        0 | 1 => None,
        2 => Some([(f[0].x + f[1].x) / 2.0, (f[0].y + f[1].y) / 2.0]),
        _ => kasa_centre(f),
    }
}

/// Least-squares circle centre: minimise Σ (|f_i − P|² − R²)², a 2×2 linear system in
/// centred coordinates. Exact circumcentre for 3 points.
fn kasa_centre(f: &[Contact]) -> Option<[f64; 2]> {
    let n = f.len() as f64;
    let (mx, my) = (
        f.iter().map(|c| c.x).sum::<f64>() / n,
        f.iter().map(|c| c.y).sum::<f64>() / n,
    );
    let (mut suu, mut svv, mut suv, mut suuu, mut svvv, mut suvv, mut svuu) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for c in f {
        let (u, v) = (c.x - mx, c.y - my);
        suu += u * u;
        svv += v * v;
        suv += u * v;
        suuu += u * u * u;
        svvv += v * v * v;
        suvv += u * v * v;
        svuu += v * u * u;
    }
    let det = suu * svv - suv * suv;
    let scale = (suu + svv).powi(2);
    if det.abs() <= 1e-12 * scale {
        return None;
    }
    let (b1, b2) = (0.5 * (suuu + suvv), 0.5 * (svvv + svuu));
    let uc = (b1 * svv - b2 * suv) / det;
    let vc = (suu * b2 - suv * b1) / det;
    Some([mx + uc, my + vc])
}

/// The pre-grasp target configuration for centre `p`: digit `i` at contact
/// `(thumb + i) mod n`, `theta_i` the counter-clockwise angle from the thumb's direction,
/// `d_i = |f − P| + c`. Also returns the hand yaw: the table-frame angle (degrees) of the
/// direction from P to the thumb's contact.
pub fn target_config(problem: &CentreProblem, p: [f64; 2]) -> (HandConfig, f64) {
    let f = problem.fingertips;
    let n = f.len();
    let ang = |c: &Contact| (c.y - p[1]).atan2(c.x - p[0]).to_degrees();
    let yaw = ang(&f[problem.thumb]).rem_euclid(360.0);
    let mut theta = Vec::with_capacity(n);
    let mut d = Vec::with_capacity(n);
    for i in 0..n {
        let c = &f[(problem.thumb + i) % n];
        let t = if i == 0 { 0.0 } else { (ang(c) - yaw).rem_euclid(360.0) };
        theta.push(t);
        d.push((c.x - p[0]).hypot(c.y - p[1]) + problem.clearance_mm);
    }
    (HandConfig::new(theta, d), yaw)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(x: f64, y: f64) -> Contact {
        Contact { x, y, nx: 0.0, ny: 0.0 }
    }

    #[test]
    fn circumcentre_of_three_points_and_kasa_of_four_concyclic() {
        let p = special_centre(&[c(10.0, 0.0), c(0.0, 10.0), c(-10.0, 0.0)]).unwrap();
        assert!(p[0].abs() < 1e-12 && p[1].abs() < 1e-12, "{p:?}");
        let p = special_centre(&[c(13.0, 2.0), c(3.0, 12.0), c(-7.0, 2.0), c(3.0, -8.0)]).unwrap();
        assert!((p[0] - 3.0).abs() < 1e-9 && (p[1] - 2.0).abs() < 1e-9, "{p:?}");
        assert!(special_centre(&[c(0.0, 0.0), c(1.0, 1.0), c(2.0, 2.0)]).is_none());
        assert_eq!(special_centre(&[c(0.0, 0.0), c(4.0, 2.0)]), Some([2.0, 1.0]));
    }

    #[test]
    fn target_angles_run_counter_clockwise_from_the_thumb() {
        let f = cyclic_order(&[c(0.0, 50.0), c(50.0, 0.0), c(-50.0, 0.0)]);
        assert_eq!((f[0].x, f[1].x, f[2].x), (-50.0, 50.0, 0.0));
        let lim = [Limits {
            lo_mm: 0.0,
            hi_mm: 100.0,
        }; 3];
        let prob = CentreProblem {
            fingertips: &f,
            thumb: 2,
            limits: &lim,
            gamma_deg: 45.0,
            clearance_mm: 5.0,
            squeeze_mm: 0.0,
            mu: 0.5,
        };
        let (q, yaw) = target_config(&prob, [0.0, 0.0]);
        assert!((yaw - 90.0).abs() < 1e-12);
        assert_eq!(q.theta_deg, vec![0.0, 90.0, 270.0]);
        assert_eq!(q.d_mm, vec![55.0, 55.0, 55.0]);
    }
}
