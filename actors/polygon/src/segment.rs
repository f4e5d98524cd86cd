//! The coarse object mask: thresholds on the flat-fielded features, then morphology.
//!
//! **Thresholding by a background model, not Otsu.** Otsu splits the grey-level histogram
//! in two, which fails exactly where this cell needs it not to: white objects on a grey table
//! (the threshold lands between the object and the table's *dark* side), objects of
//! several colours, vignetting (the table is darker in the corners than some objects), coloured
//! light, and shadows (a shadow is darker than the table, like a black object). The table model
//! ([`crate::TableModel`]) divides out illumination, and a pixel is object when it differs from
//! the table beyond what the table's own texture does (measured in the same image):
//!
//! * chroma `k > max(median_k + K·σ_k, k_min) + T·max(0, 1 − s)` (a colour that the table's grey
//!   has not; `T` = [`SHADOW_TINT`] allows a shadow's slight tint, `k_min` = [`MIN_CHROMA`] is
//!   what a camera's chroma is good to), or
//! * brightness `s > 1 + K·σ_s` (brighter than the table), or
//! * `s < shadow_floor` (darker than any shadow the cell's light casts).
//!
//! A neutral darkening between `shadow_floor` and the table is shadow and stays table. Dark
//! grey parts enclosed by the object (a can's lid) are recovered by hole filling, and strong
//! edges next to the mask with a highlight nearby (a metal rim), or darkened creased relief (a
//! can's ringed wall), are added (`add_texture`).
//!
//! Then a morphological *close* ([`CLOSE_PX`] ellipse) bridges small gaps on the object's edge and
//! an *open* (3x3 cross) removes isolated noise pixels; specks are rejected later by area
//! ([`crate::blob`]).
//!
//! All of this runs on the working image, the frame reduced 2x by block averages (see
//! [`crate::Polygonizer`]); sizes in pixels below are of that image (one is two of the frame).

use crate::Features;
use crate::PolygonError;
use crate::error::cv;
use crate::image::{mask_to_mat, mat_bytes};
use opencv::core::{BORDER_CONSTANT, Mat, Point, Scalar, Size, ToInputArray};
use opencv::imgproc;
use opencv::prelude::*;

/// Threshold factor `K` on the table's spread.
pub const K_SIGMA: f64 = 6.0;

/// The least chroma threshold, however little the table's chroma spreads. A frame whose colour was
/// smoothed, by a codec (JPEG, video) or by resampling (the tilted-camera variant's bilinear warp),
/// has little chroma noise left on the table, so `median_k + K·σ_k` falls (the banana at JPEG
/// quality 90: 0.013, against 0.031 on its rendering) and the table's own slow tint (its light's
/// colour drifting across the image, which the table model leaves) or a codec's faint colour
/// crosses it. 0.02 is about three grey levels of one channel at a mid-grey table (`k = √(2/3)·d/T`
/// for one channel off by `d` levels, `T` = 120). The 14 YCB renderings, whose noise is each
/// pixel's own, have thresholds of 0.0201 to 0.0307 and do not change (their outlines and their 56
/// variants' are the same to the byte); the fixtures' Rubik's cube tilted goes from 2.31 to 1.32
/// mm, and JPEG quality 98 misses by less (the sugar box 14.67 → 8.00 mm, the mustard bottle 20.14
/// → 4.18, the tuna can 17.35 → 3.64), though 6 of 14 still missed (5 since `tint::MIN_NOISE`,
/// 1 since [`crate::codec`] reads the grid of a frame's colour; docs/vision.md, "Camera
/// formats"). A webcam's YUYV frame does not need it: the working image's 2x2 blocks hold whole
/// pixel pairs, each pair one colour.
pub const MIN_CHROMA: f32 = 0.02;

/// The least chroma threshold of a block-coded frame ([`crate::codec`]: JPEG, MJPEG), above
/// [`MIN_CHROMA`]: the codec quantises the chroma of each block, and its error rings in stripes
/// across the block (beside the spatula's black end at JPEG quality 90, a column of table 8
/// working pixels high at chroma 0.021, which the close joined to the object: 10.42 mm).
/// Measured on the 14 renderings as JPEG frames (docs/vision.md, "Camera formats"): quality 90
/// 8 → 9 of 14 (the spatula 2.54 mm), 85 7 → 8, 75 6 → 8 (the mustard bottle and the spatula),
/// 98 and 95 unchanged (13 and 12); 0.0225 gives the same counts, 0.0275 loses the sugar box at
/// quality 98 (3.06 mm), and 0.03 worsens the bleach cleanser at 90 (4.70 → 7.19 mm), though
/// both gain the Windex bottle at 90 (9.35 → 3.5 mm). (Quality 85 and the other chroma
/// subsamplings: frames made by Python's OpenCV, measured by `--example accuracy DIR`.)
pub const BLOCK_CODED_MIN_CHROMA: f32 = 0.025;

