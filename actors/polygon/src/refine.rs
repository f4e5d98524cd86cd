//! Placing the object's edge to a fraction of a pixel.
//!
//! The coarse mask's thresholds sit a few noise widths from the table, so its edge is biased
//! outward on coloured objects and inward on dark ones. Near the edge of the (hole-filled)
//! chosen blob, each pixel is re-decided against the *local* contrast: with `g` the contrast
//! to the table ([`crate::Features`]), `g_in` its mean over object pixels well inside the blob
//! and `g_out` over pixels well outside (a shadow included), within an 11x11 window (sliding
//! column sums, looked up for band pixels only),
//! the pixel is object iff `g > (g_in + g_out) / 2` — the half-contrast level, where an edge
//! covering half the pixel lies. Where `g_in − g_out` is too small to decide, the coarse label stays.
//!
//! Beside a shadow, object and shadow differ from the table by about as much and the level says
//! little; there the pixel is also object when its ratio `r = I / B` lies past the middle of
//! the line from the outside's mean ratio `o` to the inside's `i`: with `α = (r − o)·(i − o) /
//! ‖i − o‖²` the fraction of the pixel the object covers under the linear mixing model
//! `r = o + α (i − o)`, iff `α > ½`. There, and beside a tinted object, a pixel the coarse
//! mask left out joins only if the pixel rule calls it object: a neutral darkening is a shadow,
//! not the blurred edge of a dark grey object.
//!
//! The outer contour of the result (OpenCV's border following) passes through the centres of the
//! boundary pixels, half a pixel inside the true edge; each contour point `p` is moved along the
//! outward normal `n` to where the deciding test's function `f` (`Edge`) crosses zero between
//! `p` and `p + n`, linearly interpolated (half a pixel when undecidable).

use crate::error::cv;
use crate::features::{ContrastWindow, contrast_window_into};
use crate::image::{mask_to_mat, mat_bytes};
use crate::segment::PixelRule;
use crate::segment::{ellipse, morph};
use crate::{Bgr, Features, PolygonError, TableModel};
use opencv::core::{Mat, Point, Scalar, Size, Vector};
use opencv::imgproc;

/// The refinement's per-window buffers: the window's blurred pixels and its contrast planes.
#[derive(Default)]
struct Scratch {
    smooth: Vec<u8>,
    planes: ContrastWindow,
}

thread_local! {
    /// The refinement's buffers, kept on each thread from one frame to the next: a window of
    /// the plate's size is 2 MB of planes, and fresh pages cost more than filling them (the
    /// refinement −25 % on the plate). Only memory is kept: every frame writes them anew
    /// (`image::gaussian3_window`, [`contrast_window_into`]).
    static SCRATCH: std::cell::Cell<Scratch> = std::cell::Cell::new(Scratch::default());
}

/// Smallest local contrast `g_in − g_out`, in units of the table's brightness spread, to move an edge.
const MIN_CONTRAST_SIGMA: f64 = 4.0;

/// Margin of the work window around the blob, full-resolution pixels: more than the band's
/// half-width plus the averaging window's half-width, so the window gives the same result as
/// the whole image.
const ROI_MARGIN: usize = 12;

/// Mean outer contrast, in units of the smallest decidable contrast, above which the outside
/// is taken for shadow (see [`half_contrast`]).
const SHADOW_OUTSIDE_SIGMA: f32 = 2.0;

/// Chroma of the inside's mean ratio, in multiples of the pixel rule's chroma threshold for a
/// lit pixel, from which the object counts as tinted in [`half_contrast`]: its blurred edge,
/// half object, then carries about half its tint, 1.5 times that threshold (less the allowance
/// the rule makes for a dark pixel's tint, `SHADOW_TINT · (1 − s)`: edge pixels a little over
/// half object may stay out), and a neutral darkening the coarse mask left out is a shadow, not
/// that edge (a thin hard shadow beside the red plate,
/// whose window's outside is mostly table, joined: 3.26 mm).
const TINTED_INSIDE: f32 = 3.0;

/// Half-width of the band of pixels re-decided around the coarse edge.
const BAND_PX: i32 = 2;

/// Side of the window over which the inner and outer contrast are averaged.
const WINDOW_PX: i32 = 11;

