//! Faintly tinted grey parts told from shadows by the direction of their colour.
//!
//! A grey object part darker than the table (the outer face of a can's rim, seen obliquely on
//! the side away from the camera's nadir) and the shadow beside it can have the same brightness;
//! the pixel rule ([`crate::segment::PixelRule`]) then tells them apart by chroma only when the
//! part's chroma exceeds the table's by `K·σ_k`, and the *magnitude* `k = ‖r − s·1‖` of a
//! faint tint is swamped by noise (a noise vector adds its length whatever its direction). Two
//! facts of the image separate them better:
//!
//! * **a shadow's chroma is proportional to its darkness**: a shadow takes away a fraction `β`
//!   of the key light, so with `κ_c` the key light's share of channel `c`'s illumination the
//!   ratio to the lit table is `r_c = 1 − β·κ_c`, `s = 1 − β·κ̄`, and `r − s·1 = (1 − s)·t`
//!   with `t = −(κ − κ̄·1)/κ̄`, one vector per image (the tint of its shadows; fitted on the
//!   YCB renderings, `|t|` 0.007 on the tuna can's to 0.08 on the plate's). `t` is fitted by
//!   least squares, `t = Σ cᵢ(1 − sᵢ) / Σ (1 − sᵢ)²` with `c = r − s·1`, over the darkened
//!   pixels (`s < 1 − K·σ_s`) off the blob at [`REACH_PX`] to [`REACH_PX`]` + `[`REFERENCE_PX`]
//!   from it, nearly all shadow;
//! * **an object part carries its object's tint**: the mean chroma `u` of the blob's pixels in
//!   the [`NEIGHBOURHOOD_PX`]-square around a candidate is the direction a grey part of the
//!   object there points in.
//!
//! A darkened pixel at most [`REACH_PX`] from the blob that the pixel rule does not call object
//! joins when the part of its chroma no shadow explains, projected on the object's direction,
//! `(c − (1 − s)·t) · u/|u|`, exceeds [`TINT_SIGMA`] times the table's chroma noise along one
//! direction (`σ = median k / 1.1774` on the table, the Rayleigh median of two-dimensional Gaussian
//! noise, at least [`MIN_NOISE`]: [`crate::segment::PixelRule::tint_noise`]), and so does `|u|`.
//! The projection is signed, so the noise adds its spread, not its length. Its own chroma along
//! that direction, `c · u/|u|`, must also exceed [`OWN_TINT_SIGMA`]` · σ`: taking the shadows' tint
//! off tells how much of a pixel's chroma no shadow explains, but cannot give a neutral pixel the
//! object's tint (a neutral pixel beside shadows tinted against the object is the shadow of another
//! light, not a tinted part). Only where the object is faintly tinted do pixels take part (the mean
//! chroma magnitude of those blob pixels, a bound on `|u|`, under [`MAX_TINT`], which the working
//! image's features give without the ratios): a strongly coloured part is object by the pixel rule
//! at any shading, while the blur mixes a coloured edge's colour into the table pixel beside it,
//! which this rule would take for a tinted grey part. Joined pixels must connect to the blob
//! through joined pixels.
//!
//! Runs last of the grey-part rules, after the penumbra trim ([`crate::shadow::trim_penumbra`]),
//! which does not look at chroma and would remove a tinted rim beside a shadow again.
//!
//! Measured on the YCB renderings (docs/vision.md): the tuna can's rim band on the side away from
//! the nadir (s 0.52–0.79, chroma 0.016–0.040 along the can's bluish tint, against a shadow of
//! 0.002–0.009) joins: 3.63 mm inside the truth → 2.6 mm, with the penumbra trim's flat floor
//! the can meets both targets (IoU 0.9577 → 0.9670, Hausdorff 3.63 → 2.78 mm); the Windex bottle
//! 2.58 → 2.19 mm, the bleach bottle 4.43 → 4.16 mm; no other rendering moves by more than
//! 0.0004 IoU or 0.01 mm. On the banana's frame the rule costs about 0.3 ms (most of it the
//! window's distances; the banana, coloured all round, has no candidate past the tint gate).

use crate::features::contrast_window;
use crate::segment::{K_SIGMA, PixelRule};
use crate::shadow::Window;
use crate::{Features, PolygonError, TableModel};

/// How far from the blob (working pixels) a tinted grey part may extend it.
pub const REACH_PX: usize = 3;

/// Width of the band beyond [`REACH_PX`] whose darkened pixels measure the shadows' tint.
pub const REFERENCE_PX: usize = 8;

/// Side of the square around a candidate in which the object's tint is measured (odd).
pub const NEIGHBOURHOOD_PX: usize = 9;

/// Projected chroma (units of the table's noise along one direction) that joins a pixel.
pub const TINT_SIGMA: f32 = 3.5;

