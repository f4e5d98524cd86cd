//! Distance of every pixel of a mask to the nearest zero pixel: the 5x5 chamfer distance
//! (Borgefors), the same numbers as OpenCV's `distanceTransform(DIST_L2, DIST_MASK_5)` in its
//! own code (an OpenCV built with Intel's IPP, which Debian's is not, hands this call to IPP).
//!
//! A chamfer distance is the shortest path to a zero pixel through steps of the 5x5
//! neighbourhood, each step weighted by an approximation of its length: `a = 1` along a row or
//! column, `b = 1.4` along a diagonal, `c = 2.1969` for a knight's move. Two raster passes
//! compute it exactly: top-down, left to right, each pixel takes the least of `d(q) + w(p − q)`
//! over the neighbours `q` already visited (the two rows above and the pixel to the left); then
//! bottom-up, right to left, over the mirrored neighbours. Within 2 % of the Euclidean distance
//! (the weights are Borgefors' optimum for this mask), and what the shadow rules' outward
//! normals (`∇d`) and reach (`d ≤ R`) were tuned on.
//!
//! The weights are fixed-point, `round(w · 2¹⁶)` of the `f32` weights, summed as `u32`, the
//! result divided by `2¹⁶` in `f32`, as OpenCV does, so the two agree to the bit (a unit test
//! checks it on random masks). Each pass splits into the part from rows already finished
//! (a plain element-wise minimum over shifted slices, which the compiler vectorises) and the
//! sequential scan along the row; the minimum is order-free, so the split changes no value.

/// Fixed-point shift of the weights.
const SHIFT: u32 = 16;

/// `round(w · 2¹⁶)` of an `f32` weight.
const fn fixed(w: f32) -> u32 {
    (w * (1u32 << SHIFT) as f32 + 0.5) as u32
}

/// Row or column step.
const HV: u32 = fixed(1.0);
/// Diagonal step.
const DIAG: u32 = fixed(1.4);
/// Knight's move.
const LONG: u32 = fixed(2.1969);
/// "Infinity", OpenCV's `INIT_DIST0 = INT_MAX >> 2` (8192 px): what a pixel with no zero
/// pixel in the mask gets; no sum of it and a few steps overflows.
const FAR: u32 = (i32::MAX >> 2) as u32;

/// The least of `row[k] + weight` over the steps from the two rows `r2` (two away) and `r1` (the
/// next), for each pixel `k` of a run, into `near`: `r2` and `r1` are the padded rows from the
/// run's column `start − 2` on, `[k]` reading column `start + k − 2`. The top-down pass reads
/// the rows above, the bottom-up pass the rows below (the 5x5 mask's steps are symmetric about
/// the centre column, so the same columns serve both).
#[inline(always)]
fn from_two_rows(near: &mut [u32], r2: &[u32], r1: &[u32]) {
    let n = near.len();
    let (r2, r1) = (&r2[..n + 4], &r1[..n + 4]);
    for (k, out) in near.iter_mut().enumerate() {
        let a = (r2[k + 1] + LONG).min(r2[k + 3] + LONG);
        let b = (r1[k] + LONG).min(r1[k + 4] + LONG);
        let c = (r1[k + 1] + DIAG).min(r1[k + 3] + DIAG);
        *out = a.min(b).min(c).min(r1[k + 2] + HV);
    }
}

