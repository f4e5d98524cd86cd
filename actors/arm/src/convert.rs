//! The one place where the crate's three number worlds meet.
//!
//! * Interfaces (config, protocol, plans) speak plain `f64` millimetres and degrees
//!   ([`shared::PoseMm`], `[f64; 2]`).
//! * Frame algebra (table frame <-> robot base frame) uses nalgebra 0.35
//!   (`Isometry2<f64>`), the workspace's linear-algebra crate.
//! * Collision queries use parry2d 0.31, which is built on glam (`f32`, radians): its
//!   `Pose`/`Vector` do not mix with nalgebra's, so every value crosses here and nowhere
//!   else. `f32` keeps about 0.06 µm at 1 m, far below every clearance of the cell.

use nalgebra::{Isometry2, Point2, Vector2};
use parry2d::math::{Pose, Vector};
use shared::PoseMm;

/// The planar part of a pose as a nalgebra isometry (mm, radians inside).
pub fn iso(p: &PoseMm) -> Isometry2<f64> {
    Isometry2::new(Vector2::new(p.x_mm, p.y_mm), p.yaw_deg.to_radians())
}

/// A pose from a nalgebra isometry and a height; the yaw is `yaw_hint_deg` plus the
/// isometry's angle relative to it, so unwrapped yaws (beyond ±180°) survive.
pub fn pose_from_iso(m: &Isometry2<f64>, z_mm: f64, yaw_hint_deg: f64) -> PoseMm {
    let a = m.rotation.angle().to_degrees();
    let yaw_deg = yaw_hint_deg + wrap_deg(a - yaw_hint_deg);
    PoseMm {
        x_mm: m.translation.x,
        y_mm: m.translation.y,
        z_mm,
        yaw_deg,
    }
}

/// `a` wrapped into `(-180, 180]` degrees.
pub fn wrap_deg(a: f64) -> f64 {
    let w = a.rem_euclid(360.0);
    if w > 180.0 { w - 360.0 } else { w }
}

/// A point for nalgebra.
pub fn point(p: [f64; 2]) -> Point2<f64> {
    Point2::new(p[0], p[1])
}

/// A point or vector for parry.
pub fn vec(p: [f64; 2]) -> Vector {
    Vector::new(p[0] as f32, p[1] as f32)
}

/// A parry pose from a table-frame position and yaw in degrees.
pub fn parry_pose(x_mm: f64, y_mm: f64, yaw_deg: f64) -> Pose {
    Pose::new(vec([x_mm, y_mm]), yaw_deg.to_radians() as f32)
}

/// The parry pose of a hand pose (its planar part).
pub fn parry_hand_pose(p: &PoseMm) -> Pose {
    parry_pose(p.x_mm, p.y_mm, p.yaw_deg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_keep_unwrapped_yaw() {
        let p = PoseMm {
            x_mm: 10.0,
            y_mm: -3.0,
            z_mm: 7.0,
            yaw_deg: 350.0,
        };
        let q = pose_from_iso(&iso(&p), p.z_mm, 340.0);
        assert!(
            (q.yaw_deg - 350.0).abs() < 1e-9 && (q.x_mm - 10.0).abs() < 1e-12,
            "{q:?}"
        );
        let pp = parry_hand_pose(&p);
        let t = pp.transform_point(vec([1.0, 0.0]));
        let n = iso(&p) * point([1.0, 0.0]);
        assert!((t.x as f64 - n.x).abs() < 1e-4 && (t.y as f64 - n.y).abs() < 1e-4);
        assert_eq!(wrap_deg(190.0), -170.0);
        assert_eq!(wrap_deg(-180.0), 180.0);
    }
}