/// Chroma a shadow may carry per unit of darkening: shadows are lit by the ambient light only,
/// whose colour differs slightly from the key light's (measured ≈ 0.07 on the YCB renderings).
pub const SHADOW_TINT: f32 = 0.12;

/// Diameter of the closing's elliptic kernel, pixels (of the working image: 10 of the frame).
pub const CLOSE_PX: i32 = 5;

/// The per-pixel thresholds of one image (see the module's documentation).
#[derive(Debug, Clone, Copy)]
pub struct PixelRule {
    /// Chroma threshold `max(median_k + K·σ_k, MIN_CHROMA)` of a lit pixel
    /// ([`BLOCK_CODED_MIN_CHROMA`] in a block-coded frame).
    pub chroma: f32,
    /// Brightness above which a pixel is object.
    pub bright: f32,
    /// Brightness below which a pixel is object (`shadow_floor`).
    pub dark: f32,
    /// The tint rule's unit of chroma noise along one direction ([`crate::tint`]):
    /// `σ = median_k / 1.1774` on the table (the Rayleigh median of two-dimensional Gaussian
    /// noise), at least [`crate::tint::MIN_NOISE`] ([`crate::tint::BLOCK_CODED_MIN_NOISE`] in a
    /// block-coded frame).
    pub tint_noise: f32,
    /// Whether a block codec coded the frame ([`crate::codec::is_block_coded`]): then colour must
    /// also stand out of the codec's ringing ([`coarse_mask`]).
    pub block_coded: bool,
}

impl PixelRule {
    /// The thresholds measured on the table of `f`, with the configured `shadow_floor`, for a
    /// frame that a block codec coded or not (`block_coded`, [`crate::codec::is_block_coded`]).
    /// The floors that guard against a codec taking the table's chroma noise away are chosen here,
    /// once for every rule.
    pub fn new(f: &Features, shadow_floor: f64, block_coded: bool) -> Self {
        let (min_chroma, min_tint_noise) = if block_coded {
            (BLOCK_CODED_MIN_CHROMA, crate::tint::BLOCK_CODED_MIN_NOISE)
        } else {
            (MIN_CHROMA, crate::tint::MIN_NOISE)
        };
        Self {
            chroma: ((f.chroma_median + K_SIGMA * f.sigma_chroma) as f32).max(min_chroma),
            bright: (1.0 + K_SIGMA * f.sigma_brightness) as f32,
            dark: shadow_floor as f32,
            tint_noise: ((f.chroma_median / 1.1774) as f32).max(min_tint_noise),
            block_coded,
        }
    }

    /// Whether a pixel of brightness `s` and chroma `k` differs from the table (and from a shadow).
    #[inline]
    pub fn is_object(&self, s: f32, k: f32) -> bool {
        self.is_object_above(s, k, 0.0)
    }

    /// [`PixelRule::is_object`] where colour must also exceed `chroma_floor` (beside a saturated
    /// object in a block-coded frame, the codec's ringing: [`coarse_mask`]).
    ///
    /// The tests are combined without short-circuit (the same answer: they have no side
    /// effects), so that a loop over pixels can compute them for several at once.
    #[inline]
    pub fn is_object_above(&self, s: f32, k: f32, chroma_floor: f32) -> bool {
        ((k > chroma_floor) & (k > self.chroma + SHADOW_TINT * (1.0 - s).max(0.0)))
            | (s > self.bright)
            | (s < self.dark)
    }
}

/// Share of the largest chroma within [`RINGING_PX`] that a pixel's chroma must exceed to be
/// colour, in a block-coded frame ([`coarse_mask`]). Beside the Windex bottle's dark blue part
/// (chroma 0.05–0.15) at JPEG quality 90 the codec's halo on the table reached 0.027–0.047, a
/// third of it, and joined (9.35 mm). Measured on the 14 renderings as JPEG frames (with
/// [`BLOCK_CODED_MIN_CHROMA`]): 0.15 gave quality 90 9, 85 8 and 75 8 of 14; 0.3 gives 10, 10
/// and 10 (the Windex bottle 2.11 mm at 90; the strawberry 4.19 → 1.21 and the plate 4.36 → 1.09
/// mm at 75), 98 and 95 unchanged (13 and 12); 0.25–0.4 give the same counts but for 85 at 0.25
/// (9), 0.5 loses two at 98.
pub const RINGING_SHARE: f32 = 0.3;

/// Reach of a codec's chroma ringing, working pixels: a 4:2:0 chroma block, 16 pixels of the
/// frame ([`coarse_mask`]).
pub const RINGING_PX: i32 = 8;

