//! Traces a block codec leaves in a frame: the JPEG (and MJPEG) grid.
//!
//! JPEG codes a frame in 8x8 blocks of pixels, each quantised on its own, so brightness steps
//! more between neighbouring pixels of two blocks (columns `8k + 7` and `8k + 8`) than between
//! neighbours inside a block. The *luma blockiness* is the ratio of the two mean absolute steps of
//! the channel sum `g = B + G + R`, along every eighth row:
//!
//! ```text
//! luma = mean |g(8k + 8) − g(8k + 7)| / mean |g(x + 1) − g(x)| over x ≢ 7 (mod 8)
//! ```
//!
//! About 1 on a frame that no block codec touched; measured on the 14 YCB renderings, their 56
//! harder-condition variants, a YUYV frame of each, sensor noise and the fixtures: 0.94–1.06 (the
//! fixtures' hard shadow and tilted camera at the two ends).
//! JPEG at quality 90 gives 1.39–1.76, quality 75 1.82–2.77 (OpenCV's encoder); quality 95 gives
//! 1.01–1.19, and quality 98, whose brightness blocks hardly show, 0.95–0.99.
//!
//! The colour of a JPEG frame is coded in blocks too, and coarser: its chroma planes are
//! quantised more, and most encoders (OpenCV's, and MJPEG webcams) halve them across (4:2:2) or
//! both ways (4:2:0), which makes a chroma block 16 pixels wide. The *chroma blockiness* is the
//! same ratio for the colour differences `B − G` and `R − G` (the larger of the two), with the
//! steps inside blocks taken at even columns only:
//!
//! ```text
//! chroma = max over c ∈ {B − G, R − G} of
//!          mean |c(8k + 8) − c(8k + 7)| / mean |c(x + 1) − c(x)| over x + 1 even, x + 1 ≢ 0 (mod 8)
//! ```
//!
//! The boundaries are every 8 pixels, as for the brightness: a 4:4:4 chroma block is 8 pixels
//! wide, and a subsampled one's boundaries (every 16) are among them.
//!
//! A frame whose colour was halved across in pixel pairs (a webcam's uncompressed YUYV, 4:2:2)
//! steps in colour between pairs only, at even columns: compared with all steps, the block
//! boundaries (even columns too) would read 1.6–2.1 on the YUYV frames of the 14 renderings;
//! compared with the other even columns, 0.99–1.06 (the renderings themselves 0.99–1.05). JPEG
//! quality 98 gives 1.41–1.92, quality 95 1.40–5.87, quality 90 1.27–15.4 (OpenCV's encoder,
//! 4:2:0); at 4:2:2 and 4:4:4, quality 98 and 95 give 1.35–6.4.
//!
//! A frame is taken as block-coded when its luma blockiness exceeds [`BLOCK_CODED`] or its
//! chroma blockiness [`CHROMA_BLOCK_CODED`]. A frame scaled or warped after coding loses the
//! grid's alignment and reads as uncoded. The 60 rows of a 640x480 frame cost about 0.04 ms
//! (0.07–0.11 ms with the pixel walk the sums replaced; best of 20 rounds, alternated).

/// Luma blockiness above which a frame is taken as block-coded: far above what any uncoded frame
/// measured (1.06), below JPEG quality 90's least (1.27 on the fixtures, 1.39 on the renderings).
pub const BLOCK_CODED: f64 = 1.2;

/// Chroma blockiness above which a frame is taken as block-coded: above what any uncoded frame
/// measured (the renderings, their variants, YUYV frames and the fixtures: 1.12 at most, the
/// fixtures' tilted camera, whose warp smooths the steps inside blocks), below the least of JPEG
/// quality 98 and 95 at 4:2:0, 4:2:2 and 4:4:4 (1.35, quality 98 at 4:2:2). A thin margin on each
/// side (0.13 and 0.10): the 30 rows a 320x240 frame samples give noisy estimates.
pub const CHROMA_BLOCK_CODED: f64 = 1.25;

/// Whether the 8-bit BGR frame `bgr` (`width` pixels a row) is block-coded
/// ([`Blockiness::is_block_coded`] of its [`blockiness`]).
pub fn is_block_coded(bgr: &[u8], width: usize) -> bool {
    blockiness(bgr, width).is_block_coded()
}

/// Rows sampled by [`blockiness`]: one in this many.
const ROW_STEP: usize = 8;

/// The two measures of a frame's JPEG grid (see the module's documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blockiness {
    /// Of the channel sum `B + G + R`.
    pub luma: f64,
    /// Of the colour differences `B − G` and `R − G`, the larger, inside steps at even columns.
    pub chroma: f64,
}

impl Blockiness {
    /// Whether these measures mark a block-coded frame: the luma blockiness above
    /// [`BLOCK_CODED`] or the chroma blockiness above [`CHROMA_BLOCK_CODED`].
    pub fn is_block_coded(&self) -> bool {
        self.luma > BLOCK_CODED || self.chroma > CHROMA_BLOCK_CODED
    }
}

