//! The edge of a surface that falls away from the camera: the foot of its shading ramp.
//!
//! The refinement ([`crate::refine`]) puts the edge at the half-contrast level, where a step
//! blurred by the lens covers half a pixel. A white bottle's flank is no step: its shading falls
//! off over several pixels as the surface turns away, to a floor a little below the table (the
//! contact line), and the silhouette lies at the *foot* of that ramp, not half-way down it (the
//! bleach bottle's lower side: the half-contrast edge 3–4 px inside the truth).
//!
//! Along the outward normal `n` of each contour point `p`, the brightness `s(t)` of `p + t·n`
//! is sampled every half pixel from −[`INSIDE_PX`] to +[`OUTSIDE_PX`]. Walking out from `t = 0`
//! while `s` does not rise by more than half the table's spread `σ`, the lowest sample is the
//! floor `s_f`. The point moves to the ramp's foot — the first sample within `σ` of the floor,
//! or, past half the fall, the first where the ramp flattens (it falls by less than `σ/2` over
//! the next pixel: a soft shadow beside the object deepening slowly outward puts the lowest
//! sample far out; on the bleach bottle's lower side the foot was 4 px past the truth, 7.5 px
//! out for 3.2, IoU +0.0005 on its rendering and up to +0.0014 on its variants, nothing else
//! moving) — when
//!
//! * the floor is below the table (`s_f < 1 − 1.5σ`: a contact line, not the table itself),
//! * the fall from the object's plateau (the brightest sample of `t ≤ −1.5`) is at least `6σ`,
//! * it is a ramp: between the samples at 80 % and at 20 % of the fall lie at least
//!   [`MIN_RAMP_PX`] (a blurred step falls within about a pixel; the sugar box's edge, a step
//!   followed by the table's slow darkening beside the box, moved 26 points with 3 px and kept
//!   its 2.73 mm, and went to 5.42 mm with 2 px),
//! * and, unless `n` faces the trusted light (within [`LIT_CONE_DEG`] of the direction towards
//!   it, where no cast shadow lies to be mistaken for the floor), the floor is a *narrow line*:
//!   within [`LINE_PX`] beyond it the brightness rises again by [`LINE_RISE_SIGMA`]` · σ` — the
//!   contact line, or a face of the object seen edge on, with the lit table beyond. A cast
//!   shadow's floor is wider (the caster's height times the light's angular size). Or the floor
//!   is a *valley reached smoothly*: the brightness rises again at once beyond it
//!   ([`VALLEY_START_SIGMA`]` · σ` within a pixel, [`VALLEY_RISE_SIGMA`]` · σ` within
//!   [`VALLEY_PX`]) — a soft shadow darkest next to the object, brightening away from it —
//!   and no drop over one pixel of the fall (from the plateau's brightest sample to the floor)
//!   exceeds [`SMOOTH_FALL`] of the whole fall: a surface turning away, not a blurred step (most
//!   of its height within a pixel) ahead of a cast shadow. Either way the floor is narrow: no
//!   sample more than a pixel before its lowest one is within `σ/2` of it (a flat floor with a
//!   noise dip at its far end is no line and no valley). What this cannot tell: a smooth flank
//!   followed at once by a shadow that keeps darkening outward (a caster above the table) has
//!   its lowest point out in that shadow, and the edge would move there; none of the 14
//!   renderings, their 56 variants or the fixtures shows one (the narrowness changed none of
//!   them but the bleach bottle's hard-shadow variant, +0.0006 IoU).
//!
//! The moves are then replaced by their median over [`MEDIAN_POINTS`] neighbours along the
//! contour, so that a lone noisy profile moves nothing; a point faces the light when the mean of
//! the normals over those points does (a pixel contour's own normals step by 45°, and along a
//! flank near the cone's edge they flickered in and out of it: the bleach bottle's neck kept a
//! notch, 4.10 → 4.04 mm with the mean). Measured on the YCB renderings: on the
//! lit side the bleach bottle's IoU 0.9644 → 0.9748 (Hausdorff 4.16 → 4.10 mm: its worst points
//! are a notch at the base's recess and the top of its right end, which falls towards the
//! shadow side), the sugar box's 0.9839 → 0.9841, no other rendering moved; on the
//! harder-condition variants the bleach bottle gains 0.006–0.011 IoU on all four. The narrow
//! lines elsewhere: the sugar box's shaded corner, its side face a darker line one or two
//! pixels wide beside the box, 0.9841 / 2.73 → 0.9848 / 2.60 mm, and under the tilted camera and
//! the coloured light 3.18 and 3.20 → 2.67 and 2.51 mm; no other rendering moves. Taken on
//! every side without the narrow-line test, it moved four renderings (the Rubik's cube −0.0014
//! IoU, the bleach bottle's area past the truth's). It costs about 0.75 ms on the bleach bottle
//! (a long flank walked every half pixel; 0.48 ms on the lit side alone), 0.27 ms on the banana
//! (0.14) and 0.17 ms on the plate (measured alternately in one run of the stages example).
//! The smooth valley: the bleach bottle's shoulder, whose flank falls from 1.42 to 0.88 over
//! 4–5 px into its soft shadow's darkest line while the shadow brightens only to 0.93–0.94 over
//! 3 px (no narrow line), 0.9762 / 3.97 → 0.9793 / 2.95 mm, which meets both targets (its worst
//! point now the bevel at its base, at the table's own brightness); its speck variant the same,
//! 3.97 → 2.95 mm, its other variants +0.002 IoU or −0.0009 (the hard shadow); the sugar box
//! +0.0005 IoU, tilted 2.67 → 2.54 mm; the Rubik's cube −0.0005 IoU (its crop in the fixtures
//! under coloured light −0.0026); nothing else moves. A fifth for the smooth fall left one
//! shoulder profile out, dropping a little more over a pixel (3.47 mm); 0.3–0.4 took the same
//! bleach outline and cost the Rubik's cube up to 0.0023 IoU. Without the rise at once, a flat
//! floor three pixels wide joined (a hard shadow's: the unit tests' square), and the Rubik's
//! cube lost 0.0011–0.0019 IoU.