/// The coarse mask (0 or 255), row-major.
///
/// In a block-coded frame (`rule.block_coded`, [`crate::codec`]: JPEG, MJPEG) the codec rings every
/// coloured object's hue around it, a halo reaching up to a chroma block from its edge, a few
/// per cent of a saturated object's chroma (0.02–0.07 beside the banana, whose chroma is about
/// 1, at quality 90) and up to a third of a dark one's (see [`RINGING_SHARE`]). There a pixel is
/// colour only if its chroma also exceeds [`RINGING_SHARE`] of the largest within [`RINGING_PX`]
/// (a pale part right beside a saturated one is then left to the other tests). Applied to every
/// frame (at 15 %), this cost the bleach cleanser's rendering 2.95 → 4.70 mm and the extra-large
/// clamp tilted 0.82 → 8.09 mm; uncoded frames do not get it.
pub fn coarse_mask(f: &Features, rule: &PixelRule) -> Result<Vec<u8>, PolygonError> {
    let floor = if rule.block_coded {
        Some(ringing_floor(f)?)
    } else {
        None
    };
    let raw = rule_mask(&f.chroma, &f.brightness, floor.as_deref(), rule);
    let raw = add_texture(raw, f)?;
    let closed = close(&raw, f.width, f.height)?;
    let mut opened = Mat::default();
    morph(
        &mask_to_mat(&closed, f.width, f.height)?,
        &mut opened,
        imgproc::MORPH_OPEN,
        &ellipse(3)?,
    )?;
    mat_bytes(&opened)
}

/// [`PixelRule::is_object_above`] of every pixel (chroma `k`, brightness `s`, the chroma floor
/// `floor` or none), 0 or 255: one loop over the planes (an AVX2 clone where the CPU has it),
/// with no per-pixel lookup of whether there is a floor.
#[cfg_attr(not(feature = "baseline-only"), multiversion::multiversion(targets("x86_64+avx2")))]
fn rule_mask(k: &[f32], s: &[f32], floor: Option<&[f32]>, rule: &PixelRule) -> Vec<u8> {
    let object = |s: f32, k: f32, floor: f32| u8::from(rule.is_object_above(s, k, floor)) * 255;
    match floor {
        None => k.iter().zip(s).map(|(&k, &s)| object(s, k, 0.0)).collect(),
        Some(fl) => k.iter().zip(s).zip(fl).map(|((&k, &s), &f)| object(s, k, f)).collect(),
    }
}

/// [`RINGING_SHARE`] of the largest chroma within [`RINGING_PX`] of each pixel (a dilation of the
/// chroma plane by that square, the image's edge replicated).
fn ringing_floor(f: &Features) -> Result<Vec<f32>, PolygonError> {
    let src = Mat::new_rows_cols_with_data(f.height as i32, f.width as i32, &f.chroma).map_err(cv("ringing"))?;
    let side = 2 * RINGING_PX + 1;
    let square = imgproc::get_structuring_element(imgproc::MORPH_RECT, Size::new(side, side), Point::new(-1, -1))
        .map_err(cv("structuring element"))?;
    let mut largest = Mat::default();
    imgproc::dilate(
        &src,
        &mut largest,
        &square,
        Point::new(-1, -1),
        1,
        opencv::core::BORDER_REPLICATE,
        Scalar::default(),
    )
    .map_err(cv("ringing"))?;
    Ok(largest
        .data_typed::<f32>()
        .map_err(cv("ringing"))?
        .iter()
        .map(|&k| RINGING_SHARE * k)
        .collect())
}

/// The morphological close of a 0/255 mask (`w x h`) by the [`CLOSE_PX`] ellipse (OpenCV's
/// neutral border): bridges gaps and cracks up to about two pixels wide.
pub fn close(mask: &[u8], w: usize, h: usize) -> Result<Vec<u8>, PolygonError> {
    let m = mask_to_mat(mask, w, h)?;
    let mut closed = Mat::default();
    morph(&m, &mut closed, imgproc::MORPH_CLOSE, &ellipse(CLOSE_PX)?)?;
    mat_bytes(&closed)
}