/// The refined outer contour of `blob` in sub-pixel coordinates of the full-resolution image,
/// and the refined pixel count.
///
/// `blob` (0/255) and `f` are at the working resolution, `scale` (1 or more) times coarser
/// than `full` (8-bit BGR) in each direction, pixel `(u, v)` of the working image centred on
/// `(scale·u + (scale − 1)/2, …)` of the full one; `model` is the table model of the full
/// image ([`TableModel::upscaled`]). The blob's holes are filled and it is enlarged, each
/// working pixel a `scale x scale` block, to the full-resolution window of its bounding box
/// grown by `ROI_MARGIN` (for `scale` 2 that is exactly OpenCV's bilinear enlargement cut at
/// half: of the four working pixels around a full-resolution one, the nearest carries 9/16 of
/// the weight, the other three 7/16 together; and filling the holes commutes with it, a block
/// enlargement keeping which pixels touch which), and only that window is
/// denoised (3x3 Gaussian, `image::gaussian3_window`) and turned into contrast `g`
/// (`features::contrast_window`).
/// The flanks are then extended to the foot of their ramps ([`crate::flank`]): on the side
/// facing `toward_light` (a unit vector towards the trusted light, [`crate::shadow::LitSide`])
/// down to any floor below the table, elsewhere down to a narrow dark line or a narrow valley
/// the fall reaches smoothly.
pub fn refine_outline(
    blob: &[u8],
    f: &Features,
    rule: &PixelRule,
    scale: usize,
    full: &Bgr,
    model: &TableModel,
    toward_light: Option<[f64; 2]>,
) -> Result<(Vec<[f64; 2]>, usize), PolygonError> {
    let (w, h) = (f.width, f.height);
    let (fw, fh) = (full.width, full.height);
    if scale == 0 || w * scale > fw || h * scale > fh || model.width() != w * scale {
        return Err(PolygonError::BadImage(format!(
            "refinement: working image {w}x{h} x{scale} does not match {fw}x{fh}"
        )));
    }
    let rect @ (x0, y0, sw, sh) = crate::image::bounding_box(blob, w, h, ROI_MARGIN.div_ceil(scale))
        .ok_or_else(|| PolygonError::Degenerate("empty blob".into()))?;
    let crop = crate::image::crop(blob, w, 1, rect);
    let (rw, rh) = (sw * scale, sh * scale);
    let (fx0, fy0) = (x0 * scale, y0 * scale);
    let filled = crate::image::enlarge(&fill_holes(&crop, sw, sh)?, sw, sh, scale);
    // In the memory the thread's previous frame used: the window denoised, and its planes
    // where the band's window sums and the edge placement read them only.
    let mut scratch = SCRATCH.take();
    let Scratch { smooth, planes } = &mut scratch;
    crate::image::gaussian3_window(&full.data, fw, fh, (fx0, fy0, rw, rh), smooth);
    let band = Band::around(&filled, rw, rh)?;
    contrast_window_into(planes, smooth, model, rule, (fx0, fy0, rw, rh), Some(&band.reach_runs));
    let min_tint = TINTED_INSIDE * rule.chroma;
    let refined = refine_in(&filled, &band, planes, rw, rh, f.sigma_brightness, min_tint);
    // Flanks that fall away over a ramp: their edge at the ramp's foot.
    let refined = refined.map(|(ring, count)| {
        let s_at = |x: f64, y: f64| brightness_at(planes, &band.reach, rw, rh, x, y);
        let sigma = f.sigma_brightness;
        (crate::flank::extend_flanks(&ring, &s_at, toward_light, sigma), count)
    });
    SCRATCH.set(scratch);
    let (ring, count) = refined?;
    Ok((
        ring.into_iter()
            .map(|p| [p[0] + fx0 as f64, p[1] + fy0 as f64])
            .collect(),
        count,
    ))
}

/// The brightness `s` (the mean of the ratio's channels) at `(x, y)` of the window, bilinear,
/// `None` unless all four pixels around it are in the planes' `reach`.
fn brightness_at(planes: &ContrastWindow, reach: &[u8], w: usize, h: usize, x: f64, y: f64) -> Option<f32> {
    if !(x >= 0.0 && y >= 0.0) {
        return None;
    }
    let (u, v) = (x.floor() as usize, y.floor() as usize);
    let i = v * w + u;
    if u + 1 >= w || v + 1 >= h || [i, i + 1, i + w, i + w + 1].iter().any(|&k| reach[k] == 0) {
        return None;
    }
    let r = bilinear(&planes.ratio, w, h, x, y, lerp3);
    Some((r[0] + r[1] + r[2]) * (1.0 / 3.0))
}

/// The band re-decided around the edge of a hole-free mask: the mask eroded and dilated by the
/// ellipse of half-width [`BAND_PX`] (the band is what the dilation adds to the erosion).
struct Band {
    /// The eroded mask (0/255): object pixels well inside.
    inner: Vec<u8>,
    /// The dilated mask (0/255): off it, pixels well outside.
    outer: Vec<u8>,
    /// The pixels within the [`WINDOW_PX`] square of a band pixel (0/255): all that the window
    /// sums of the band read, and the sub-pixel step's reach beyond it. Far inside a large
    /// object, and far outside, nothing is read.
    reach: Vec<u8>,
    /// The runs of the band's own pixels (on the dilated mask, off the eroded one) and of
    /// `reach`, each walked several times.
    pixel_runs: crate::image::Runs,
    reach_runs: crate::image::Runs,
}

impl Band {
    fn around(filled: &[u8], w: usize, h: usize) -> Result<Self, PolygonError> {
        let fm = mask_to_mat(filled, w, h)?;
        let k = ellipse(2 * BAND_PX + 1)?;
        let (mut inner, mut outer) = (Mat::default(), Mat::default());
        morph(&fm, &mut inner, imgproc::MORPH_ERODE, &k)?;
        morph(&fm, &mut outer, imgproc::MORPH_DILATE, &k)?;
        let (inner, outer) = (mat_bytes(&inner)?, mat_bytes(&outer)?);
        let band: Vec<u8> = inner
            .iter()
            .zip(&outer)
            .map(|(&i, &o)| if o != 0 && i == 0 { 255 } else { 0 })
            .collect();
        let square =
            imgproc::get_structuring_element(imgproc::MORPH_RECT, Size::new(WINDOW_PX, WINDOW_PX), Point::new(-1, -1))
                .map_err(cv("structuring element"))?;
        let mut reach = Mat::default();
        morph(&mask_to_mat(&band, w, h)?, &mut reach, imgproc::MORPH_DILATE, &square)?;
        let reach = mat_bytes(&reach)?;
        Ok(Self {
            pixel_runs: crate::image::Runs::of(&band, w, h),
            reach_runs: crate::image::Runs::of(&reach, w, h),
            inner,
            outer,
            reach,
        })
    }
}

