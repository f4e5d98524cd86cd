//! The table model: a smooth illumination surface fitted to the table, used to flat-field
//! the image (this is the pipeline's *contrast balancing*, report §V-A).
//!
//! The image is cut into blocks of `b x b` pixels ([`BLOCKS_ACROSS`] along its longer side); each channel `c` of the block means is fitted
//! by a bivariate polynomial of total degree 4 in normalised coordinates,
//! `B_c(x, y) = Σ_{i+j≤4} a_cij x^i y^j`, by iteratively reweighted least squares: blocks whose
//! relative residual `max_c |m_c / B_c − 1|` exceeds `max(3σ, 2 %)` (σ from the median absolute
//! deviation) are taken for object and dropped, together with their neighbours, and the fit is
//! repeated. Vignetting, uneven and coloured light all divide out in the ratio `r_c = I_c / B_c`,
//! which is `1` on the table, `s·1` in a shadow (`s < 1`, neutral) and anything else on an object.

use crate::PolygonError;

/// Blocks across the longer side of the image (at least 4 pixels each): 6 pixels of the
/// 320-pixel working image of a 640x480 frame, 53x40 blocks. (80x60 blocks gave the same
/// outlines within 0.03 mm at 1.6x the fitting time; 40x30 lost 0.5 mm on the sugar box.)
pub const BLOCKS_ACROSS: usize = 53;

/// Number of monomials `x^i y^j` with `i + j ≤ 4`.
pub const TERMS: usize = 15;
const DEGREE: usize = 4;

/// Monomials at normalised `(x, y)`.
fn basis(x: f64, y: f64) -> [f64; TERMS] {
    let (mut xp, mut yp) = ([1.0; DEGREE + 1], [1.0; DEGREE + 1]);
    for i in 1..=DEGREE {
        xp[i] = xp[i - 1] * x;
        yp[i] = yp[i - 1] * y;
    }
    let mut out = [0.0; TERMS];
    let mut k = 0;
    for d in 0..=DEGREE {
        for j in 0..=d {
            out[k] = xp[d - j] * yp[j];
            k += 1;
        }
    }
    out
}

/// The fitted table illumination.
#[derive(Debug, Clone)]
pub struct TableModel {
    coeffs: [[f64; TERMS]; 3],
    width: usize,
    height: usize,
    /// Fraction of blocks that the fit kept as table.
    pub table_fraction: f64,
    /// Block-level inlier flags (row-major, `bw x bh`), block size `block`.
    pub(crate) inliers: Vec<bool>,
    pub(crate) block: usize,
    pub(crate) bw: usize,
}