/// Add the textured pixels near the colour/brightness mask: grey parts of an object (a can's
/// metal rim, a white cap's highlights, a glossy handle) differ from the table by their edges,
/// not by their colour. A pixel is added when
///
/// * its texture `t > median_t + K_TEXTURE·σ_t` (a strong edge, far above the table's grain),
/// * it lies within [`TEXTURE_REACH_PX`] of the mask (farther away it is a mark on the table),
/// * and it is not a shadow's edge: somewhere in its [`HIGHLIGHT_PX`]² neighbourhood `s > 1 + K_HIGHLIGHT·σ_s`
///   (brighter than the table: a highlight, which no shadow has). A shadow's edge, hard or
///   soft, runs between the table (`s ≈ 1`) and a darkening, and is never added.
///
/// A pixel is also added when it lies in *relief* ([`relief`]: darkened and creased, like a
/// can's ringed wall).
///
/// The price: a smooth grey part lit darker than the table with no highlight near its edge
/// (the under-side of a black handle) is told from a shadow neither here nor by the thresholds
/// (the blob's lit side is tried later, [`crate::shadow`]).
fn add_texture(mut raw: Vec<u8>, f: &Features) -> Result<Vec<u8>, PolygonError> {
    let (w, h) = (f.width, f.height);
    let tt = (f.texture_median + K_TEXTURE * f.sigma_texture) as f32;
    let bright = (1.0 + K_HIGHLIGHT * f.sigma_brightness) as f32;
    let m = mask_to_mat(&raw, w, h)?;
    let mut near = Mat::default();
    morph(
        &m,
        &mut near,
        imgproc::MORPH_DILATE,
        &ellipse(2 * TEXTURE_REACH_PX + 1)?,
    )?;
    let near = mat_bytes(&near)?;
    let relief = relief(&raw, &near, f)?;
    // The highlight test last, at the few pixels that pass the others (the square's maximum there,
    // borders replicated, costs less than a dilation of the whole brightness plane).
    for (i, r) in raw.iter_mut().enumerate() {
        if *r == 0
            && near[i] != 0
            && (relief[i] || (f.texture(i % w, i / w) > tt && local_max(&f.brightness, w, h, i % w, i / w) > bright))
        {
            *r = 255;
        }
    }
    Ok(raw)
}

/// The largest of `p` (`w x h`) over the [`HIGHLIGHT_PX`]² square centred on `(u, v)`, borders
/// replicated (what a dilation by that square gives there).
fn local_max(p: &[f32], w: usize, h: usize, u: usize, v: usize) -> f32 {
    let r = HIGHLIGHT_PX as usize / 2;
    let (u0, u1) = (u.saturating_sub(r), (u + r).min(w - 1));
    let (v0, v1) = (v.saturating_sub(r), (v + r).min(h - 1));
    (v0..=v1)
        .flat_map(|y| &p[y * w + u0..=y * w + u1])
        .fold(f32::NEG_INFINITY, |m, &x| m.max(x))
}

/// The darkened pixels near the mask that lie in *relief*: grey object parts such as a can's
/// ringed metal wall are darker than the table but not smooth. Of the pixels not yet object,
/// within reach of the mask and darkened (`s < 1 − K·σ_s`), those with a strong 4-neighbour
/// Laplacian `|Δs| > K_RELIEF·σ_s` are *creases*, valleys (`Δs > 0`) or ridges (`Δs < 0`, and a
/// peak or still curving down off the object beside it, see [`crease_map`]); a
/// pixel is relief when its [`RELIEF_PX`]² window holds creases on at least [`RELIEF_SHARE`] of
/// its pixels, with valleys and ridges each on at least [`RELIEF_EACH`], and it is a crease
/// itself or lies between creases ([`RELIEF_GAP_PX`] on each side, along a row, a column or a
/// diagonal). A shadow, soft or hard, is smooth inside; its edges are valleys only (the
/// darkened side of a step; the step down into a darker object beside it is no ridge, see
/// [`crease_map`]), so a strip of shadow between two edges is not relief. Without the
/// last condition the window reached `RELIEF_PX / 2` beyond the outermost crease: a flat
/// shadow beside a can's ringed wall joined two pixels deep (the tuna can's hard-shadow
/// variant; its plain rendering 0.9670 / 2.78 mm → 0.9709 / 2.59 mm with it).
///
/// Measured margin (YCB renderings and the hard-shadow variant, see docs/vision.md): with
/// `K_RELIEF` 8 instead of 10, or windows of 9 px with a share of 0.15, the hard shadow beside
/// the fixtures' large clamp or apple becomes relief; with a share of 0.3, the can's wall stops
/// connecting to it.
fn relief(raw: &[u8], near: &[u8], f: &Features) -> Result<Vec<bool>, PolygonError> {
    let (w, h) = (f.width, f.height);
    let dark = (1.0 - K_SIGMA * f.sigma_brightness) as f32;
    let lt = (K_RELIEF * f.sigma_brightness) as f32;
    let sb = &f.brightness;
    let creases = crease_map(raw, near, sb, w, h, dark, lt);
    let mut out = vec![false; w * h];
    // Relief can only lie near the creases.
    let Some((bx, by, bw, bh)) = crate::image::bounding_box(&creases, w, h, 0) else {
        return Ok(out);
    };
    let (x0, y0, x1, y1) = (bx, by, bx + bw - 1, by + bh - 1);
    // Summed-area table of (valleys, ridges) over the box grown by half a window.
    let r = (RELIEF_PX / 2) as usize;
    let (x0, y0, x1, y1) = (
        x0.saturating_sub(r),
        y0.saturating_sub(r),
        (x1 + r).min(w - 1),
        (y1 + r).min(h - 1),
    );
    let (bw, bh) = (x1 - x0 + 1, y1 - y0 + 1);
    let mut sat = vec![[0u32; 2]; (bw + 1) * (bh + 1)];
    for v in 0..bh {
        let mut row = [0u32; 2];
        for u in 0..bw {
            match creases[(y0 + v) * w + x0 + u] {
                VALLEY => row[0] += 1,
                RIDGE => row[1] += 1,
                _ => {}
            }
            let up = sat[v * (bw + 1) + u + 1];
            sat[(v + 1) * (bw + 1) + u + 1] = [up[0] + row[0], up[1] + row[1]];
        }
    }
    let area = (RELIEF_PX * RELIEF_PX) as f32;
    let (need, each) = (RELIEF_SHARE * area, RELIEF_EACH * area);
    for v in 0..bh {
        for u in 0..bw {
            let i = (y0 + v) * w + x0 + u;
            if raw[i] != 0 || near[i] == 0 || sb[i] >= dark {
                continue;
            }
            let (ua, ub, va, vb) = (
                u.saturating_sub(r),
                (u + r + 1).min(bw),
                v.saturating_sub(r),
                (v + r + 1).min(bh),
            );
            let at = |x: usize, y: usize| sat[y * (bw + 1) + x];
            let (a, b, c, d) = (at(ua, va), at(ub, va), at(ua, vb), at(ub, vb));
            let valleys = (d[0] + a[0] - b[0] - c[0]) as f32;
            let ridges = (d[1] + a[1] - b[1] - c[1]) as f32;
            out[i] = valleys + ridges >= need
                && valleys >= each
                && ridges >= each
                && between_creases(&creases, w, h, x0 + u, y0 + v);
        }
    }
    Ok(out)
}

