//! Centres that leave one finger as it is: no press for it in the procedure.
//!
//! Every finger whose angle changes, or whose extension relative to the thumb's changes,
//! must be pressed at least once on the way to a target (`planner::lower_bound`), and a
//! press costs `press_s + switch_s + release_s` (4.36 s of the shipped time model, more than
//! most motor travel). A centre `p` leaves finger `j` alone when its target angle and
//! relative extension are the current ones:
//!
//! ```text
//! θ_j(p) = ∠ccw(f_0 − p, f_j − p) = θ_j,cur            (angle from the thumb's fingertip f_0)
//! g(p)   = |f_j − p| − |f_0 − p| − (d_j,cur − d_0,cur) = 0   (the clearance c cancels)
//! ```
//!
//! **The angle condition is an arc** (inscribed-angle theorem). In the frame with the chord
//! `f_0 f_j` from `(−1, 0)` to `(1, 0)` (unit: half its length `ℓ`; `y` to the chord's
//! left), the centres seeing it under the counter-clockwise angle `θ` are the points of the
//! circle of centre `(0, cot θ)` and radius `1 / |sin θ|` with `y · sin θ > 0`: above the
//! chord for `θ < 180°`, below it for `θ > 180°`. (Check: at `θ = 90°` the circle is the unit
//! circle, and from `(0, 1)` the directions to `(−1, 0)` and `(1, 0)` are 225° and 315°, 90°
//! apart counter-clockwise.)
//!
//! **The extension condition is one equation along it**: `g` is continuous on the arc,
//! sampled at [`ARC_SAMPLES`] points; each sign change is bisected to machine precision. Two
//! conditions in two unknowns: isolated centres, usually none or one or two per finger. Only
//! one finger can be kept (two would be four conditions); `θ = 180°` (the arc degenerates
//! into the chord) is skipped. Whether a centre is valid (eq. 1–7) is the caller's check.

use super::CentreProblem;
use shared::HandConfig;
use std::f64::consts::TAU;

/// Samples of the arc searched for sign changes of `g`.
pub const ARC_SAMPLES: usize = 256;

/// The centres of `problem` at which finger `j` (for each `j` in `1..n`) keeps the angle
/// and the extension relative to the thumb's that it has in `current`; not checked against
/// the constraints. Each comes with the finger it keeps.
pub fn keeping_centres(problem: &CentreProblem, current: &HandConfig) -> Vec<([f64; 2], usize)> {
    let f = problem.fingertips;
    let n = f.len();
    let mut out = Vec::new();
    if current.theta_deg.len() != n || current.d_mm.len() != n {
        return out;
    }
    let f0 = f[problem.thumb].pos();
    for j in 1..n {
        let fj = f[(problem.thumb + j) % n].pos();
        let rel = current.d_mm[j] - current.d_mm[0];
        for p in arc_roots(f0, fj, current.theta_deg[j].to_radians(), rel) {
            out.push((p, j));
        }
    }
    out
}

