//! The arm's workspace: the table -> base frame transform and the reach annulus, height
//! and wrist-yaw ranges of `[arm]`.
//!
//! A move is a straight line of the hand centre with height and yaw interpolated
//! linearly (what the controller executes, see `PROTOCOL.md`). Its height and yaw are
//! linear and its distance from the base axis convex along the line, so a move stays
//! inside the workspace iff both end poses do and the line's closest approach to the
//! base axis is at least the inner reach radius.

use crate::convert;
use shared::{ArmSection, CellGeometry, PoseMm, point_segment_distance};

/// A pose outside the arm's workspace.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WorkspaceError {
    /// The hand centre is outside the reach annulus.
    #[error("hand centre {r_mm:.1} mm from the base axis, outside arm.reach_mm [{lo}, {hi}]")]
    Reach {
        /// Horizontal distance from the base axis.
        r_mm: f64,
        /// Inner radius.
        lo: f64,
        /// Outer radius.
        hi: f64,
    },
    /// The height is outside `arm.z_mm`.
    #[error("height {z_mm:.1} mm outside arm.z_mm [{lo}, {hi}]")]
    Height {
        /// Height asked.
        z_mm: f64,
        /// Lowest.
        lo: f64,
        /// Highest.
        hi: f64,
    },
    /// The wrist yaw is outside `arm.yaw_deg`.
    #[error("wrist yaw {yaw_deg:.1}° (base frame) outside arm.yaw_deg [{lo}, {hi}]")]
    Yaw {
        /// Yaw asked, base frame.
        yaw_deg: f64,
        /// Lowest.
        lo: f64,
        /// Highest.
        hi: f64,
    },
    /// The straight line passes too close to the base axis.
    #[error("the straight move passes {r_mm:.1} mm from the base axis, inside arm.reach_mm's inner radius {lo}")]
    Inner {
        /// Closest approach.
        r_mm: f64,
        /// Inner radius.
        lo: f64,
    },
}

/// A table-frame pose expressed in the robot base frame.
pub fn to_base(geom: &CellGeometry, p: &PoseMm) -> PoseMm {
    let m = base_in_table(geom).inverse() * convert::iso(p);
    convert::pose_from_iso(&m, p.z_mm, p.yaw_deg - geom.base.yaw_deg)
}

/// A base-frame pose expressed in the table frame.
pub fn to_table(geom: &CellGeometry, p: &PoseMm) -> PoseMm {
    let m = base_in_table(geom) * convert::iso(p);
    convert::pose_from_iso(&m, p.z_mm, p.yaw_deg + geom.base.yaw_deg)
}

/// The robot base's planar pose in the table frame (`[cell_geometry].base`).
fn base_in_table(geom: &CellGeometry) -> nalgebra::Isometry2<f64> {
    let b = &geom.base;
    convert::iso(&PoseMm {
        x_mm: b.x_mm,
        y_mm: b.y_mm,
        z_mm: 0.0,
        yaw_deg: b.yaw_deg,
    })
}

/// Whether a table-frame pose is inside the workspace.
pub fn check_pose(arm: &ArmSection, geom: &CellGeometry, p: &PoseMm) -> Result<(), WorkspaceError> {
    let q = to_base(geom, p);
    let r_mm = q.x_mm.hypot(q.y_mm);
    let [lo, hi] = arm.reach_mm;
    if r_mm < lo - 1e-6 || r_mm > hi + 1e-6 {
        return Err(WorkspaceError::Reach { r_mm, lo, hi });
    }
    let [lo, hi] = arm.z_mm;
    if p.z_mm < lo - 1e-6 || p.z_mm > hi + 1e-6 {
        return Err(WorkspaceError::Height { z_mm: p.z_mm, lo, hi });
    }
    let [lo, hi] = arm.yaw_deg;
    if q.yaw_deg < lo - 1e-6 || q.yaw_deg > hi + 1e-6 {
        return Err(WorkspaceError::Yaw {
            yaw_deg: q.yaw_deg,
            lo,
            hi,
        });
    }
    Ok(())
}

