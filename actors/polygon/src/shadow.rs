//! Grey object parts told from shadows.
//!
//! The pixel rule ([`crate::segment::PixelRule`]) takes a neutral darkening of the table
//! above `shadow_floor` for shadow. Object parts of that kind — the shaded flank of a white
//! bottle, the grey-lit under-side of a black handle, the recess at the bottom of a bottle — are
//! then lost. Two facts of how shadows look tell many of them apart, one rule each:
//!
//! * **A shadow is darkest at its caster** ([`join_before_valley`]): going outward from an
//!   object resting on the table, a cast shadow brightens across its penumbra and never darkens;
//!   a grey part darkens *into* the valley where the shadow begins. Pixels between the blob and
//!   such a valley are object.
//! * **One key light, one side** ([`join_lit_side`]): every shadow the object casts lies on the
//!   *same* side of it, away from the light, while grey object parts lie on any side:
//!
//! 1. the candidates are the pixels within [`REACH_PX`] of the chosen blob that are darkened
//!    (`s < 1 − K·σ_s`) but not object by the pixel rule;
//! 2. a candidate is *explained* as shadow by a direction `L` (from the object to its shadow)
//!    when the blob lies towards the light from it: some pixel `p − t·L`, `1 ≤ t ≤` [`RAY_PX`],
//!    is blob. Of [`DIRECTIONS`] directions, the shadow's is the one explaining the largest
//!    share of the candidates' darkness `Σ (1 − s)`, leaving out those on the object's mixed
//!    edge ([`MIXED_EDGE_PX`]: a blurred edge is darkened on every side);
//! 3. only if that share is at least [`MIN_CONCENTRATION`] (two lights from opposite sides, or
//!    darkening all round, explain less and nothing is changed), the candidates that neither it
//!    nor its two neighbouring directions explain, which no shadow of this light can cover, join
//!    the blob where they connect to it. (The light is known to one step of the directions
//!    tried; with the shadow's direction alone, a second light 34° from the first — the
//!    hard-shadow variant of the Rubik's cube — left the edge of its shadow unexplained, and it
//!    joined: 14.3 mm.) A light farther from it is looked for among the other directions
//!    (`second_shadow`): a shadow darkens the whole side of its caster facing away from its
//!    light, so a sweep of the blob along one of them that is darkened on at least
//!    [`MIN_SHADOW_COVER`] of its pixels is a second light's shadow, and what its rays explain
//!    does not join either (the power drill's hard-shadow variant, 79° from the rendered light:
//!    9.8 → 3.2 mm); a grey part lies along a piece of a side only, and such a sweep is mostly
//!    table.
//!
//! Measured on the YCB renderings: the valley rule recovers the bleach bottle's shaded top flank
//! and most of its bottom recess (IoU 0.931 → 0.963, Hausdorff 7.32 → 4.98 mm) and part of the
//! tuna can's wall (IoU 0.949 → 0.958), and moves no other object by more than 0.0001 IoU; the
//! lit-side rule joins the grey-lit lower half of the extra-large clamp's handle (Hausdorff
//! 8.5 → 3.6 mm). The grey strip along that clamp's lower arm, which a light from the other
//! side *could* shadow and which ends in a sharp step to the table rather than in a valley, is
//! recovered by neither.
//!
//! A third rule takes **thin grey rims** ([`join_thin_rim`]): a band at most two pixels wide that
//! ends in a sharp step to the table and is thin everywhere (a hard shadow is thin only where it
//! tapers, as part of its wide body); it recovers that strip of the extra-large clamp.
//!
//! A fourth rule *removes* pixels, the valley rule's inverse: **a shadow's darkest line and its
//! penumbra** ([`trim_penumbra`]) at the blob's boundary, where a grey part was joined by the
//! relief or texture rule (the dark line beside a can's ringed wall).
//!
//! All run on the working (half-resolution) image after the blob choice, on the blob's window,
//! the valley rule first (what it joins is then no candidate of the lit-side rule), then the
//! lit-side and rim rules, the trim last.

use crate::error::cv;
use crate::image::mask_to_mat;
use crate::segment::{K_SIGMA, PixelRule};
use crate::{Features, PolygonError};
use opencv::core::Mat;
use opencv::imgproc;
use opencv::prelude::*;

/// How far from the blob (working pixels) a grey part may extend it.
pub const REACH_PX: usize = 8;

/// Smallest share of the candidates' darkness one shadow direction must explain to be trusted.
pub const MIN_CONCENTRATION: f64 = 0.75;

/// Directions tried for the shadow.
pub const DIRECTIONS: usize = 16;

/// How far (working pixels) from a shadow pixel towards the light the blob must be.
pub const RAY_PX: usize = 16;

/// How far (working pixels, chamfer distance) from the blob the object's *mixed edge* lies: its
/// 8-neighbours (chamfer 1 and 1.4), pixels part object, part what lies beyond, which the blob
/// leaves out. [`join_lit_side`] allows for them twice:
///
/// * a ray from a candidate towards the light reaches the blob when it comes this close to it
///   (and half a pixel closer than the candidate itself: a ray from a pixel beside the blob
///   starts that close). Along a shadow's side edge, which runs from the object's corner along
///   the light, the ray passes beside the blob rather than into it: with the blob itself as the
///   target (0), the side edge of the sugar box's hard shadow joined (9.5 mm);
/// * candidates this close do not count in the share of darkness a light explains. A blurred
///   edge is darkened on every side of a dark object, where no one light explains it: the
///   extra-large clamp defocused by 0.8 px had a share of 0.73, under [`MIN_CONCENTRATION`],
///   and lost the grey strip of its lower arm (8.16 mm; with its edge left out, share 0.86,
///   1.17 mm).
///
/// The same edge is why a second light's shadow is at least [`MIN_SHADOW_PX`] long.
pub const MIXED_EDGE_PX: f32 = 1.5;

/// What [`join_lit_side`] found.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LitSide {
    /// Direction from the object to its shadow (unit vector in image axes), when trusted.
    pub shadow_dir: Option<[f64; 2]>,
    /// Share of the candidates' darkness that direction explains, `0..1`.
    pub concentration: f64,
    /// A second light's shadow, when one was found: its direction from the object (as
    /// `shadow_dir`) and its length, working pixels.
    pub second_shadow: Option<([f64; 2], usize)>,
    /// Pixels added to the blob.
    pub added: usize,
}

/// [`Window::open_brightness`]: one loop over each row of the window (an AVX2 clone where the
/// CPU has it).
#[cfg_attr(not(feature = "baseline-only"), multiversion::multiversion(targets("x86_64+avx2")))]
fn open_brightness_of(win: &Window, f: &Features, rule: &PixelRule) -> Vec<f32> {
    let mut open = Vec::with_capacity(win.w * win.h);
    for (v, outside) in win.outside.chunks_exact(win.w).enumerate() {
        let i = win.at(0, v, f.width);
        let (s, k) = (&f.brightness[i..i + win.w], &f.chroma[i..i + win.w]);
        open.extend(
            outside
                .iter()
                .zip(s)
                .zip(k)
                .map(|((&o, &s), &k)| if o != 0 && !rule.is_object(s, k) { s } else { f32::NAN }),
        );
    }
    open
}

/// The rays by which a trusted light whose shadow lies along `[dx, dy]` explains a pixel as
/// shadow ([`Window::explained`]): that direction and its two neighbours among the
/// [`DIRECTIONS`] (the light is known to one step), the whole [`RAY_PX`] long.
fn cone_rays([dx, dy]: [f64; 2]) -> Vec<Vec<(isize, isize)>> {
    let step = std::f64::consts::TAU / DIRECTIONS as f64;
    [-step, 0.0, step]
        .iter()
        .map(|a| Window::ray(dx * a.cos() - dy * a.sin(), dx * a.sin() + dy * a.cos()).to_vec())
        .collect()
}

/// The ray by which a shadow `len` pixels long along `[dx, dy]` explains a pixel as shadow: one
/// pixel longer than the shadow.
fn shadow_ray([dx, dy]: [f64; 2], len: usize) -> Vec<(isize, isize)> {
    Window::ray(dx, dy)[..(len + 1).min(RAY_PX)].to_vec()
}

/// The [`DIRECTIONS`] directions tried, as unit vectors (image axes).
fn directions() -> impl Iterator<Item = (f64, f64)> {
    (0..DIRECTIONS).map(|a| {
        let th = a as f64 * std::f64::consts::TAU / DIRECTIONS as f64;
        (th.cos(), th.sin())
    })
}