/// A valley in [`crease_map`].
const VALLEY: u8 = 1;
/// A ridge in [`crease_map`].
const RIDGE: u8 = 2;

/// The creases of [`relief`] at the pixels not yet object (`raw` 0), within reach (`near` not 0)
/// and darkened (brightness `sb` below `dark`), 0 elsewhere (and on the image's edge): a
/// [`VALLEY`] where the 4-neighbour Laplacian `Δs > lt`, a [`RIDGE`] where `Δs < −lt` and the
/// pixel is a *peak* (brighter than both its neighbours along a row, a column or a diagonal)
/// or still curves down (`Δs' < 0`) with the steps into its darker object neighbours left out
/// (`Δs'` is `Δs` without the terms `s_n − s < 0` of its neighbours `n` in `raw`, summed term by
/// term, so that flat neighbours add exactly 0).
///
/// A hard shadow beside an object darker than itself (the power drill's black body) steps
/// down into it at its last pixel, a mixed one a little darker than the shadow: `Δs < −lt`
/// from that step alone, while off the object the pixel lies below its shadow neighbours
/// (`Δs' > 0`). That is the object's edge, not a crease; as a ridge, with the valley of the
/// table's step three pixels away, it made the strip between them relief (the drill's
/// hard-shadow variant, 3.83 → 2.48 mm). The lighter bands of a can's ringed wall stay ridges:
/// between two rings that are object already, each is a peak; beside one, it still curves
/// down off it. With `Δs' < −lt` instead of `< 0` the tuna can lost its rim's outer band as a
/// JPEG of quality 98 (3.92 mm, a miss); without the peak test, under the coloured light (2.59 →
/// 3.12 mm).
///
/// Decided without a branch a pixel, along each row, which the compiler vectorises (with an
/// early exit a pixel, the plate's frame took 0.5 M instructions more, the same creases).
#[cfg_attr(not(feature = "baseline-only"), multiversion::multiversion(targets("x86_64+avx2")))]
fn crease_map(raw: &[u8], near: &[u8], sb: &[f32], w: usize, h: usize, dark: f32, lt: f32) -> Vec<u8> {
    let mut creases = vec![0u8; w * h];
    for v in 1..h.saturating_sub(1) {
        let (up, row, down) = (&sb[(v - 1) * w..][..w], &sb[v * w..][..w], &sb[(v + 1) * w..][..w]);
        let (raw_up, raw_down) = (&raw[(v - 1) * w..][..w], &raw[(v + 1) * w..][..w]);
        let (raw, near) = (&raw[v * w..][..w], &near[v * w..][..w]);
        let out = &mut creases[v * w..][..w];
        for u in 1..w - 1 {
            let s = row[u];
            let (left, right) = (row[u - 1], row[u + 1]);
            let lap = left + right + up[u] + down[u] - 4.0 * s;
            // A ridge: brighter than both neighbours along a row, a column or a diagonal, or
            // still curving down with the steps into darker object pixels left out.
            let peak = (s > left.max(right))
                | (s > up[u].max(down[u]))
                | (s > up[u - 1].max(down[u + 1]))
                | (s > up[u + 1].max(down[u - 1]));
            // The Laplacian's terms without the steps down into object pixels, summed term by
            // term (a flat neighbour adds exactly 0, whatever the rounding of `lap`).
            let off = |n: f32, object: u8| if object != 0 { (n - s).max(0.0) } else { n - s };
            let off_object =
                off(left, raw[u - 1]) + off(right, raw[u + 1]) + off(up[u], raw_up[u]) + off(down[u], raw_down[u]);
            let valley = lap > lt;
            let ridge = (lap < -lt) & (peak | (off_object < 0.0));
            let crease = (raw[u] == 0) & (near[u] != 0) & (s < dark) & (valley | ridge);
            out[u] = if !crease {
                0
            } else if valley {
                VALLEY
            } else {
                RIDGE
            };
        }
    }
    creases
}