/// The cell's fixed poses inside the workspace, before anything moves: the photo pose,
/// the drop-off, and the drop-off raised by `arm.lift_mm` (where the grasp motion retreats
/// to). The error names the key and the limit.
pub fn check_fixed_poses(arm: &ArmSection, geom: &CellGeometry) -> Result<(), String> {
    let retreat = PoseMm {
        z_mm: geom.drop_off.z_mm + arm.lift_mm,
        ..geom.drop_off
    };
    for (key, p) in [
        ("cell_geometry.photo_pose", &geom.photo_pose),
        ("cell_geometry.drop_off", &geom.drop_off),
        ("cell_geometry.drop_off raised by arm.lift_mm", &retreat),
    ] {
        check_pose(arm, geom, p).map_err(|e| {
            format!(
                "{key} (x {:.1} y {:.1} z {:.1} mm, yaw {:.1} deg) is outside the arm's workspace: {e}",
                p.x_mm, p.y_mm, p.z_mm, p.yaw_deg
            )
        })?;
    }
    Ok(())
}

/// Whether the straight move `a -> b` stays inside the workspace.
pub fn check_move(arm: &ArmSection, geom: &CellGeometry, a: &PoseMm, b: &PoseMm) -> Result<(), WorkspaceError> {
    check_pose(arm, geom, a)?;
    check_pose(arm, geom, b)?;
    let (qa, qb) = (to_base(geom, a), to_base(geom, b));
    let r_mm = point_segment_distance([0.0, 0.0], [qa.x_mm, qa.y_mm], [qb.x_mm, qb.y_mm]);
    if r_mm < arm.reach_mm[0] - 1e-6 {
        return Err(WorkspaceError::Inner {
            r_mm,
            lo: arm.reach_mm[0],
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fixed_poses_are_checked_naming_the_key() {
        let (arm, geom) = (ArmSection::default(), CellGeometry::default());
        check_fixed_poses(&arm, &geom).unwrap();
        let far = CellGeometry {
            drop_off: PoseMm {
                y_mm: 5500.0,
                ..geom.drop_off
            },
            ..geom.clone()
        };
        let e = check_fixed_poses(&arm, &far).unwrap_err();
        assert!(
            e.starts_with("cell_geometry.drop_off (x") && e.contains("arm.reach_mm"),
            "{e}"
        );
        let high = CellGeometry {
            drop_off: PoseMm {
                z_mm: arm.z_mm[1] - arm.lift_mm / 2.0,
                ..geom.drop_off
            },
            ..geom.clone()
        };
        let e = check_fixed_poses(&arm, &high).unwrap_err();
        assert!(e.contains("raised by arm.lift_mm") && e.contains("arm.z_mm"), "{e}");
    }

    #[test]
    fn frames_round_trip_and_limits_are_named() {
        let geom = CellGeometry {
            base: shared::Frame2 {
                x_mm: 100.0,
                y_mm: 50.0,
                yaw_deg: 90.0,
            },
            ..CellGeometry::default()
        };
        let p = PoseMm {
            x_mm: 100.0,
            y_mm: 450.0,
            z_mm: 200.0,
            yaw_deg: 120.0,
        };
        let q = to_base(&geom, &p);
        assert!(
            (q.x_mm - 400.0).abs() < 1e-9 && q.y_mm.abs() < 1e-9 && (q.yaw_deg - 30.0).abs() < 1e-9,
            "{q:?}"
        );
        let back = to_table(&geom, &q);
        assert!((back.x_mm - p.x_mm).abs() < 1e-9 && (back.yaw_deg - p.yaw_deg).abs() < 1e-9);
        let arm = ArmSection::default();
        check_pose(&arm, &geom, &p).unwrap();
        let far = PoseMm { y_mm: 1500.0, ..p };
        assert!(matches!(
            check_pose(&arm, &geom, &far),
            Err(WorkspaceError::Reach { .. })
        ));
        let a = PoseMm {
            x_mm: 400.0,
            y_mm: 50.0,
            ..p
        };
        let b = PoseMm {
            x_mm: -200.0,
            y_mm: 50.0,
            ..p
        };
        assert!(matches!(
            check_move(&arm, &geom, &a, &b),
            Err(WorkspaceError::Inner { .. })
        ));
    }
}