/// The chamfer distance of every pixel of the `w x h` mask (row-major, 0 = a zero pixel) to
/// the nearest zero pixel, row-major; `FAR``/2¹⁶` everywhere when the mask has none.
///
/// Each run's steps from the two rows already finished are one loop of independent pixels
/// (which the compiler vectorises), the step from the neighbour along the row a sequential scan
/// of one comparison a pixel, and the conversion to `f32` a loop of its own.
#[cfg_attr(not(feature = "baseline-only"), multiversion::multiversion(targets("x86_64+avx2")))]
pub fn chamfer_distance(mask: &[u8], w: usize, h: usize) -> Vec<f32> {
    assert_eq!(mask.len(), w * h, "mask of {} pixels is not {w}x{h}", mask.len());
    // Rows padded by 2 on each side, with 2 padding rows above and below, all FAR; pixel
    // (u, v) sits at column u + 2 of padded row v + 2.
    let stride = w + 4;
    let mut t = vec![FAR; stride * (h + 4)];
    let mut near = vec![0u32; w];
    // The runs of non-zero pixels of each row: a zero pixel is 0 in both passes, so only the
    // runs are computed (inside a large blob, most of the window is zero).
    let runs = crate::image::Runs::of(mask, w, h);
    for v in 0..h {
        let (done, rest) = t.split_at_mut((v + 2) * stride);
        let (up2, up1) = (&done[v * stride..][..stride], &done[(v + 1) * stride..][..stride]);
        let cur = &mut rest[..stride];
        cur[2..w + 2].fill(0);
        for run in runs.row(v) {
            let near = &mut near[..run.len()];
            from_two_rows(near, &up2[run.start..], &up1[run.start..]);
            // The pixel before a run is a zero pixel, or the padding.
            let mut left = if run.start == 0 { FAR } else { 0 };
            let row = &mut cur[run.start + 2..][..near.len()];
            for k in 0..near.len() {
                left = near[k].min(left + HV).min(FAR);
                row[k] = left;
            }
        }
    }
    let mut out = vec![0f32; w * h];
    let scale = 1.0 / (1u32 << SHIFT) as f32;
    for v in (0..h).rev() {
        let (head, done) = t.split_at_mut((v + 3) * stride);
        let (down1, down2) = (&done[..stride], &done[stride..2 * stride]);
        let cur = &mut head[(v + 2) * stride..][..stride];
        for run in runs.row(v) {
            let near = &mut near[..run.len()];
            from_two_rows(near, &down2[run.start..], &down1[run.start..]);
            let row = &mut cur[run.start + 2..][..near.len()];
            // The pixel after a run is a zero pixel, or the padding.
            let mut right = if run.end == w { FAR } else { 0 };
            for k in (0..near.len()).rev() {
                right = row[k].min(near[k]).min(right + HV);
                row[k] = right;
            }
            for (o, &d) in out[v * w + run.start..v * w + run.end].iter_mut().zip(row.iter()) {
                *o = d as f32 * scale;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::mask_to_mat;
    use opencv::core::Mat;
    use opencv::imgproc;
    use opencv::prelude::*;

    fn opencv_distance(mask: &[u8], w: usize, h: usize) -> Vec<f32> {
        let mut dist = Mat::default();
        imgproc::distance_transform(
            &mask_to_mat(mask, w, h).unwrap(),
            &mut dist,
            imgproc::DIST_L2,
            imgproc::DIST_MASK_5,
            opencv::core::CV_32F,
        )
        .unwrap();
        dist.data_typed::<f32>().unwrap().to_vec()
    }

    #[test]
    fn the_weights_are_opencvs() {
        assert_eq!((HV, DIAG, LONG), (65536, 91750, 143976));
    }

    #[test]
    fn matches_opencv_to_the_bit_on_random_masks() {
        // A small linear congruential generator: blobs of zeros of several densities, sizes
        // down to one pixel wide, and a mask with a single zero pixel.
        let mut seed = 12345u64;
        let mut next = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 33) as u32
        };
        for (w, h, zero_per_mille) in [
            (1, 1, 1000),
            (1, 9, 300),
            (9, 1, 300),
            (5, 5, 100),
            (37, 23, 20),
            (120, 80, 2),
            (64, 64, 300),
        ] {
            let mask: Vec<u8> = (0..w * h)
                .map(|_| if next() % 1000 < zero_per_mille { 0 } else { 255 })
                .collect();
            let mut mask = mask;
            mask[(h / 2) * w + w / 2] = 0;
            assert_eq!(chamfer_distance(&mask, w, h), opencv_distance(&mask, w, h), "{w}x{h}");
        }
        // No zero pixel at all: "infinity" everywhere, as OpenCV's.
        let mask = vec![255u8; 6 * 4];
        assert_eq!(chamfer_distance(&mask, 6, 4), opencv_distance(&mask, 6, 4));
    }

    #[test]
    fn steps_cost_their_weights() {
        let (w, h) = (7, 7);
        let mut mask = vec![255u8; w * h];
        mask[3 * w + 3] = 0;
        let d = chamfer_distance(&mask, w, h);
        assert_eq!(d[3 * w + 3], 0.0);
        assert_eq!(d[3 * w + 4], 1.0);
        assert!((d[4 * w + 4] - 1.4).abs() < 1e-4);
        assert!((d[4 * w + 5] - 2.1969).abs() < 1e-4);
        assert!((d[3 * w + 6] - 3.0).abs() < 1e-4);
    }
}
