//! Traces a block codec leaves in a frame: the JPEG (and MJPEG) grid.
//!
//! JPEG codes a frame in 8x8 blocks of pixels, each quantised on its own, so brightness steps
//! more between neighbouring pixels of two blocks (columns `8k + 7` and `8k + 8`) than between
//! neighbours inside a block. The *blockiness* is the ratio of the two mean absolute steps of
//! the channel sum `B + G + R`, along every eighth row:
//!
//! ```text
//! blockiness = mean |g(8k + 8) − g(8k + 7)| / mean |g(x + 1) − g(x)| over x ≢ 7 (mod 8)
//! ```
//!
//! About 1 on a frame that no block codec touched; measured on the 14 YCB renderings, their 56
//! harder-condition variants, a YUYV frame of each, sensor noise and the fixtures: 0.95–1.03.
//! JPEG at quality 90 gives 1.39–1.76, quality 75 1.82–2.77 (OpenCV's encoder); quality 95 gives
//! 1.01–1.19, and quality 98, whose blocks hardly show, 0.95–0.99. A frame scaled or warped after
//! coding loses the grid's alignment and reads as uncoded. The 60 rows of a 640x480 frame cost
//! about 0.05 ms.

/// Blockiness above which a frame is taken as block-coded ([`blockiness`]): far above what any
/// uncoded frame measured (1.03), below JPEG quality 90's least (1.39).
pub const BLOCK_CODED: f64 = 1.2;

/// Whether the 8-bit BGR frame `bgr` (`width` pixels a row) is block-coded: its [`blockiness`]
/// above [`BLOCK_CODED`].
pub fn is_block_coded(bgr: &[u8], width: usize) -> bool {
    blockiness(bgr, width) > BLOCK_CODED
}

/// Rows sampled by [`blockiness`]: one in this many.
const ROW_STEP: usize = 8;

/// The frame's blockiness (see the module's documentation) of an 8-bit BGR frame `bgr`, `width`
/// pixels a row; 1 for a frame too small to tell (narrower than two blocks) or without steps.
pub fn blockiness(bgr: &[u8], width: usize) -> f64 {
    if width < 16 {
        return 1.0;
    }
    let (mut across, mut n_across, mut within, mut n_within) = (0u64, 0u64, 0u64, 0u64);
    for row in bgr.chunks_exact(3 * width).step_by(ROW_STEP) {
        let mut prev: Option<i32> = None;
        for (x, px) in row.chunks_exact(3).enumerate() {
            let g = px[0] as i32 + px[1] as i32 + px[2] as i32;
            if let Some(p) = prev {
                let step = (g - p).unsigned_abs() as u64;
                // The step from pixel x − 1 to x crosses a block boundary when x ≡ 0 (mod 8).
                if x % 8 == 0 {
                    (across, n_across) = (across + step, n_across + 1);
                } else {
                    (within, n_within) = (within + step, n_within + 1);
                }
            }
            prev = Some(g);
        }
    }
    if n_across == 0 || within == 0 {
        return 1.0;
    }
    (across as f64 / n_across as f64) / (within as f64 / n_within as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 64 x 32 frame whose grey is `f(x, y)` on all three channels.
    fn frame(f: impl Fn(usize, usize) -> u8) -> Vec<u8> {
        let mut out = Vec::with_capacity(64 * 32 * 3);
        for y in 0..32 {
            for x in 0..64 {
                out.extend([f(x, y); 3]);
            }
        }
        out
    }

    #[test]
    fn a_blocky_frame_is_told_from_a_smooth_or_noisy_one() {
        // Noise the same everywhere: about 1.
        let noise = |x: usize, y: usize| ((x * 7919 + y * 104_729) % 13) as u8 + 100;
        let b = blockiness(&frame(noise), 64);
        assert!((0.7..1.3).contains(&b), "{b}");
        // The same noise with each 8-pixel block shifted by its own offset: block-coded.
        let blocky = |x: usize, y: usize| noise(x, y) + ((x / 8) % 3) as u8 * 9;
        let b = blockiness(&frame(blocky), 64);
        assert!(b > BLOCK_CODED && is_block_coded(&frame(blocky), 64), "{b}");
        // Too narrow, or flat: nothing to tell.
        assert_eq!(blockiness(&frame(noise)[..3 * 8], 8), 1.0);
        assert_eq!(blockiness(&frame(|_, _| 128), 64), 1.0);
    }
}