/// Whether pixel `(u, v)` of the `w x h` crease map is a crease or lies between creases: along
/// a row, a column or a diagonal, a crease within [`RELIEF_GAP_PX`] on each side.
fn between_creases(creases: &[u8], w: usize, h: usize, u: usize, v: usize) -> bool {
    let r = RELIEF_GAP_PX as isize;
    let at = |x: isize, y: isize| {
        x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h && creases[y as usize * w + x as usize] != 0
    };
    let (u, v) = (u as isize, v as isize);
    if at(u, v) {
        return true;
    }
    [(1, 0), (0, 1), (1, 1), (1, -1)]
        .iter()
        .any(|&(dx, dy)| (1..=r).any(|k| at(u + k * dx, v + k * dy)) && (1..=r).any(|k| at(u - k * dx, v - k * dy)))
}

/// Laplacian threshold of a crease, in units of the table's brightness spread (see `relief`).
pub const K_RELIEF: f64 = 10.0;

/// Side of the window of the relief test (working pixels).
pub const RELIEF_PX: i32 = 9;

/// How far (working pixels) a relief pixel that is no crease itself may lie from the creases on
/// either side of it (see `relief`): the can's rings are two to three pixels apart.
pub const RELIEF_GAP_PX: usize = 2;

/// Share of a window's pixels that must be creases for relief.
pub const RELIEF_SHARE: f32 = 0.2;

/// Share of a window's pixels that must be valleys, and ridges, for relief.
pub const RELIEF_EACH: f32 = 0.06;

/// Brightness above the table, in units of its spread, that marks a highlight (see `add_texture`).
pub const K_HIGHLIGHT: f64 = 6.0;

/// Threshold factor on the table's texture spread.
pub const K_TEXTURE: f64 = 40.0;

/// How far (pixels of the working image) textured pixels may extend the colour/brightness mask.
pub const TEXTURE_REACH_PX: i32 = 6;

/// Side of the square in which a highlight must lie next to a textured pixel (working pixels).
pub const HIGHLIGHT_PX: i32 = 5;

/// An elliptic structuring element of `n x n` pixels.
pub(crate) fn ellipse(n: i32) -> Result<Mat, PolygonError> {
    imgproc::get_structuring_element(imgproc::MORPH_ELLIPSE, Size::new(n, n), Point::new(-1, -1))
        .map_err(cv("structuring element"))
}

