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

/// The steps of the top-down pass from the pixels already visited in the two rows above: how
/// many rows up, the column as an offset into the padded row (`k` reads column `u + k − 2`),
/// and the step's weight. The bottom-up pass takes their mirror images (rows down, `4 − k`).
const STEPS_FROM_ABOVE: [(usize, usize, u32); 7] = [
    (2, 1, LONG),
    (2, 3, LONG),
    (1, 0, LONG),
    (1, 1, DIAG),
    (1, 2, HV),
    (1, 3, DIAG),
    (1, 4, LONG),
];

/// The chamfer distance of every pixel of the `w x h` mask (row-major, 0 = a zero pixel) to
/// the nearest zero pixel, row-major; `FAR``/2¹⁶` everywhere when the mask has none.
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
    let mut runs = Vec::new();
    let min_of = |near: &mut [u32], row: &[u32], from: usize, weight: u32| {
        let len = near.len();
        for (n, &d) in near.iter_mut().zip(&row[from..from + len]) {
            *n = (*n).min(d + weight);
        }
    };
    for v in 0..h {
        let (done, rest) = t.split_at_mut((v + 2) * stride);
        let (up2, up1) = (&done[v * stride..][..stride], &done[(v + 1) * stride..][..stride]);
        let cur = &mut rest[..stride];
        cur[2..w + 2].fill(0);
        crate::image::runs_of_set(&mask[v * w..(v + 1) * w], &mut runs);
        for run in &runs {
            let near = &mut near[run.clone()];
            near.fill(FAR);
            for (up, offset, weight) in STEPS_FROM_ABOVE {
                min_of(near, if up == 2 { up2 } else { up1 }, run.start + offset, weight);
            }
            // The pixel before a run is a zero pixel, or the padding.
            let mut left = if run.start == 0 { FAR } else { 0 };
            for (d, &n) in cur[run.start + 2..run.end + 2].iter_mut().zip(near.iter()) {
                *d = n.min(left + HV).min(FAR);
                left = *d;
            }
        }
    }
    let mut out = vec![0f32; w * h];
    let scale = 1.0 / (1u32 << SHIFT) as f32;
    for v in (0..h).rev() {
        let (head, done) = t.split_at_mut((v + 3) * stride);
        let (down1, down2) = (&done[..stride], &done[stride..2 * stride]);
        let cur = &mut head[(v + 2) * stride..];
        crate::image::runs_of_set(&mask[v * w..(v + 1) * w], &mut runs);
        for run in &runs {
            let near = &mut near[run.clone()];
            near.copy_from_slice(&cur[run.start + 2..run.end + 2]);
            for (down, offset, weight) in STEPS_FROM_ABOVE {
                min_of(
                    near,
                    if down == 2 { down2 } else { down1 },
                    run.start + 4 - offset,
                    weight,
                );
            }
            // The pixel after a run is a zero pixel, or the padding.
            let mut right = if run.end == w { FAR } else { 0 };
            for ((d, &n), o) in cur[run.start + 2..run.end + 2]
                .iter_mut()
                .zip(near.iter())
                .zip(&mut out[v * w + run.start..v * w + run.end])
                .rev()
            {
                *d = n.min(right + HV);
                right = *d;
                *o = *d as f32 * scale;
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