/// The blob's bounding box grown by `margin` working pixels, with the distance of every pixel of
/// it to the blob (zero on the blob): the ground both rules of this module work on.
pub(crate) struct Window {
    pub(crate) x0: usize,
    pub(crate) y0: usize,
    pub(crate) w: usize,
    pub(crate) h: usize,
    /// 255 off the blob, 0 on it, `w x h`.
    pub(crate) outside: Vec<u8>,
    /// Chamfer distance to the nearest blob pixel ([`crate::distance`]), `w x h`.
    pub(crate) dist: Vec<f32>,
}

impl Window {
    /// `None` for an empty blob.
    pub(crate) fn around(blob: &[u8], w: usize, h: usize, margin: usize) -> Result<Option<Self>, PolygonError> {
        let Some(mut win) = Self::bare(blob, w, h, margin) else {
            return Ok(None);
        };
        win.dist = crate::distance::chamfer_distance(&win.outside, win.w, win.h);
        Ok(Some(win))
    }

    /// The window without its distances (`dist` empty: [`Window::outward_normal`] is not for
    /// it), `None` for an empty blob.
    fn bare(blob: &[u8], w: usize, h: usize, margin: usize) -> Option<Self> {
        let rect @ (x0, y0, rw, rh) = crate::image::bounding_box(blob, w, h, margin)?;
        let outside = crate::image::crop(blob, w, 1, rect)
            .into_iter()
            .map(|b| if b != 0 { 0u8 } else { 255 })
            .collect();
        Some(Self {
            x0,
            y0,
            w: rw,
            h: rh,
            outside,
            dist: Vec::new(),
        })
    }

    /// Index in the window of the pixel nearest `(x, y)` (window coordinates), if inside it.
    fn nearest(&self, x: f64, y: f64) -> Option<usize> {
        let (u, v) = (x.round(), y.round());
        // NaN, and anything left of or above the window, is outside.
        if !(u >= 0.0 && v >= 0.0) {
            return None;
        }
        self.index(u as isize, v as isize)
    }

    /// Index in the window of pixel `(u, v)` (window coordinates, maybe off it), if inside it.
    fn index(&self, u: isize, v: isize) -> Option<usize> {
        (u >= 0 && v >= 0 && (u as usize) < self.w && (v as usize) < self.h).then(|| v as usize * self.w + u as usize)
    }

    /// The pixel offsets of a ray of [`RAY_PX`] steps from a pixel back along the direction
    /// `(dx, dy)` (towards the light of a shadow cast that way), rounded once for every pixel:
    /// `round(u − t·d) = u + round(−t·d)` for whole `u` off exact halves, which the directions'
    /// irrational steps never give.
    fn ray(dx: f64, dy: f64) -> [(isize, isize); RAY_PX] {
        std::array::from_fn(|t| {
            (
                (-((t + 1) as f64) * dx).round() as isize,
                (-((t + 1) as f64) * dy).round() as isize,
            )
        })
    }

    /// Whether `ray` ([`Window::ray`]) from window pixel `(u, v)` reaches the blob: a step on it,
    /// or within `graze` of it and half a pixel closer to it than `(u, v)` (a ray from a pixel
    /// beside the blob starts within any graze of it; see [`MIXED_EDGE_PX`]).
    fn ray_reaches(&self, ray: &[(isize, isize)], u: usize, v: usize, graze: f32) -> bool {
        let near = graze.min(self.dist[v * self.w + u] - 0.5);
        let at = |&(ox, oy): &(isize, isize)| self.index(u as isize + ox, v as isize + oy);
        if near <= 0.0 {
            // On the blob itself (the mask is a byte a pixel, the distances four).
            return ray.iter().any(|o| at(o).is_some_and(|j| self.outside[j] == 0));
        }
        ray.iter().any(|o| at(o).is_some_and(|j| self.dist[j] <= near))
    }

    /// Whether one of `rays` ([`cone_rays`], [`shadow_ray`]) from window pixel `(u, v)` reaches the blob,
    /// grazing it within [`MIXED_EDGE_PX`]: a shadow of the lights they stand for.
    fn explained(&self, rays: &[Vec<(isize, isize)>], u: usize, v: usize) -> bool {
        rays.iter().any(|ray| self.ray_reaches(ray, u, v, MIXED_EDGE_PX))
    }

    /// Brightness of each window pixel off the blob that the pixel rule does not call object
    /// (open table, a shadow, a grey part), NaN on the blob and on object pixels.
    pub(crate) fn open_brightness(&self, f: &Features, rule: &PixelRule) -> Vec<f32> {
        open_brightness_of(self, f, rule)
    }

    /// The blob's outward normal at window pixel `j` (not on the window's edge): the gradient
    /// of the distance to the blob, `None` where it is ill-defined (`|∇d| < 0.5`, a
    /// concavity's medial line).
    fn outward_normal(&self, j: usize) -> Option<(f64, f64)> {
        self.gradient_direction(&self.dist, j)
    }

    /// The direction of the central-difference gradient of `field` (a window-sized distance
    /// map) at window pixel `j`, not on the window's edge; `None` where `|∇field| < 0.5` (a
    /// distance map's medial line, where the direction is ill-defined).
    fn gradient_direction(&self, field: &[f32], j: usize) -> Option<(f64, f64)> {
        let gx = 0.5 * (field[j + 1] - field[j - 1]);
        let gy = 0.5 * (field[j + self.w] - field[j - self.w]);
        let norm = (gx * gx + gy * gy).sqrt();
        (norm >= 0.5).then(|| ((gx / norm) as f64, (gy / norm) as f64))
    }

    /// Index in the whole image (of width `width`) of window pixel `(u, v)`.
    pub(crate) fn at(&self, u: usize, v: usize, width: usize) -> usize {
        (self.y0 + v) * width + self.x0 + u
    }

    /// Add to `blob` the window pixels marked in `grown` (`w x h`, non-zero = candidate)
    /// that connect to the blob through candidates (8-connected); how many were added.
    ///
    /// A flood through the candidates from those beside the blob (8-neighbours of a blob
    /// pixel), without labelling the window's components. The blob choice keeps one component
    /// and the joins add only what connects to it; should the penumbra trim split it, the
    /// candidates beside any of its parts join (labelling, which this replaced, took only the
    /// part holding the blob's first pixel; no outline of the renderings, their variants or the
    /// JPEG, YUYV and defocused sets made from them changed).
    pub(crate) fn join_connected(&self, blob: &mut [u8], width: usize, mut grown: Vec<u8>) -> usize {
        let (w, h) = (self.w, self.h);
        // The 8-neighbours of window pixel j, in the window.
        let neighbours = |j: usize| {
            let (u, v) = (j % w, j / w);
            let (u0, u1, v0, v1) = (
                u.saturating_sub(1),
                (u + 1).min(w - 1),
                v.saturating_sub(1),
                (v + 1).min(h - 1),
            );
            (v0..=v1)
                .flat_map(move |y| (u0..=u1).map(move |x| y * w + x))
                .filter(move |&k| k != j)
        };
        // A candidate is taken (its mark cleared) when it is first pushed.
        let mut stack: Vec<usize> = Vec::new();
        for (j, (g, &o)) in grown.iter_mut().zip(&self.outside).enumerate() {
            if *g != 0 && (o == 0 || neighbours(j).any(|k| self.outside[k] == 0)) {
                *g = 0;
                if o != 0 {
                    stack.push(j);
                }
            }
        }
        let mut added = 0;
        while let Some(j) = stack.pop() {
            blob[self.at(j % w, j / w, width)] = 255;
            added += 1;
            for k in neighbours(j) {
                if grown[k] != 0 {
                    grown[k] = 0;
                    stack.push(k);
                }
            }
        }
        added
    }
}