pub(crate) fn morph(src: &impl ToInputArray, dst: &mut Mat, op: i32, kernel: &Mat) -> Result<(), PolygonError> {
    imgproc::morphology_ex(
        src,
        dst,
        op,
        kernel,
        Point::new(-1, -1),
        1,
        BORDER_CONSTANT,
        // OpenCV's neutral border (+inf for erosion, -inf for dilation): the image edge neither
        // grows nor shrinks the mask, so an object cut by the border still touches it.
        imgproc::morphology_default_border_value().map_err(cv("morphology"))?,
    )
    .map_err(cv("morphology"))
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// The creases are those of the definition tested pixel by pixel: on random masks
        /// and brightness (a shadow's levels and dark lines, NaN-free), thresholds anywhere.
        #[test]
        fn the_crease_map_is_the_per_pixel_definition(
            (w, h) in (1usize..40, 1usize..30),
            seed in proptest::prelude::any::<u64>(),
            dark in 0.5f32..1.1,
            lt in 0.0f32..0.6,
        ) {
            let raw = crate::image::speckled_mask(w, h, 0.3, seed);
            let near = crate::image::speckled_mask(w, h, 0.8, seed ^ 0x5555);
            let sb: Vec<f32> = crate::image::speckled_mask(w, h, 0.5, seed.rotate_left(17))
                .iter()
                .zip(crate::image::speckled_mask(w, h, 0.3, seed.rotate_left(31)))
                .map(|(&a, b)| 0.4 + 0.5 * f32::from(a / 255) + 0.3 * f32::from(b / 255))
                .collect();
            let mut want = vec![0u8; w * h];
            for v in 1..h.saturating_sub(1) {
                for u in 1..w - 1 {
                    let i = v * w + u;
                    if raw[i] != 0 || near[i] == 0 || sb[i] >= dark {
                        continue;
                    }
                    let s = sb[i];
                    let lap = sb[i - 1] + sb[i + 1] + sb[i - w] + sb[i + w] - 4.0 * s;
                    let peak = [1, w, w + 1, w - 1].iter().any(|&k| s > sb[i - k] && s > sb[i + k]);
                    // Each neighbour's term, an object neighbour's only where it is brighter.
                    let off_object = [i - 1, i + 1, i - w, i + w]
                        .iter()
                        .map(|&n| if raw[n] != 0 { (sb[n] - s).max(0.0) } else { sb[n] - s })
                        .fold(0.0f32, |a, t| a + t);
                    if lap > lt {
                        want[i] = VALLEY;
                    } else if lap < -lt && (peak || off_object < 0.0) {
                        want[i] = RIDGE;
                    }
                }
            }
            proptest::prop_assert_eq!(crease_map(&raw, &near, &sb, w, h, dark, lt), want);
        }
    }

    /// A 40 x 30 scene whose brightness depends on the column only: the object (1.4) on columns
    /// `u < 8`, a ringed wall on `8..20` (dark lines 0.45 every other column from 9, 0.75
    /// between), a flat shadow (0.6) on `20..26`, the table (1) beyond; the mask is the object.
    fn wall_and_shadow() -> (Vec<u8>, Features) {
        let (w, h) = (40, 30);
        let s = |u: usize| match u {
            0..8 => 1.4,
            8..20 if u % 2 == 1 => 0.45,
            8..20 => 0.75,
            20..26 => 0.6,
            _ => 1.0,
        };
        let raw = (0..w * h).map(|i| if i % w < 8 { 255 } else { 0 }).collect();
        (raw, Features::of_columns(w, h, s))
    }

    #[test]
    fn the_chroma_threshold_never_falls_below_what_a_camera_resolves() {
        // A typical frame's table: its own spread sets the threshold (0.005 + 6 x 0.003).
        let mut f = Features::of_columns(8, 8, |_| 1.0);
        let typical = PixelRule::new(&f, 0.45, false).chroma;
        assert!((typical - 0.023).abs() < 1e-6, "{typical}");
        // Chroma shared by pixel pairs or smoothed by a codec: a table with almost no chroma
        // noise keeps the floor, and a faint tint of the table's light is not taken for colour.
        (f.chroma_median, f.sigma_chroma) = (0.002, 0.0018);
        let smoothed = PixelRule::new(&f, 0.45, false);
        assert_eq!(smoothed.chroma, MIN_CHROMA);
        assert!(!smoothed.is_object(1.0, 0.015));
        assert!(smoothed.is_object(1.0, 0.022));
        // A block-coded frame's codec rings in its chroma: the higher floor.
        let coded = PixelRule::new(&f, 0.45, true);
        assert_eq!(coded.chroma, BLOCK_CODED_MIN_CHROMA);
        assert!(!coded.is_object(1.0, 0.022));
        assert!(coded.is_object(1.0, 0.03));
        // Where the table's own spread sets it, it stays.
        (f.chroma_median, f.sigma_chroma) = (0.005, 0.004);
        assert_eq!(
            PixelRule::new(&f, 0.45, true).chroma,
            PixelRule::new(&f, 0.45, false).chroma
        );
    }

    #[test]
    fn in_a_block_coded_frame_a_halo_of_a_third_of_a_dark_object_s_chroma_is_not_colour() {
        // A dark blue part (brightness 0.6, chroma 0.12) on columns 0..12; four columns past it
        // (16..20) the codec's halo on the table, chroma 0.033: over the chroma threshold (0.025),
        // under RINGING_SHARE of the part's chroma (0.036).
        let (w, h) = (40, 30);
        let mut f = Features::of_columns(w, h, |u| if u < 12 { 0.6 } else { 1.0 });
        for (i, k) in f.chroma.iter_mut().enumerate() {
            *k = match i % w {
                0..12 => 0.12,
                16..20 => 0.033,
                _ => 0.005,
            };
        }
        let row = |m: &[u8]| -> Vec<usize> { (0..w).filter(|&u| m[15 * w + u] != 0).collect() };
        let coded = coarse_mask(&f, &PixelRule::new(&f, 0.45, true)).unwrap();
        assert_eq!(row(&coded), (0..12).collect::<Vec<_>>());
        // Uncoded, the same pixels are colour.
        let uncoded = coarse_mask(&f, &PixelRule::new(&f, 0.45, false)).unwrap();
        assert!((16..20).all(|u| uncoded[15 * w + u] != 0));
    }

    #[test]
    fn relief_takes_a_ringed_wall_but_not_the_flat_shadow_beside_it() {
        let (raw, f) = wall_and_shadow();
        let near = vec![255u8; raw.len()];
        let relief = relief(&raw, &near, &f).unwrap();
        let at = |u: usize| relief[15 * f.width + u];
        assert!((9..19).all(at), "the wall between its creases is relief");
        // Two pixels past the last crease (column 19) the 9x9 window still holds many creases;
        // no crease lies on the far side.
        assert!(!(21..26).any(at), "the flat shadow is not relief");
    }

    #[test]
    fn beside_a_darker_object_pixel_a_ridge_must_curve_down_off_it() {
        // 3 x 3 brightness around a centre pixel of 0.41, the pixel left of it object (0.1),
        // threshold 0.25: Δs = −0.31 from that step alone.
        let at_centre = |n: [f32; 9]| {
            let mut raw = vec![0u8; 9];
            raw[3] = 255;
            crease_map(&raw, &[255; 9], &n, 3, 3, 0.85, 0.25)[4]
        };
        let s = 0.41;
        // Flat off the object (its other neighbours exactly as bright, in levels no binary
        // fraction gives): no ridge, whatever the rounding (`Δs − (s_left − s)` came out −6e-8).
        assert_eq!(at_centre([s, s, s, 0.1, s, s, s, s, s]), 0);
        // Brighter to the right and above, much darker below, the diagonals not darker: no
        // peak along any line, but off the object it still curves down (0.1 + 0.1 − 0.3).
        assert_eq!(at_centre([s, s + 0.1, s, 0.1, s, s + 0.1, s, s - 0.3, s]), RIDGE);
    }

    #[test]
    fn a_shadow_strip_beside_a_dark_object_is_not_relief_but_a_wall_between_dark_rings_is() {
        // Levels in binary fractions, so that a Laplacian of zero is exactly zero.
        let (w, h) = (40, 30);
        let near = vec![255u8; w * h];
        let mask =
            |is: &dyn Fn(usize) -> bool| -> Vec<u8> { (0..w * h).map(|i| if is(i % w) { 255 } else { 0 }).collect() };
        let relief_at = |raw: &[u8], f: &Features| {
            let r = relief(raw, &near, f).unwrap();
            (0..w).filter(|&u| r[15 * w + u]).collect::<Vec<_>>()
        };
        // A black object (0.125) on columns u < 8, a hard shadow (0.5) on 8..11, the table
        // beyond. The shadow's last pixel steps down into the object (Δs = −0.375, past
        // −K_RELIEF·σ = −0.25; off the object 0) and its first one up to the table (+0.5): a
        // ridge and a valley three columns apart, the shadow's flat level between them.
        let strip = Features::of_columns(w, h, |u| match u {
            0..8 => 0.125,
            8..11 => 0.5,
            _ => 1.0,
        });
        assert_eq!(
            relief_at(&mask(&|u| u < 8), &strip),
            Vec::<usize>::new(),
            "the shadow strip is not relief"
        );
        // A dark object (0.25, below any shadow's floor) on u < 8 and a ringed wall on 8..20:
        // lighter bands (0.75) between dark rings that are object already (0.25) or darkened
        // (0.375), with the period light, darkened, light, object, light, object: the light
        // band between two object rings is flat off them (a peak across them), the one beside
        // a darkened ring still curves down towards it.
        let ring = |u: usize| (8..20).contains(&u) && (u - 8) % 6 % 2 == 1;
        let object = |u: usize| u < 8 || (ring(u) && (u - 8) % 6 != 1);
        let wall = Features::of_columns(w, h, |u| match u {
            0..8 => 0.25,
            8..20 if object(u) => 0.25,
            8..20 if ring(u) => 0.375,
            8..20 => 0.75,
            _ => 1.0,
        });
        assert_eq!(
            relief_at(&mask(&object), &wall),
            (8..20).filter(|&u| !object(u)).collect::<Vec<_>>(),
            "the wall off its object rings is relief"
        );
    }
}