/// [`refine_outline`] on a window: `filled` (hole-free, [`fill_holes`]), its `band` and the
/// planes are `w x h`.
///
/// One pass over the band `±2` pixels around the coarse edge (window 11), even when the coarse
/// edge came from the half-resolution image: a wider band, or a second pass, reaches into the
/// shadow beside the object, where the half-contrast level is wrong (measured on the YCB
/// renderings: Hausdorff up to 2x worse).
fn refine_in(
    filled: &[u8],
    band: &Band,
    planes: &ContrastWindow,
    w: usize,
    h: usize,
    sigma_brightness: f64,
    min_tint: f32,
) -> Result<(Vec<[f64; 2]>, usize), PolygonError> {
    let min_c = (MIN_CONTRAST_SIGMA * sigma_brightness) as f32;
    let (refined, edges) = half_contrast(filled, band, planes, w, h, min_c, min_tint)?;
    // The largest part of the refined mask (the band may split off crumbs), hole-free, its
    // slots closed (on that part alone, so that no slot joins a crumb to it) and its spurs
    // opened; the contour is that of the largest part again (an opening may cut off a tip's
    // last pixels, a crumb that `count` includes: a pixel or two).
    let largest = crate::image::largest_contour(&mask_to_mat(&refined, w, h)?, "refined blob")?;
    let mut object = draw_filled(&Vector::from_iter([largest]), w, h)?;
    close_slots(&mut object, &band.pixel_runs, w, h);
    open_spurs(&mut object, filled, &band.pixel_runs, w, h);
    let contour = crate::image::largest_contour(&mask_to_mat(&object, w, h)?, "refined blob")?;
    let pts: Vec<[f64; 2]> = contour.iter().map(|p| [p.x as f64, p.y as f64]).collect();
    let count = object.iter().filter(|&&b| b != 0).count();
    Ok((subpixel(&pts, planes, w, h, &edges), count))
}

/// Fill, in the 0/255 `mask` (`w x h`), every slot one or two pixels wide between two object
/// pixels of a row, then of a column, among the `band`'s pixels (the ones the refinement
/// decided): a 1x3 morphological closing along the rows, then a 3x1 one along the columns, on
/// the band only. (A slot between two pixels the refinement added just outside the band is
/// left.) A column's closing may shut a mouth and leave a hole behind it; the outline is the
/// outer contour, which a hole does not change.
///
/// The band's pixels are decided one by one; where the edge runs beside the table at the
/// table's own brightness (the bleach bottle's bevel, whose contour then had a slot two pixels
/// wide and three deep: 4.04 mm), a few of them fall out between pixels kept on either side. A
/// notch that narrow is below what this image resolves (the lens blurs over about a pixel), and
/// the coarse mask, closed by a 5x5 ellipse at half resolution, has none.
fn close_slots(mask: &mut [u8], band: &crate::image::Runs, w: usize, h: usize) {
    // A gap of one pixel (object at −1 and +1) or of two (−1 and +2, −2 and +1).
    along_rows_then_columns(mask, band, w, h, |_, l| {
        l.at(0) || (l.at(-1) && (l.at(1) || l.at(2))) || (l.at(-2) && l.at(1))
    });
}

/// Remove, from the 0/255 `mask` (`w x h`), every spur one or two pixels wide along a row, then
/// along a column, among the `band`'s pixels that the `coarse` mask (`w x h`, the hole-filled
/// blob the band surrounds) left out: a 1x3 morphological opening along the rows, then a 3x1
/// one along the columns, on the refinement's additions only. The mirror of [`close_slots`]:
/// the band's pixels are decided one by one, and where the edge runs beside a soft shadow as
/// dark as the object's rim, one or two of them side by side pass the test, with pixels that
/// fail on either side, and stand out of the edge (the tuna can's under coloured light: a spur
/// two pixels wide into the shadow below its rim, 3.03 mm, its worst point). The coarse mask,
/// closed at half resolution, has no such spur, and what it holds is left: a pointed tip of
/// the object (the power drill's, the banana's) is in it, and the opening on every band pixel
/// cut the drill's tip (1.41 → 1.77 mm).
fn open_spurs(mask: &mut [u8], coarse: &[u8], band: &crate::image::Runs, w: usize, h: usize) {
    // Kept: in the coarse mask, or in a run of three (−2..0, −1..+1, 0..+2).
    along_rows_then_columns(mask, band, w, h, |i, l| {
        l.at(0) && (coarse[i] != 0 || (l.at(-1) && (l.at(-2) || l.at(1))) || (l.at(1) && l.at(2)))
    });
}