/// Add to `blob` (0/255, `f.width x f.height`) the darkened pixels on its lit side (see the
/// module's documentation).
pub fn join_lit_side(blob: &mut [u8], f: &Features, rule: &PixelRule) -> Result<LitSide, PolygonError> {
    let w = f.width;
    let Some(win) = Window::around(blob, f.width, f.height, REACH_PX + 1)? else {
        return Ok(LitSide::default());
    };
    let (rw, rh, dist) = (win.w, win.h, &win.dist);
    let at = |u: usize, v: usize| win.at(u, v, w);
    let dark = (1.0 - K_SIGMA * f.sigma_brightness) as f32;
    let mut cands = Vec::new();
    let mut wsum = 0.0f64;
    for v in 1..rh - 1 {
        for u in 1..rw - 1 {
            let d = dist[v * rw + u];
            let i = at(u, v);
            let (s, k) = (f.brightness[i], f.chroma[i]);
            if d <= 0.0 || d > REACH_PX as f32 || s >= dark || rule.is_object(s, k) {
                continue;
            }
            let wt = (1.0 - s as f64).max(0.0);
            wsum += wt;
            cands.push((u, v, wt));
        }
    }
    if wsum <= 0.0 {
        return Ok(LitSide::default());
    }
    // For each direction, which candidates it explains as shadow: the blob lies towards the light,
    // on the ray from the candidate back along the direction. On every other candidate row and
    // column (the share, not the pixels, is wanted), and without those on the object's mixed
    // edge ([`MIXED_EDGE_PX`]).
    let sample: Vec<&(usize, usize, f64)> = cands
        .iter()
        .filter(|c| c.0 % 2 == 0 && c.1 % 2 == 0 && dist[c.1 * rw + c.0] > MIXED_EDGE_PX)
        .collect();
    let mut best = (0.0f64, 0.0f64, 0.0f64);
    for (dx, dy) in directions() {
        let ray = Window::ray(dx, dy);
        let explained: f64 = sample
            .iter()
            .filter(|c| win.ray_reaches(&ray, c.0, c.1, 0.0))
            .map(|c| c.2)
            .sum();
        if explained > best.0 {
            best = (explained, dx, dy);
        }
    }
    let (explained, dx, dy) = best;
    let sampled: f64 = sample.iter().map(|c| c.2).sum();
    let conc = if sampled > 0.0 { explained / sampled } else { 0.0 };
    if conc < MIN_CONCENTRATION {
        return Ok(LitSide {
            concentration: conc,
            ..LitSide::default()
        });
    }
    // Lit-side candidates, in the window; keep what connects to the blob.
    // Explained by the shadow's direction or one of its two neighbours among the directions
    // tried: the light is known to one step, and a second light close to it (the hard-shadow
    // variant beside a rendered soft shadow) casts its shadow within that cone. Here a ray
    // reaches the blob when it grazes it ([`MIXED_EDGE_PX`]); the share above, which decides whether
    // the light is trusted at all, keeps the strict test (grazing, it trusted a light on the
    // Windex bottle whose share is below the bar, and the bottle's shadow joined: 14 mm).
    let cone = cone_rays([dx, dy]);
    let unexplained: Vec<(usize, usize)> = cands
        .iter()
        .filter(|c| !win.explained(&cone, c.0, c.1))
        .map(|c| (c.0, c.1))
        .collect();
    // A second light's shadow, which the cone leaves unexplained (the hard-shadow variants: a
    // key light beside the rendered one): the blob swept `T` pixels away from that light.
    let second_shadow = if unexplained.len() < MIN_LEFTOVER {
        None
    } else {
        let mut candidate = vec![false; rw * rh];
        for c in &cands {
            candidate[c.1 * rw + c.0] = true;
        }
        second_shadow(&win, [dx, dy], &candidate, &unexplained)
    };
    let second = second_shadow.map_or(Vec::new(), |(d, len)| vec![shadow_ray(d, len)]);
    let mut grown = vec![0u8; rw * rh];
    for &(u, v) in &unexplained {
        if !win.explained(&second, u, v) {
            grown[v * rw + u] = 255;
        }
    }
    let mut lit = LitSide {
        shadow_dir: Some([dx, dy]),
        concentration: conc,
        second_shadow,
        added: 0,
    };
    lit.added = win.join_connected(blob, w, grown);
    Ok(lit)
}

/// Fewest candidates the trusted light must leave unexplained for [`join_lit_side`] to look for
/// a second light: fewer join as a few pixels at most, and the search costs about 0.2 ms on the
/// plate (which leaves 4).
pub const MIN_LEFTOVER: usize = 8;

/// Smallest share of the pixels a second light's shadow would cover that must be darkened for
/// [`join_lit_side`] to take that light for real.
pub const MIN_SHADOW_COVER: f64 = 0.8;

/// Shortest second light's shadow (working pixels) [`join_lit_side`] looks for: one or two
/// pixels beside the blob are its mixed edge and its rim, dark on many objects all round. (The
/// cover counted from this step on, not from the blob, lost the synthetic sugar box's second
/// light in the unit tests; on the renderings it changed nothing.)
pub const MIN_SHADOW_PX: usize = 3;

/// The second light's shadow of [`join_lit_side`]: a direction (from the object, more than one
/// step from the trusted light's shadow `[dx, dy]`) and a length `T ≥` [`MIN_SHADOW_PX`] such
/// that the sweep of the blob `T` pixels along it is darkened (a `candidate`) on at least
/// [`MIN_SHADOW_COVER`] of its pixels, over the pixels within [`REACH_PX`] of the blob on every
/// third row and column (those the trusted light explains too: without them, a grey part is
/// most of what is left of a side, and the extra-large clamp's handle was taken for a shadow,
/// 1.01 → 8.29 mm) — the longest such `T` for each direction, and of the
/// directions the one whose shadow explains the most of the `unexplained` candidates; `None` if
/// it explains none. A shadow darkens the whole side of its caster facing away from its light,
/// and beyond its length the table is lit; a grey part of the object lies along a piece of a
/// side only, and a sweep over the whole side is mostly table.
fn second_shadow(
    win: &Window,
    [dx, dy]: [f64; 2],
    candidate: &[bool],
    unexplained: &[(usize, usize)],
) -> Option<([f64; 2], usize)> {
    let ring: Vec<(usize, usize)> = (1..win.h - 1)
        .step_by(3)
        .flat_map(|v| (1..win.w - 1).step_by(3).map(move |u| (u, v)))
        .filter(|&(u, v)| {
            let j = v * win.w + u;
            win.outside[j] != 0 && win.dist[j] <= REACH_PX as f32
        })
        .collect();
    let mut best: Option<([f64; 2], usize, usize)> = None;
    for (ex, ey) in directions() {
        // Outside the trusted light's cone (more than one step from it).
        if ex * dx + ey * dy > (1.5 * std::f64::consts::TAU / DIRECTIONS as f64).cos() {
            continue;
        }
        let ray = Window::ray(ex, ey);
        // Per sweep length t: pixels first reached at step t, and how many are darkened.
        let (mut all, mut shadow) = ([0usize; RAY_PX + 1], [0usize; RAY_PX + 1]);
        for &(u, v) in &ring {
            // The first step on the blob. A ray that leaves the (convex) window stays off it,
            // and one farther from the blob than the steps it has left (a step moves a pixel,
            // and its rounding up to one more) cannot reach it.
            for (t, &(ox, oy)) in ray.iter().enumerate() {
                let Some(k) = win.index(u as isize + ox, v as isize + oy) else {
                    break;
                };
                if win.outside[k] == 0 {
                    all[t + 1] += 1;
                    shadow[t + 1] += candidate[v * win.w + u] as usize;
                    break;
                }
                if win.dist[k] > (RAY_PX - t) as f32 + 2.0 {
                    break;
                }
            }
        }
        // The longest sweep darkened enough.
        let (mut n, mut m, mut len) = (0, 0, None);
        for t in 1..=RAY_PX {
            (n, m) = (n + all[t], m + shadow[t]);
            if t >= MIN_SHADOW_PX && n > 0 && m as f64 >= MIN_SHADOW_COVER * n as f64 {
                len = Some(t);
            }
        }
        let Some(len) = len else { continue };
        let ray = [shadow_ray([ex, ey], len)];
        let explained = unexplained.iter().filter(|c| win.explained(&ray, c.0, c.1)).count();
        if best.is_none_or(|b| explained > b.2) {
            best = Some(([ex, ey], len, explained));
        }
    }
    best.filter(|b| b.2 > 0).map(|(d, t, _)| (d, t))
}

/// How far beyond a pixel (working pixels, along the outward normal of the blob) the valley of
/// a shadow is looked for.
pub const VALLEY_LOOKOUT_PX: usize = 6;

/// How much darker than the pixel (in units of the table's brightness spread) the valley must be.
pub const VALLEY_DEPTH_SIGMA: f64 = 4.0;

/// How far beyond the valley (working pixels) the shadow must brighten again by the same depth.
pub const VALLEY_RISE_PX: usize = 4;

