//! Per-pixel features of the flat-fielded image.
//!
//! With `r_c = I_c / B_c` (see [`crate::TableModel`]), for each pixel:
//! * brightness `s = (r_B + r_G + r_R) / 3` (1 on the table, < 1 in a shadow),
//! * chroma `k = ‖r − s·1‖₂` (0 on the table *and* in a neutral shadow),
//! * texture `t = |∇s|`, the Sobel gradient magnitude of `s` (computed per pixel where asked,
//!   [`Features::texture`]; the Sobel sum is divided by 8 so that a ramp of slope `a` per pixel
//!   gives `a`).
//!
//! The contrast to the table `g = ‖r − 1‖₂`, which places the edge ([`crate::refine`]), is
//! computed only where it is needed, at full resolution ([`contrast_window`]). Since `r − s·1`
//! is orthogonal to `1`, `g² = k² + 3 (s − 1)²`.
//!
//! The table's own spread of `s`, `k` and `t` (texture and sensor noise) is measured on pixels
//! of the blocks the illumination fit kept, so the thresholds adapt to each image.

use crate::TableModel;
use crate::background::median;
use crate::image::Runs;
use crate::segment::PixelRule;

/// Feature planes, row-major `width x height`.
#[derive(Debug, Clone)]
pub struct Features {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// Brightness ratio `s`.
    pub brightness: Vec<f32>,
    /// Chroma `k`.
    pub chroma: Vec<f32>,
    /// Median of `t` on the table.
    pub texture_median: f64,
    /// Robust spread of `t` on the table.
    pub sigma_texture: f64,
    /// Robust spread (1.4826 MAD) of `s` on the table.
    pub sigma_brightness: f64,
    /// Median of `k` on the table.
    pub chroma_median: f64,
    /// Robust spread of `k` on the table.
    pub sigma_chroma: f64,
}

/// `1 / B_c` along one row of the image: the row's illumination polynomials in f32, and the
/// normalised column of the pixel `x0` and its step.
struct InverseTableRow {
    p: [[f32; 5]; 3],
    xa: f64,
    dx: f64,
}

/// Pixels [`InverseTableRow::fill_planes`] computes a channel of at a time.
const RUN: usize = 64;

impl InverseTableRow {
    fn new(model: &TableModel, v: usize, x0: usize) -> Self {
        Self {
            p: model.row_poly(v).map(|q| q.map(|a| a as f32)),
            xa: model.norm_u(x0 as f64),
            dx: model.norm_u(x0 as f64 + 1.0) - model.norm_u(x0 as f64),
        }
    }

    /// `1 / B_c` (f32 Horner) for the pixels `x0 + first .. x0 + first + n`, channel `c` into
    /// `planes[c]` (each `n` long).
    ///
    /// By runs of [`RUN`] pixels, one channel at a time over each run: a plain loop over a
    /// slice, which the compiler vectorises, division included. Always inlined, so that its
    /// callers' AVX2 versions vectorise it with AVX2 too.
    #[inline(always)]
    fn fill_planes(&self, first: usize, mut planes: [&mut [f32]; 3]) {
        let n = planes[0].len();
        let mut xs = [0f32; RUN];
        for start in (0..n).step_by(RUN) {
            let xs = &mut xs[..RUN.min(n - start)];
            for (k, x) in xs.iter_mut().enumerate() {
                // Through u32 (exact for any image), which converts to f64 by vector: usize does not.
                *x = (self.xa + ((first + start + k) as u32) as f64 * self.dx) as f32;
            }
            for (q, plane) in self.p.iter().zip(planes.iter_mut()) {
                for (o, &x) in plane[start..start + xs.len()].iter_mut().zip(xs.iter()) {
                    let b = (((q[4] * x + q[3]) * x + q[2]) * x + q[1]) * x + q[0];
                    *o = 1.0 / b.max(1.0);
                }
            }
        }
    }
}

/// Brightness `s` (the mean of the ratio's channels) and squared chroma `k² = ‖r − s·1‖²` of a
/// ratio `r = I / B`.
#[inline]
pub(crate) fn brightness_chroma2(r: [f32; 3]) -> (f32, f32) {
    let s = (r[0] + r[1] + r[2]) * (1.0 / 3.0);
    (s, (r[0] - s).powi(2) + (r[1] - s).powi(2) + (r[2] - s).powi(2))
}