/// Largest angle between the mean outward normal around a point (over [`MEDIAN_POINTS`]) and the
/// direction towards the light at which the point counts as lit. The light is estimated as one
/// of 16 directions, 22.5° apart: at 78° a stretch of the bleach bottle's lower flank, its
/// contour turned to 80–82° for six points, was taken as unlit, kept at its half-contrast edge
/// between neighbours moved to the ramp's foot (a notch, 4.73 mm on its webcam YUYV frame, 2.95
/// with 84°; nothing but the bleach bottle moves, docs/vision.md).
pub const LIT_CONE_DEG: f64 = 84.0;

/// How far inside the edge (pixels) the object's plateau is looked for.
pub const INSIDE_PX: f64 = 5.0;

/// How far outside the edge (pixels) the ramp's floor is looked for.
pub const OUTSIDE_PX: f64 = 10.0;

/// Narrowest ramp (pixels between 80 % and 20 % of its fall) taken for a surface falling away.
pub const MIN_RAMP_PX: f64 = 3.0;

/// Contour points over which the moves' median is taken.
pub const MEDIAN_POINTS: usize = 7;

/// Off the lit side, how far beyond a ramp's floor (pixels) the brightness must rise again ...
/// (2 px since 2026-12-25: the sugar box's shaded corner under JPEG quality 90, its side face's
/// line smeared by the codec's ringing, rises back by 2σ only 2 px beyond the floor, 3.18 →
/// 2.40 mm; its rendering 2.60 → 2.52 mm; from 2 to 3 px the same, and nothing else crosses a
/// target, the least else moving at 2 px: the bleach bottle's frames within 0.0004 IoU, the
/// Rubik's cube's within 0.0021, docs/vision.md)
pub const LINE_PX: f64 = 2.0;

/// ... and by how much (units of the table's brightness spread) for the floor to be a line.
pub const LINE_RISE_SIGMA: f32 = 2.0;

/// Off the lit side, a floor that is no narrow line is still a flank's foot when it is a valley
/// the fall reaches smoothly: the brightness rises again at once, by this much (units of the
/// table's brightness spread) within a pixel beyond the floor ...
pub const VALLEY_START_SIGMA: f32 = 0.5;

/// ... and by this much ...
pub const VALLEY_RISE_SIGMA: f32 = 1.0;

/// ... within this many pixels ...
pub const VALLEY_PX: f64 = 4.0;

/// ... and no drop over one pixel of the fall exceeds this share of the whole fall.
pub const SMOOTH_FALL: f32 = 0.25;

