//! The feasible centre region A of eq. (7) as polygons (i_overlay boolean operations),
//! drawable and sampleable.
//!
//! Tolerance: discs that P must lie in are replaced by inscribed polygons and discs P
//! must avoid by circumscribed ones, each with sagitta at most `tol_mm`. So the
//! polygonal region is contained in the true A and misses only a band of width
//! `tol_mm` along its boundary: every point sampled from it satisfies the exact
//! constraints (up to rounding at the boundary, which [`super::constraints`] catches).
//!
//! For two digits A lies on the segment between the fingertips: it is returned as the
//! sub-segments whose points pass the exact check, found on a grid of [`SEGMENT_STEPS`].

use super::CentreProblem;
use super::constraints::check_centre;
use crate::Rejection;
use i_overlay::core::fill_rule::FillRule;
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::float::single::SingleFloatOverlay;
use rand::Rng;
use shared::signed_area;

/// Grid points per segment for two-digit regions.
pub const SEGMENT_STEPS: usize = 256;

/// Polygons as i_overlay writes them: shapes, each an outer contour (counter-clockwise)
/// followed by its holes (clockwise).
pub type Shapes = Vec<Vec<Vec<[f64; 2]>>>;

/// A feasible region.
#[derive(Debug, Clone, PartialEq)]
pub enum Region {
    /// A planar region (three or more digits).
    Polygons(Shapes),
    /// Pieces of the segment between two fingertips.
    Segments(Vec<[[f64; 2]; 2]>),
}

impl Region {
    /// Area in mm² (0 for segments).
    pub fn area_mm2(&self) -> f64 {
        match self {
            Region::Polygons(s) => s.iter().flatten().map(|c| signed_area(c)).sum(),
            Region::Segments(_) => 0.0,
        }
    }

