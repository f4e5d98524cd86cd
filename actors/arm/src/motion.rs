//! The motion model: how long the controller takes for one move.
//!
//! A *travel* move runs the hand centre's straight line and the wrist yaw each on a
//! trapezoidal velocity profile (cruise speed `v`, acceleration `a`), synchronised so
//! both end together:
//!
//! ```text
//! t(L; v, a) = L / v + v / a        if L >= v² / a   (reaches cruise speed)
//!            = 2 sqrt(L / a)        otherwise        (triangular profile)
//! t_travel   = max(t(|Δx|; linear_mm_s, linear_mm_s2), t(|Δψ|; yaw_deg_s, yaw_deg_s2))
//! ```
//!
//! The knob's moves against a face run at constant low speed (force-limited contact, no
//! profile): `t_press = |Δx| / press_mm_s`, and a rotate (the wrist turning with a knob
//! held) `t_rotate = |Δψ| / rotate_deg_s`. The simulated arm sleeps exactly these times
//! (divided by its time scale), so they are also what the simulated world measures.

use serde::{Deserialize, Serialize};
use shared::{ArmSection, PoseMm};

/// The speed class of a move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Speed {
    /// Free motion: trapezoidal profiles at the cruise speeds.
    Travel,
    /// A knob moving to, into or out of a face: `press_mm_s`.
    Press,
    /// The wrist turning while a knob is held: `rotate_deg_s`.
    Rotate,
}

/// Duration of a trapezoidal (or triangular) profile over `l`, seconds.
pub fn profile_s(l: f64, v: f64, a: f64) -> f64 {
    let l = l.abs();
    if l <= 0.0 {
        0.0
    } else if l >= v * v / a {
        l / v + v / a
    } else {
        2.0 * (l / a).sqrt()
    }
}

/// Duration of the move `from -> to` at `speed`, seconds.
pub fn duration_s(arm: &ArmSection, from: &PoseMm, to: &PoseMm, speed: Speed) -> f64 {
    let dist = ((to.x_mm - from.x_mm).powi(2) + (to.y_mm - from.y_mm).powi(2) + (to.z_mm - from.z_mm).powi(2)).sqrt();
    let dyaw = (to.yaw_deg - from.yaw_deg).abs();
    match speed {
        Speed::Travel => {
            profile_s(dist, arm.linear_mm_s, arm.linear_mm_s2).max(profile_s(dyaw, arm.yaw_deg_s, arm.yaw_deg_s2))
        }
        Speed::Press => dist / arm.press_mm_s,
        Speed::Rotate => dyaw / arm.rotate_deg_s + dist / arm.press_mm_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_are_continuous_at_the_switch() {
        let (v, a) = (250.0, 500.0);
        let l = v * v / a;
        assert!((profile_s(l, v, a) - profile_s(l - 1e-9, v, a)).abs() < 1e-6);
        assert!((profile_s(500.0, v, a) - 2.5).abs() < 1e-12);
        assert!((profile_s(31.25, v, a) - 0.5).abs() < 1e-12);
        let arm = ArmSection::default();
        let p = PoseMm::default();
        let q = PoseMm { yaw_deg: 90.0, ..p };
        // 90° at 90°/s with 180°/s²: reaches cruise exactly -> 1 + 0.5 s
        assert!((duration_s(&arm, &p, &q, Speed::Travel) - 1.5).abs() < 1e-12);
        assert!((duration_s(&arm, &p, &q, Speed::Rotate) - 3.0).abs() < 1e-12);
    }
}