/// The points `p` seeing `a → b` under the counter-clockwise angle `theta` (radians) with
/// `|b − p| − |a − p| = rel`.
fn arc_roots(a: [f64; 2], b: [f64; 2], theta: f64, rel: f64) -> Vec<[f64; 2]> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let half = 0.5 * dx.hypot(dy);
    let s = theta.sin();
    if half <= 0.0 || s.abs() < 1e-9 {
        return Vec::new();
    }
    let (ux, uy) = (dx / (2.0 * half), dy / (2.0 * half));
    let m = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
    let (oy, r) = (theta.cos() / s, 1.0 / s.abs());
    // The arc's point at parameter ψ, in table coordinates, if on the arc's side.
    let at = |psi: f64| {
        let (x, y) = (r * psi.cos(), oy + r * psi.sin());
        (y * s > 0.0).then(|| [m[0] + half * (x * ux - y * uy), m[1] + half * (x * uy + y * ux)])
    };
    let g = |p: [f64; 2]| (b[0] - p[0]).hypot(b[1] - p[1]) - (a[0] - p[0]).hypot(a[1] - p[1]) - rel;
    let psi = |k: usize| TAU * k as f64 / ARC_SAMPLES as f64;
    let mut roots = Vec::new();
    for k in 0..ARC_SAMPLES {
        let (lo, hi) = (psi(k), psi(k + 1));
        let (Some(p), Some(q)) = (at(lo), at(hi)) else {
            continue;
        };
        let (gp, gq) = (g(p), g(q));
        if gp == 0.0 {
            roots.push(p);
            continue;
        }
        if gp.signum() == gq.signum() {
            continue;
        }
        let (mut lo, mut hi, mut glo) = (lo, hi, gp);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            let Some(pm) = at(mid) else { break };
            let gm = g(pm);
            if gm.signum() == glo.signum() {
                (lo, glo) = (mid, gm);
            } else {
                hi = mid;
            }
        }
        if let Some(p) = at(0.5 * (lo + hi)) {
            roots.push(p);
        }
    }
    roots
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Contact;
    use crate::centre::target_config;
    use shared::Limits;

    fn c(x: f64, y: f64) -> Contact {
        Contact { x, y, nx: 0.0, ny: 0.0 }
    }

    #[test]
    fn at_every_centre_found_the_kept_finger_has_its_current_angle_and_relative_extension() {
        // Three fingertips; the current hand is the target of some centre q, so at least q
        // itself must be found for each finger, and every centre found must keep it.
        let f = [c(40.0, 0.0), c(-20.0, 35.0), c(-25.0, -30.0)];
        let lim = [Limits {
            lo_mm: 0.0,
            hi_mm: 200.0,
        }; 3];
        for thumb in 0..3 {
            let prob = CentreProblem {
                fingertips: &f,
                thumb,
                limits: &lim,
                gamma_deg: 45.0,
                clearance_mm: 5.0,
                squeeze_mm: 0.0,
                mu: 0.5,
            };
            let q = [3.0, -4.0];
            let (current, _) = target_config(&prob, q);
            let found = keeping_centres(&prob, &current);
            for j in 1..3 {
                let mine: Vec<_> = found.iter().filter(|(_, k)| *k == j).collect();
                assert!(
                    mine.iter().any(|(p, _)| (p[0] - q[0]).hypot(p[1] - q[1]) < 1e-6),
                    "thumb {thumb}, finger {j}: {q:?} not among {mine:?}"
                );
                for (p, _) in mine {
                    let (t, _) = target_config(&prob, *p);
                    assert!(
                        (t.theta_deg[j] - current.theta_deg[j]).abs() < 1e-7,
                        "{t:?} vs {current:?}"
                    );
                    let (rel_t, rel_c) = (t.d_mm[j] - t.d_mm[0], current.d_mm[j] - current.d_mm[0]);
                    assert!((rel_t - rel_c).abs() < 1e-7, "{rel_t} vs {rel_c}");
                }
            }
        }
    }

    #[test]
    fn the_arc_is_on_the_chords_left_below_180_degrees_and_on_its_right_above() {
        let (a, b) = ([-1.0, 0.0], [1.0, 0.0]);
        // rel = 0: the perpendicular bisector meets the arc at (0, ±1) for 90° / 270°.
        let up = arc_roots(a, b, 90f64.to_radians(), 0.0);
        assert!(
            up.iter().any(|p| p[0].abs() < 1e-9 && (p[1] - 1.0).abs() < 1e-9),
            "{up:?}"
        );
        let down = arc_roots(a, b, 270f64.to_radians(), 0.0);
        assert!(
            down.iter().any(|p| p[0].abs() < 1e-9 && (p[1] + 1.0).abs() < 1e-9),
            "{down:?}"
        );
        // A relative extension longer than the chord cannot be had.
        assert!(arc_roots(a, b, 90f64.to_radians(), 2.5).is_empty());
    }
}