impl TableModel {
    /// Fit the table illumination to an 8-bit BGR image.
    pub fn fit(bgr: &[u8], width: usize, height: usize) -> Result<Self, PolygonError> {
        let block = (width.max(height) / BLOCKS_ACROSS).max(4);
        let (bw, bh) = (width / block, height / block);
        if bw < 8 || bh < 6 {
            return Err(PolygonError::BadImage(format!("{width}x{height} is too small")));
        }
        let mut means = vec![[0.0f64; 3]; bw * bh];
        let mut pos = vec![[0.0f64; 2]; bw * bh];
        // Each band of `block` rows summed into one row of channel sums (adding byte rows to a
        // u32 row vectorises), then each block's columns of that row; the same integer sums as
        // block by block.
        let mut band = vec![0u32; bw * block * 3];
        for by in 0..bh {
            band.fill(0);
            for y in by * block..(by + 1) * block {
                let row = &bgr[y * width * 3..][..band.len()];
                for (a, &b) in band.iter_mut().zip(row) {
                    *a += b as u32;
                }
            }
            for (bx, cols) in band.chunks_exact(block * 3).enumerate() {
                let mut acc = [0u32; 3];
                for px in cols.chunks_exact(3) {
                    acc[0] += px[0];
                    acc[1] += px[1];
                    acc[2] += px[2];
                }
                let n = (block * block) as f64;
                means[by * bw + bx] = [acc[0] as f64 / n, acc[1] as f64 / n, acc[2] as f64 / n];
                let cx = (bx as f64 + 0.5) * block as f64 - 0.5;
                let cy = (by as f64 + 0.5) * block as f64 - 0.5;
                pos[by * bw + bx] = [norm(cx, width), norm(cy, height)];
            }
        }
        let bases: Vec<[f64; TERMS]> = pos.iter().map(|p| basis(p[0], p[1])).collect();
        // The normal equations of the kept blocks: all of them at first, then updated by the
        // blocks whose flag a pass changed (a fraction of the image), not summed anew.
        let mut normal = normal_all(&bases, &means);
        let mut inliers = vec![true; bw * bh];
        let mut coeffs = [[0.0; TERMS]; 3];
        for _ in 0..6 {
            coeffs = solve_ls(&normal).ok_or_else(|| PolygonError::NoTable("illumination fit is singular".into()))?;
            // max_c |m_c / B_c − 1| per block, B evaluated by rows (Horner in x on each row's polynomial).
            let mut dev = vec![0.0f64; bw * bh];
            for by in 0..bh {
                let p = row_poly_at(&coeffs, pos[by * bw][1]);
                for bx in 0..bw {
                    let (i, x) = (by * bw + bx, pos[by * bw + bx][0]);
                    dev[i] = (0..3)
                        .map(|c| {
                            let q = &p[c];
                            let f = ((((q[4] * x + q[3]) * x + q[2]) * x + q[1]) * x + q[0]).max(1.0);
                            (means[i][c] / f - 1.0).abs()
                        })
                        .fold(0.0, f64::max);
                }
            }
            let mut kept: Vec<f64> = dev.iter().zip(&inliers).filter(|(_, k)| **k).map(|(d, _)| *d).collect();
            let sigma = 1.4826 * median(&mut kept);
            let limit = (3.0 * sigma).max(0.02);
            let out: Vec<bool> = dev.iter().map(|&d| d > limit).collect();
            let mut next = vec![true; bw * bh];
            for by in 0..bh {
                for bx in 0..bw {
                    if out[by * bw + bx] {
                        for yy in by.saturating_sub(1)..(by + 2).min(bh) {
                            for xx in bx.saturating_sub(1)..(bx + 2).min(bw) {
                                next[yy * bw + xx] = false;
                            }
                        }
                    }
                }
            }
            let n = next.iter().filter(|k| **k).count();
            if n < TERMS * 4 || n * 5 < bw * bh {
                return Err(PolygonError::NoTable(format!(
                    "only {n} of {} image blocks look like one smooth table surface",
                    bw * bh
                )));
            }
            if next == inliers {
                break;
            }
            for (((b, m), now), before) in bases.iter().zip(&means).zip(&next).zip(&inliers) {
                if now != before {
                    accumulate(&mut normal, b, m, if *now { 1.0 } else { -1.0 });
                }
            }
            inliers = next;
        }
        let table_fraction = inliers.iter().filter(|k| **k).count() as f64 / (bw * bh) as f64;
        Ok(Self {
            coeffs,
            width,
            height,
            table_fraction,
            inliers,
            block,
            bw,
        })
    }

    /// The table brightness of channel `c` (B, G, R) at pixel `(u, v)`.
    pub fn at(&self, c: usize, u: f64, v: f64) -> f64 {
        dot(&self.coeffs[c], &basis(norm(u, self.width), norm(v, self.height)))
    }

    /// Whether pixel `(u, v)` lies in a block the fit kept as table.
    pub fn is_table(&self, u: usize, v: usize) -> bool {
        let (bx, by) = (u / self.block, v / self.block);
        bx < self.bw && self.inliers.get(by * self.bw + bx).copied().unwrap_or(false)
    }

    /// The polynomial of row `v` as coefficients in powers of the normalised column,
    /// `B_c(x) = Σ_i p_i x^i` (Horner-friendly), for each channel.
    pub(crate) fn row_poly(&self, v: usize) -> [[f64; DEGREE + 1]; 3] {
        row_poly_at(&self.coeffs, norm(v as f64, self.height))
    }

    /// The same illumination for the image `factor` times larger in each direction, of which
    /// the fitted image is the block-average reduction (OpenCV `INTER_AREA`). The pixel `u` of
    /// the large image lies at `(u + 0.5) / factor − 0.5` of the small one, so both have the
    /// same normalised coordinate `2 (u + 0.5) / n − 1`: the coefficients carry over unchanged.
    pub fn upscaled(&self, factor: usize) -> Self {
        Self {
            width: self.width * factor,
            height: self.height * factor,
            block: self.block * factor,
            ..self.clone()
        }
    }

    /// Image width, pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Image height, pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Normalised column of pixel `u`.
    pub(crate) fn norm_u(&self, u: f64) -> f64 {
        norm(u, self.width)
    }
}

/// The polynomials of `coeffs` on the row at normalised `y`, as coefficients in powers of `x`.
fn row_poly_at(coeffs: &[[f64; TERMS]; 3], y: f64) -> [[f64; DEGREE + 1]; 3] {
    let mut yp = [1.0; DEGREE + 1];
    for j in 1..=DEGREE {
        yp[j] = yp[j - 1] * y;
    }
    let mut out = [[0.0; DEGREE + 1]; 3];
    for (c, o) in out.iter_mut().enumerate() {
        let mut k = 0;
        for d in 0..=DEGREE {
            for j in 0..=d {
                o[d - j] += coeffs[c][k] * yp[j];
                k += 1;
            }
        }
    }
    out
}