/// How far below the table's brightness (units of its spread) a pixel beside a darkened one
/// must be to count in its 3x3 mean ([`join_before_valley`]).
pub const VALLEY_TABLE_SIGMA: f64 = 2.0;

// A darkened pixel (below `1 − K_SIGMA·σ_s`) is below the table's level itself, so it counts in
// its own mean, which is then never empty.
const _: () = assert!(VALLEY_TABLE_SIGMA <= K_SIGMA);

/// Add to `blob` the pixels that lie between it and the darkest line of a shadow beside it
/// ("before the valley"), and return how many.
///
/// A shadow cast on the table by an object resting on it is darkest where it meets its caster
/// and brightens outward, across its penumbra, to the table: along the outward normal `n` of the
/// object, its brightness `s(t)` never decreases. A grey part of the object (the shaded flank of
/// a white bottle, the recess at its bottom) that the pixel rule left out breaks this:
/// going outward, it *darkens* into the valley where the shadow, or the object's dark rim, begins.
/// So a pixel `p` within [`REACH_PX`] of the blob, not object by the pixel rule, is object when
/// some point `p + t·n`, `1 ≤ t ≤` [`VALLEY_LOOKOUT_PX`], is darker than `p` by
/// [`VALLEY_DEPTH_SIGMA`]` · σ_s` and darkened itself (`s < 1 − K·σ_s`), and the shadow brightens
/// again beyond it by as much within [`VALLEY_RISE_PX`] (a dark band running into another part of
/// the object is no valley); the walk stops at the blob or at a pixel the rule calls object. The
/// brightness of `p` is the 3x3 mean of the pixels off the blob, so single noisy pixels decide
/// nothing; around a darkened `p`, of those more than [`VALLEY_TABLE_SIGMA`]` · σ_s` below the
/// table only: the lit table beside a hard shadow's mixed outer edge would lift it above the shadow
/// it looks across (the power drill's hard-shadow variant beside its black knob, 5.85 → 3.83 mm;
/// the drill the same from 1 to 4 σ). Grey object pixels beside it still count: a defocused can
/// rim's dark rings join because the bright rings beside them lift their mean, and connect the rest
/// of the rim (the tuna can defocused by 0.8 px: 12.14 mm with the smaller of the pixel's own
/// brightness and the mean instead, or the median; with only the darkened pixels counted, the
/// Windex bottle under sensor noise lost its sprayer's grey part, 34.70 mm). Such pixels join where
/// they connect to the blob.
/// `n` is the gradient of the distance to the blob; where it is ill-defined (a concavity's
/// medial line, `|∇d| < 0.5`) nothing is decided.
///
/// Within a shadow's umbra, on the table beyond it and on a lit side nothing darker lies
/// further out, and nothing changes.
#[cfg_attr(not(feature = "baseline-only"), multiversion::multiversion(targets("x86_64+avx2")))]
pub fn join_before_valley(blob: &mut [u8], f: &Features, rule: &PixelRule) -> Result<usize, PolygonError> {
    let w = f.width;
    let margin = REACH_PX + VALLEY_LOOKOUT_PX + 1;
    let Some(win) = Window::around(blob, f.width, f.height, margin)? else {
        return Ok(0);
    };
    let (rw, rh) = (win.w, win.h);
    let dark = (1.0 - K_SIGMA * f.sigma_brightness) as f32;
    let table_level = (1.0 - VALLEY_TABLE_SIGMA * f.sigma_brightness) as f32;
    // 3x3 mean brightness of the pixels off the blob around window pixel (u, v), not on the
    // window's edge (a bright object would lift the pixels beside it); around a darkened pixel,
    // without those at the table's level.
    let mean = |u: usize, v: usize| {
        let lit = f.brightness[win.at(u, v, w)] >= dark;
        let (mut acc, mut n) = (0.0f32, 0.0f32);
        for vv in v - 1..=v + 1 {
            for uu in u - 1..=u + 1 {
                let s = f.brightness[win.at(uu, vv, w)];
                if win.outside[vv * rw + uu] != 0 && (lit || s < table_level) {
                    acc += s;
                    n += 1.0;
                }
            }
        }
        acc / n.max(1.0)
    };
    let depth = (VALLEY_DEPTH_SIGMA * f.sigma_brightness) as f32;
    // NaN on the blob and on pixels the rule calls object: a valley is on open table, not
    // between two parts of the object.
    let open = win.open_brightness(f, rule);
    // Only pixels with a darkened open pixel within the look-out can have a valley ahead.
    let darkened: Vec<u8> = open.iter().map(|&s| if s < dark { 255 } else { 0 }).collect();
    let mut near_dark = Mat::default();
    let side = 2 * VALLEY_LOOKOUT_PX as i32 + 1;
    let k = imgproc::get_structuring_element(
        imgproc::MORPH_RECT,
        opencv::core::Size::new(side, side),
        opencv::core::Point::new(-1, -1),
    )
    .map_err(cv("structuring element"))?;
    crate::segment::morph(
        &mask_to_mat(&darkened, rw, rh)?,
        &mut near_dark,
        imgproc::MORPH_DILATE,
        &k,
    )?;
    let near_dark = crate::image::mat_bytes(&near_dark)?;
    let open_at = |x: f64, y: f64| win.nearest(x, y).map(|j| open[j]).filter(|s| !s.is_nan());
    let mut grown = vec![0u8; rw * rh];
    for v in 1..rh - 1 {
        for u in 1..rw - 1 {
            let j = v * rw + u;
            let d = win.dist[j];
            if d > REACH_PX as f32 || open[j].is_nan() || near_dark[j] == 0 {
                continue;
            }
            let Some((nx, ny)) = win.outward_normal(j) else {
                continue;
            };
            let here = mean(u, v);
            // Walk out: the darkest point within the look-out, then a rise beyond it.
            let (mut low, mut low_t, mut valley) = (here, 0, false);
            for t in 1..=VALLEY_LOOKOUT_PX + VALLEY_RISE_PX {
                let Some(s) = open_at(u as f64 + t as f64 * nx, v as f64 + t as f64 * ny) else {
                    break;
                };
                if t <= VALLEY_LOOKOUT_PX && s < low {
                    (low, low_t) = (s, t);
                }
                if low_t > 0 && t > low_t && low < dark && low < here - depth && s > low + depth {
                    valley = true;
                    break;
                }
            }
            if valley {
                grown[j] = 255;
            }
        }
    }
    Ok(win.join_connected(blob, w, grown))
}

/// How far from the blob (working pixels) a thin grey rim may reach ([`join_thin_rim`]).
pub const RIM_PX: usize = 2;

/// Smallest rise of brightness (a fraction of the table's) from a rim's last pixel to the
/// table's next one ([`join_thin_rim`]): a sharp outer edge. The extra-large clamp's grey strip
/// steps up by 0.35 or more on its rendering, by 0.33–0.34 in places under the tilted camera's
/// (bilinear) resampling, which left notches in it at 0.35 (3.33 mm); from 0.27 to 0.32 no
/// rendering moves by more than 0.0007 IoU (the clamp itself, which gains).
pub const RIM_STEP: f32 = 0.32;

