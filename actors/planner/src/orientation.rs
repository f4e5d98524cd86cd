//! Orientation planning (report §IV-A): rotation steps, each finger at most once.
//!
//! A rotation step presses finger `j`, sweeps it to its target and releases it. It is
//! legal when no other digit lies within `gamma` of the swept interval
//! ([`shared::sweep_is_clear`]). Theorem 1 of the report shows that some remaining
//! finger can always be rotated directly while fingers keep their counter-clockwise
//! order, so the *first-possible first-change* rule below (take the lowest-numbered
//! finger whose sweep is clear, repeat) rotates every finger exactly once.

use shared::{ANGLE_TOL_DEG, HandConfig, sweep_is_clear};

/// Orientation planning failed: no remaining finger can move (only possible when the
/// start or target violates the gap rule, which validation rejects first).
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("no finger can rotate to its target from theta_deg = {theta_deg:?} (remaining fingers {remaining:?})")]
pub struct OrientationError {
    /// Angles when the planner got stuck.
    pub theta_deg: Vec<f64>,
    /// Fingers not yet at their targets.
    pub remaining: Vec<usize>,
}

/// Targets are matched to fingers in counter-clockwise order: the finger entries of the
/// target are sorted by angle (each keeping its extension), the thumb stays first.
pub fn order_target(target: &HandConfig) -> HandConfig {
    let n = target.theta_deg.len().min(target.d_mm.len());
    let mut fingers: Vec<(f64, f64)> = (1..n).map(|i| (target.theta_deg[i], target.d_mm[i])).collect();
    fingers.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = HandConfig::new(vec![target.theta_deg[0]], vec![target.d_mm[0]]);
    for (t, d) in fingers {
        out.theta_deg.push(t);
        out.d_mm.push(d);
    }
    out
}

/// Fingers whose angle differs from the target.
pub fn fingers_to_rotate(theta_deg: &[f64], target_deg: &[f64]) -> Vec<usize> {
    (1..theta_deg.len())
        .filter(|&j| (theta_deg[j] - target_deg[j]).abs() > ANGLE_TOL_DEG)
        .collect()
}

/// The order in which to rotate the remaining fingers from `theta_deg` to `target_deg`
/// (first-possible first-change). Every finger in the result is rotated exactly once.
pub fn rotation_order(theta_deg: &[f64], target_deg: &[f64], gamma_deg: f64) -> Result<Vec<usize>, OrientationError> {
    let mut theta = theta_deg.to_vec();
    let mut remaining = fingers_to_rotate(&theta, target_deg);
    let mut order = Vec::with_capacity(remaining.len());
    while !remaining.is_empty() {
        let Some(pos) = remaining
            .iter()
            .position(|&j| sweep_is_clear(&theta, j, target_deg[j], gamma_deg))
        else {
            return Err(OrientationError {
                theta_deg: theta,
                remaining,
            });
        };
        let j = remaining.remove(pos);
        theta[j] = target_deg[j];
        order.push(j);
    }
    Ok(order)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn report_example_rotates_finger_two_first() {
        assert_eq!(
            rotation_order(&[0.0, 60.0, 110.0], &[0.0, 180.0, 270.0], 45.0).unwrap(),
            vec![2, 1]
        );
    }

    #[test]
    fn fingers_already_in_place_are_left_alone() {
        assert_eq!(
            rotation_order(&[0.0, 90.0, 200.0], &[0.0, 90.0, 250.0], 45.0).unwrap(),
            vec![2]
        );
        assert!(rotation_order(&[0.0, 90.0], &[0.0, 90.0], 45.0).unwrap().is_empty());
    }

    #[test]
    fn targets_are_matched_counter_clockwise() {
        let t = order_target(&HandConfig::new(vec![0.0, 270.0, 100.0], vec![1.0, 2.0, 3.0]));
        assert_eq!(t.theta_deg, vec![0.0, 100.0, 270.0]);
        assert_eq!(t.d_mm, vec![1.0, 3.0, 2.0]);
    }
}