/// The ratio `r = I / B` of one pixel (`px` its B, G, R bytes, `inverse_b` its `1 / B`).
///
/// The callers read `1 / B` from three planes ([`InverseTableRow::fill_planes`]) beside the
/// interleaved pixels: with `1 / B` interleaved too, their loops did not vectorise. Each zips
/// the planes itself: an iterator of ratios shared by the two did not vectorise either (the
/// feature planes 2.0 → 4.9 M instructions a frame on the plate, the contrast window 2.0 →
/// 3.1 M).
#[inline(always)]
fn ratio(px: &[u8], inverse_b: [f32; 3]) -> [f32; 3] {
    [
        px[0] as f32 * inverse_b[0],
        px[1] as f32 * inverse_b[1],
        px[2] as f32 * inverse_b[2],
    ]
}

/// The brightness and chroma planes of an 8-bit BGR image under `model` ([`Features`]).
#[cfg_attr(not(feature = "baseline-only"), multiversion::multiversion(targets("x86_64+avx2")))]
fn brightness_chroma_planes(bgr: &[u8], model: &TableModel) -> (Vec<f32>, Vec<f32>) {
    let (w, h) = (model.width(), model.height());
    let n = w * h;
    let mut brightness = vec![0f32; n];
    let mut chroma = vec![0f32; n];
    let [mut i0, mut i1, mut i2] = std::array::from_fn(|_| vec![0f32; w]);
    for v in 0..h {
        InverseTableRow::new(model, v, 0).fill_planes(0, [&mut i0, &mut i1, &mut i2]);
        let px = bgr[v * w * 3..(v + 1) * w * 3].chunks_exact(3);
        let (bs, ks) = (&mut brightness[v * w..(v + 1) * w], &mut chroma[v * w..(v + 1) * w]);
        for ((((px, s_out), k_out), i0), (i1, i2)) in px.zip(bs).zip(ks).zip(&i0).zip(i1.iter().zip(&i2)) {
            let (s, k2) = brightness_chroma2(ratio(px, [*i0, *i1, *i2]));
            *s_out = s;
            *k_out = k2.sqrt();
        }
    }
    (brightness, chroma)
}

impl Features {
    /// Compute the features of an 8-bit BGR image (ideally lightly denoised) under `model`.
    pub fn compute(bgr: &[u8], model: &TableModel) -> Self {
        let (w, h) = (model.width(), model.height());
        let (brightness, chroma) = brightness_chroma_planes(bgr, model);
        // Room for every sample (one pixel in three each way).
        let samples = h.div_ceil(3) * w.div_ceil(3);
        let (mut ss, mut ks, mut ts) = (
            Vec::with_capacity(samples),
            Vec::with_capacity(samples),
            Vec::with_capacity(samples),
        );
        for v in (1..h).step_by(3) {
            for u in (1..w).step_by(3) {
                if model.is_table(u, v) {
                    ss.push(brightness[v * w + u] as f64);
                    ks.push(chroma[v * w + u] as f64);
                    ts.push(sobel_at(&brightness, w, h, u, v) as f64);
                }
            }
        }
        let t_med = median(&mut ts);
        let mut t_dev: Vec<f64> = ts.iter().map(|t| (t - t_med).abs()).collect();
        let s_med = median(&mut ss);
        let mut s_dev: Vec<f64> = ss.iter().map(|s| (s - s_med).abs()).collect();
        let k_med = median(&mut ks);
        let mut k_dev: Vec<f64> = ks.iter().map(|k| (k - k_med).abs()).collect();
        Self {
            width: w,
            height: h,
            brightness,
            chroma,
            texture_median: t_med,
            sigma_texture: (1.4826 * median(&mut t_dev)).max(1e-3),
            sigma_brightness: (1.4826 * median(&mut s_dev)).max(1e-3),
            chroma_median: k_med,
            sigma_chroma: (1.4826 * median(&mut k_dev)).max(1e-3),
        }
    }
}