/// Add to `blob` the pixels of thin grey rims and return how many: a band at most [`RIM_PX`]
/// wide along the blob, darkened (`s < 1 − K·σ_s`) and not object by the pixel rule, that ends
/// in a *sharp* step up to the table (by at least [`RIM_STEP`] within one pixel, the table
/// going on beyond it), and is *thin everywhere*: the connected darkened pixels it belongs to
/// reach no farther than `RIM_PX + 1` from the blob (and stay inside the work window).
///
/// Such a band is a facet of the object seen at a grazing angle (the grey side of the
/// extra-large clamp's lower arm, lit darker than the table, ending in the arm's sharp edge).
/// A soft shadow has no sharp step (its penumbra brightens over several pixels); a hard shadow
/// has one, but is thin only where it tapers, and there it is part of its wide body, which
/// the thinness test rejects. Along the outward normal `n` of the blob (as in
/// [`join_before_valley`]) the walk from a candidate stops at the first table-bright pixel.
///
/// Measured (docs/vision.md): the extra-large clamp 0.9799 / 3.58 mm → 0.9892 / 1.48 mm; no
/// other YCB rendering moves by more than 0.0002 IoU; of the harder-condition variants over
/// the 14 renderings, the extra-large clamp's hard shadow loses IoU (0.9753 → 0.9597, its
/// Hausdorff 6.26 mm unchanged) and its coloured-light, speck and tilted variants gain
/// (3.58 → 1.63, 1.48 and 1.07 mm). With a reach of 3 px the Windex bottle's hard shadow
/// went from 3.41 to 6.94 mm (thin shadows of its nozzle parts).
pub fn join_thin_rim(blob: &mut [u8], f: &Features, rule: &PixelRule) -> Result<usize, PolygonError> {
    let w = f.width;
    let Some(win) = Window::around(blob, f.width, f.height, RIM_PX + 4)? else {
        return Ok(0);
    };
    let (rw, rh) = (win.w, win.h);
    let dark = (1.0 - K_SIGMA * f.sigma_brightness) as f32;
    let open = win.open_brightness(f, rule);
    let open_at = |x: f64, y: f64| win.nearest(x, y).map(|j| open[j]).filter(|s| !s.is_nan());
    let darkened: Vec<u8> = open.iter().map(|&s| if s < dark { 255 } else { 0 }).collect();
    let thin = (RIM_PX + 1) as f32;
    // First the candidates with a sharp step ahead (few, or none on most frames).
    let mut grown = vec![0u8; rw * rh];
    let mut any = false;
    for v in 1..rh - 1 {
        for u in 1..rw - 1 {
            let j = v * rw + u;
            let d = win.dist[j];
            if d > RIM_PX as f32 || darkened[j] == 0 {
                continue;
            }
            let Some((nx, ny)) = win.outward_normal(j) else {
                continue;
            };
            let along = |t: usize| open_at(u as f64 + t as f64 * nx, v as f64 + t as f64 * ny);
            let mut last = open[j];
            for t in 1..=RIM_PX + 1 {
                let Some(s) = along(t) else { break };
                if s >= dark {
                    if s - last >= RIM_STEP && along(t + 1).is_some_and(|b| b >= dark) && d + t as f32 <= thin {
                        grown[j] = 255;
                        any = true;
                    }
                    break;
                }
                last = s;
            }
        }
    }
    if !any {
        return Ok(0);
    }
    // Then thinness: the darkened open pixels' components, each with its farthest distance
    // from the blob (one touching the window's edge may go on beyond it: wide).
    let mut labels = Mat::default();
    let n = imgproc::connected_components(&mask_to_mat(&darkened, rw, rh)?, &mut labels, 8, opencv::core::CV_32S)
        .map_err(cv("components"))? as usize;
    let lab = labels.data_typed::<i32>().map_err(cv("components"))?;
    let mut reach = vec![0f32; n];
    for (j, _) in darkened.iter().enumerate().filter(|(_, d)| **d != 0) {
        let (u, v, l) = (j % rw, j / rw, lab[j] as usize);
        reach[l] = if u == 0 || v == 0 || u == rw - 1 || v == rh - 1 {
            f32::INFINITY
        } else {
            reach[l].max(win.dist[j])
        };
    }
    for (g, &l) in grown.iter_mut().zip(lab) {
        if *g != 0 && reach[l as usize] > thin {
            *g = 0;
        }
    }
    Ok(win.join_connected(blob, w, grown))
}

/// Longest climb (working pixels) from a shadow's darkest line to the table ([`trim_penumbra`]).
pub const PENUMBRA_PX: usize = 6;

/// Fall (units of the table's brightness spread) a penumbra's climb may show to noise ([`trim_penumbra`]).
pub const PENUMBRA_NOISE_SIGMA: f64 = 2.0;

/// Pixels beyond a penumbra's end that must stay at the table's level ([`trim_penumbra`]).
pub const PENUMBRA_TABLE_PX: usize = 1;

/// How far inward from the blob's boundary (working pixels) [`trim_penumbra`] looks for a
/// shadow's darkest line.
pub const PENUMBRA_FLOOR_PX: usize = 2;

/// Brightness below the table (units of its spread) at which a climb has reached the table.
pub const PENUMBRA_TABLE_SIGMA: f64 = 2.0;