/// The [`Blockiness`] of an 8-bit BGR frame `bgr`, `width` pixels a row; each measure 1 for a
/// frame too small to tell (narrower than two blocks) or without steps, and infinite for one
/// that steps across block boundaries only.
pub fn blockiness(bgr: &[u8], width: usize) -> Blockiness {
    if width < 16 {
        return Blockiness { luma: 1.0, chroma: 1.0 };
    }
    step_sums(bgr, width).blockiness()
}

/// The absolute steps [`blockiness`] sums over the sampled rows, and their counts: for the
/// channel sum, `B − G` and `R − G` (index 0, 1, 2), across block boundaries and inside blocks
/// (for the colour differences at even columns only).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct StepSums {
    across: [u64; 3],
    within: [u64; 3],
    n_across: u64,
    n_within: u64,
    n_within_even: u64,
}

impl StepSums {
    /// The ratios of the mean steps (see the module's documentation).
    fn blockiness(&self) -> Blockiness {
        let ratio = |k: usize, n: u64| {
            if self.n_across == 0 || self.across[k] + self.within[k] == 0 {
                1.0
            } else if self.within[k] == 0 {
                f64::INFINITY
            } else {
                (self.across[k] as f64 / self.n_across as f64) / (self.within[k] as f64 / n as f64)
            }
        };
        Blockiness {
            luma: ratio(0, self.n_within),
            chroma: ratio(1, self.n_within_even).max(ratio(2, self.n_within_even)),
        }
    }
}

