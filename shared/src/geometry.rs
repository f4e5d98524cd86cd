//! Angular geometry of the circular rail: the collision rule for a finger's sweep.

/// Tolerance on extensions, in millimetres, used by every comparison against a limit
/// and by the validator's end check.
pub const DIST_TOL_MM: f64 = 1e-6;

/// Tolerance on angles, in degrees, used by the gap rule and the validator's end check.
pub const ANGLE_TOL_DEG: f64 = 1e-6;

/// Whether finger `j` can sweep from its current angle `theta_deg[j]` to `to_deg`.
///
/// The rail is a circle, but no finger may pass the thumb, so a finger's angle lives in
/// the open interval `(0°, 360°)` and its sweep is the plain interval
/// `[min(a, b), max(a, b)]`. Every other digit `k` (the thumb counted both at `0°` and
/// at `360°`) must stay at least `gamma_deg` away from every point of that interval:
///
/// ```text
///   theta_k <= min(a, b) - gamma   or   theta_k >= max(a, b) + gamma
/// ```
///
/// This is the report's rotation-step condition (§IV-A) with the 45° wedge of every
/// digit generalised to `gamma`. Comparisons allow [`ANGLE_TOL_DEG`].
///
/// ```
/// // (0, 60, 110) -> finger 1 cannot reach 180 (it would pass finger 2 at 110)...
/// assert!(!shared::sweep_is_clear(&[0.0, 60.0, 110.0], 1, 180.0, 45.0));
/// // ...but finger 2 can reach 270.
/// assert!(shared::sweep_is_clear(&[0.0, 60.0, 110.0], 2, 270.0, 45.0));
/// ```
pub fn sweep_is_clear(theta_deg: &[f64], j: usize, to_deg: f64, gamma_deg: f64) -> bool {
    let from = theta_deg[j];
    let (lo, hi) = if from <= to_deg { (from, to_deg) } else { (to_deg, from) };
    if lo < gamma_deg - ANGLE_TOL_DEG || hi > 360.0 - gamma_deg + ANGLE_TOL_DEG {
        return false; // too close to (or through) the thumb at 0° / 360°
    }
    theta_deg.iter().enumerate().all(|(k, &phi)| {
        k == j || k == 0 || phi <= lo - gamma_deg + ANGLE_TOL_DEG || phi >= hi + gamma_deg - ANGLE_TOL_DEG
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_respects_thumb_on_both_sides() {
        assert!(sweep_is_clear(&[0.0, 90.0], 1, 45.0, 45.0));
        assert!(!sweep_is_clear(&[0.0, 90.0], 1, 44.0, 45.0));
        assert!(sweep_is_clear(&[0.0, 90.0], 1, 315.0, 45.0));
        assert!(!sweep_is_clear(&[0.0, 90.0], 1, 316.0, 45.0));
    }

    #[test]
    fn sweep_keeps_gap_to_neighbours_at_both_ends() {
        let th = [0.0, 90.0, 180.0, 270.0];
        assert!(sweep_is_clear(&th, 2, 135.0, 45.0));
        assert!(!sweep_is_clear(&th, 2, 134.0, 45.0));
        assert!(sweep_is_clear(&th, 2, 225.0, 45.0));
        assert!(!sweep_is_clear(&th, 2, 226.0, 45.0));
    }
}