/// Re-decide each of the `band`'s pixels of the 0/255 `mask` (`w x h`) from its line, along
/// the rows, then along the columns: `rule(i, line)` is the new state of pixel `i`, from
/// [`Line::at`] before that direction's pass.
fn along_rows_then_columns(
    mask: &mut [u8],
    band: &crate::image::Runs,
    w: usize,
    h: usize,
    rule: impl Fn(usize, &Line) -> bool,
) {
    // Along the rows (neighbours 1 apart, `len` w to a line) then the columns (w apart, h).
    for (step, len) in [(1, w), (w, h)] {
        let before = mask.to_vec();
        for v in 0..h {
            for u in band.row(v).iter().flat_map(|r| r.clone()) {
                let i = v * w + u;
                let line = Line {
                    mask: &before,
                    i,
                    pos: if step == 1 { u } else { v },
                    step,
                    len,
                };
                mask[i] = if rule(i, &line) { 255 } else { 0 };
            }
        }
    }
}

/// A pixel's row or column in a 0/255 mask: pixel `i`, at `pos` of the `len` pixels of its
/// line, its neighbours `step` apart.
struct Line<'a> {
    mask: &'a [u8],
    i: usize,
    pos: usize,
    step: usize,
    len: usize,
}

impl Line<'_> {
    /// Whether the pixel `k` steps along the line is object (off the image: no).
    #[inline]
    fn at(&self, k: isize) -> bool {
        let p = self.pos as isize + k;
        (0..self.len as isize).contains(&p) && self.mask[(self.i as isize + k * self.step as isize) as usize] != 0
    }
}

/// The edge test of one band pixel: where its function `f` is positive the pixel is object,
/// and the edge lies where `f` crosses zero.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Edge {
    /// Too little local contrast to decide: the label stays.
    Undecided,
    /// Table outside: `f = g − t`, `t` the half-contrast level.
    Level(f32),
    /// A shadow outside: `f = (r − o)·e − ½` with `o` the outside's mean ratio and
    /// `e = d / ‖d‖²`, `d` the inside's mean ratio minus `o` — the linear mixing model, `½`
    /// where an edge covers half the pixel.
    /// Either test passes: `f = max(g − t, (r − o)·e − ½)`; `level` is `None` where the
    /// contrast levels are too close to decide (`f` is then the mixing test's alone).
    Mix {
        level: Option<f32>,
        outside: [f32; 3],
        e: [f32; 3],
    },
}

/// The edge tests of the band pixels that have one: (window pixel, test), in raster order (a
/// few thousand, looked up once per contour point; a per-pixel index would be a fresh plane).
struct Edges {
    decided: Vec<(usize, Edge)>,
}

impl Edges {
    fn at(&self, i: usize) -> Edge {
        self.decided
            .binary_search_by_key(&i, |d| d.0)
            .map_or(Edge::Undecided, |k| self.decided[k].1)
    }
}

impl Edge {
    /// `f` at a pixel of contrast `g` and ratio `r` (`NaN` when undecided).
    fn at(&self, g: f32, r: [f32; 3]) -> f32 {
        match *self {
            Edge::Undecided => f32::NAN,
            Edge::Level(t) => g - t,
            Edge::Mix { level, outside: o, e } => {
                let mix = (r[0] - o[0]) * e[0] + (r[1] - o[1]) * e[1] + (r[2] - o[2]) * e[2] - 0.5;
                level.map_or(mix, |t| mix.max(g - t))
            }
        }
    }
}

/// One re-decision of the band `±radius` around the edge of the hole-free mask `filled`: each
/// band pixel is object iff it is past the half-way point between the means of the object and
/// of the outside in its `win x win` window ([`Edge`]; [`Edge::Undecided`] where the two means
/// differ too little, the label then kept).
///
/// With table outside the half-way point is a contrast level `(g_in + g_out) / 2`. With a
/// shadow outside (mean outer contrast at least [`SHADOW_OUTSIDE_SIGMA`] times the smallest
/// decidable contrast) a contrast level no longer tells object from shadow, both differing from
/// the table by as much: the pixel's ratio is projected on the line from the outside's mean
/// ratio to the inside's instead (a mixed pixel lies on it), and a pixel the coarse mask left
/// out joins only if the pixel rule calls it object. So too beside a tinted object (the
/// inside's mean ratio of chroma `min_tint` or more, [`TINTED_INSIDE`]), whatever lies outside.
#[cfg_attr(not(feature = "baseline-only"), multiversion::multiversion(targets("x86_64+avx2")))]
fn half_contrast(
    filled: &[u8],
    band: &Band,
    planes: &ContrastWindow,
    w: usize,
    h: usize,
    min_c: f32,
    min_tint: f32,
) -> Result<(Vec<u8>, Edges), PolygonError> {
    let (contrast, ratio, object) = (&planes.contrast, &planes.ratio, &planes.object);
    // Room for every band pixel's test, so that the list never grows by copying.
    let mut edges = Edges {
        decided: Vec::with_capacity(band.pixel_runs.pixel_count()),
    };
    let mut refined = filled.to_vec();
    window_sums(band, planes, w, h, |i, m| {
        let (ni, no) = (m[1], m[6]);
        if ni < 0.5 || no < 0.5 {
            return;
        }
        let (a, b) = ((m[0] / ni) as f32, (m[5] / no) as f32);
        let inside: [f32; 3] = std::array::from_fn(|k| (m[2 + k] / ni) as f32);
        let shadow_outside = b >= SHADOW_OUTSIDE_SIGMA * min_c;
        let edge = if shadow_outside {
            let o: [f32; 3] = std::array::from_fn(|k| (m[7 + k] / no) as f32);
            let d: [f32; 3] = std::array::from_fn(|k| inside[k] - o[k]);
            let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            if d2.sqrt() < min_c {
                return;
            }
            Edge::Mix {
                level: (a - b >= min_c).then_some(0.5 * (a + b)),
                outside: o,
                e: d.map(|x| x / d2),
            }
        } else {
            if a - b < min_c {
                return;
            }
            Edge::Level(0.5 * (a + b))
        };
        edges.decided.push((i, edge));
        // Past the half-way point, a pixel the coarse mask left out joins only if it is not
        // a neutral darkening while a shadow lies outside (a shadow has contrast too; with
        // plain table outside, a neutral darkening is the blurred edge of a dark object) or
        // while the object is tinted (its blurred edge is tinted too).
        let tint = crate::features::brightness_chroma2(inside).1.sqrt();
        let joins = filled[i] != 0 || object[i] || !(shadow_outside || tint >= min_tint);
        // Where the contrast levels are too close to decide, the coarse label stands
        // unless the mixing test says object.
        let past = match edge {
            Edge::Mix { level: None, .. } => filled[i] != 0 || edge.at(contrast[i], ratio[i]) > 0.0,
            _ => edge.at(contrast[i], ratio[i]) > 0.0,
        };
        refined[i] = if past && joins { 255 } else { 0 };
    });
    Ok((refined, edges))
}