    /// Whether `p` lies in the region (polygons: even-odd rule over all contours).
    pub fn contains(&self, p: [f64; 2]) -> bool {
        match self {
            Region::Polygons(s) => s.iter().flatten().filter(|c| crosses(c, p)).count() % 2 == 1,
            Region::Segments(segs) => segs.iter().any(|[a, b]| {
                let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                let t = ((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / (ex * ex + ey * ey);
                let q = [a[0] + t * ex, a[1] + t * ey];
                (0.0..=1.0).contains(&t) && (q[0] - p[0]).hypot(q[1] - p[1]) < 1e-9
            }),
        }
    }

    /// A uniformly random point of the region (rejection sampling in the bounding box
    /// for polygons, by length for segments); `None` after 10,000 misses.
    pub fn sample(&self, rng: &mut impl Rng) -> Option<[f64; 2]> {
        match self {
            Region::Polygons(s) => {
                let pts = s.iter().flatten().flatten();
                let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
                for p in pts {
                    for k in 0..2 {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                }
                if !(lo[0] < hi[0] && lo[1] < hi[1]) {
                    return None;
                }
                (0..10_000).find_map(|_| {
                    let p = [rng.gen_range(lo[0]..hi[0]), rng.gen_range(lo[1]..hi[1])];
                    self.contains(p).then_some(p)
                })
            }
            Region::Segments(segs) => {
                let lens: Vec<f64> = segs.iter().map(|[a, b]| (b[0] - a[0]).hypot(b[1] - a[1])).collect();
                let total: f64 = lens.iter().sum();
                if total <= 0.0 {
                    return None;
                }
                let mut u = rng.gen_range(0.0..total);
                for (k, [a, b]) in segs.iter().enumerate() {
                    if u <= lens[k] {
                        let t = u / lens[k];
                        return Some([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
                    }
                    u -= lens[k];
                }
                None
            }
        }
    }
}

/// The region A for one centre problem, or the constraint that left it empty (checked
/// in pipeline order: limits (1)–(2), penetration, friction cones, angle gaps (3)–(6);
/// for two digits the farthest reason met along the segment).
pub fn feasible_region(problem: &CentreProblem, tol_mm: f64) -> Result<Region, Rejection> {
    let f = problem.fingertips;
    let n = f.len();
    if n < 2 {
        return Err(Rejection::NotPenetrating);
    }
    if !discs_can_meet(problem) {
        return Err(Rejection::UnreachableLimits);
    }
    if n == 2 {
        return segment_region(problem);
    }
    let reach = problem.limits.iter().map(|l| l.hi_mm).fold(0.0, f64::max) * 4.0 + 10.0;
    // (1)-(2): annuli.
    let mut a: Shapes = vec![vec![disc(
        f[0].pos(),
        problem.limits_at(0).hi_mm - problem.clearance_mm,
        tol_mm,
        true,
    )]];
    for (j, c) in f.iter().enumerate() {
        let l = problem.limits_at(j);
        let outer = l.hi_mm - problem.clearance_mm;
        if outer <= 0.0 {
            return Err(Rejection::UnreachableLimits);
        }
        if j > 0 {
            a = intersect(&a, &disc(c.pos(), outer, tol_mm, true));
        }
        let inner = l.lo_mm + problem.squeeze_mm;
        if inner > 0.0 {
            a = a.overlay(
                &disc(c.pos(), inner, tol_mm, false),
                OverlayRule::Difference,
                FillRule::NonZero,
            );
        }
        if a.is_empty() {
            return Err(Rejection::UnreachableLimits);
        }
    }
    // Penetration: strictly left of every chord f_j -> f_{j+1}.
    for j in 0..n {
        a = intersect(&a, &left_half_plane(f[j].pos(), f[(j + 1) % n].pos(), reach));
        if a.is_empty() {
            return Err(Rejection::NotPenetrating);
        }
    }
    // Closing directions inside the friction cones.
    let alpha = problem.mu.atan();
    for c in f {
        let axis = (-c.ny).atan2(-c.nx);
        let l = reach / alpha.cos().max(1e-3);
        let p = c.pos();
        let e = |t: f64| [p[0] + l * t.cos(), p[1] + l * t.sin()];
        a = intersect(&a, &vec![p, e(axis - alpha), e(axis + alpha)]);
        if a.is_empty() {
            return Err(Rejection::ClosingOutsideFrictionCone);
        }
    }
    // (3)-(6): the angle discs, centre on the left of each chord.
    let gamma = problem.gamma_deg.to_radians();
    for j in 0..n {
        let (p, q) = (f[j].pos(), f[(j + 1) % n].pos());
        let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
        let len = dx.hypot(dy);
        let radius = len / (2.0 * gamma.sin());
        let h = radius * gamma.cos();
        let centre = [(p[0] + q[0]) / 2.0 - dy / len * h, (p[1] + q[1]) / 2.0 + dx / len * h];
        a = intersect(&a, &disc(centre, radius, tol_mm, true));
        if a.is_empty() {
            return Err(Rejection::AngleGap);
        }
    }
    if a.is_empty() || Region::Polygons(a.clone()).area_mm2() <= 0.0 {
        return Err(Rejection::NoValidCentre);
    }
    Ok(Region::Polygons(a))
}

/// A cheap necessary condition of (1), tried before any polygon: every outer disc has a
/// positive radius and every two of them meet (`|f_i − f_j| ≤ R_i + R_j`,
/// `R = L_max − c`). Most unreachable grasps of large objects stop here.
fn discs_can_meet(problem: &CentreProblem) -> bool {
    let f = problem.fingertips;
    let outer = |j: usize| problem.limits_at(j).hi_mm - problem.clearance_mm;
    (0..f.len()).all(|i| {
        outer(i) > 0.0 && (i + 1..f.len()).all(|j| (f[i].x - f[j].x).hypot(f[i].y - f[j].y) <= outer(i) + outer(j))
    })
}

fn intersect(a: &Shapes, contour: &Vec<[f64; 2]>) -> Shapes {
    a.overlay(contour, OverlayRule::Intersect, FillRule::NonZero)
}

fn segment_region(problem: &CentreProblem) -> Result<Region, Rejection> {
    let (a, b) = (problem.fingertips[0].pos(), problem.fingertips[1].pos());
    let at = |t: f64| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
    let mut segs = Vec::new();
    let mut start: Option<f64> = None;
    let mut farthest: Option<Rejection> = None;
    for k in 1..SEGMENT_STEPS {
        let t = k as f64 / SEGMENT_STEPS as f64;
        match check_centre(problem, at(t)) {
            Ok(()) => {
                start.get_or_insert(t);
            }
            Err(r) => {
                farthest = farthest.max(Some(r));
                if let Some(s) = start.take() {
                    segs.push([at(s), at(t - 1.0 / SEGMENT_STEPS as f64)]);
                }
            }
        }
    }
    if let Some(s) = start {
        segs.push([at(s), at((SEGMENT_STEPS - 1) as f64 / SEGMENT_STEPS as f64)]);
    }
    if segs.is_empty() {
        Err(farthest.unwrap_or(Rejection::NoValidCentre))
    } else {
        Ok(Region::Segments(segs))
    }
}

/// A regular polygon approximating the disc (centre, radius) with sagitta ≤ tol:
/// inscribed (vertices on the circle) if `inscribed`, else circumscribed.
pub fn disc(c: [f64; 2], radius: f64, tol_mm: f64, inscribed: bool) -> Vec<[f64; 2]> {
    let tol = tol_mm.clamp(1e-4, radius.max(1e-4));
    let half = (1.0 - tol / radius.max(tol)).clamp(-1.0, 1.0).acos().max(1e-3);
    let k = ((std::f64::consts::PI / half).ceil() as usize).clamp(8, 2048);
    let r = if inscribed {
        radius
    } else {
        radius / (std::f64::consts::PI / k as f64).cos()
    };
    (0..k)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / k as f64;
            [c[0] + r * t.cos(), c[1] + r * t.sin()]
        })
        .collect()
}

/// A large square on the left of the directed line a → b.
fn left_half_plane(a: [f64; 2], b: [f64; 2], size: f64) -> Vec<[f64; 2]> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l = dx.hypot(dy);
    let (ux, uy) = (dx / l, dy / l);
    let (vx, vy) = (-uy, ux);
    let p0 = [a[0] - size * ux, a[1] - size * uy];
    let p1 = [b[0] + size * ux, b[1] + size * uy];
    vec![
        p0,
        p1,
        [p1[0] + size * vx, p1[1] + size * vy],
        [p0[0] + size * vx, p0[1] + size * vy],
    ]
}

fn crosses(c: &[[f64; 2]], p: [f64; 2]) -> bool {
    let mut inside = false;
    let n = c.len();
    for i in 0..n {
        let (a, b) = (c[i], c[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) && a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]) > p[0] {
            inside = !inside;
        }
    }
    inside
}
