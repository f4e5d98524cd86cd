//! Ferrari–Canny epsilon (L1 wrench space), specialised for the small wrench sets of a
//! planar grasp (`2n ≤ 16` points).
//!
//! Let `W = hull(w_1..w_m)`. For any direction `u` the support `h(u) = max_k u·w_k`
//! satisfies `h(u) / |u| ≥ ε` when the ball of radius ε lies in W, with equality when
//! `u` is a facet normal. Every facet normal is the normal `u = (w_j - w_i) × (w_k - w_i)`
//! of some triple of points, so
//!
//! ```text
//!   ε = max(0, min over triples (i, j, k), signs ± of  h(±u) / |u|)
//! ```
//!
//! which needs no hull construction, no adjacency and no branches on degenerate
//! (coplanar) inputs: a triple that is not a facet only gives an upper bound. If the
//! origin is not strictly inside W some facet has `h ≤ 0`, and the loop stops early
//! with 0. For `m = 6` (three contacts) this is 20 triples × 4 dot products (the
//! triple's own points share one plane value).

use super::QualityMeasure;
use crate::wrench::{EdgeWrenches, Wrench, cross, dot, sub};
use crate::{Contact, WrenchFrame};

/// Triples whose normal is shorter than this (squared) are collinear and skipped.
const DEGENERATE: f64 = 1e-20;

/// The `epsilon` measure.
pub struct Epsilon;

impl QualityMeasure for Epsilon {
    fn name(&self) -> &'static str {
        "epsilon"
    }
    fn score(&self, frame: &WrenchFrame, contacts: &[Contact]) -> f64 {
        ball_radius(EdgeWrenches::new(frame, contacts).as_slice())
    }
}

/// The radius of the largest origin-centred ball inside `hull(w)`, 0 if the origin is
/// not strictly inside.
#[inline]
pub fn ball_radius(w: &[Wrench]) -> f64 {
    let m = w.len();
    let mut best2 = f64::INFINITY; // best (h/|u|)² so far
    for i in 0..m {
        for j in i + 1..m {
            let a = sub(w[j], w[i]);
            for k in j + 1..m {
                let u = cross(a, sub(w[k], w[i]));
                let nn = dot(u, u);
                if nn < DEGENERATE {
                    continue;
                }
                // w_i, w_j, w_k all lie on the plane u·x = d0; only the others are dotted.
                let d0 = dot(u, w[i]);
                let (mut hi, mut lo) = (d0, d0);
                for (l, &p) in w.iter().enumerate() {
                    if l != i && l != j && l != k {
                        let d = dot(u, p);
                        hi = hi.max(d);
                        lo = lo.min(d);
                    }
                }
                let v = hi.min(-lo);
                if v <= 0.0 {
                    return 0.0;
                }
                if v * v < best2 * nn {
                    best2 = v * v / nn;
                }
            }
        }
    }
    if best2.is_finite() { best2.sqrt() } else { 0.0 }
}

/// The same radius through the general-purpose hull of [`crate::hull3`] (baseline).
pub fn ball_radius_baseline(w: &[Wrench]) -> f64 {
    crate::hull3::ball_radius(w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn octahedron_radius() {
        let w = [
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ];
        let expect = 1.0 / 3f64.sqrt();
        assert!((ball_radius(&w) - expect).abs() < 1e-12);
        assert!((ball_radius_baseline(&w) - expect).abs() < 1e-12);
        assert_eq!(ball_radius(&w[..5]), 0.0);
    }

    proptest! {
        #[test]
        fn agrees_with_the_general_hull(pts in prop::collection::vec(prop::array::uniform3(-1.0..1.0f64), 4..16)) {
            let fast = ball_radius(&pts);
            let slow = ball_radius_baseline(&pts);
            prop_assert!((fast - slow).abs() < 1e-9, "fast {fast} slow {slow}");
        }
    }
}