/// Per-pixel planes of a full-resolution window ([`contrast_window`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContrastWindow {
    /// The contrast `g = ‖I / B − 1‖₂`.
    pub contrast: Vec<f32>,
    /// The ratio `r = I / B` (B, G, R).
    pub ratio: Vec<[f32; 3]>,
    /// Whether the pixel is object by the pixel rule.
    pub object: Vec<bool>,
}

/// The contrast `g = ‖I / B − 1‖₂`, the ratio `r = I / B` and whether each pixel is object by
/// `rule` (see [`crate::segment`]) on a window of `rw x rh` pixels whose top-left pixel is
/// `(x0, y0)` of the image `model` was fitted to; `bgr` holds the window's pixels, row-major.
/// With `only` (the runs of a `rw x rh` mask), the pixels off its runs are left out (zero, not
/// object), and rows without any are skipped whole.
pub fn contrast_window(
    bgr: &[u8],
    model: &TableModel,
    rule: &PixelRule,
    rect: (usize, usize, usize, usize),
    only: Option<&Runs>,
) -> ContrastWindow {
    let mut out = ContrastWindow::default();
    contrast_window_into(&mut out, bgr, model, rule, rect, only);
    out
}

/// [`contrast_window`] into the planes of `out`, whatever they held (their memory is reused: on
/// these machines a fresh page costs more than the arithmetic that fills it).
#[cfg_attr(not(feature = "baseline-only"), multiversion::multiversion(targets("x86_64+avx2")))]
pub fn contrast_window_into(
    out: &mut ContrastWindow,
    bgr: &[u8],
    model: &TableModel,
    rule: &PixelRule,
    (x0, y0, rw, rh): (usize, usize, usize, usize),
    only: Option<&Runs>,
) {
    out.contrast.clear();
    out.contrast.resize(rw * rh, 0.0);
    out.ratio.clear();
    out.ratio.resize(rw * rh, [0.0; 3]);
    out.object.clear();
    out.object.resize(rw * rh, false);
    let [mut i0, mut i1, mut i2] = std::array::from_fn(|_| vec![0f32; rw]);
    if let Some(m) = only {
        assert_eq!(m.rows(), rh, "runs of {} rows for a {rw}x{rh} window", m.rows());
    }
    let row_range = 0..rw;
    let whole = std::slice::from_ref(&row_range);
    for v in 0..rh {
        let row = &bgr[v * rw * 3..(v + 1) * rw * 3];
        // The runs of wanted pixels of the row (the whole row without `only`).
        let runs = only.map_or(whole, |m| m.row(v));
        if runs.is_empty() {
            continue;
        }
        let inverse = InverseTableRow::new(model, y0 + v, x0);
        for run in runs.iter().cloned() {
            let n = run.len();
            let (i0, i1, i2) = (&mut i0[..n], &mut i1[..n], &mut i2[..n]);
            inverse.fill_planes(run.start, [&mut *i0, &mut *i1, &mut *i2]);
            let px = row[3 * run.start..3 * run.end].chunks_exact(3);
            let span = v * rw + run.start..v * rw + run.end;
            let (gs, rs, os) = (
                &mut out.contrast[span.clone()],
                &mut out.ratio[span.clone()],
                &mut out.object[span],
            );
            for (((((px, g), rr), o), i0), (i1, i2)) in px
                .zip(gs.iter_mut())
                .zip(rs.iter_mut())
                .zip(os.iter_mut())
                .zip(i0.iter())
                .zip(i1.iter().zip(i2.iter()))
            {
                let r = ratio(px, [*i0, *i1, *i2]);
                let (s, k2) = brightness_chroma2(r);
                *g = (k2 + 3.0 * (s - 1.0).powi(2)).sqrt();
                *rr = r;
                *o = rule.is_object(s, k2.sqrt());
            }
        }
    }
}

impl Features {
    /// Texture `t = |∇s|` at pixel `(u, v)` (computed where asked: most of the frame never is).
    #[inline]
    pub fn texture(&self, u: usize, v: usize) -> f32 {
        sobel_at(&self.brightness, self.width, self.height, u, v)
    }
}

