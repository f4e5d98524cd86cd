//! The cheap force-closure test run before any scoring.
//!
//! 1. The contacts' force cones must positively span the plane: sorted by angle, the
//!    cone-edge directions leave no gap of π or more (else some force direction can
//!    never be resisted). O(n log n), no wrenches needed.
//! 2. The origin must lie strictly inside the hull of the primitive wrenches; this is
//!    [`super::epsilon::ball_radius`] > 0, which stops at the first separating plane.

use crate::wrench::EdgeWrenches;
use crate::{Contact, Rejection, WrenchFrame};

/// `Ok` if the grasp is force-closure, else the reason.
pub fn force_closure(frame: &WrenchFrame, contacts: &[Contact]) -> Result<(), Rejection> {
    if !forces_span_plane(frame.mu, contacts) {
        return Err(Rejection::ForcesDoNotSpan);
    }
    if super::epsilon::ball_radius(EdgeWrenches::new(frame, contacts).as_slice()) > 0.0 {
        Ok(())
    } else {
        Err(Rejection::NoForceClosure)
    }
}

/// Whether the friction cones (edges at ±atan mu about the inward normals) positively
/// span the plane of forces.
pub fn forces_span_plane(mu: f64, contacts: &[Contact]) -> bool {
    let alpha = mu.atan();
    let mut ang = [0.0f64; 16];
    let m = 2 * contacts.len();
    for (i, c) in contacts.iter().enumerate() {
        let t = (-c.ny).atan2(-c.nx);
        ang[2 * i] = t - alpha;
        ang[2 * i + 1] = t + alpha;
    }
    let a = &mut ang[..m];
    for v in a.iter_mut() {
        *v = v.rem_euclid(std::f64::consts::TAU);
    }
    a.sort_by(f64::total_cmp);
    let mut max_gap = a[0] + std::f64::consts::TAU - a[m - 1];
    for k in 1..m {
        max_gap = max_gap.max(a[k] - a[k - 1]);
    }
    // Cones of half-angle alpha also cover the inside of each [t - alpha, t + alpha]:
    // the gap test on edges alone is exact because a gap inside a cone is not a gap.
    max_gap < std::f64::consts::PI - 1e-12
}