/// Values summed per window by [`window_sums`]: for the inner pixels (eroded mask) the contrast
/// `g`, the count and the ratio's three channels, then the same for the outer pixels (off the
/// dilated mask).
const SUMS: usize = 10;

/// For each band pixel `i`, in raster order, `visit(i, m)` with `m` the [`SUMS`] over the
/// `WINDOW_PX` square around it (clipped to the window) of its inner and outer pixels.
///
/// Sliding column sums: `cols[u]` holds, for the rows of the current window, the sums over
/// column `u`; rows enter and leave as the window moves down, and along a run of band pixels the
/// sum of the pixel to the left slides, one column entering and one leaving, instead of
/// `WINDOW_PX` summed anew. (A full summed-area table costs more in fresh memory than in
/// arithmetic.) Pixels off the band's reach are left out: no band pixel's window holds them, so
/// every sum handed out is the same (up to the rounding of sums that once held them and no
/// longer do).
#[inline(always)]
fn window_sums(band: &Band, planes: &ContrastWindow, w: usize, h: usize, mut visit: impl FnMut(usize, &[f64; SUMS])) {
    let (contrast, ratio) = (&planes.contrast, &planes.ratio);
    let (inner_b, outer_b) = (&band.inner, &band.outer);
    let value = |i: usize| -> Option<(usize, f64, [f32; 3])> {
        let at = if inner_b[i] != 0 {
            0
        } else if outer_b[i] == 0 {
            5
        } else {
            return None;
        };
        Some((at, contrast[i] as f64, ratio[i]))
    };
    let mut cols = vec![[0f64; SUMS]; w];
    let add_row = |cols: &mut [[f64; SUMS]], v: usize, sign: f64| {
        for run in band.reach_runs.row(v) {
            for (u, c) in run.clone().zip(&mut cols[run.clone()]) {
                if let Some((at, g, r)) = value(v * w + u) {
                    c[at] += sign * g;
                    c[at + 1] += sign;
                    for k in 0..3 {
                        c[at + 2 + k] += sign * r[k] as f64;
                    }
                }
            }
        }
    };
    let half = (WINDOW_PX / 2) as usize;
    for v in 0..half.min(h) {
        add_row(&mut cols, v, 1.0);
    }
    for v in 0..h {
        if v + half < h {
            add_row(&mut cols, v + half, 1.0);
        }
        if v > half {
            add_row(&mut cols, v - half - 1, -1.0);
        }
        let mut m = [0f64; SUMS];
        let row = band.pixel_runs.row(v);
        for (u, first) in row.iter().flat_map(|r| r.clone().map(move |u| (u, u == r.start))) {
            if first {
                m = [0f64; SUMS];
                for c in &cols[u.saturating_sub(half)..(u + half + 1).min(w)] {
                    for k in 0..SUMS {
                        m[k] += c[k];
                    }
                }
            } else {
                if let Some(c) = cols.get(u + half) {
                    for k in 0..SUMS {
                        m[k] += c[k];
                    }
                }
                if u > half {
                    let c = &cols[u - half - 1];
                    for k in 0..SUMS {
                        m[k] -= c[k];
                    }
                }
            }
            visit(v * w + u, &m);
        }
    }
}