/// The pixel's own chroma along the object's direction (units of the table's noise along one
/// direction) that a joining pixel must also have, before the shadows' tint is taken off: a pixel
/// less tinted than the fitted shadows, but not tinted like the object itself, is the shadow of
/// another light (a neutral hard shadow under bluish rendered shadows beside the red power drill:
/// its hard-shadow variant 8.71 → 5.85 mm). From 1.75 to 2.0 no rendering or variant moves
/// otherwise; at 2.5 the sugar box's coloured-light and YUYV variants lose 0.08 and 0.21 mm; at
/// [`TINT_SIGMA`] the bleach cleanser's rendering misses (2.95 → 3.29 mm: its bevel's pixels carry
/// 0.014–0.041 of their own); at 1.75 the unit tests' neutral rim (`joined(0.07, 0.0, -0.1)`) would
/// join 32 of its 260 pixels, 15 at 1.9, none from 1.98.
pub const OWN_TINT_SIGMA: f32 = 2.0;

/// Floor on the table's chroma noise along one direction (`σ`), under the 14 renderings' own
/// (0.0038–0.0060 where the rule has candidates): a codec takes the table's chroma noise away
/// (0.0001–0.0027 on the renderings' JPEG frames), and, measured against what was left, the faint
/// tint that the blur or the codec's ringing gives the table beside an object was joined as a
/// tinted part. Measured (2026-12-24): the renderings and their 56 uncompressed variants, the YUYV
/// frames and the sensor-noise, exposure and defocus frames unchanged; JPEG quality 98: 8 → 9 of 14
/// (the tuna can, 3.64 mm); quality 90: 7 → 8 (the extra-large clamp 6.10 → 0.98 mm; the tuna can
/// 0.926 → 0.954 IoU, the bleach cleanser 5.59 → 4.70 mm, the spatula 0.961 → 0.976 IoU); quality
/// 75: 5 → 6 (the extra-large clamp); the fixtures' large clamp at quality 90 0.947 → 0.961 IoU
/// (7.91 mm).
pub const MIN_NOISE: f32 = 0.0035;

/// The floor on `σ` in a block-coded frame (chosen by [`crate::segment::PixelRule::new`]), above
/// [`MIN_NOISE`]: the codec's chroma ringing in a soft shadow beside the black large clamp at JPEG
/// quality 90 carried the clamp's tint by more than `OWN_TINT_SIGMA` · [`MIN_NOISE`], and two
/// columns of that shadow joined (3.60 mm; the fixtures' crop of it 3.65 mm, their known gap).
/// Measured on the 14 renderings as JPEG frames: quality 95 12 → 13 of 14, 90 10 → 11, 75 10 →
/// 11, 98 unchanged (13); the fixtures' large clamp at 90 3.65 → 0.99 mm. 0.006–0.008 give the
/// same counts; 0.005 and 0.009 lose one each.
pub const BLOCK_CODED_MIN_NOISE: f32 = 0.007;

/// Mean chroma magnitude of the object's pixels near a candidate above which the object is
/// coloured there, not grey.
pub const MAX_TINT: f32 = 0.1;

/// Fewest blob pixels in a candidate's neighbourhood to measure the object's tint on.
pub const MIN_NEIGHBOURS: usize = 3;

/// Fewest reference pixels for a measured shadow tint (below it the shadows count as neutral).
pub const MIN_REFERENCE: usize = 20;