/// Remove from `blob` the pixels on a shadow's darkest line and outward of it, and return how
/// many: the inverse of [`join_before_valley`].
///
/// Along the blob's outward normal `n` a cast shadow is darkest where it meets its caster and
/// climbs across its penumbra to the table, over a width set by the light's angular size times
/// the caster's height (for the renderings' 0.13 rad and a 33 mm can, about 2.5 working px);
/// an object's own edge is a step within the lens blur. So a boundary pixel `p` of the blob
/// that the pixel rule does not call object (a grey part joined by texture or relief) is
/// shadow when
///
/// * its darkest line `q` lies at `p` or up to [`PENUMBRA_FLOOR_PX`] grey pixels inward, in the
///   blob: walking in from `p`, the first pixel no brighter than `p` by more than
///   [`VALLEY_DEPTH_SIGMA`]` · σ_s` (the pixel the object's edge covers in part), the second no
///   brighter than the darkest so far by more than [`PENUMBRA_NOISE_SIGMA`]` · σ_s` (a flat
///   floor of the shadow is followed to its inner side, a penumbra the blob took whole down to
///   its bottom; an object darkening towards its edge stops the walk);
/// * going out from `q` (through `p`), the brightness climbs — never falling below its highest
///   so far by more than [`PENUMBRA_NOISE_SIGMA`]` · σ_s`, the noise of a flat stretch — is still
///   darkened one step out of `q` (`s < 1 − K·σ_s`) and not yet at the table one step off the
///   blob (no sharp step), and reaches the table (`s ≥ 1 −` [`PENUMBRA_TABLE_SIGMA`]` · σ_s`, and
///   so for [`PENUMBRA_TABLE_PX`] more pixels) within [`PENUMBRA_PX`] steps of `q` — a penumbra.
///   The climb proper, counted from the floor's last pixel (the last within the noise of the
///   darkest; `q` itself when none is), takes at least two steps, three when `q` lies inside
///   the blob (a grey band of the object ending in a blurred step climbs in two);
/// * and a part of the object *right* inside `q` is brighter than it by
///   [`VALLEY_DEPTH_SIGMA`]` · σ_s`: a valley between the object and its shadow, not the
///   object's own darkening towards its edge.
///
/// Then `q` and the pixels out to `p` are removed. This is what keeps the shadow's darkest line
/// beside a ringed can wall (a valley like the wall's own creases, taken by the relief rule)
/// out of the outline. Measured on the tuna can (docs/vision.md): with a strict climb from `p`
/// itself, at most four steps and two table pixels, the shadow's floor beside the can's right
/// side, three working pixels wide and flat within the noise, stayed in the outline (3.5 mm
/// outside the truth; 3.7 mm in the speck variant, whose speck lay two pixels past the climb).
pub fn trim_penumbra(blob: &mut [u8], f: &Features, rule: &PixelRule) -> Result<usize, PolygonError> {
    let w = f.width;
    let margin = PENUMBRA_PX + PENUMBRA_TABLE_PX + 2;
    let Some(win) = Window::bare(blob, f.width, f.height, margin) else {
        return Ok(0);
    };
    let (rw, rh) = (win.w, win.h);
    let grey = |i: usize| !rule.is_object(f.brightness[i], f.chroma[i]);
    // The candidates: grey pixels of the blob with a pixel off it beside them (on most frames
    // few or none, and then nothing more is computed).
    let candidates: Vec<(usize, usize)> = (1..rh - 1)
        .flat_map(|v| (1..rw - 1).map(move |u| (u, v)))
        .filter(|&(u, v)| {
            let j = v * rw + u;
            let o = &win.outside;
            o[j] == 0 && (o[j - 1] | o[j + 1] | o[j - rw] | o[j + rw]) != 0 && grey(win.at(u, v, w))
        })
        .collect();
    if candidates.is_empty() {
        return Ok(0);
    }
    // Distance of each blob pixel to the nearest pixel off the blob: its negative gradient is
    // the outward normal at the blob's boundary.
    let inside: Vec<u8> = win.outside.iter().map(|&o| 255 - o).collect();
    let din = crate::distance::chamfer_distance(&inside, rw, rh);
    let dark = (1.0 - K_SIGMA * f.sigma_brightness) as f32;
    let table = (1.0 - PENUMBRA_TABLE_SIGMA * f.sigma_brightness) as f32;
    let depth = (VALLEY_DEPTH_SIGMA * f.sigma_brightness) as f32;
    let mut cut = Vec::new();
    for &(u, v) in &candidates {
        // Outward: against the gradient of the distance into the blob.
        let Some((gx, gy)) = win.gradient_direction(&din, v * rw + u) else {
            continue;
        };
        let (nx, ny) = (-gx, -gy);
        // Window pixel at t steps along n (negative t: inward), with whether it is blob.
        let along = |t: isize| {
            win.nearest(u as f64 + t as f64 * nx, v as f64 + t as f64 * ny)
                .map(|k| (win.at(k % rw, k / rw, w), win.outside[k] == 0))
        };
        let here = f.brightness[win.at(u, v, w)];
        // In: the darkest line `q`: inward from here over at most two grey pixels of the blob,
        // the first no brighter than here by the valley's depth (the pixel the object's edge
        // covers in part), the second no brighter than the darkest so far by the noise (a flat
        // floor goes to its inner side, a penumbra the blob took to its bottom; an object
        // darkening towards its edge stops the walk).
        let noise = (PENUMBRA_NOISE_SIGMA * f.sigma_brightness) as f32;
        let (mut low, mut low_t) = (here, 0isize);
        for t in 1..=PENUMBRA_FLOOR_PX as isize {
            let Some((i, true)) = along(-t) else { break };
            let s = f.brightness[i];
            if !grey(i) || s > low + if t == 1 { depth } else { noise } {
                break;
            }
            low = low.min(s);
            low_t = t;
        }
        // Out from `q`: a penumbra's climb to the table, darkened one step out of `q` and not
        // at the table one step off the blob (no sharp step), never falling by more than the
        // noise.
        let (mut top, mut floor_end, mut penumbra) = (low, 0isize, false);
        // The climb proper, from the floor's last pixel, takes at least two steps; three when
        // the darkest line lies inside the blob, so that a grey band of the object ending in a
        // blurred step (a two-pixel climb) is not read as a shadow's floor.
        let min_climb = if low_t == 0 { 2 } else { 3 };
        for t in 1..=PENUMBRA_PX as isize {
            let Some((i, on)) = along(t - low_t) else { break };
            if on && t > low_t {
                break;
            }
            let s = f.brightness[i];
            if s < top - noise || !grey(i) || (t == 1 && s >= dark) {
                break;
            }
            if s <= low + noise {
                floor_end = t;
            }
            if s >= table {
                penumbra = t - floor_end >= min_climb
                    && t - low_t >= 2
                    && (1..=PENUMBRA_TABLE_PX as isize)
                        .all(|k| along(t - low_t + k).is_some_and(|(i, on)| !on && f.brightness[i] >= table));
                break;
            }
            top = top.max(s);
        }
        if !penumbra {
            continue;
        }
        // A brighter part of the object right inside the darkest line.
        let Some((i, true)) = along(-(low_t + 1)) else { continue };
        if f.brightness[i] > low + depth {
            cut.extend((0..=low_t).filter_map(|t| along(-t).map(|(i, _)| i)));
        }
    }
    // A pixel may be cut from two boundary pixels: count each once.
    let mut removed = 0;
    for &i in &cut {
        removed += usize::from(blob[i] != 0);
        blob[i] = 0;
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Features of a `w x h` image whose brightness is `s(u)` along every row (no chroma), with
    /// the table's spread of a typical frame, and a blob on the columns `u < 10`.
    fn scene(w: usize, h: usize, s: impl Fn(usize) -> f32) -> (Vec<u8>, Features) {
        let blob = (0..w * h).map(|i| if i % w < 10 { 255 } else { 0 }).collect();
        (blob, Features::of_columns(w, h, s))
    }

    /// A 40 x 30 scene: table, a bright blob on `u < 10` for rows `10..20`, and beside it on
    /// those rows the brightness `s(u, v)` for `u ≥ 10` (the table elsewhere).
    fn rim_scene(s: impl Fn(usize, usize) -> f32) -> (Vec<u8>, Features) {
        let (w, h) = (40, 30);
        let (_, mut f) = scene(w, h, |_| 1.0);
        let rows = 10..20;
        for v in rows.clone() {
            for u in 0..w {
                f.brightness[v * w + u] = if u < 10 { 1.4 } else { s(u, v) };
            }
        }
        let blob = (0..w * h)
            .map(|i| if i % w < 10 && rows.contains(&(i / w)) { 255 } else { 0 })
            .collect();
        (blob, f)
    }

    /// A `w x h` scene whose brightness at each pixel is the mean over 4x4 samples of it of
    /// `at(i, x, y)` (`i` the pixel's index), which gives the brightness at `(x, y)` and whether
    /// the object covers it there; the blob is the pixels at least half covered.
    fn sampled(w: usize, h: usize, mut at: impl FnMut(usize, f64, f64) -> (f64, bool)) -> (Vec<u8>, Features) {
        let (_, mut f) = scene(w, h, |_| 1.0);
        let mut blob = vec![0u8; w * h];
        for v in 0..h {
            for u in 0..w {
                let i = v * w + u;
                let (mut sum, mut covered) = (0.0, 0);
                for k in 0..16 {
                    let (x, y) = (
                        u as f64 + (k % 4) as f64 / 4.0 + 0.125,
                        v as f64 + (k / 4) as f64 / 4.0 + 0.125,
                    );
                    let (s, on) = at(i, x, y);
                    sum += s;
                    covered += usize::from(on);
                }
                f.brightness[i] = (sum / 16.0) as f32;
                if covered >= 8 {
                    blob[i] = 255;
                }
            }
        }
        (blob, f)
    }

    /// A 64 x 64 scene, table of brightness 1, lit as the sugar box's hard-shadow variant: a
    /// bright box (1.4) 24 x 12 pixels whose long side runs along `(cos 42°, sin 42°)`, 8° off
    /// the key light, from `(cos 34°, sin 34°)`; its hard shadow (0.55), the box shifted 5.4
    /// pixels away from that light; the shadow (0.7) of a second light 33° from the first, the rendered scene's, the
    /// box shifted 10 pixels along `(cos 247°, sin 247°)`, that the lit-side rule trusts (it is
    /// the larger); where they overlap the darker; and if `grey`, a grey band (0.6, object but
    /// not blob) 2 pixels wide along the box's short side facing the key light. Each pixel mixes
    /// what covers it (4x4 samples); the blob is the pixels at least half covered by the box.
    fn box_and_two_shadows(grey: bool, rendered: f64) -> (Vec<u8>, Features, Vec<bool>) {
        let (w, h) = (64, 64);
        let (c, s) = (42f64.to_radians().cos(), 42f64.to_radians().sin());
        let (kc, ks) = (34f64.to_radians().cos(), 34f64.to_radians().sin());
        let (c2, s2) = (rendered.to_radians().cos(), rendered.to_radians().sin());
        // Box coordinates of a point: along the light, and across it.
        let local = |x: f64, y: f64| ((x - 34.0) * c + (y - 30.0) * s, -(x - 34.0) * s + (y - 30.0) * c);
        let in_box = |x: f64, y: f64| {
            let (a, b) = local(x, y);
            a.abs() < 12.0 && b.abs() < 6.0
        };
        let in_grey = |x: f64, y: f64| {
            let (a, b) = local(x, y);
            grey && (12.0..14.0).contains(&a) && b.abs() < 6.0
        };
        let mut band = vec![false; w * h];
        let (blob, f) = sampled(w, h, |i, x, y| {
            if in_box(x, y) {
                (1.4, true)
            } else if in_grey(x, y) {
                band[i] = true;
                (0.6, false)
            } else if in_box(x + 5.4 * kc, y + 5.4 * ks) {
                (0.55, false)
            } else if in_box(x - 10.0 * c2, y - 10.0 * s2) {
                (0.7, false)
            } else {
                (1.0, false)
            }
        });
        (blob, f, band)
    }

    /// The direction `[dx, dy]` is within `steps` of the [`DIRECTIONS`] steps of `deg`°.
    fn within([dx, dy]: [f64; 2], deg: f64, steps: f64) -> bool {
        let (c, s) = (deg.to_radians().cos(), deg.to_radians().sin());
        dx * c + dy * s >= (steps * std::f64::consts::TAU / DIRECTIONS as f64).cos() - 1e-9
    }

    #[test]
    fn a_ray_grazing_the_blob_reaches_it_and_one_leaving_it_does_not() {
        // A blob on columns 10..20 of rows 10..20 of a 30 x 30 image; its window is the image.
        let (w, h) = (30, 30);
        let blob: Vec<u8> = (0..w * h)
            .map(|i| {
                if (10..20).contains(&(i % w)) && (10..20).contains(&(i / w)) {
                    255
                } else {
                    0
                }
            })
            .collect();
        let win = Window::around(&blob, w, h, 10).unwrap().unwrap();
        assert_eq!((win.x0, win.y0, win.w, win.h), (0, 0, w, h));
        // From (5, 20), level with the row right below the blob, towards +x: the ray runs along
        // row 20, beside the blob, into no blob pixel.
        let along = Window::ray(-1.0, 0.0);
        assert!(!win.ray_reaches(&along, 5, 20, 0.0));
        assert!(win.ray_reaches(&along, 5, 20, MIXED_EDGE_PX));
        // From (15, 20), right below the blob, away from it (towards +y): it starts within the
        // graze but never comes closer.
        let away = Window::ray(0.0, -1.0);
        assert!(!win.ray_reaches(&away, 15, 20, MIXED_EDGE_PX));
        // Towards the blob (-y), it steps on it.
        assert!(win.ray_reaches(&Window::ray(0.0, 1.0), 15, 20, 0.0));
    }

    /// Run the lit-side rule on [`box_and_two_shadows`] without a grey part, the rendered light's
    /// shadow along `rendered`°: it must trust that light, leave the blob as it was (both
    /// shadows stay table), and find the key light's shadow (along 214°, 5.4 px) as the second.
    fn both_shadows_stay_table(rendered: f64) {
        let (mut blob, f, _) = box_and_two_shadows(false, rendered);
        let before = blob.clone();
        let lit = join_lit_side(&mut blob, &f, &PixelRule::new(&f, 0.45, false)).unwrap();
        let dir = lit.shadow_dir.expect("trusted");
        assert!(within(dir, rendered, 1.5), "the rendered light's shadow: {dir:?}");
        assert_eq!(lit.added, 0);
        assert_eq!(blob, before);
        let (second, len) = lit.second_shadow.expect("a second light");
        assert!(within(second, 214.0, 1.0), "the key light's shadow: {second:?}");
        assert!((MIN_SHADOW_PX..=8).contains(&len), "length {len}");
    }

    #[test]
    fn a_second_lights_hard_shadow_stays_table() {
        // The sugar box's variant: the rendered light 33° from the key light. The side edge of
        // the key light's shadow runs from a corner of the box along that light, 11° outside
        // the cone the lit-side rule explains by; here the second light explains it (with the
        // graze alone 14 of its pixels joined; on the sugar box's rendering it is the graze that
        // does, 9.5 mm without it: the graze is tested on its own above).
        both_shadows_stay_table(247.0);
    }

    #[test]
    fn a_far_second_lights_hard_shadow_stays_table() {
        // The power drill's variant: the rendered light 79° from the key light, whose shadow
        // the trusted light's cone cannot explain; it is the box swept away from the key light,
        // darkened all along, and its second light explains it.
        both_shadows_stay_table(293.0);
    }

    #[test]
    fn a_grey_part_on_the_lit_side_joins() {
        for rendered in [247.0, 293.0] {
            let (mut blob, f, band) = box_and_two_shadows(true, rendered);
            let before = blob.clone();
            let lit = join_lit_side(&mut blob, &f, &PixelRule::new(&f, 0.45, false)).unwrap();
            assert!(lit.shadow_dir.is_some());
            // Only band pixels join, and of the band's 16 darkened pixels (of its 2 x 12, the
            // others are mixed with the box or the table) at least 14: the key light's shadow,
            // found as the second light beside the rendered one at 247°, explains one.
            let joined: Vec<usize> = (0..blob.len()).filter(|&i| blob[i] != before[i]).collect();
            assert!(
                joined.iter().all(|&i| band[i]),
                "rendered light at {rendered}°: a pixel off the band joined"
            );
            assert!(
                joined.len() >= 14,
                "rendered light at {rendered}°: {} joined",
                joined.len()
            );
        }
    }

    #[test]
    fn a_blurred_edge_all_round_does_not_hide_the_light() {
        // A dark object (0.2) on 20..40 x 20..40 of a 60 x 60 table, its edge blurred: the
        // pixels beside it (8-neighbours) mix it with what lies beyond, 0.6. Its shadow
        // (0.55) on the 9 rows below it, a grey part (0.65, object but not blob) on 8 columns
        // of the 3 rows above (a piece of that side: along all of it, it would be a second
        // light's shadow). Counted, the edge all round would leave the shadow's light a share
        // under MIN_CONCENTRATION, and nothing would join.
        let (w, h) = (60, 60);
        let (_, mut f) = scene(w, h, |_| 1.0);
        let mut blob = vec![0u8; w * h];
        let object = |u: usize, v: usize| (20..40).contains(&u) && (20..40).contains(&v);
        let edge = |u: usize, v: usize| !object(u, v) && (19..41).contains(&u) && (19..41).contains(&v);
        let shadow = |u: usize, v: usize| (20..41).contains(&u) && (41..50).contains(&v);
        let grey = |u: usize, v: usize| (26..34).contains(&u) && (16..19).contains(&v);
        for v in 0..h {
            for u in 0..w {
                let i = v * w + u;
                f.brightness[i] = if object(u, v) {
                    blob[i] = 255;
                    0.2
                } else if edge(u, v) {
                    0.6
                } else if shadow(u, v) {
                    0.55
                } else if grey(u, v) {
                    0.65
                } else {
                    1.0
                };
            }
        }
        let lit = join_lit_side(&mut blob, &f, &PixelRule::new(&f, 0.45, false)).unwrap();
        assert!(lit.concentration >= MIN_CONCENTRATION, "{lit:?}");
        assert!(within(lit.shadow_dir.expect("a trusted light"), 90.0, 0.0), "{lit:?}");
        let at = |u: usize, v: usize| blob[v * w + u] != 0;
        assert!(
            (16..19).all(|v| (26..34).all(|u| at(u, v))),
            "the grey part joins: {lit:?}"
        );
        assert!((41..50).all(|v| (20..41).all(|u| !at(u, v))), "the shadow stays table");
    }

    #[test]
    fn a_thin_grey_rim_with_a_sharp_outer_edge_joins() {
        // A dark rim, and a lighter one whose step (0.34) is what the extra-large clamp's strip
        // keeps under the tilted camera's resampling.
        for rim in [0.5, 0.66] {
            let (mut blob, f) = rim_scene(|u, _| if u < 12 { rim } else { 1.0 });
            let rule = PixelRule::new(&f, 0.45, false);
            assert!(join_thin_rim(&mut blob, &f, &rule).unwrap() > 0, "rim at {rim}");
            assert_eq!(joined_columns(&blob, 40, 15), 2, "rim at {rim}");
        }
    }

    #[test]
    fn a_wide_hard_shadow_and_a_soft_edge_stay_table() {
        let rule_of = |f: &Features| PixelRule::new(f, 0.45, false);
        // A hard shadow six pixels wide: sharp, but not thin.
        let (mut blob, f) = rim_scene(|u, _| if u < 16 { 0.55 } else { 1.0 });
        assert_eq!(join_thin_rim(&mut blob, &f, &rule_of(&f)).unwrap(), 0);
        // A hard shadow tapering to two pixels on rows 10..15, eight wide on rows 15..20: its
        // thin part belongs to its wide body.
        let (mut blob, f) = rim_scene(|u, v| if u < if v < 15 { 12 } else { 18 } { 0.55 } else { 1.0 });
        assert_eq!(join_thin_rim(&mut blob, &f, &rule_of(&f)).unwrap(), 0);
        // A thin band whose outer edge brightens over three pixels: no sharp step.
        let (mut blob, f) = rim_scene(|u, _| match u {
            10 | 11 => 0.5,
            12 => 0.7,
            13 => 0.85,
            _ => 1.0,
        });
        assert_eq!(join_thin_rim(&mut blob, &f, &rule_of(&f)).unwrap(), 0);
    }

    /// Trim a 40 x 20 scene whose rows all have a bright object on `u < 10`, the brightness
    /// `beside[k]` at `u = 10 + k`, and the table beyond, with the blob on `u < blob_end` (grey
    /// pixels joined by relief beyond the object): how many pixels were removed, and how many
    /// of `u >= 10` the blob keeps on a row.
    fn trim_profile(blob_end: usize, beside: &[f32]) -> (usize, usize) {
        let (w, h) = (40, 20);
        let (_, f) = scene(w, h, |u| match u {
            0..=9 => 1.4,
            _ => beside.get(u - 10).copied().unwrap_or(1.0),
        });
        let mut blob: Vec<u8> = (0..w * h).map(|i| if i % w < blob_end { 255 } else { 0 }).collect();
        let removed = trim_penumbra(&mut blob, &f, &PixelRule::new(&f, 0.45, false)).unwrap();
        (removed, joined_columns(&blob, w, 10))
    }

    #[test]
    fn a_shadows_darkest_line_and_its_penumbra_are_trimmed() {
        // The object's last bright ring (0.72) at u = 10, the shadow's darkest line (0.54) at
        // u = 11, its penumbra climbing over u = 12..14 to the table; the object keeps u = 10.
        assert_eq!(trim_profile(13, &[0.72, 0.54, 0.65, 0.84, 0.97]).1, 1);
    }

    #[test]
    fn a_shadows_flat_floor_and_a_penumbra_the_blob_took_are_trimmed() {
        // The tuna can's right side: the object up to u = 10, the shadow's floor (0.56..0.60,
        // flat within the noise) on u = 11..14, of which the blob took 11 and 12, then a climb
        // over three pixels to the table, six steps from the floor's inner side (the most
        // PENUMBRA_PX allows).
        assert_eq!(trim_profile(13, &[1.4, 0.58, 0.57, 0.56, 0.60, 0.72, 0.92, 0.97]).1, 1);
        // The speck variant of the tuna can: the blob took the darkest line (0.55 at u = 11)
        // and the climb out of it to 0.84 (u = 13), whose next steps reach the table.
        assert_eq!(trim_profile(14, &[0.72, 0.55, 0.65, 0.84, 0.94, 0.97]).1, 1);
    }

    #[test]
    fn an_object_darkening_to_its_edge_or_ending_in_a_step_is_not_trimmed() {
        // A grey band darkening outward into a soft edge: the darkest line at the band's outer
        // side, and from there a climb of two pixels, no penumbra. (Brightening outward, 0.53
        // against the bright part then 0.55, 0.59, 0.76, 0.95, it is a shadow's floor and
        // penumbra and is trimmed since the darkest line is looked for two pixels in.)
        assert_eq!(trim_profile(13, &[0.59, 0.55, 0.53, 0.76, 0.95]).0, 0);
        // A valley right at the edge, but a sharp step to the table beyond it: the object's edge.
        assert_eq!(trim_profile(13, &[0.72, 0.72, 0.55]).0, 0);
        // A ramp beyond the valley that ends on a bright ring, not on the table.
        assert_eq!(trim_profile(13, &[0.72, 0.54, 0.65, 0.84, 0.97, 0.7]).0, 0);
    }

    #[test]
    fn an_object_darkening_to_its_edge_before_a_penumbra_is_not_trimmed() {
        // The object's grey band darkens outward (0.61, 0.58, 0.55) and a shadow's penumbra
        // climbs beyond it: the walk in stops at 0.61 (brighter than the darkest by more than the
        // noise), and right inside the line so found lies no brighter part.
        assert_eq!(trim_profile(13, &[0.61, 0.58, 0.55, 0.70, 0.85, 0.97]).0, 0);
    }

    #[test]
    fn a_grey_band_ending_in_a_sharp_step_off_the_blob_is_not_trimmed() {
        // A grey band (0.55 .. 0.64) beside a bright part, the table right beyond the blob: the
        // object's own edge, however the band is shaded.
        assert_eq!(trim_profile(13, &[0.55, 0.62, 0.64]).0, 0);
    }

    #[test]
    fn a_grey_band_of_the_object_ending_in_a_blurred_step_is_not_trimmed() {
        // Two grey pixels of the object (0.6) beside a bright part, then the edge blurred over
        // one pixel (0.8) to the table: a valley-like line, but a two-pixel climb, no penumbra.
        assert_eq!(trim_profile(12, &[0.6, 0.6, 0.8]).0, 0);
    }

    fn joined_columns(blob: &[u8], w: usize, row: usize) -> usize {
        blob[row * w..(row + 1) * w].iter().filter(|&&b| b != 0).count() - 10
    }

    #[test]
    fn a_grey_flank_before_a_shadow_valley_joins() {
        // Bright object (u < 10), a flank darkening 0.95 → 0.75 over u = 10..13, the shadow's
        // darkest line at u = 14 (0.55), its penumbra brightening to the table by u = 20.
        let s = |u: usize| match u {
            0..=9 => 1.4,
            10..=13 => 0.95 - 0.05 * (u - 10) as f32,
            14 => 0.55,
            15..=19 => 0.55 + 0.09 * (u - 14) as f32,
            _ => 1.0,
        };
        let (w, h) = (40, 20);
        let (mut blob, f) = scene(w, h, s);
        let rule = PixelRule::new(&f, 0.45, false);
        let added = join_before_valley(&mut blob, &f, &rule).unwrap();
        assert!(added > 0);
        // The flank joins up to the valley, not beyond it.
        let cols = joined_columns(&blob, w, h / 2);
        assert!((3..=4).contains(&cols), "joined {cols} columns");
    }

    /// A 64 x 64 scene, table of brightness 1: a dark square (0.1, side 24 about (32, 32),
    /// turned by `deg`°) and its hard shadow (0.52), the square shifted by `(dx, dy)`; each
    /// pixel mixes what covers it (4x4 samples); the blob is the pixels at least half covered by
    /// the square.
    fn square_and_hard_shadow(deg: f64, dx: f64, dy: f64) -> (Vec<u8>, Features) {
        let (w, h) = (64, 64);
        let (c, s) = (deg.to_radians().cos(), deg.to_radians().sin());
        let in_square = |x: f64, y: f64| {
            let (a, b) = ((x - 32.0) * c + (y - 32.0) * s, -(x - 32.0) * s + (y - 32.0) * c);
            a.abs() < 12.0 && b.abs() < 12.0
        };
        sampled(w, h, |_, x, y| {
            if in_square(x, y) {
                (0.1, true)
            } else if in_square(x - dx, y - dy) {
                (0.52, false)
            } else {
                (1.0, false)
            }
        })
    }

    #[test]
    fn a_hard_shadows_mixed_edge_is_no_grey_part() {
        // Near a corner the shadow's outer edge, its pixels part table, looks out across the
        // shadow to the table; its 3x3 mean, were the lit table beside it counted, would be
        // brighter than the shadow by more than the depth (the power drill's hard-shadow variant
        // beside its black knob, 5.85 → 3.83 mm). Every offset from 1 to 5 pixels of a square
        // upright: with the table counted, 1 to 8 pixels joined on 54 of the 81. The fix is
        // partial off the axes: turned by 2 to 85°, 8 to 25 of the 81 offsets still join up to 7
        // pixels, where the walk runs along the shadow's stair-stepped edge and meets a mixed
        // pixel darker than its own (and a strip half a pixel wide, mixed pixels only, joins one).
        for (i, j) in (2..=10).flat_map(|i| (2..=10).map(move |j| (i, j))) {
            let (dx, dy) = (-0.5 * i as f64, -0.5 * j as f64);
            let (mut blob, f) = square_and_hard_shadow(0.0, dx, dy);
            let rule = PixelRule::new(&f, 0.45, false);
            let added = join_before_valley(&mut blob, &f, &rule).unwrap();
            assert_eq!(added, 0, "shadow shifted by ({dx}, {dy})");
        }
    }

    #[test]
    fn a_shadow_brightening_outward_stays_table() {
        // The same object with only a penumbra beside it: darkest at the object, brighter outward.
        let s = |u: usize| match u {
            0..=9 => 1.4,
            10..=15 => 0.55 + 0.075 * (u - 10) as f32,
            _ => 1.0,
        };
        let (w, h) = (40, 20);
        let (mut blob, f) = scene(w, h, s);
        let rule = PixelRule::new(&f, 0.45, false);
        assert_eq!(join_before_valley(&mut blob, &f, &rule).unwrap(), 0);
    }

    #[test]
    fn a_dark_band_running_into_another_object_part_is_no_valley() {
        // Between two parts of the object (u < 10 and u ≥ 16) the table darkens towards the
        // second part (occlusion), with no brightening after it: nothing joins.
        let s = |u: usize| match u {
            0..=9 => 1.4,
            10..=15 => 0.95 - 0.06 * (u - 10) as f32,
            _ => 0.2,
        };
        let (w, h) = (40, 20);
        let (mut blob, f) = scene(w, h, s);
        let rule = PixelRule::new(&f, 0.45, false);
        assert_eq!(join_before_valley(&mut blob, &f, &rule).unwrap(), 0);
    }
}