/// The [`StepSums`] of a frame at least 2 pixels wide.
///
/// Each sampled row is split into the planes of `B + G + R`, `B − G` and `R − G`; the sum of
/// every step of a plane and the sum of its steps at even columns are loops of independent
/// pixels (which the compiler vectorises), the steps across block boundaries (one in eight) are
/// summed apart and taken off. Integer sums: the same numbers as a walk pixel by pixel (a
/// proptest checks it).
#[cfg_attr(not(feature = "baseline-only"), multiversion::multiversion(targets("x86_64+avx2")))]
fn step_sums(bgr: &[u8], width: usize) -> StepSums {
    let (mut across, mut within) = ([0u64; 3], [0u64; 3]);
    let mut planes = [vec![0i16; width], vec![0i16; width], vec![0i16; width]];
    let mut rows = 0u64;
    for row in bgr.chunks_exact(3 * width).step_by(ROW_STEP) {
        rows += 1;
        let [g, bg, rg] = &mut planes;
        for (((px, g), bg), rg) in row
            .chunks_exact(3)
            .zip(g.iter_mut())
            .zip(bg.iter_mut())
            .zip(rg.iter_mut())
        {
            let (b, gr, r) = (px[0] as i16, px[1] as i16, px[2] as i16);
            (*g, *bg, *rg) = (b + gr + r, b - gr, r - gr);
        }
        for (k, p) in planes.iter().enumerate() {
            let step = |x: usize| (p[x] - p[x - 1]).unsigned_abs() as u64;
            // The step from pixel x − 1 to x crosses a block boundary when x ≡ 0 (mod 8).
            let boundary: u64 = (8..width).step_by(8).map(step).sum();
            // All steps (x ≥ 1), or those at even x ≥ 2: pixel pairs (x − 1, x) from column 1.
            let all: u64 = if k == 0 {
                p.windows(2).map(|s| (s[1] - s[0]).unsigned_abs() as u32).sum::<u32>() as u64
            } else {
                p[1..]
                    .chunks_exact(2)
                    .map(|s| (s[1] - s[0]).unsigned_abs() as u32)
                    .sum::<u32>() as u64
            };
            across[k] += boundary;
            within[k] += all - boundary;
        }
    }
    // Steps x = 1 .. width − 1: (width − 1) / 8 across boundaries, (width − 1) / 2 at even x.
    let n_across = rows * ((width as u64 - 1) / 8);
    StepSums {
        across,
        within,
        n_across,
        n_within: rows * (width as u64 - 1) - n_across,
        n_within_even: rows * ((width as u64 - 1) / 2) - n_across,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 64 x 32 BGR frame whose pixel `(x, y)` is `f(x, y)`.
    fn frame(f: impl Fn(usize, usize) -> [u8; 3]) -> Vec<u8> {
        let mut out = Vec::with_capacity(64 * 32 * 3);
        for y in 0..32 {
            for x in 0..64 {
                out.extend(f(x, y));
            }
        }
        out
    }

    /// Noise the same everywhere, 100–112.
    fn noise(x: usize, y: usize) -> u8 {
        ((x * 7919 + y * 104_729) % 13) as u8 + 100
    }

    #[test]
    fn a_blocky_frame_is_told_from_a_smooth_or_noisy_one() {
        // Grey noise: about 1.
        let b = blockiness(&frame(|x, y| [noise(x, y); 3]), 64);
        assert!((0.7..1.3).contains(&b.luma), "{b:?}");
        // The same noise with each 8-pixel block shifted by its own offset: block-coded.
        let blocky = |x: usize, y: usize| [noise(x, y) + ((x / 8) % 3) as u8 * 9; 3];
        let b = blockiness(&frame(blocky), 64);
        assert!(b.luma > BLOCK_CODED && is_block_coded(&frame(blocky), 64), "{b:?}");
        // Too narrow, or flat: nothing to tell.
        let flat = Blockiness { luma: 1.0, chroma: 1.0 };
        assert_eq!(blockiness(&frame(|x, y| [noise(x, y); 3])[..3 * 8], 8), flat);
        assert_eq!(blockiness(&frame(|_, _| [128; 3]), 64), flat);
        // Grey constant inside each block, stepping at its boundaries only: infinitely blocky.
        let steps = frame(|x, _| [100 + (x / 8 % 2) as u8 * 10; 3]);
        assert_eq!(blockiness(&steps, 64).luma, f64::INFINITY);
        assert!(is_block_coded(&steps, 64));
    }

    /// Colour noise of one value per horizontal pixel pair (a YUYV frame's 4:2:2 colour), on
    /// grey noise: `B = n + c`, `R = n − c`, `c` 0–12 a pair, plus `offset(x)`.
    fn paired_colour(offset: impl Fn(usize) -> u8) -> Vec<u8> {
        frame(move |x, y| {
            let n = noise(x, y) + 20;
            let c = noise(x / 2 * 2 + 1, y + 7) - 100 + offset(x);
            [n + c, n, n - c]
        })
    }

    #[test]
    fn a_frame_whose_colour_comes_in_pixel_pairs_is_not_block_coded() {
        // Steps of colour between pairs only: against every step inside a block, the block
        // boundaries (which fall between pairs) would read about 2.
        let b = blockiness(&paired_colour(|_| 0), 64);
        assert!((0.7..CHROMA_BLOCK_CODED).contains(&b.chroma), "{b:?}");
        assert!(!is_block_coded(&paired_colour(|_| 0), 64));
    }

    #[test]
    fn colour_coded_in_blocks_marks_a_frame_whose_brightness_shows_no_grid() {
        // Each 16-pixel chroma block's colour shifted by its own offset, B up as much as R
        // down: the channel sum, and so the luma blockiness, unchanged.
        let blocky = paired_colour(|x| ((x / 16) % 3) as u8 * 12);
        let b = blockiness(&blocky, 64);
        assert_eq!(b.luma, blockiness(&paired_colour(|_| 0), 64).luma);
        assert!(b.luma < BLOCK_CODED && b.chroma > 1.5, "{b:?}");
        assert!(is_block_coded(&blocky, 64));
    }

    /// [`step_sums`] by their definition, pixel by pixel (the pipeline's form until the sums
    /// were vectorised): the reference they are checked against.
    fn walk_sums(bgr: &[u8], width: usize) -> StepSums {
        let (mut across, mut within) = ([0u64; 3], [0u64; 3]);
        let (mut n_across, mut n_within, mut n_within_even) = (0u64, 0u64, 0u64);
        let value = |px: &[u8]| {
            let (b, g, r) = (px[0] as i32, px[1] as i32, px[2] as i32);
            [b + g + r, b - g, r - g]
        };
        for row in bgr.chunks_exact(3 * width).step_by(ROW_STEP) {
            let mut prev = value(&row[..3]);
            for (x, px) in row.chunks_exact(3).enumerate().skip(1) {
                let now = value(px);
                let step = |k: usize| (now[k] - prev[k]).unsigned_abs() as u64;
                // The step from pixel x − 1 to x crosses a block boundary when x ≡ 0 (mod 8).
                if x % 8 == 0 {
                    for (k, a) in across.iter_mut().enumerate() {
                        *a += step(k);
                    }
                    n_across += 1;
                } else {
                    within[0] += step(0);
                    n_within += 1;
                    if x % 2 == 0 {
                        within[1] += step(1);
                        within[2] += step(2);
                        n_within_even += 1;
                    }
                }
                prev = now;
            }
        }
        StepSums {
            across,
            within,
            n_across,
            n_within,
            n_within_even,
        }
    }

    proptest::proptest! {
        /// The vectorised sums are the walk's, on random frames (widths not a multiple of 8 or
        /// of 2 among them; values over the whole byte range, so that every step size occurs).
        #[test]
        fn the_sums_are_the_walks(
            width in 16usize..90,
            height in 1usize..40,
            seed in proptest::prelude::any::<u64>(),
            levels in 1u32..=256,
        ) {
            let bgr: Vec<u8> = crate::image::random_bytes(width * height * 3, seed)
                .into_iter()
                .map(|b| (b as u32 % levels) as u8)
                .collect();
            proptest::prop_assert_eq!(step_sums(&bgr, width), walk_sums(&bgr, width));
        }
    }
}