/// Join to `blob` the faintly tinted grey parts beside it (see the module's documentation) and
/// return how many pixels were added. `bgr` is the working image `f` was computed from (8-bit
/// BGR, row-major) and `model` its table model.
pub fn join_own_tint(
    blob: &mut [u8],
    f: &Features,
    rule: &PixelRule,
    bgr: &[u8],
    model: &TableModel,
) -> Result<usize, PolygonError> {
    let (w, h) = (f.width, f.height);
    let Some(win) = Window::around(blob, w, h, REACH_PX + REFERENCE_PX + 1)? else {
        return Ok(0);
    };
    let (rw, rh) = (win.w, win.h);
    // Darkened pixels off the blob that the pixel rule does not call object (NaN elsewhere,
    // which compares false).
    let dark = (1.0 - K_SIGMA * f.sigma_brightness) as f32;
    let open = win.open_brightness(f, rule);
    let off_blob_grey = |j: usize| open[j] < dark;
    let half = NEIGHBOURHOOD_PX / 2;
    // The blob's pixels in the neighbourhood of window pixel `j`.
    let neighbourhood = |j: usize| {
        let (u0, v0) = (j % rw, j / rw);
        (v0.saturating_sub(half)..(v0 + half + 1).min(rh))
            .flat_map(move |v| (u0.saturating_sub(half)..(u0 + half + 1).min(rw)).map(move |u| v * rw + u))
            .filter(|&q| win.outside[q] == 0)
    };
    // The candidates beside a faintly tinted part of the object: the mean chroma magnitude of
    // the blob's pixels around them (a bound on the length of their mean chroma) under MAX_TINT.
    let candidates: Vec<usize> = (0..rw * rh)
        .filter(|&j| win.dist[j] <= REACH_PX as f32 && off_blob_grey(j))
        .filter(|&j| {
            let (sum, n) = neighbourhood(j).fold((0f32, 0usize), |(s, n), q| {
                (s + f.chroma[win.at(q % rw, q / rw, w)], n + 1)
            });
            n >= MIN_NEIGHBOURS && sum < MAX_TINT * n as f32
        })
        .collect();
    if candidates.is_empty() {
        return Ok(0);
    }
    let rect = (win.x0, win.y0, rw, rh);
    let planes = contrast_window(&crate::image::crop(bgr, w, 3, rect), model, rule, rect, None);
    let chroma_vec = |j: usize| {
        let r = planes.ratio[j];
        let s = (r[0] + r[1] + r[2]) / 3.0;
        ([r[0] - s, r[1] - s, r[2] - s], s)
    };
    // The shadows' tint t, fitted on the darkened band beyond the reach.
    let (mut num, mut den, mut count) = ([0f64; 3], 0f64, 0usize);
    for j in 0..rw * rh {
        let d = win.dist[j];
        if d > REACH_PX as f32 && d <= (REACH_PX + REFERENCE_PX) as f32 && off_blob_grey(j) {
            let (c, s) = chroma_vec(j);
            let dk = (1.0 - s) as f64;
            for (n, x) in num.iter_mut().zip(c) {
                *n += x as f64 * dk;
            }
            den += dk * dk;
            count += 1;
        }
    }
    let tint: [f32; 3] = if count >= MIN_REFERENCE && den > 0.0 {
        num.map(|n| (n / den) as f32)
    } else {
        [0.0; 3]
    };
    let sigma = rule.tint_noise;
    let mut grown = vec![0u8; rw * rh];
    let mut any = false;
    for &j in &candidates {
        let (mut u, mut n) = ([0f32; 3], 0usize);
        for q in neighbourhood(j) {
            let (c, _) = chroma_vec(q);
            for (a, b) in u.iter_mut().zip(c) {
                *a += b;
            }
            n += 1;
        }
        let u = u.map(|a| a / n as f32);
        let norm = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        if norm <= TINT_SIGMA * sigma {
            continue;
        }
        let (c, s) = chroma_vec(j);
        let along = |x: [f32; 3]| (0..3).map(|i| x[i] * u[i] / norm).sum::<f32>();
        let unexplained = along(std::array::from_fn(|i| c[i] - (1.0 - s) * tint[i]));
        if unexplained > TINT_SIGMA * sigma && along(c) > OWN_TINT_SIGMA * sigma {
            grown[j] = 255;
            any = true;
        }
    }
    if !any {
        return Ok(0);
    }
    Ok(win.join_connected(blob, w, grown))
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: usize = 120;
    const H: usize = 90;
    /// The table's colour (B, G, R) and the direction of the object's tint (blue up, red down).
    const TABLE: [f32; 3] = [120.0, 125.0, 130.0];
    const TINT_DIR: [f32; 3] = [std::f32::consts::FRAC_1_SQRT_2, 0.0, -std::f32::consts::FRAC_1_SQRT_2];

    /// A working image: a dark disc tinted `object_tint` (radius 20 about (60, 45)), a grey rim two pixels wide
    /// around it with the tint `rim_tint` along the object's direction, and on the right a
    /// shadow (brightness 0.6, chroma `shadow_tint` per unit of darkening along the same
    /// direction) out to radius 32; deterministic noise of ±1 grey level, on each channel apart
    /// or, if `grey_noise`, the same on the three (a codec's frame: brightness noise, no chroma
    /// noise). Returns the image, the blob (the disc) and which pixels are rim and shadow.
    fn scene(
        object_tint: f32,
        rim_tint: f32,
        shadow_tint: f32,
        grey_noise: bool,
    ) -> (Vec<u8>, Vec<u8>, Vec<bool>, Vec<bool>) {
        let mut img = vec![0u8; W * H * 3];
        let (mut blob, mut rim, mut shadow) = (vec![0u8; W * H], vec![false; W * H], vec![false; W * H]);
        let mut seed = 12345u32;
        for v in 0..H {
            for u in 0..W {
                let i = v * W + u;
                let r = ((u as f32 - 60.0).powi(2) + (v as f32 - 45.0).powi(2)).sqrt();
                let (s, tint) = if r <= 20.0 {
                    blob[i] = 255;
                    (0.4, object_tint)
                } else if r <= 22.0 {
                    rim[i] = true;
                    (0.7, rim_tint)
                } else if r <= 32.0 && u > 60 {
                    shadow[i] = true;
                    (0.6, 0.4 * shadow_tint)
                } else {
                    (1.0, 0.0)
                };
                let mut noise = 0.0;
                for c in 0..3 {
                    if c == 0 || !grey_noise {
                        seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12345);
                        noise = ((seed >> 16) % 3) as f32 - 1.0;
                    }
                    img[i * 3 + c] = (TABLE[c] * (s + tint * TINT_DIR[c]) + noise).round() as u8;
                }
            }
        }
        (img, blob, rim, shadow)
    }

    /// Run the rule on a scene (noise on each channel apart); how many rim and shadow pixels
    /// joined, of how many.
    fn joined(object_tint: f32, rim_tint: f32, shadow_tint: f32) -> (usize, usize, usize, usize) {
        joined_in(scene(object_tint, rim_tint, shadow_tint, false))
    }

    /// [`joined`] on a scene made already.
    fn joined_in(
        (img, mut blob, rim, shadow): (Vec<u8>, Vec<u8>, Vec<bool>, Vec<bool>),
    ) -> (usize, usize, usize, usize) {
        let model = TableModel::fit(&img, W, H).unwrap();
        let f = Features::compute(&img, &model);
        let rule = PixelRule::new(&f, 0.45, false);
        for (i, &r) in rim.iter().enumerate() {
            assert!(
                !r || !rule.is_object(f.brightness[i], f.chroma[i]),
                "the rim is grey to the pixel rule"
            );
        }
        join_own_tint(&mut blob, &f, &rule, &img, &model).unwrap();
        let count = |m: &[bool]| m.iter().zip(&blob).filter(|(m, b)| **m && **b != 0).count();
        (
            count(&rim),
            rim.iter().filter(|&&r| r).count(),
            count(&shadow),
            shadow.iter().filter(|&&s| s).count(),
        )
    }

    #[test]
    fn a_grey_rim_carrying_the_objects_tint_joins_and_the_shadow_beside_it_does_not() {
        let (rim, rims, shadow, _) = joined(0.07, 0.045, 0.0);
        assert!(rim * 10 >= rims * 9, "{rim} of {rims} rim pixels joined");
        assert_eq!(shadow, 0);
    }

    #[test]
    fn a_neutral_rim_stays_out() {
        let (rim, _, shadow, _) = joined(0.07, 0.0, 0.0);
        assert_eq!((rim, shadow), (0, 0));
    }

    #[test]
    fn a_shadow_tinted_like_the_object_is_explained_by_the_shadows_tint() {
        // The shadow's chroma, 0.024 at its darkness along the object's own direction, is above
        // what the rule asks of a rim; the fitted shadow tint explains it.
        let (rim, rims, shadow, shadows) = joined(0.07, 0.045, 0.06);
        assert_eq!(shadow, 0, "{shadow} of {shadows} shadow pixels joined");
        assert!(rim * 10 >= rims * 8, "{rim} of {rims} rim pixels joined");
    }

    #[test]
    fn a_rim_less_tinted_than_the_shadows_stays_out() {
        // The shadows' chroma points away from the object's tint (0.04 at their darkness); a rim
        // a little tinted away from the object too (0.01, a third of what a shadow of its
        // darkness carries) is less tinted than a shadow, not therefore tinted like the object
        // (a neutral hard shadow of another light under bluish rendered shadows, beside the red
        // power drill). Without the own-chroma test 82 of its 260 pixels join.
        let (rim, _, shadow, _) = joined(0.07, -0.01, -0.1);
        assert_eq!((rim, shadow), (0, 0));
    }

    #[test]
    fn without_chroma_noise_a_faint_tint_stays_out() {
        // A codec's frame: the table's chroma noise gone (the noise the same on all channels),
        // a rim tinted 0.01 along the object's direction, under the tint a sensor's noise
        // would show; measured against the vanished noise it would join (all of it without
        // MIN_NOISE), against MIN_NOISE it does not.
        let (rim, _, shadow, _) = joined_in(scene(0.07, 0.01, 0.0, true));
        assert_eq!((rim, shadow), (0, 0));
    }

    #[test]
    fn beside_a_coloured_object_nothing_joins() {
        // The same tinted rim beside a strongly coloured object (chroma 0.3, over MAX_TINT):
        // the blur of a coloured edge would look like it.
        let (rim, _, shadow, _) = joined(0.3, 0.045, 0.0);
        assert_eq!((rim, shadow), (0, 0));
    }
}
