//! The centres from which a grasp of three or more fingertips is penetrating, whatever the
//! hand: a convex polygon, clipped in microseconds, so that a grasp no hand centre can take
//! is rejected once, before the feasible region of each fingertip set and thumb assignment
//! ([`super::region::feasible_region`], polygon boolean operations) is built.
//!
//! Of the constraints on the centre `P` (see [`super`]) two depend on the fingertips alone:
//!
//! * `P` strictly left of every chord `f_j → f_{j+1}` (the fingertips in cyclic order): a
//!   half-plane each;
//! * every closing direction `P − f_j` within `α = atan(μ)` of the inward normal `−n_j`:
//!   `P` in the wedge with apex `f_j` and sides at angles `θ_j ∓ α`, `θ_j` the angle of `−n_j`,
//!   which for `α < 90°` is the intersection of two half-planes,
//!   `(d_j⁻ × (P − f_j)) ≥ 0` and `(d_j⁺ × (P − f_j)) ≤ 0`, `d_j^∓ = (cos(θ_j ∓ α), sin(θ_j ∓ α))`.
//!
//! Their intersection `W` is convex; it is clipped from a square around the fingertips by
//! each half-plane in turn (Sutherland–Hodgman). The region `A` of eq. (7) lies in `W`, so
//! `W = ∅` means no centre is valid for any fingertip set or thumb assignment. (The wedges
//! are unbounded here; [`super::region`] cuts them at a finite reach, a smaller set.)

use crate::{Contact, Rejection};
use shared::signed_area;

/// Areas below this (mm²) count as empty: a polygon of zero width left by rounding.
pub const EMPTY_MM2: f64 = 1e-9;