/// `ring` (a closed contour, either orientation, about a pixel between points) with its points
/// on flanks moved to the foot of their ramps (see the module's documentation); `s_at(x, y)`
/// is the brightness relative to the table at a sub-pixel position, `None` where unknown (the
/// walk stops there), `toward_light` a unit vector towards the trusted light (`None`: no side
/// is lit, every floor must be a narrow line), `sigma` the table's brightness spread.
pub fn extend_flanks(
    ring: &[[f64; 2]],
    s_at: &dyn Fn(f64, f64) -> Option<f32>,
    toward_light: Option<[f64; 2]>,
    sigma: f64,
) -> Vec<[f64; 2]> {
    let n = ring.len();
    if n < MEDIAN_POINTS {
        return ring.to_vec();
    }
    let cos_lit = LIT_CONE_DEG.to_radians().cos();
    let normals = crate::geometry::outward_normals(ring);
    // The contour points of the median's window around point i.
    let window = |i: usize| (0..MEDIAN_POINTS).map(move |k| (i + n + k - MEDIAN_POINTS / 2) % n);
    // Whether a point faces the light, by the contour's direction over the median's points: a
    // pixel contour's own normals step by 45°, and where the contour runs near the cone's edge
    // they flicker in and out of it (the bleach bottle's neck kept a notch, 4.10 mm).
    let faces_light = |i: usize| {
        toward_light.is_some_and(|l| {
            let sum = window(i)
                .filter_map(|j| normals[j])
                .fold([0.0, 0.0], |a, m| [a[0] + m[0], a[1] + m[1]]);
            let len = sum[0].hypot(sum[1]);
            len > 0.0 && (sum[0] * l[0] + sum[1] * l[1]) / len >= cos_lit
        })
    };
    let moves: Vec<f64> = (0..n)
        .map(|i| match normals[i] {
            Some(nrm) => {
                let lit = faces_light(i);
                let floor = if lit { Floor::AnyBelowTable } else { Floor::LineOrValley };
                foot_of_ramp(ring[i], nrm, s_at, sigma as f32, floor).unwrap_or(0.0)
            }
            None => 0.0,
        })
        .collect();
    let mut around = [0f64; MEDIAN_POINTS];
    (0..n)
        .map(|i| {
            for (a, j) in around.iter_mut().zip(window(i)) {
                *a = moves[j];
            }
            if around.iter().all(|&m| m == 0.0) {
                return ring[i];
            }
            around.sort_by(f64::total_cmp);
            let t = around[MEDIAN_POINTS / 2];
            match normals[i] {
                Some(nrm) if t > 0.0 => [ring[i][0] + t * nrm[0], ring[i][1] + t * nrm[1]],
                _ => ring[i],
            }
        })
        .collect()
}

/// What a ramp's floor must be for [`foot_of_ramp`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Floor {
    /// Below the table (the lit side: no cast shadow lies there).
    AnyBelowTable,
    /// Below the table, narrow, and a line (the brightness rises again by [`LINE_RISE_SIGMA`]
    /// within [`LINE_PX`] beyond it) or a valley the fall reaches smoothly (see the module's
    /// documentation): any other side.
    LineOrValley,
}

