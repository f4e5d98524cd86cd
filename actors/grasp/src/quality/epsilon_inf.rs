//! The L∞ epsilon: the radius of the largest origin-centred ball inside the Minkowski
//! sum `W∞ = Σ_i hull(0, w_i+, w_i-)` of the contacts' friction-cone triangles (the
//! wrench space when every finger may push with unit force independently, GraspIt's
//! "L-infinity" space).
//!
//! The support of a Minkowski sum is the sum of supports,
//! `h(u) = Σ_i max(0, u·w_i+, u·w_i-)`, and every facet of a sum of polygons in 3-D is
//! spanned by two edges of the summands, so its normal is the cross product of two of
//! the `3n` edge directions `w_i+`, `w_i-`, `w_i- − w_i+`. As for [`super::epsilon`]:
//!
//! ```text
//!   ε∞ = max(0, min over edge pairs (e, f), signs ± of  h(±(e × f)) / |e × f|)
//! ```
//!
//! The baseline builds the hull of all `3^n` vertex sums with [`crate::hull3`].

use super::QualityMeasure;
use crate::wrench::{EdgeWrenches, Wrench, cross, dot, sub};
use crate::{Contact, WrenchFrame};

const DEGENERATE: f64 = 1e-20;

/// The `epsilon-inf` measure.
pub struct EpsilonInf;

impl QualityMeasure for EpsilonInf {
    fn name(&self) -> &'static str {
        "epsilon-inf"
    }
    fn score(&self, frame: &WrenchFrame, contacts: &[Contact]) -> f64 {
        ball_radius_inf(EdgeWrenches::new(frame, contacts).as_slice())
    }
}

/// ε∞ for edge wrenches given in pairs (`w[2i]`, `w[2i + 1]` of contact `i`).
#[inline]
pub fn ball_radius_inf(w: &[Wrench]) -> f64 {
    let n = w.len() / 2;
    let mut edges = [[0.0; 3]; 24];
    for i in 0..n {
        edges[3 * i] = w[2 * i];
        edges[3 * i + 1] = w[2 * i + 1];
        edges[3 * i + 2] = sub(w[2 * i + 1], w[2 * i]);
    }
    let e = &edges[..3 * n];
    let mut best2 = f64::INFINITY;
    for p in 0..e.len() {
        for q in p + 1..e.len() {
            let u = cross(e[p], e[q]);
            let nn = dot(u, u);
            if nn < DEGENERATE {
                continue;
            }
            let (mut hp, mut hm) = (0.0, 0.0);
            for i in 0..n {
                let a = dot(u, w[2 * i]);
                let b = dot(u, w[2 * i + 1]);
                hp += a.max(b).max(0.0);
                hm += (-a).max(-b).max(0.0);
            }
            let v: f64 = hp.min(hm);
            if v <= 1e-15 {
                return 0.0;
            }
            if v * v < best2 * nn {
                best2 = v * v / nn;
            }
        }
    }
    if best2.is_finite() { best2.sqrt() } else { 0.0 }
}

/// Baseline: the hull of all `3^n` sums of one point per triangle.
pub fn ball_radius_inf_baseline(w: &[Wrench]) -> f64 {
    let n = w.len() / 2;
    let mut sums = vec![[0.0; 3]];
    for i in 0..n {
        let mut next = Vec::with_capacity(sums.len() * 3);
        for s in &sums {
            next.push(*s);
            for p in [w[2 * i], w[2 * i + 1]] {
                next.push([s[0] + p[0], s[1] + p[1], s[2] + p[2]]);
            }
        }
        sums = next;
    }
    crate::hull3::ball_radius(&sums)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn agrees_with_the_general_hull(
            pairs in prop::collection::vec((prop::array::uniform3(-1.0..1.0f64), prop::array::uniform3(-1.0..1.0f64)), 2..5)
        ) {
            // two wrenches per contact, 2 to 4 contacts
            let w: Vec<Wrench> = pairs.iter().flat_map(|(a, b)| [*a, *b]).collect();
            let fast = ball_radius_inf(&w);
            let slow = ball_radius_inf_baseline(&w);
            prop_assert!((fast - slow).abs() < 1e-9, "fast {fast} slow {slow}");
        }
    }
}
