//! The exact test of one centre against every constraint of [`super`] (no polygons).

use super::CentreProblem;
use crate::Rejection;

/// Angular tolerance of the exact checks, degrees.
pub const ANGLE_TOL_DEG: f64 = 1e-9;

/// `Ok` if `p` satisfies every constraint, else the first one it violates, in pipeline
/// order (that of [`Rejection`]): limits (1)–(2), penetration, friction cone, angle gap (3).
pub fn check_centre(problem: &CentreProblem, p: [f64; 2]) -> Result<(), Rejection> {
    let f = problem.fingertips;
    let n = f.len();
    if !p[0].is_finite() || !p[1].is_finite() || n < 2 {
        return Err(Rejection::NotPenetrating);
    }
    // Extension limits, eq. (1)-(2).
    for (j, c) in f.iter().enumerate() {
        let l = problem.limits_at(j);
        let d = (c.x - p[0]).hypot(c.y - p[1]);
        if d + problem.clearance_mm > l.hi_mm + shared::DIST_TOL_MM
            || d - problem.squeeze_mm < l.lo_mm - shared::DIST_TOL_MM
        {
            return Err(Rejection::UnreachableLimits);
        }
    }
    // Penetration: relative interior of the hull, seen in the cyclic order.
    if n == 2 {
        let (a, b) = (f[0].pos(), f[1].pos());
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let len2 = ex * ex + ey * ey;
        let t = ((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / len2;
        let off = ((p[0] - a[0]) * ey - (p[1] - a[1]) * ex).abs() / len2.sqrt();
        if !(t > 1e-9 && t < 1.0 - 1e-9 && off <= 1e-9 * len2.sqrt().max(1.0)) {
            return Err(Rejection::NotPenetrating);
        }
    } else {
        let mut total = 0.0;
        for j in 0..n {
            let gap = ccw_gap_deg(p, f[j].pos(), f[(j + 1) % n].pos());
            if !(gap > ANGLE_TOL_DEG && gap < 180.0 - ANGLE_TOL_DEG) {
                return Err(Rejection::NotPenetrating);
            }
            total += gap;
        }
        if (total - 360.0).abs() > 1e-6 {
            return Err(Rejection::NotPenetrating); // winds twice (a star order)
        }
    }
    // Closing directions inside the friction cones.
    let alpha = problem.mu.atan().to_degrees();
    for c in f {
        let (dx, dy) = (p[0] - c.x, p[1] - c.y);
        let cos = (-(dx * c.nx + dy * c.ny) / dx.hypot(dy)).clamp(-1.0, 1.0);
        if cos.acos().to_degrees() > alpha + ANGLE_TOL_DEG {
            return Err(Rejection::ClosingOutsideFrictionCone);
        }
    }
    // Angle between neighbouring digits, eq. (3)-(6).
    for j in 0..n {
        if ccw_gap_deg(p, f[j].pos(), f[(j + 1) % n].pos()) < problem.gamma_deg - ANGLE_TOL_DEG {
            return Err(Rejection::AngleGap);
        }
    }
    Ok(())
}

/// The counter-clockwise angle from direction `a − p` to direction `b − p`, in `[0, 360)`.
pub fn ccw_gap_deg(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ta = (a[1] - p[1]).atan2(a[0] - p[0]);
    let tb = (b[1] - p[1]).atan2(b[0] - p[0]);
    (tb - ta).to_degrees().rem_euclid(360.0)
}
