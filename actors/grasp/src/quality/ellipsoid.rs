//! Grasp-matrix measures: G is the 3×2n matrix whose columns are each contact's normal
//! and tangential unit-force wrenches ([`WrenchFrame::basis_wrenches`]). The force
//! ellipsoid `{G f : |f| ≤ 1}` has volume proportional to `sqrt(det(G Gᵀ))`
//! (`ellipsoid-volume`) and smallest semi-axis `σ_min(G) = sqrt(λ_min(G Gᵀ))`
//! (`ellipsoid-min-sv`). Both are 0 without force closure (checked with the fast
//! epsilon test first), since an ellipsoid alone does not know about friction.

use super::QualityMeasure;
use crate::wrench::EdgeWrenches;
use crate::{Contact, WrenchFrame};

/// The `ellipsoid-volume` measure.
pub struct EllipsoidVolume;
/// The `ellipsoid-min-sv` measure.
pub struct EllipsoidMinSv;

impl QualityMeasure for EllipsoidVolume {
    fn name(&self) -> &'static str {
        "ellipsoid-volume"
    }
    fn score(&self, frame: &WrenchFrame, contacts: &[Contact]) -> f64 {
        if !has_closure(frame, contacts) {
            return 0.0;
        }
        det3(&gram(frame, contacts)).max(0.0).sqrt()
    }
}

impl QualityMeasure for EllipsoidMinSv {
    fn name(&self) -> &'static str {
        "ellipsoid-min-sv"
    }
    fn score(&self, frame: &WrenchFrame, contacts: &[Contact]) -> f64 {
        if !has_closure(frame, contacts) {
            return 0.0;
        }
        min_eigen_sym3(&gram(frame, contacts)).max(0.0).sqrt()
    }
}

fn has_closure(frame: &WrenchFrame, contacts: &[Contact]) -> bool {
    super::epsilon::ball_radius(EdgeWrenches::new(frame, contacts).as_slice()) > 0.0
}

/// `G Gᵀ = Σ_k g_k g_kᵀ` over the 2n basis wrenches.
pub fn gram(frame: &WrenchFrame, contacts: &[Contact]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for c in contacts {
        for g in frame.basis_wrenches(c) {
            for r in 0..3 {
                for s in 0..3 {
                    m[r][s] += g[r] * g[s];
                }
            }
        }
    }
    m
}

/// Determinant of a 3×3 matrix.
pub fn det3(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// Smallest eigenvalue of a symmetric 3×3 matrix (closed form, trigonometric method).
pub fn min_eigen_sym3(a: &[[f64; 3]; 3]) -> f64 {
    let p1 = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    let q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
    if p1 <= 1e-30 * (q * q).max(1e-300) {
        return a[0][0].min(a[1][1]).min(a[2][2]);
    }
    let p2 = (a[0][0] - q).powi(2) + (a[1][1] - q).powi(2) + (a[2][2] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    let mut b = *a;
    for (i, row) in b.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (*v - if i == j { q } else { 0.0 }) / p;
        }
    }
    let r = (det3(&b) / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    // eigenvalues q + 2p cos(phi + 2πk/3); the smallest is k = 1.
    q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_eigen_of_known_matrices() {
        let d = [[3.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0]];
        assert!((min_eigen_sym3(&d) - 1.0).abs() < 1e-12);
        // [[2,1,0],[1,2,0],[0,0,5]]: eigenvalues 1, 3, 5.
        let m = [[2.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 5.0]];
        assert!((min_eigen_sym3(&m) - 1.0).abs() < 1e-12);
        assert!((det3(&m) - 15.0).abs() < 1e-12);
    }
}