/// Fill the holes of a 0/255 mask (everything inside its outer contours).
pub fn fill_holes(mask: &[u8], w: usize, h: usize) -> Result<Vec<u8>, PolygonError> {
    let m = mask_to_mat(mask, w, h)?;
    let mut contours: Vector<Vector<Point>> = Vector::new();
    imgproc::find_contours(
        &m,
        &mut contours,
        imgproc::RETR_EXTERNAL,
        imgproc::CHAIN_APPROX_SIMPLE,
        Point::new(0, 0),
    )
    .map_err(cv("contours"))?;
    draw_filled(&contours, w, h)
}

/// A `w x h` 0/255 mask of everything on or inside the closed `contours`.
fn draw_filled(contours: &Vector<Vector<Point>>, w: usize, h: usize) -> Result<Vec<u8>, PolygonError> {
    let mut out = Mat::new_rows_cols_with_default(h as i32, w as i32, opencv::core::CV_8UC1, Scalar::all(0.0))
        .map_err(cv("fill"))?;
    imgproc::draw_contours(
        &mut out,
        contours,
        -1,
        Scalar::all(255.0),
        imgproc::FILLED,
        imgproc::LINE_8,
        &opencv::core::no_array(),
        i32::MAX,
        Point::new(0, 0),
    )
    .map_err(cv("fill"))?;
    mat_bytes(&out)
}

/// Bilinear interpolation of the plane `p` (`w x h`, any value type combined by `mix`) at
/// `(x, y)`, clamped to the plane.
/// Linear interpolation of a plane's values, for [`bilinear`].
fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + (b - a) * t
}

/// [`lerp`] of ratios, channel by channel.
fn lerp3(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    std::array::from_fn(|c| a[c] + (b[c] - a[c]) * t)
}

fn bilinear<T: Copy>(p: &[T], w: usize, h: usize, x: f64, y: f64, mix: impl Fn(T, T, f32) -> T) -> T {
    let x = x.clamp(0.0, (w - 1) as f64);
    let y = y.clamp(0.0, (h - 1) as f64);
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
    let a = mix(p[y0 * w + x0], p[y0 * w + x1], fx);
    let b = mix(p[y1 * w + x0], p[y1 * w + x1], fx);
    mix(a, b, fy)
}