/// `|∇p|` at `(u, v)` by the 3x3 Sobel operator (divided by 8), borders replicated.
#[inline]
fn sobel_at(p: &[f32], w: usize, h: usize, u: usize, v: usize) -> f32 {
    let (um, up) = (u.saturating_sub(1), (u + 1).min(w - 1));
    let (a, b, c) = (
        &p[v.saturating_sub(1) * w..][..w],
        &p[v * w..][..w],
        &p[(v + 1).min(h - 1) * w..][..w],
    );
    let gx = (a[up] + 2.0 * b[up] + c[up]) - (a[um] + 2.0 * b[um] + c[um]);
    let gy = (c[um] + 2.0 * c[u] + c[up]) - (a[um] + 2.0 * a[u] + a[up]);
    (gx * gx + gy * gy).sqrt() * 0.125
}

#[cfg(test)]
impl Features {
    /// Features of a `w x h` test scene whose brightness is `s(u)` along every row (no chroma),
    /// with the table's spread of a typical frame.
    pub(crate) fn of_columns(w: usize, h: usize, s: impl Fn(usize) -> f32) -> Self {
        Self {
            width: w,
            height: h,
            brightness: (0..w * h).map(|i| s(i % w)).collect(),
            chroma: vec![0.0; w * h],
            texture_median: 0.01,
            sigma_texture: 0.005,
            sigma_brightness: 0.025,
            chroma_median: 0.005,
            sigma_chroma: 0.003,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vignetted table (160x120) with a red disc and noise, its model, features and rule.
    fn scene() -> (Vec<u8>, TableModel, PixelRule) {
        let (w, h) = (160, 120);
        let mut seed = 7u32;
        let mut img = vec![0u8; w * h * 3];
        for v in 0..h {
            for u in 0..w {
                let (x, y) = (u as f64 / w as f64 - 0.5, v as f64 / h as f64 - 0.5);
                let disc = (u as f64 - 70.0).powi(2) + (v as f64 - 55.0).powi(2) < 600.0;
                for c in 0..3 {
                    seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12345);
                    let noise = ((seed >> 16) % 5) as f64 - 2.0;
                    let table = (120.0 + 8.0 * c as f64) * (1.0 - 0.4 * (x * x + y * y));
                    let value = if disc { [40.0, 50.0, 190.0][c] } else { table };
                    img[(v * w + u) * 3 + c] = (value + noise).round() as u8;
                }
            }
        }
        let model = TableModel::fit(&img, w, h).unwrap();
        let f = Features::compute(&img, &model);
        let rule = PixelRule::new(&f, 0.45, false);
        (img, model, rule)
    }

    #[test]
    fn a_masked_window_holds_the_same_values_where_wanted() {
        let (img, model, rule) = scene();
        let rect = (13, 7, 90, 80);
        let bgr = crate::image::crop(&img, 160, 3, rect);
        let whole = contrast_window(&bgr, &model, &rule, rect, None);
        assert!(whole.object.iter().any(|&o| o) && whole.object.iter().any(|&o| !o));
        assert_eq!(
            contrast_window(&bgr, &model, &rule, rect, Some(&Runs::of(&[255; 90 * 80], 90, 80))),
            whole
        );
        // Runs starting anywhere in a row, rows without any, a row wanted whole.
        let mask: Vec<u8> = (0..90 * 80)
            .map(|i| {
                let (u, v) = (i % 90, i / 90);
                if v % 7 == 3 || v == 40 || (v % 5 != 0 && (u * 7 + v * 3) % 11 < 4) {
                    255
                } else {
                    0
                }
            })
            .collect();
        let part = contrast_window(&bgr, &model, &rule, rect, Some(&Runs::of(&mask, 90, 80)));
        for (i, &m) in mask.iter().enumerate() {
            if m != 0 {
                assert_eq!(part.contrast[i].to_bits(), whole.contrast[i].to_bits(), "pixel {i}");
                assert_eq!(
                    part.ratio[i].map(f32::to_bits),
                    whole.ratio[i].map(f32::to_bits),
                    "pixel {i}"
                );
                assert_eq!(part.object[i], whole.object[i], "pixel {i}");
            } else {
                assert_eq!(
                    (part.contrast[i], part.ratio[i], part.object[i]),
                    (0.0, [0.0; 3], false)
                );
            }
        }
    }
}
