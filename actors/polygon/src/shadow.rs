//! Grey object parts told from shadows by the side of the object they lie on.
//!
//! The pixel rule ([`crate::segment::PixelRule`]) takes a neutral darkening of the table
//! above `shadow_floor` for shadow. Object parts of that kind — the grey-lit under-side of a
//! black handle, the recess at the bottom of a white bottle — are then lost. But a cell is lit
//! by one key light: every shadow the object casts lies on the *same* side of it, away from the
//! light, while grey object parts lie on any side. So:
//!
//! 1. the candidates are the pixels within [`REACH_PX`] of the chosen blob that are darkened
//!    (`s < 1 − K·σ_s`) but not object by the pixel rule;
//! 2. a candidate is *explained* as shadow by a direction `L` (from the object to its shadow)
//!    when the blob lies towards the light from it: some pixel `p − t·L`, `1 ≤ t ≤` [`RAY_PX`],
//!    is blob. Of [`DIRECTIONS`] directions, the shadow's is the one explaining the largest
//!    share of the candidates' darkness `Σ (1 − s)`;
//! 3. only if that share is at least [`MIN_CONCENTRATION`] (two lights from opposite sides, or
//!    darkening all round, explain less and nothing is changed), the candidates it does not
//!    explain, which no shadow of this light can cover, join the blob where they connect to it.
//!
//! Measured on the YCB renderings: the grey-lit lower half of the extra-large clamp's handle
//! joins (Hausdorff 8.5 → 3.6 mm); the grey strip along its lower arm, which a light from the
//! other side *could* shadow, is not recovered.
//!
//! Runs on the working (half-resolution) image after the blob choice, on the blob's window.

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

/// What [`join_lit_side`] found.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LitSide {
    /// Direction from the object to its shadow (unit vector in image axes), when trusted.
    pub shadow_dir: Option<[f64; 2]>,
    /// Share of the candidates' darkness that direction explains, `0..1`.
    pub concentration: f64,
    /// Pixels added to the blob.
    pub added: usize,
}

/// Add to `blob` (0/255, `f.width x f.height`) the darkened pixels on its lit side (see the
/// module's documentation).
pub fn join_lit_side(blob: &mut [u8], f: &Features, rule: &PixelRule) -> Result<LitSide, PolygonError> {
    let (w, h) = (f.width, f.height);
    let (mut x0, mut y0, mut x1, mut y1) = (w, h, 0, 0);
    for (v, row) in blob.chunks_exact(w).enumerate() {
        if let (Some(a), Some(b)) = (row.iter().position(|&b| b != 0), row.iter().rposition(|&b| b != 0)) {
            (x0, x1, y0, y1) = (x0.min(a), x1.max(b), y0.min(v), y1.max(v));
        }
    }
    if x0 > x1 {
        return Ok(LitSide::default());
    }
    let m = REACH_PX + 1;
    let (x0, y0) = (x0.saturating_sub(m), y0.saturating_sub(m));
    let (x1, y1) = ((x1 + m).min(w - 1), (y1 + m).min(h - 1));
    let (rw, rh) = (x1 - x0 + 1, y1 - y0 + 1);
    let at = |u: usize, v: usize| (y0 + v) * w + x0 + u;
    // Distance to the blob (zero on it).
    let outside: Vec<u8> = (0..rw * rh)
        .map(|i| if blob[at(i % rw, i / rw)] != 0 { 0 } else { 255 })
        .collect();
    let mut dist = Mat::default();
    imgproc::distance_transform(
        &mask_to_mat(&outside, rw, rh)?,
        &mut dist,
        imgproc::DIST_L2,
        imgproc::DIST_MASK_5,
        opencv::core::CV_32F,
    )
    .map_err(cv("distance"))?;
    let dist = dist.data_typed::<f32>().map_err(cv("distance"))?;
    let dark = (1.0 - K_SIGMA * f.sigma_brightness) as f32;
    let inside = |u: f64, v: f64| {
        let (ui, vi) = (u.round(), v.round());
        ui >= 0.0
            && vi >= 0.0
            && (ui as usize) < rw
            && (vi as usize) < rh
            && outside[vi as usize * rw + ui as usize] == 0
    };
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
    // For each direction, which candidates it explains as shadow: the blob lies towards the light.
    let hits = |dx: f64, dy: f64, u: usize, v: usize| {
        (1..=RAY_PX).any(|t| inside(u as f64 - t as f64 * dx, v as f64 - t as f64 * dy))
    };
    let sample = || cands.iter().filter(|c| c.0 % 2 == 0 && c.1 % 2 == 0);
    let mut best = (0.0f64, 0.0f64, 0.0f64);
    for a in 0..DIRECTIONS {
        let th = a as f64 * std::f64::consts::TAU / DIRECTIONS as f64;
        let (dx, dy) = (th.cos(), th.sin());
        // On every other candidate row and column (the share, not the pixels, is wanted).
        let explained: f64 = sample().filter(|c| hits(dx, dy, c.0, c.1)).map(|c| c.2).sum();
        if explained > best.0 {
            best = (explained, dx, dy);
        }
    }
    let (explained, dx, dy) = best;
    let sampled: f64 = sample().map(|c| c.2).sum();
    let conc = if sampled > 0.0 { explained / sampled } else { 0.0 };
    if conc < MIN_CONCENTRATION {
        return Ok(LitSide {
            shadow_dir: None,
            concentration: conc,
            added: 0,
        });
    }
    // Blob plus lit-side candidates, in the window; keep what connects to the blob.
    let mut grown: Vec<u8> = outside.iter().map(|&o| if o == 0 { 255 } else { 0 }).collect();
    for &(u, v, _) in &cands {
        if !hits(dx, dy, u, v) {
            grown[v * rw + u] = 255;
        }
    }
    let gm = mask_to_mat(&grown, rw, rh)?;
    let mut labels = Mat::default();
    imgproc::connected_components(&gm, &mut labels, 8, opencv::core::CV_32S).map_err(cv("components"))?;
    let lab = labels.data_typed::<i32>().map_err(cv("components"))?;
    // The blob is one 8-connected component: any of its pixels names it.
    let Some(blob_label) = outside.iter().position(|&o| o == 0).map(|i| lab[i]) else {
        return Ok(LitSide::default());
    };
    let mut added = 0;
    for v in 0..rh {
        for u in 0..rw {
            let j = v * rw + u;
            if outside[j] != 0 && grown[j] != 0 && lab[j] == blob_label {
                blob[at(u, v)] = 255;
                added += 1;
            }
        }
    }
    Ok(LitSide {
        shadow_dir: Some([dx, dy]),
        concentration: conc,
        added,
    })
}