/// Move each boundary-pixel centre outward to the interpolated crossing of its edge function.
fn subpixel(pts: &[[f64; 2]], planes: &ContrastWindow, w: usize, h: usize, edges: &Edges) -> Vec<[f64; 2]> {
    let n = pts.len();
    if n < 5 {
        return pts.to_vec();
    }
    let normals = crate::geometry::outward_normals(pts);
    (0..n)
        .map(|i| {
            let p = pts[i];
            let Some(nrm) = normals[i] else { return p };
            let j = p[1] as usize * w + p[0] as usize;
            let edge = edges.at(j);
            let f0 = edge.at(planes.contrast[j], planes.ratio[j]);
            let (x1, y1) = (p[0] + nrm[0], p[1] + nrm[1]);
            let f1 = edge.at(
                bilinear(&planes.contrast, w, h, x1, y1, lerp),
                bilinear(&planes.ratio, w, h, x1, y1, lerp3),
            );
            let t = if f0 > 0.0 && f1 < 0.0 {
                (f0 / (f0 - f1)) as f64
            } else {
                0.5
            };
            [p[0] + t * nrm[0], p[1] + t * nrm[1]]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// The sliding sums equal the window's sums taken pixel by pixel (all pixels of the
        /// clipped square, whatever the band's reach), on blobs of up to three discs placed
        /// anywhere, cut by the window's border too, over random planes.
        #[test]
        fn the_sliding_window_sums_are_the_window_s_sums(
            (w, h) in (12usize..48, 12usize..40),
            discs in prop::collection::vec((-0.2f64..1.2, -0.2f64..1.2, 2.0f64..12.0), 1..4),
            seed in any::<u64>(),
        ) {
            let mut blob = vec![0u8; w * h];
            for (v, row) in blob.chunks_mut(w).enumerate() {
                for (u, b) in row.iter_mut().enumerate() {
                    let inside = |&(x, y, r): &(f64, f64, f64)| {
                        (u as f64 - x * w as f64).hypot(v as f64 - y * h as f64) <= r
                    };
                    if discs.iter().any(inside) {
                        *b = 255;
                    }
                }
            }
            // A xorshift stream for the planes: plain data, no image needed.
            let mut bits = crate::image::xorshift(seed);
            let mut next = move || (bits() >> 40) as f32 / (1u64 << 24) as f32;
            let mut planes = ContrastWindow::default();
            for _ in 0..w * h {
                planes.contrast.push(next());
                planes.ratio.push([next(), next(), next()]);
                planes.object.push(false);
            }
            let band = Band::around(&blob, w, h).unwrap();
            let mut visited = Vec::new();
            window_sums(&band, &planes, w, h, |i, m| visited.push((i, *m)));
            let in_band: Vec<usize> = (0..h)
                .flat_map(|v| band.pixel_runs.row(v).iter().flat_map(move |r| r.clone().map(move |u| v * w + u)))
                .collect();
            prop_assert_eq!(visited.iter().map(|v| v.0).collect::<Vec<_>>(), in_band);
            let half = (WINDOW_PX / 2) as usize;
            for (i, m) in visited {
                let (u, v) = (i % w, i / w);
                let mut want = [0f64; SUMS];
                for y in v.saturating_sub(half)..(v + half + 1).min(h) {
                    for x in u.saturating_sub(half)..(u + half + 1).min(w) {
                        let j = y * w + x;
                        let at = match (band.inner[j] != 0, band.outer[j] != 0) {
                            (true, _) => 0,
                            (false, false) => 5,
                            (false, true) => continue,
                        };
                        want[at] += planes.contrast[j] as f64;
                        want[at + 1] += 1.0;
                        for k in 0..3 {
                            want[at + 2 + k] += planes.ratio[j][k] as f64;
                        }
                    }
                }
                for k in 0..SUMS {
                    prop_assert!((m[k] - want[k]).abs() < 1e-9, "pixel ({}, {}) sum {}: {} vs {}", u, v, k, m[k], want[k]);
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// The blob's enlargement: a block enlargement by 2 is OpenCV's bilinear one cut at half,
        /// and filling holes before it gives what filling them after it gives, on random masks
        /// (speckled, so that they hold holes, diagonal touches and one-pixel necks).
        #[test]
        fn filling_then_enlarging_is_enlarging_bilinearly_then_filling(
            (w, h) in (2usize..30, 2usize..30),
            density in 0.2f64..0.9,
            seed in any::<u64>(),
        ) {
            let mask = crate::image::speckled_mask(w, h, density, seed);
            let mut big = Mat::default();
            imgproc::resize(
                &mask_to_mat(&mask, w, h).unwrap(),
                &mut big,
                Size::new(2 * w as i32, 2 * h as i32),
                0.0,
                0.0,
                imgproc::INTER_LINEAR,
            )
            .unwrap();
            let bilinear: Vec<u8> = mat_bytes(&big).unwrap().into_iter().map(|b| if b >= 128 { 255 } else { 0 }).collect();
            prop_assert_eq!(&crate::image::enlarge(&mask, w, h, 2), &bilinear);
            prop_assert_eq!(
                crate::image::enlarge(&fill_holes(&mask, w, h).unwrap(), w, h, 2),
                fill_holes(&bilinear, 2 * w, 2 * h).unwrap()
            );
        }
    }

    /// A 40 x 30 window: a yellow object (ratio B 0.6, G 1.2, R 1.4) on columns 5..10 of rows
    /// 5..25, a neutral shadow (0.55) beside it on columns 11..30 of those rows, the table (1)
    /// elsewhere, and on column 10 a pixel mixed from the two, `alpha` of it object. The coarse
    /// blob is the object's columns 5..10.
    fn shadow_scene(alpha: f32) -> (Vec<u8>, ContrastWindow, usize, usize) {
        scene_with_shadow(alpha, 20)
    }

    /// [`shadow_scene`] with a shadow `width` columns wide (11..11 + width).
    fn scene_with_shadow(alpha: f32, width: usize) -> (Vec<u8>, ContrastWindow, usize, usize) {
        let (w, h) = (40, 30);
        let obj = [0.6f32, 1.2, 1.4];
        let ratio_at = |u: usize, v: usize| -> [f32; 3] {
            if !(5..25).contains(&v) {
                return [1.0; 3];
            }
            match u {
                5..=9 => obj,
                10 => obj.map(|c| alpha * c + (1.0 - alpha) * 0.55),
                u if (11..11 + width).contains(&u) => [0.55; 3],
                _ => [1.0; 3],
            }
        };
        let mut planes = ContrastWindow::default();
        let mut blob = vec![0u8; w * h];
        for v in 0..h {
            for u in 0..w {
                let r = ratio_at(u, v);
                let k = crate::features::brightness_chroma2(r).1.sqrt();
                planes
                    .contrast
                    .push(r.iter().map(|c| (c - 1.0).powi(2)).sum::<f32>().sqrt());
                planes.ratio.push(r);
                planes.object.push(k > 0.05);
                if (5..10).contains(&u) && (5..25).contains(&v) {
                    blob[v * w + u] = 255;
                }
            }
        }
        (blob, planes, w, h)
    }

    /// The largest x of the refined ring on the rows 10..20 (the object's right edge).
    fn right_edge(alpha: f32) -> f64 {
        right_edge_of(shadow_scene(alpha), f32::INFINITY)
    }

    /// The largest x of the refined ring of a scene on the rows 10..20, the object tinted from
    /// chroma `min_tint` on.
    fn right_edge_of((blob, planes, w, h): (Vec<u8>, ContrastWindow, usize, usize), min_tint: f32) -> f64 {
        let band = Band::around(&blob, w, h).unwrap();
        let (ring, _) = refine_in(&blob, &band, &planes, w, h, 0.025, min_tint).unwrap();
        ring.iter()
            .filter(|p| (10.0..20.0).contains(&p[1]))
            .map(|p| p[0])
            .fold(f64::NEG_INFINITY, f64::max)
    }

    #[test]
    fn slots_up_to_two_pixels_wide_are_closed_along_rows_and_columns() {
        // Row 1: object at columns 1, 3, 6 and 10, slots of 1, 2 and 3 pixels between them.
        // Column 12: object at rows 0, 3 and 7, slots of 2 and 3 pixels.
        let (w, h) = (14, 8);
        let mut mask = vec![0u8; w * h];
        for u in [1, 3, 6, 10] {
            mask[w + u] = 255;
        }
        for v in [0, 3, 7] {
            mask[v * w + 12] = 255;
        }
        let mut band = vec![255u8; w * h];
        // Off the band nothing is filled: the second pixel of row 1's two-pixel slot.
        let mut off_band = mask.clone();
        band[w + 5] = 0;
        close_slots(&mut off_band, &crate::image::Runs::of(&band, w, h), w, h);
        assert_eq!(off_band[w + 4], 255);
        assert_eq!(off_band[w + 5], 0);
        band[w + 5] = 255;
        close_slots(&mut mask, &crate::image::Runs::of(&band, w, h), w, h);
        let row: Vec<usize> = (0..w).filter(|&u| mask[w + u] != 0).collect();
        // (Column 12's slot crosses row 1.)
        assert_eq!(row, [1, 2, 3, 4, 5, 6, 10, 12]);
        let column: Vec<usize> = (0..h).filter(|&v| mask[v * w + 12] != 0).collect();
        assert_eq!(column, [0, 1, 2, 3, 7]);
        // Nothing else joined (a slot is within one line, not across lines).
        assert_eq!(mask.iter().filter(|&&b| b != 0).count(), row.len() + column.len() - 1);
    }

    #[test]
    fn spurs_up_to_two_pixels_wide_beyond_the_coarse_mask_are_removed() {
        // Object (and coarse mask) rows 0..=3; the refinement added below them: a spur one
        // pixel wide at column 2 (rows 4, 5), one two wide at columns 5-6 (row 4), a run of
        // three at columns 9..=11 (row 4), a tip at column 0 (rows 4, 5) that the coarse mask
        // holds too, and a spur at column 13 (rows 4, 5) off the band.
        let (w, h) = (14, 7);
        let mut coarse = vec![0u8; w * h];
        coarse[..4 * w].fill(255);
        coarse[4 * w] = 255;
        coarse[5 * w] = 255;
        let mut mask = coarse.clone();
        for (v, u) in [
            (4, 2),
            (5, 2),
            (4, 5),
            (4, 6),
            (4, 9),
            (4, 10),
            (4, 11),
            (4, 13),
            (5, 13),
        ] {
            mask[v * w + u] = 255;
        }
        let mut band = vec![255u8; w * h];
        band[4 * w + 13] = 0;
        band[5 * w + 13] = 0;
        open_spurs(&mut mask, &coarse, &crate::image::Runs::of(&band, w, h), w, h);
        let row = |v: usize| (0..w).filter(|&u| mask[v * w + u] != 0).collect::<Vec<_>>();
        assert_eq!(row(4), [0, 9, 10, 11, 13]);
        assert_eq!(row(5), [0, 13]);
        assert!((0..4).all(|v| row(v).len() == w));
        assert!(row(6).is_empty());
    }

    #[test]
    fn the_band_s_reach_leaves_every_edge_where_it_was() {
        // The window sums skip the pixels off the band's reach: with the reach the whole
        // window, the same ring.
        for alpha in [0.3, 0.7] {
            let (blob, planes, w, h) = shadow_scene(alpha);
            let band = Band::around(&blob, w, h).unwrap();
            assert!(band.reach.contains(&0), "the reach is not the whole window");
            let everywhere = Band {
                reach: vec![255; w * h],
                ..Band::around(&blob, w, h).unwrap()
            };
            assert_eq!(
                refine_in(&blob, &band, &planes, w, h, 0.025, f32::INFINITY).unwrap(),
                refine_in(&blob, &everywhere, &planes, w, h, 0.025, f32::INFINITY).unwrap()
            );
        }
    }

    #[test]
    fn a_thin_shadow_beside_a_tinted_object_stays_out() {
        // A hard shadow two pixels wide, the table beyond: the window's outside is mostly
        // table, so the contrast level decides, and the shadow (contrast 0.78) is past it. The
        // object is tinted (chroma 0.59, the object plane's threshold 0.05): its blurred edge
        // would be tinted too, and the neutral shadow stays out.
        let thin = || scene_with_shadow(0.7, 2);
        let x = right_edge_of(thin(), TINTED_INSIDE * 0.05);
        assert!((10.0..11.0).contains(&x), "edge at {x}");
        // Taken for the blurred edge of a dark object, the shadow joins as far as the band
        // reaches (its first column).
        let joined = right_edge_of(thin(), f32::INFINITY);
        assert!(joined > 11.0, "edge at {joined}");
    }

    #[test]
    fn beside_a_shadow_the_edge_lies_where_the_mixed_pixel_is_half_object() {
        // Object and shadow differ from the table by about as much (contrast 0.60 against
        // 0.78): a contrast level cannot place this edge, the mixing line can. The mixed
        // pixel's centre is at x = 10: with 70 % object the edge is 0.2 / 0.7 px beyond it.
        let x = right_edge(0.7);
        assert!((x - (10.0 + 0.2 / 0.7)).abs() < 0.05, "edge at {x}");
        // With 30 % object the mixed pixel stays out, and the edge is interpolated between the
        // object's last pixel (f = ½) and it (f = −0.2).
        let x = right_edge(0.3);
        assert!((x - (9.0 + 0.5 / 0.7)).abs() < 0.05, "edge at {x}");
    }
}