/// The convex region `W` (counter-clockwise vertices) of the centres from which the
/// fingertips `f` (cyclic order, at least three) penetrate with friction coefficient `mu`,
/// or the constraint that left it empty: [`Rejection::NotPenetrating`] (the chords) or
/// [`Rejection::ClosingOutsideFrictionCone`] (the wedges, clipped after the chords).
pub fn penetration_region(f: &[Contact], mu: f64) -> Result<Vec<[f64; 2]>, Rejection> {
    if f.len() < 3 {
        return Err(Rejection::NotPenetrating);
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for c in f {
        lo = [lo[0].min(c.x), lo[1].min(c.y)];
        hi = [hi[0].max(c.x), hi[1].max(c.y)];
    }
    let m = (hi[0] - lo[0]).max(hi[1] - lo[1]) + 1.0;
    let mut w = vec![
        [lo[0] - m, lo[1] - m],
        [hi[0] + m, lo[1] - m],
        [hi[0] + m, hi[1] + m],
        [lo[0] - m, hi[1] + m],
    ];
    let n = f.len();
    for j in 0..n {
        let (a, b) = (f[j].pos(), f[(j + 1) % n].pos());
        w = clip_left(&w, a, [b[0] - a[0], b[1] - a[1]]);
        if signed_area(&w) <= EMPTY_MM2 {
            return Err(Rejection::NotPenetrating);
        }
    }
    let alpha = mu.atan();
    for c in f {
        let axis = (-c.ny).atan2(-c.nx);
        let p = c.pos();
        let (lo_dir, hi_dir) = (axis - alpha, axis + alpha);
        // left of the ray at θ − α, right of the ray at θ + α (its reverse's left)
        w = clip_left(&w, p, [lo_dir.cos(), lo_dir.sin()]);
        w = clip_left(&w, p, [-hi_dir.cos(), -hi_dir.sin()]);
        if signed_area(&w) <= EMPTY_MM2 {
            return Err(Rejection::ClosingOutsideFrictionCone);
        }
    }
    Ok(w)
}

/// The part of the convex polygon `poly` on the left of (or on) the line through `a` with
/// direction `d`: one Sutherland–Hodgman step.
fn clip_left(poly: &[[f64; 2]], a: [f64; 2], d: [f64; 2]) -> Vec<[f64; 2]> {
    let side = |p: [f64; 2]| d[0] * (p[1] - a[1]) - d[1] * (p[0] - a[0]);
    let mut out = Vec::with_capacity(poly.len() + 1);
    for i in 0..poly.len() {
        let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
        let (sp, sq) = (side(p), side(q));
        if sp >= 0.0 {
            out.push(p);
        }
        if (sp >= 0.0) != (sq >= 0.0) {
            let t = sp / (sp - sq);
            out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::centre::constraints::check_centre;
    use crate::centre::{CentreProblem, cyclic_order};
    use rand::{Rng, SeedableRng};
    use shared::Limits;

    /// A fingertip at angle `t` (degrees) on a circle of radius 50 with its normal turned
    /// `tilt` degrees from the outward radial one.
    fn on_circle(t: f64, tilt: f64) -> Contact {
        let (t, n) = (t.to_radians(), (t + tilt).to_radians());
        Contact {
            x: 50.0 * t.cos(),
            y: 50.0 * t.sin(),
            nx: n.cos(),
            ny: n.sin(),
        }
    }

    /// Whether `p` lies in the convex counter-clockwise polygon `w` (boundary included, to
    /// rounding).
    fn contains(w: &[[f64; 2]], p: [f64; 2]) -> bool {
        let n = w.len();
        (0..n).all(|i| {
            let (a, b) = (w[i], w[(i + 1) % n]);
            (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= -1e-9
        })
    }

    #[test]
    fn three_fingertips_on_a_circle_see_its_centre() {
        let f = cyclic_order(&[on_circle(0.0, 0.0), on_circle(120.0, 0.0), on_circle(240.0, 0.0)]);
        let w = penetration_region(&f, 0.5).unwrap();
        assert!(contains(&w, [0.0, 0.0]));
        assert!(!contains(&w, [60.0, 0.0]));
        assert!(signed_area(&w) > 0.0);
    }

    #[test]
    fn normals_turned_past_the_friction_angle_leave_no_centre() {
        // every normal turned 40° one way: with μ = 0.5 (26.6°) no wedge contains the centre,
        // and they cannot meet inside the triangle
        let f = cyclic_order(&[on_circle(0.0, 40.0), on_circle(120.0, 40.0), on_circle(240.0, 40.0)]);
        assert_eq!(penetration_region(&f, 0.5), Err(Rejection::ClosingOutsideFrictionCone));
        // with μ = 1 (45°) they do
        assert!(penetration_region(&f, 1.0).is_ok());
    }

    #[test]
    fn fingertips_on_one_side_do_not_penetrate() {
        // clockwise listing: the centre would have to be right of every chord
        let f = [on_circle(0.0, 0.0), on_circle(240.0, 0.0), on_circle(120.0, 0.0)];
        assert_eq!(penetration_region(&f, 0.5), Err(Rejection::NotPenetrating));
    }

    /// The region holds every centre the exact check accepts, for any hand: a random
    /// fingertip triple and random centres, checked against generous limits.
    #[test]
    fn no_valid_centre_lies_outside_the_region() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let limits = [Limits {
            lo_mm: 0.0,
            hi_mm: 1000.0,
        }; 3];
        let (mut valid, mut empty) = (0, 0);
        for _ in 0..400 {
            let f = cyclic_order(&[0, 1, 2].map(|_| on_circle(rng.gen_range(0.0..360.0), rng.gen_range(-60.0..60.0))));
            let problem = CentreProblem {
                fingertips: &f,
                thumb: 0,
                limits: &limits,
                gamma_deg: 1.0,
                clearance_mm: 0.0,
                squeeze_mm: 0.0,
                mu: 0.5,
            };
            let w = penetration_region(&f, 0.5);
            empty += usize::from(w.is_err());
            for _ in 0..50 {
                let p = [rng.gen_range(-60.0..60.0), rng.gen_range(-60.0..60.0)];
                if check_centre(&problem, p).is_ok() {
                    valid += 1;
                    let w = w
                        .as_ref()
                        .unwrap_or_else(|r| panic!("{p:?} valid, region empty: {r:?}"));
                    assert!(contains(w, p), "valid centre {p:?} outside the region {w:?}");
                }
            }
        }
        // both cases occur
        assert!(valid > 100 && empty > 20, "valid {valid}, empty {empty}");
    }
}
