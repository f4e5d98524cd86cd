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
//! sampled at [`ARC_SAMPLES`] points (those inside the fingertips' bounding box: a valid
//! centre lies inside their hull); each sign change is bisected to machine precision. Two
//! conditions in two unknowns: isolated centres, usually none or one or two per finger. Only
//! one finger can be kept (two would be four conditions); `θ = 180°` (the arc degenerates
//! into the chord) is skipped. Whether a centre is valid (eq. 1–7) is the caller's check.

use super::CentreProblem;
use shared::HandConfig;
use std::f64::consts::TAU;

/// Samples of the arc searched for sign changes of `g` (every half degree of the circle).
/// A sign change between two samples that come back to the same sign is not seen: with 256
/// samples a centre on the bundled large clamp was missed (`cellctl compare` on the bundled
/// four: 18.7 % instead of 27.8 %); 720 and 2048 give the same figures on every object
/// measured.
pub const ARC_SAMPLES: usize = 720;

/// The centres of `problem` at which finger `j` (for each `j` in `1..n`) keeps the angle
/// and the extension relative to the thumb's that it has in `current`; not checked against
/// the constraints, but only inside the fingertips' bounding box (a valid centre lies inside
/// their hull). Each comes with the finger it keeps.
pub fn keeping_centres(problem: &CentreProblem, current: &HandConfig) -> Vec<([f64; 2], usize)> {
    let f = problem.fingertips;
    let n = f.len();
    let mut out = Vec::new();
    if current.theta_deg.len() != n || current.d_mm.len() != n {
        return out;
    }
    let bbox = f.iter().fold(
        [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY],
        |b, c| [b[0].min(c.x), b[1].min(c.y), b[2].max(c.x), b[3].max(c.y)],
    );
    let f0 = f[problem.thumb].pos();
    for j in 1..n {
        let fj = f[(problem.thumb + j) % n].pos();
        let rel = current.d_mm[j] - current.d_mm[0];
        for p in arc_roots(f0, fj, current.theta_deg[j].to_radians(), rel, bbox) {
            out.push((p, j));
        }
    }
    out
}

/// `(cos ψ, sin ψ)` at the [`ARC_SAMPLES`] + 1 sample angles of the circle.
fn unit_circle() -> &'static [(f64, f64)] {
    static TABLE: std::sync::OnceLock<Vec<(f64, f64)>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        (0..=ARC_SAMPLES)
            .map(|k| {
                let psi = TAU * k as f64 / ARC_SAMPLES as f64;
                (psi.cos(), psi.sin())
            })
            .collect()
    })
}

/// The points `p` inside `bbox` (`[x0, y0, x1, y1]`) seeing `a → b` under the
/// counter-clockwise angle `theta` (radians) with `|b − p| − |a − p| = rel`.
fn arc_roots(a: [f64; 2], b: [f64; 2], theta: f64, rel: f64, bbox: [f64; 4]) -> Vec<[f64; 2]> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let half = 0.5 * dx.hypot(dy);
    let s = theta.sin();
    if half <= 0.0 || s.abs() < 1e-9 {
        return Vec::new();
    }
    let (ux, uy) = (dx / (2.0 * half), dy / (2.0 * half));
    let m = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
    let (oy, r) = (theta.cos() / s, 1.0 / s.abs());
    // The arc's point at (cos ψ, sin ψ), in table coordinates, if on the arc's side and in
    // the box.
    let at = |(c, sn): (f64, f64)| {
        let (x, y) = (r * c, oy + r * sn);
        let p = [m[0] + half * (x * ux - y * uy), m[1] + half * (x * uy + y * ux)];
        (y * s > 0.0 && p[0] >= bbox[0] && p[0] <= bbox[2] && p[1] >= bbox[1] && p[1] <= bbox[3]).then_some(p)
    };
    let dist = |p: [f64; 2], q: [f64; 2]| ((q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1])).sqrt();
    let g = |p: [f64; 2]| dist(p, b) - dist(p, a) - rel;
    let samples: Vec<Option<([f64; 2], f64)>> = unit_circle().iter().map(|&cs| at(cs).map(|p| (p, g(p)))).collect();
    let mut roots = Vec::new();
    for k in 0..ARC_SAMPLES {
        let (Some((p, gp)), Some((_, gq))) = (samples[k], samples[k + 1]) else {
            continue;
        };
        if gp == 0.0 {
            roots.push(p);
            continue;
        }
        if gp.signum() == gq.signum() {
            continue;
        }
        // Bisection on ψ between the two samples.
        let step = TAU / ARC_SAMPLES as f64;
        let (mut lo, mut hi, mut glo) = (k as f64 * step, (k + 1) as f64 * step, gp);
        let mut last = p;
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            let Some(pm) = at((mid.cos(), mid.sin())) else { break };
            last = pm;
            let gm = g(pm);
            if gm.signum() == glo.signum() {
                (lo, glo) = (mid, gm);
            } else {
                hi = mid;
            }
        }
        roots.push(last);
    }
    roots
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Contact;
    use crate::centre::target_config;
    use shared::Limits;

    const BIG: [f64; 4] = [-1e9, -1e9, 1e9, 1e9];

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
        let up = arc_roots(a, b, 90f64.to_radians(), 0.0, BIG);
        assert!(
            up.iter().any(|p| p[0].abs() < 1e-9 && (p[1] - 1.0).abs() < 1e-9),
            "{up:?}"
        );
        let down = arc_roots(a, b, 270f64.to_radians(), 0.0, BIG);
        assert!(
            down.iter().any(|p| p[0].abs() < 1e-9 && (p[1] + 1.0).abs() < 1e-9),
            "{down:?}"
        );
        // A relative extension longer than the chord cannot be had.
        assert!(arc_roots(a, b, 90f64.to_radians(), 2.5, BIG).is_empty());
    }
}
