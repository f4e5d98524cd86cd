//! Per-pixel features of the flat-fielded image.
//!
//! With `r_c = I_c / B_c` (see [`crate::TableModel`]), for each pixel:
//! * brightness `s = (r_B + r_G + r_R) / 3` (1 on the table, < 1 in a shadow),
//! * chroma `k = ‖r − s·1‖₂` (0 on the table *and* in a neutral shadow),
//! * contrast `g = ‖r − 1‖₂` (0 on the table; used to place the edge, see [`crate::refine`]).
//!
//! * texture `t = |∇s|`, the Sobel gradient magnitude of `s` (per pixel; the Sobel sum is
//!   divided by 8 so that a ramp of slope `a` per pixel gives `a`).
//!
//! The table's own spread of `s`, `k` and `t` (texture and sensor noise) is measured on pixels
//! of the blocks the illumination fit kept, so the thresholds adapt to each image.

use crate::TableModel;
use crate::background::median;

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
    /// Contrast `g`.
    pub contrast: Vec<f32>,
    /// Texture `t = |∇s|`.
    pub texture: Vec<f32>,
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

impl Features {
    /// Compute the features of an 8-bit BGR image (ideally lightly denoised) under `model`.
    pub fn compute(bgr: &[u8], model: &TableModel) -> Self {
        let (w, h) = (model.width(), model.height());
        let n = w * h;
        let mut brightness = vec![0f32; n];
        let mut chroma = vec![0f32; n];
        let mut contrast = vec![0f32; n];
        let xs: Vec<f64> = (0..w).map(|u| model.norm_u(u as f64)).collect();
        let mut inv_b = vec![[0f32; 3]; w];
        for v in 0..h {
            let p = model.row_poly(v);
            for (u, ib) in inv_b.iter_mut().enumerate() {
                let x = xs[u];
                for c in 0..3 {
                    let q = &p[c];
                    let b = (((q[4] * x + q[3]) * x + q[2]) * x + q[1]) * x + q[0];
                    ib[c] = 1.0 / b.max(1.0) as f32;
                }
            }
            let row = &bgr[v * w * 3..(v + 1) * w * 3];
            for (u, px) in row.chunks_exact(3).enumerate() {
                let r = [
                    px[0] as f32 * inv_b[u][0],
                    px[1] as f32 * inv_b[u][1],
                    px[2] as f32 * inv_b[u][2],
                ];
                let s = (r[0] + r[1] + r[2]) / 3.0;
                let k = ((r[0] - s).powi(2) + (r[1] - s).powi(2) + (r[2] - s).powi(2)).sqrt();
                let g = ((r[0] - 1.0).powi(2) + (r[1] - 1.0).powi(2) + (r[2] - 1.0).powi(2)).sqrt();
                let i = v * w + u;
                brightness[i] = s;
                chroma[i] = k;
                contrast[i] = g;
            }
        }
        let texture = sobel_magnitude(&brightness, w, h);
        let mut ss = Vec::new();
        let mut ks = Vec::new();
        let mut ts = Vec::new();
        for v in (1..h).step_by(3) {
            for u in (1..w).step_by(3) {
                if model.is_table(u, v) {
                    ss.push(brightness[v * w + u] as f64);
                    ks.push(chroma[v * w + u] as f64);
                    ts.push(texture[v * w + u] as f64);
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
            contrast,
            texture,
            texture_median: t_med,
            sigma_texture: (1.4826 * median(&mut t_dev)).max(1e-3),
            sigma_brightness: (1.4826 * median(&mut s_dev)).max(1e-3),
            chroma_median: k_med,
            sigma_chroma: (1.4826 * median(&mut k_dev)).max(1e-3),
        }
    }
}

/// `|∇p|` by the 3x3 Sobel operator (divided by 8), borders replicated.
fn sobel_magnitude(p: &[f32], w: usize, h: usize) -> Vec<f32> {
    let at = |u: usize, v: usize| p[v * w + u];
    let mut out = vec![0f32; w * h];
    for v in 0..h {
        let (vm, vp) = (v.saturating_sub(1), (v + 1).min(h - 1));
        for u in 0..w {
            let (um, up) = (u.saturating_sub(1), (u + 1).min(w - 1));
            let gx = (at(up, vm) + 2.0 * at(up, v) + at(up, vp)) - (at(um, vm) + 2.0 * at(um, v) + at(um, vp));
            let gy = (at(um, vp) + 2.0 * at(u, vp) + at(up, vp)) - (at(um, vm) + 2.0 * at(u, vm) + at(up, vm));
            out[v * w + u] = (gx * gx + gy * gy).sqrt() / 8.0;
        }
    }
    out
}