/// How far along `nrm` from `p` the foot of a flank's ramp lies, if the profile there is one
/// whose floor is of the kind `floor` asks.
fn foot_of_ramp(
    p: [f64; 2],
    nrm: [f64; 2],
    s_at: &dyn Fn(f64, f64) -> Option<f32>,
    sigma: f32,
    kind: Floor,
) -> Option<f64> {
    const STEP: f64 = 0.5;
    const IN: usize = (INSIDE_PX / STEP) as usize;
    const OUT: usize = (OUTSIDE_PX / STEP) as usize;
    let sample = |k: usize| {
        s_at(
            p[0] + (k as f64 * STEP - INSIDE_PX) * nrm[0],
            p[1] + (k as f64 * STEP - INSIDE_PX) * nrm[1],
        )
    };
    // The profile every half pixel from t = −INSIDE_PX; index IN is the point itself.
    let mut profile = [0f32; IN + OUT + 1];
    // Outside first (most points end here): walk out while the brightness does not rise by
    // more than σ/2; the lowest sample is the floor.
    profile[IN] = sample(IN)?;
    let mut best = IN;
    for k in IN + 1..=IN + OUT {
        let Some(s) = sample(k) else { break };
        if s > profile[best] + 0.5 * sigma {
            break;
        }
        profile[k] = s;
        if s < profile[best] {
            best = k;
        }
    }
    let floor = profile[best];
    if best == IN || floor >= 1.0 - 1.5 * sigma {
        return None;
    }
    // Whether the brightness rises by `sigmas · σ` above the floor within `px` beyond it.
    let rises_within = |px: f64, sigmas: f32| {
        (1..=(px / STEP) as usize).any(|k| sample(best + k).is_some_and(|s| s >= floor + sigmas * sigma))
    };
    // Off the lit side the floor must be narrow, its lowest point no farther than a pixel past
    // where the brightness came within σ/2 of it (not a flat floor with a dip at its far end),
    // and be a line, or a valley: the brightness rising again at once beyond it (whose fall
    // must then be smooth, below).
    let valley = match kind {
        Floor::AnyBelowTable => false,
        Floor::LineOrValley => {
            let within_half_sigma = |s: &f32| *s <= floor + 0.5 * sigma;
            if profile[IN..best.saturating_sub((1.0 / STEP) as usize).max(IN)]
                .iter()
                .any(within_half_sigma)
            {
                return None;
            }
            if rises_within(LINE_PX, LINE_RISE_SIGMA) {
                false
            } else if rises_within(1.0, VALLEY_START_SIGMA) && rises_within(VALLEY_PX, VALLEY_RISE_SIGMA) {
                true
            } else {
                return None;
            }
        }
    };
    // Inside: the plateau, the brightest of t ≤ −1.5 (all of it known), and the fall from it.
    for (k, s) in profile[..IN].iter_mut().enumerate() {
        *s = sample(k)?;
    }
    let (top, plateau) = profile[..IN - (1.5 / STEP) as usize + 1]
        .iter()
        .copied()
        .enumerate()
        .fold((0, f32::NEG_INFINITY), |m, (k, s)| if s > m.1 { (k, s) } else { m });
    let fall = plateau - floor;
    if fall < 6.0 * sigma {
        return None;
    }
    let first_below = |level: f32| profile[..=best].iter().position(|&s| s <= level);
    let (t80, t20) = (first_below(floor + 0.8 * fall)?, first_below(floor + 0.2 * fall)?);
    if ((t20 as f64) - (t80 as f64)) * STEP < MIN_RAMP_PX {
        return None;
    }
    // A valley that is no narrow line: the fall must be smooth all the way down, a surface
    // turning away, not a blurred step (which drops most of its height within a pixel) ahead of
    // a cast shadow darkening outward.
    if valley {
        // From the plateau's brightest sample down to the floor, a pixel (three samples) apart.
        let steepest = profile[top..=best]
            .windows(3)
            .map(|p| p[0] - p[2])
            .fold(f32::NEG_INFINITY, f32::max);
        if steepest > SMOOTH_FALL * fall {
            return None;
        }
    }
    // The foot: the first sample within σ of the floor, or, past half the fall, where the ramp
    // flattens (it falls by less than σ/2 over the next pixel).
    let flat = |k: usize| k + 2 <= best && profile[k] - profile[k + 2] < 0.5 * sigma;
    let knee =
        (IN..=best).position(|k| profile[k] <= floor + sigma || (profile[k] <= floor + 0.5 * fall && flat(k)))?;
    Some(knee as f64 * STEP)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square ring of side 40 centred on (50, 50), counter-clockwise, a point every pixel.
    fn square() -> Vec<[f64; 2]> {
        let mut ring = Vec::new();
        for k in 0..40 {
            ring.push([30.0 + k as f64, 30.0]);
        }
        for k in 0..40 {
            ring.push([70.0, 30.0 + k as f64]);
        }
        for k in 0..40 {
            ring.push([70.0 - k as f64, 70.0]);
        }
        for k in 0..40 {
            ring.push([30.0, 70.0 - k as f64]);
        }
        ring
    }

    /// Brightness beside the square's right side (x = 70) as `profile(x − 70)`, the square 1.4
    /// inside, the table elsewhere.
    fn right_side(profile: impl Fn(f64) -> f32) -> impl Fn(f64, f64) -> Option<f32> {
        move |x, y| {
            Some(if (30.0..=70.0).contains(&y) && x >= 60.0 {
                profile(x - 70.0)
            } else if (30.0..70.0).contains(&x) && (30.0..70.0).contains(&y) {
                1.4
            } else {
                1.0
            })
        }
    }

    /// Beside the square's right side: its plateau 1.4 to x = 66, a ramp down to 0.9 at x = 75,
    /// then `floor` to `x = 70 + floor_end`, the table (1.0) beyond.
    fn ramp_to(floor: f32, floor_end: f64) -> impl Fn(f64, f64) -> Option<f32> {
        right_side(move |d| match d {
            d if d < -4.0 => 1.4,
            d if d < 5.0 => (1.4 - 0.5 * (d + 4.0) / 9.0) as f32,
            d if d < floor_end => floor,
            _ => 1.0,
        })
    }

    /// The largest x of the moved ring on the rows 40..60.
    fn right_edge(ring: &[[f64; 2]]) -> f64 {
        ring.iter()
            .filter(|p| (40.0..60.0).contains(&p[1]))
            .map(|p| p[0])
            .fold(f64::NEG_INFINITY, f64::max)
    }

    #[test]
    fn a_lit_flank_ramp_moves_the_edge_to_its_foot() {
        // The plateau 1.4 to x = 66, a ramp down to a floor of 0.9 at x = 75, the table (1.0)
        // from x = 78; the light from +x.
        let s = ramp_to(0.9, 8.0);
        let moved = extend_flanks(&square(), &s, Some([1.0, 0.0]), 0.025);
        let x = right_edge(&moved);
        assert!((74.0..=75.5).contains(&x), "edge at {x}");
        // Facing away from the light, nothing moves.
        let away = extend_flanks(&square(), &s, Some([-1.0, 0.0]), 0.025);
        assert_eq!(right_edge(&away), 70.0);
    }

    #[test]
    fn a_lit_flank_ramp_ahead_of_a_slow_darkening_stops_where_it_flattens() {
        // The ramp of the first test down to 0.9 at x = 75, then the table beside the object
        // darkening on slowly, 0.01 a pixel, less than σ/2 (a soft shadow deepening outward:
        // the bleach bottle's lower side): the lowest point lies at the walk's end (0.85 at
        // x = 80), within σ of it only from x = 77.5, but the ramp flattens at its foot, where
        // the edge goes.
        let s = right_side(|d| match d {
            d if d < -4.0 => 1.4,
            d if d < 5.0 => (1.4 - 0.5 * (d + 4.0) / 9.0) as f32,
            d => (0.9 - 0.01 * (d - 5.0)) as f32,
        });
        let x = right_edge(&extend_flanks(&square(), &s, Some([1.0, 0.0]), 0.025));
        assert!((74.0..=75.5).contains(&x), "edge at {x}");
    }

    #[test]
    fn a_flank_near_the_lit_cones_edge_counts_as_lit_by_its_mean_direction() {
        // The square's right side as a pixel contour would give it: its points 0, 0.6 and 1.2
        // px right of x = 70 in turn, so that their normals swing by +8.5° and −16.7° about +x.
        let mut ring = square();
        for p in ring.iter_mut().filter(|p| p[0] == 70.0 && p[1] > 30.0 && p[1] < 70.0) {
            p[0] += 0.6 * (p[1] as usize % 3) as f64;
        }
        // The lit-side profile of the first test, its floor three pixels wide (no line).
        let s = ramp_to(0.9, 8.0);
        // The light 76° off the side's direction, within the lit cone; most single normals
        // lie beyond it, their mean does not.
        for sign in [1.0, -1.0] {
            let a = sign * 76f64.to_radians();
            let x = right_edge(&extend_flanks(&ring, &s, Some([a.cos(), a.sin()]), 0.025));
            assert!((74.0..=76.7).contains(&x), "light at {}°: edge at {x}", sign * 76.0);
        }
    }

    #[test]
    fn off_the_lit_side_a_ramp_moves_only_to_a_narrow_line() {
        // The same ramp down to 0.9 at x = 75, then a dark line one pixel wide (0.88) and the
        // table: a contact line or a face seen edge on, not a shadow.
        let line = ramp_to(0.88, 6.0);
        for light in [Some([-1.0, 0.0]), Some([0.0, 1.0]), None] {
            let x = right_edge(&extend_flanks(&square(), &line, light, 0.025));
            assert!((74.0..=75.5).contains(&x), "light {light:?}: edge at {x}");
        }
        // The ramp's floor three pixels wide (a shadow's, say): it stays where it was when
        // facing away from the light (the first test), and with no light trusted.
        let wide = ramp_to(0.9, 8.0);
        assert_eq!(right_edge(&extend_flanks(&square(), &wide, None, 0.025)), 70.0);
        // A line whose rise back (0.04 a pixel) reaches 2σ only 2 px beyond its floor (a
        // codec's ringing smears it), behind a fall with a step of 0.2 in it (no smooth fall,
        // so no valley): a line still.
        let smeared = right_side(|d| match d {
            d if d < -4.0 => 1.4,
            d if d < -3.0 => (1.4 - 0.2 * (d + 4.0)) as f32,
            d if d < 5.0 => (1.2 - 0.3 * (d + 3.0) / 8.0) as f32,
            d if d < 5.5 => 0.88,
            d => (0.88 + 0.04 * (d - 5.5)).min(1.0) as f32,
        });
        let x = right_edge(&extend_flanks(&square(), &smeared, None, 0.025));
        assert!((74.0..=75.5).contains(&x), "edge at {x}");
    }

    #[test]
    fn off_the_lit_side_a_smooth_fall_into_a_shadow_s_valley_moves_to_its_floor() {
        // The ramp down to 0.88 at x = 75, where a soft shadow is darkest (the contact), and
        // the shadow brightening away from it, 0.02 a pixel to 0.94: no narrow line (it rises
        // by 0.04 within 2 px, the line asks 2σ = 0.05), but a valley, reached smoothly.
        let valley = right_side(|d| match d {
            d if d < -4.0 => 1.4,
            d if d < 5.0 => (1.4 - 0.52 * (d + 4.0) / 9.0) as f32,
            d => (0.88 + 0.02 * (d - 5.0).min(3.0)) as f32,
        });
        for light in [Some([-1.0, 0.0]), None] {
            let x = right_edge(&extend_flanks(&square(), &valley, light, 0.025));
            assert!((74.0..=75.5).contains(&x), "light {light:?}: edge at {x}");
        }
        // A blurred step (1.4 to 1.0 within a pixel) ahead of a shadow darkening outward from
        // 0.9 to 0.6 and brightening after as slowly as the valley above (no narrow line): its
        // fall spans more than the ramp's 3 px from 80 % to 20 %, but it is no smooth fall, and
        // the edge stays at the step.
        let step_then_shadow = right_side(|d| match d {
            d if d < -0.5 => 1.4,
            d if d < 0.5 => 1.0,
            d if d < 5.5 => (0.9 - 0.3 * (d - 0.5) / 5.0) as f32,
            d => (0.6 + 0.02 * (d - 5.5)).min(1.0) as f32,
        });
        assert_eq!(
            right_edge(&extend_flanks(&square(), &step_then_shadow, None, 0.025)),
            70.0
        );
        // A flat floor three pixels wide (0.90) with a dip of 0.4σ at its far end, then a rise
        // as in the valley above: its lowest point is no valley's, and the edge stays.
        let dipped = right_side(|d| match d {
            d if d < -4.0 => 1.4,
            d if d < 5.0 => (1.4 - 0.5 * (d + 4.0) / 9.0) as f32,
            d if d < 7.5 => 0.9,
            d => (0.89 + 0.02 * (d - 7.5).min(3.0)) as f32,
        });
        assert_eq!(right_edge(&extend_flanks(&square(), &dipped, None, 0.025)), 70.0);
    }

    #[test]
    fn a_blurred_step_or_a_ramp_ending_on_the_table_stays() {
        // A step blurred over a pixel, then the table darkening slowly to 0.92 (the sugar box).
        let step = right_side(|d| match d {
            d if d < -0.5 => 1.4,
            d if d < 0.5 => 1.2,
            d => (1.0 - 0.01 * d.min(8.0)) as f32,
        });
        assert_eq!(
            right_edge(&extend_flanks(&square(), &step, Some([1.0, 0.0]), 0.025)),
            70.0
        );
        // A wide ramp down to the table's own level: no contact line below it.
        let to_table = right_side(|d| (1.4 - 0.4 * ((d + 4.0) / 8.0).clamp(0.0, 1.0)) as f32);
        assert_eq!(
            right_edge(&extend_flanks(&square(), &to_table, Some([1.0, 0.0]), 0.025)),
            70.0
        );
    }
}