fn norm(p: f64, n: usize) -> f64 {
    2.0 * (p + 0.5) / n as f64 - 1.0
}

fn dot(a: &[f64; TERMS], b: &[f64; TERMS]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

pub(crate) fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let m = v.len() / 2;
    v.select_nth_unstable_by(m, |a, b| a.total_cmp(b));
    v[m]
}

/// Width of the augmented normal matrix `[AᵀA | Aᵀb_B Aᵀb_G Aᵀb_R]`.
const W: usize = TERMS + 3;

/// Add `sign` times block `(b, m)`'s terms to the augmented normal matrix. Only its upper
/// triangle is read ([`solve_ls`]); the whole rows are summed, which the compiler vectorises
/// (the triangle's rows of varying length it did not: 2.2 M instructions a frame), each entry
/// by the same additions in the same order.
#[cfg_attr(not(feature = "baseline-only"), multiversion::multiversion(targets("x86_64+avx2")))]
fn accumulate(a: &mut [[f64; W]; TERMS], b: &[f64; TERMS], m: &[f64; 3], sign: f64) {
    for i in 0..TERMS {
        let bi = sign * b[i];
        let row = &mut a[i];
        for j in 0..TERMS {
            row[j] += bi * b[j];
        }
        for c in 0..3 {
            row[TERMS + c] += bi * m[c];
        }
    }
}

/// The normal equations of all blocks (upper triangle of the augmented matrix).
fn normal_all(bases: &[[f64; TERMS]], means: &[[f64; 3]]) -> [[f64; W]; TERMS] {
    let mut a = [[0.0f64; W]; TERMS];
    for (b, m) in bases.iter().zip(means) {
        accumulate(&mut a, b, m, 1.0);
    }
    a
}

/// Least squares by the normal equations, for the three channels at once (they share the
/// matrix `AᵀA`; only `Aᵀb_c` differs): Gauss–Jordan elimination with partial pivoting on
/// `[AᵀA | Aᵀb_B Aᵀb_G Aᵀb_R]`, 15 unknowns, from its upper triangle `upper` (mirrored here).
fn solve_ls(upper: &[[f64; W]; TERMS]) -> Option<[[f64; TERMS]; 3]> {
    let mut a = *upper;
    for i in 0..TERMS {
        for j in 0..i {
            a[i][j] = a[j][i];
        }
    }
    for col in 0..TERMS {
        let piv = (col..TERMS).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, piv);
        let pivot = a[col];
        for (r, row) in a.iter_mut().enumerate() {
            if r != col {
                let f = row[col] / pivot[col];
                for (x, p) in row[col..].iter_mut().zip(&pivot[col..]) {
                    *x -= f * p;
                }
            }
        }
    }
    let mut x = [[0.0; TERMS]; 3];
    for (c, xc) in x.iter_mut().enumerate() {
        for (i, v) in xc.iter_mut().enumerate() {
            *v = a[i][TERMS + c] / a[i][i];
        }
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_vignetted_table_around_an_object() {
        let (w, h) = (160, 120);
        let truth = |c: usize, u: f64, v: f64| {
            let (x, y) = (norm(u, w), norm(v, h));
            (120.0 + 10.0 * c as f64) * (1.0 - 0.25 * (x * x + y * y)) * (1.0 + 0.05 * x)
        };
        let mut img = vec![0u8; w * h * 3];
        for v in 0..h {
            for u in 0..w {
                let in_obj = (u as f64 - 60.0).powi(2) + (v as f64 - 50.0).powi(2) < 900.0;
                for c in 0..3 {
                    img[(v * w + u) * 3 + c] = if in_obj {
                        [200, 30, 40][c]
                    } else {
                        truth(c, u as f64, v as f64).round() as u8
                    };
                }
            }
        }
        let m = TableModel::fit(&img, w, h).unwrap();
        for &(u, v) in &[(5.0, 5.0), (150.0, 110.0), (60.0, 50.0), (100.0, 20.0)] {
            for c in 0..3 {
                let rel = m.at(c, u, v) / truth(c, u, v) - 1.0;
                assert!(rel.abs() < 0.02, "c={c} at ({u},{v}): {rel}");
            }
        }
        assert!(!m.is_table(60, 50));
        assert!(m.is_table(150, 110));
        // Horner rows agree with the full polynomial.
        let p = m.row_poly(37);
        let x = m.norm_u(91.0);
        let b: f64 = (0..5).map(|i| p[1][i] * x.powi(i as i32)).sum();
        assert!((b - m.at(1, 91.0, 37.0)).abs() < 1e-9);
    }
}
