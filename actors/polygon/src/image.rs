//! Plain-data views of 8-bit images, and their conversion from and to OpenCV `Mat`.

use crate::PolygonError;
use crate::error::cv;
use opencv::boxed_ref::BoxedRef;
use opencv::core::{Mat, Point, Rect, Size, ToInputArray, Vec3b, Vector};
use opencv::imgproc;
use opencv::prelude::*;

/// An 8-bit BGR image, row-major, 3 bytes per pixel (OpenCV's order).
#[derive(Debug, Clone, PartialEq)]
pub struct Bgr {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// `width * height * 3` bytes, B G R.
    pub data: Vec<u8>,
}

impl Bgr {
    /// Copy an OpenCV image (grey, BGR or BGRA, 8-bit) into a [`Bgr`].
    pub fn from_mat(m: &Mat) -> Result<Self, PolygonError> {
        if m.empty() {
            return Err(PolygonError::BadImage("empty image".into()));
        }
        if m.depth() != opencv::core::CV_8U {
            return Err(PolygonError::BadImage(format!("depth {} is not 8-bit", m.depth())));
        }
        let mut bgr = Mat::default();
        match m.channels() {
            3 => bgr = m.try_clone().map_err(cv("copy"))?,
            1 => imgproc::cvt_color_def(m, &mut bgr, imgproc::COLOR_GRAY2BGR).map_err(cv("grey to BGR"))?,
            4 => imgproc::cvt_color_def(m, &mut bgr, imgproc::COLOR_BGRA2BGR).map_err(cv("BGRA to BGR"))?,
            c => return Err(PolygonError::BadImage(format!("{c} channels (need 1, 3 or 4)"))),
        }
        let bgr = if bgr.is_continuous() {
            bgr
        } else {
            bgr.try_clone().map_err(cv("copy"))?
        };
        Ok(Self {
            width: bgr.cols() as usize,
            height: bgr.rows() as usize,
            data: bgr.data_bytes().map_err(cv("pixels"))?.to_vec(),
        })
    }

    /// As an OpenCV `Mat` (a copy).
    pub fn to_mat(&self) -> Result<Mat, PolygonError> {
        self.as_mat()?.try_clone().map_err(cv("to Mat"))
    }

    /// As an OpenCV `Mat` borrowing the pixels (no copy).
    pub fn as_mat(&self) -> Result<BoxedRef<'_, Mat>, PolygonError> {
        Mat::new_rows_cols_with_bytes::<Vec3b>(self.height as i32, self.width as i32, &self.data).map_err(cv("to Mat"))
    }
}

/// The image reduced by 2 in each direction: each pixel the mean of a 2x2 block (OpenCV
/// `INTER_AREA`) of the top-left `2⌊w/2⌋ x 2⌊h/2⌋` part (an odd last row or column is dropped).
/// Pixel `(u, v)` of the result is centred on `(2u + 0.5, 2v + 0.5)` of the original.
pub(crate) fn half(m: &impl MatTraitConst) -> Result<Mat, PolygonError> {
    let (w, h) = (m.cols() / 2, m.rows() / 2);
    if w == 0 || h == 0 {
        return Err(PolygonError::BadImage(format!(
            "{}x{} is too small",
            m.cols(),
            m.rows()
        )));
    }
    let part = Mat::roi(m, Rect::new(0, 0, 2 * w, 2 * h)).map_err(cv("half"))?;
    let mut out = Mat::default();
    imgproc::resize(&part, &mut out, Size::new(w, h), 0.0, 0.0, imgproc::INTER_AREA).map_err(cv("half"))?;
    Ok(out)
}

/// The largest external contour of a binary image, every pixel of it (no chain
/// approximation), or `Degenerate` with `what` when the image has none.
pub(crate) fn largest_contour(bin: &impl ToInputArray, what: &str) -> Result<Vector<Point>, PolygonError> {
    let mut contours: Vector<Vector<Point>> = Vector::new();
    imgproc::find_contours(
        bin,
        &mut contours,
        imgproc::RETR_EXTERNAL,
        imgproc::CHAIN_APPROX_NONE,
        Point::new(0, 0),
    )
    .map_err(cv("contours"))?;
    let mut best: Option<(f64, Vector<Point>)> = None;
    for c in contours {
        let a = imgproc::contour_area(&c, false).map_err(cv("contour area"))?;
        if best.as_ref().is_none_or(|(b, _)| a > *b) {
            best = Some((a, c));
        }
    }
    best.map(|(_, c)| c)
        .ok_or_else(|| PolygonError::Degenerate(format!("{what} has no contour")))
}

/// The `width x height` mask (one byte a pixel, row-major) as a one-channel 8-bit `Mat` that
/// borrows its bytes (no copy: OpenCV reads them in place).
pub(crate) fn mask_to_mat(mask: &[u8], width: usize, height: usize) -> Result<BoxedRef<'_, Mat>, PolygonError> {
    if mask.len() != width * height {
        return Err(PolygonError::BadImage(format!(
            "a mask of {} bytes is not {width}x{height}",
            mask.len()
        )));
    }
    Mat::new_rows_cols_with_data(height as i32, width as i32, mask).map_err(cv("mask"))
}

/// The bytes of a continuous one-channel 8-bit `Mat`.
pub(crate) fn mat_bytes(m: &Mat) -> Result<Vec<u8>, PolygonError> {
    Ok(m.data_bytes().map_err(cv("mask bytes"))?.to_vec())
}

/// The box `(x0, y0, width, height)` around the non-zero pixels of the `w x h` mask, grown by
/// `margin` on every side and clipped to the image; `None` when the mask is all zero.
///
/// The rows holding set pixels, and their columns OR-ed into one row: branch-free folds, which
/// the compiler vectorises (a per-row search for the first and last set pixel cost 5.3 M
/// instructions a frame over the five grey-part rules' windows, this 1.4 M).
pub(crate) fn bounding_box(mask: &[u8], w: usize, h: usize, margin: usize) -> Option<(usize, usize, usize, usize)> {
    let (mut y0, mut y1) = (h, 0);
    let mut cols = vec![0u8; w];
    for (v, row) in mask.chunks_exact(w).enumerate() {
        if row.iter().fold(0u8, |a, &b| a | b) != 0 {
            (y0, y1) = (y0.min(v), v);
            for (c, &b) in cols.iter_mut().zip(row) {
                *c |= b;
            }
        }
    }
    let (x0, x1) = (cols.iter().position(|&c| c != 0)?, cols.iter().rposition(|&c| c != 0)?);
    let (x0, y0) = (x0.saturating_sub(margin), y0.saturating_sub(margin));
    let (x1, y1) = ((x1 + margin).min(w - 1), (y1 + margin).min(h - 1));
    Some((x0, y0, x1 - x0 + 1, y1 - y0 + 1))
}

/// The pixels of the box `(x0, y0, width, height)` of a row-major image `w` pixels wide with
/// `channels` values a pixel, row-major.
pub(crate) fn crop<T: Copy>(
    data: &[T],
    w: usize,
    channels: usize,
    (x0, y0, rw, rh): (usize, usize, usize, usize),
) -> Vec<T> {
    let mut out = Vec::with_capacity(rw * rh * channels);
    for row in data.chunks_exact(w * channels).skip(y0).take(rh) {
        out.extend_from_slice(&row[x0 * channels..(x0 + rw) * channels]);
    }
    out
}

/// The `w x h` mask enlarged `scale` times in each direction: each pixel a `scale x scale`
/// block of its value.
pub(crate) fn enlarge(mask: &[u8], w: usize, h: usize, scale: usize) -> Vec<u8> {
    let wide = w * scale;
    let mut out = vec![0u8; wide * h * scale];
    for (row, block) in mask.chunks_exact(w).zip(out.chunks_exact_mut(wide * scale)) {
        let (first, rest) = block.split_at_mut(wide);
        if scale == 2 {
            // The pipeline's scale, as pairs: `fill` calls memset for each block.
            for (d, &b) in first.chunks_exact_mut(2).zip(row) {
                d.copy_from_slice(&[b, b]);
            }
        } else {
            for (d, &b) in first.chunks_exact_mut(scale).zip(row) {
                d.fill(b);
            }
        }
        for copy in rest.chunks_exact_mut(wide) {
            copy.copy_from_slice(first);
        }
    }
    out
}

/// The 3x3 Gaussian blur of the window `(x0, y0, rw, rh)` of the 8-bit BGR image `img`
/// (`w x h`, row-major), into `out` (`rw x rh x 3`, whatever it held).
///
/// The kernel is `[1 2 1]ᵀ [1 2 1] / 16`: each value is `Σ kᵢ kⱼ p / 16`, the sum over the
/// pixel's 3x3 neighbourhood in the *whole* image (the pixels around the window are read where
/// there are any), the image's edge pixels repeated beyond it, exact halves rounded to even.
/// A column pass then a row pass, in `u16` (at most `16 · 255`), which the compiler vectorises.
///
/// That is OpenCV 4.6's `GaussianBlur(3x3, σ 0, BORDER_REPLICATE)` of the region of interest
/// but for a few halves: its generic separable filter's vector steps round them to even, the
/// scalar steps for the last values of a row (at most three, measured) round them up, and on a
/// whole image its fixed-point path rounds every half up. A proptest checks these statements.
/// The refinement's window ends 12 pixels beyond the blob, where no edge test reads, so its
/// outlines are OpenCV's to the byte; on the plate's window this takes 0.07 ms, OpenCV 0.25 ms.
#[cfg_attr(not(feature = "baseline-only"), multiversion::multiversion(targets("x86_64+avx2")))]
pub(crate) fn gaussian3_window(
    img: &[u8],
    w: usize,
    h: usize,
    (x0, y0, rw, rh): (usize, usize, usize, usize),
    out: &mut Vec<u8>,
) {
    assert!(
        x0 + rw <= w && y0 + rh <= h && img.len() == w * h * 3,
        "window {rw}x{rh} at ({x0}, {y0}) outside the {w}x{h} image"
    );
    out.clear();
    out.resize(rw * rh * 3, 0);
    if rw == 0 {
        return;
    }
    // The column sums of image columns `left ..= right` (the window's and one more on each side
    // where the image has it), three values a pixel, from index 3 on; one pixel of padding on
    // each side repeats the edge column's sums (the image's edge pixel, repeated).
    let (left, right) = (x0.saturating_sub(1), (x0 + rw).min(w - 1));
    let n = 3 * (right - left + 1);
    let mut cols = vec![0u16; n + 6];
    // Window column u's sums at `base + 3u`, its neighbours' 3 before and after.
    let base = 3 + 3 * (x0 - left);
    for v in 0..rh {
        let y = y0 + v;
        let row = |y: usize| &img[(y * w + left) * 3..][..n];
        let (a, b, c) = (row(y.saturating_sub(1)), row(y), row((y + 1).min(h - 1)));
        for (((s, &a), &b), &c) in cols[3..3 + n].iter_mut().zip(a).zip(b).zip(c) {
            *s = a as u16 + 2 * b as u16 + c as u16;
        }
        cols.copy_within(3..6, 0);
        cols.copy_within(n..n + 3, n + 3);
        let m = 3 * rw;
        let (l, c, r) = (&cols[base - 3..][..m], &cols[base..][..m], &cols[base + 3..][..m]);
        for (((o, &l), &c), &r) in out[v * m..][..m].iter_mut().zip(l).zip(c).zip(r) {
            let s = l + 2 * c + r;
            let q = s >> 4;
            // Up past a half, and at a half to the even neighbour.
            *o = (q + u16::from((s & 15) + (q & 1) > 8)) as u8;
        }
    }
}

/// The runs of non-zero bytes of every row of a mask ([`runs_of_set`]), for masks whose runs
/// are walked more than once.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Runs {
    /// All runs, row after row.
    spans: Vec<std::ops::Range<usize>>,
    /// Row `v`'s runs are `spans[starts[v]..starts[v + 1]]`.
    starts: Vec<usize>,
}

impl Runs {
    /// The runs of the `w x h` mask.
    pub(crate) fn of(mask: &[u8], w: usize, h: usize) -> Self {
        let mut runs = Self {
            spans: Vec::new(),
            starts: Vec::with_capacity(h + 1),
        };
        let mut row = Vec::new();
        runs.starts.push(0);
        for v in 0..h {
            runs_of_set(&mask[v * w..(v + 1) * w], &mut row);
            runs.spans.extend_from_slice(&row);
            runs.starts.push(runs.spans.len());
        }
        runs
    }

    /// How many rows the mask has.
    pub(crate) fn rows(&self) -> usize {
        self.starts.len() - 1
    }

    /// The runs of row `v`, in order.
    pub(crate) fn row(&self, v: usize) -> &[std::ops::Range<usize>] {
        &self.spans[self.indices(v)]
    }

    /// The numbers of row `v`'s runs among all runs, counted in raster order.
    pub(crate) fn indices(&self, v: usize) -> std::ops::Range<usize> {
        self.starts[v]..self.starts[v + 1]
    }

    /// Run number `i` (raster order), its columns.
    pub(crate) fn span(&self, i: usize) -> std::ops::Range<usize> {
        self.spans[i].clone()
    }

    /// How many runs the mask has.
    pub(crate) fn len(&self) -> usize {
        self.spans.len()
    }

    /// How many set pixels the runs cover.
    pub(crate) fn pixel_count(&self) -> usize {
        self.spans.iter().map(|r| r.len()).sum()
    }
}

/// The runs of non-zero bytes of `row`, in order, into `out` (cleared first).
///
/// Long stretches of one kind are passed over [`RUN_BLOCK`] bytes at a time (a block is all
/// zero when its bytes OR to zero, all set when their minimum is not zero: folds the compiler
/// vectorises), the block where a run starts or ends byte by byte. (Byte by byte throughout, the
/// search was a third of the chamfer distance's time: the blob's inside is long runs of zeros.)
pub(crate) fn runs_of_set(row: &[u8], out: &mut Vec<std::ops::Range<usize>>) {
    out.clear();
    let mut u = 0;
    loop {
        let a = first_from(row, u, true);
        if a == row.len() {
            return;
        }
        u = first_from(row, a, false);
        out.push(a..u);
    }
}

/// Bytes [`runs_of_set`] passes over at a time.
const RUN_BLOCK: usize = 16;

/// The first index from `u` on whose byte is set (`set`) or zero (`!set`); `row.len()` if none.
#[inline(always)]
fn first_from(row: &[u8], mut u: usize, set: bool) -> usize {
    while let Some(block) = row.get(u..u + RUN_BLOCK) {
        let uniform = if set {
            block.iter().fold(0u8, |a, &b| a | b) == 0
        } else {
            block.iter().fold(255u8, |a, &b| a.min(b)) != 0
        };
        if !uniform {
            break;
        }
        u += RUN_BLOCK;
    }
    row[u..]
        .iter()
        .position(|&b| (b != 0) == set)
        .map_or(row.len(), |k| u + k)
}

/// Test data: the xorshift stream seeded by `seed` (Marsaglia's 13, 7, 17 shifts).
#[cfg(test)]
pub(crate) fn xorshift(seed: u64) -> impl FnMut() -> u64 {
    let mut x = seed | 1;
    move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    }
}

/// Test data: `n` bytes of the [`xorshift`] stream seeded by `seed`.
#[cfg(test)]
pub(crate) fn random_bytes(n: usize, seed: u64) -> Vec<u8> {
    let mut next = xorshift(seed);
    (0..n).map(|_| (next() >> 24) as u8).collect()
}

/// Test data: a `w x h` 0/255 mask whose pixels are set with probability `density`, from the
/// [`xorshift`] stream seeded by `seed`.
#[cfg(test)]
pub(crate) fn speckled_mask(w: usize, h: usize, density: f64, seed: u64) -> Vec<u8> {
    let mut next = xorshift(seed);
    (0..w * h)
        .map(|_| {
            if ((next() >> 11) as f64 / (1u64 << 53) as f64) < density {
                255
            } else {
                0
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bounding_box_is_grown_clipped_and_cropped() {
        let (w, h) = (10, 8);
        let mut m = vec![0u8; w * h];
        assert_eq!(bounding_box(&m, w, h, 2), None);
        (m[2 * w + 3], m[5 * w + 8]) = (255, 1);
        assert_eq!(bounding_box(&m, w, h, 0), Some((3, 2, 6, 4)));
        // Grown by 2: clipped at the right edge (column 9), not at the others.
        let rect = bounding_box(&m, w, h, 2).unwrap();
        assert_eq!(rect, (1, 0, 9, 8));
        let c = crop(&m, w, 1, (3, 2, 6, 4));
        assert_eq!((c.len(), c[0], c[3 * 6 + 5]), (24, 255, 1));
        let rgb: Vec<u16> = (0..(w * h * 3) as u16).collect();
        assert_eq!(crop(&rgb, w, 3, (1, 1, 2, 1)), [33, 34, 35, 36, 37, 38]);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(500))]

        /// The window's blur is the 3x3 sum of its definition at every pixel, halves rounded to
        /// even, on random images and windows (at the image's edges and corners, one pixel wide
        /// or high, and the whole image); and OpenCV's `GaussianBlur` of the same region of
        /// interest differs from it only where OpenCV rounds a half up: everywhere on the whole
        /// image, and in the last three values of a row of a region of interest.
        #[test]
        fn the_window_blur_is_its_definition_and_opencvs(
            w in 1usize..40,
            h in 1usize..30,
            corner in (0.0f64..1.0, 0.0f64..1.0),
            size in (0.0f64..=1.0, 0.0f64..=1.0),
            seed in proptest::prelude::any::<u64>(),
        ) {
            let img = random_bytes(w * h * 3, seed);
            let x0 = ((corner.0 * w as f64) as usize).min(w - 1);
            let y0 = ((corner.1 * h as f64) as usize).min(h - 1);
            let rw = 1 + ((size.0 * (w - x0 - 1) as f64).round() as usize);
            let rh = 1 + ((size.1 * (h - y0 - 1) as f64).round() as usize);
            let mut ours = vec![7u8; 5];
            gaussian3_window(&img, w, h, (x0, y0, rw, rh), &mut ours);
            let full = Mat::new_rows_cols_with_bytes::<Vec3b>(h as i32, w as i32, &img).unwrap();
            let roi = Mat::roi(&full, Rect::new(x0 as i32, y0 as i32, rw as i32, rh as i32)).unwrap();
            let mut theirs = Mat::default();
            imgproc::gaussian_blur(&roi, &mut theirs, Size::new(3, 3), 0.0, 0.0, opencv::core::BORDER_REPLICATE)
                .unwrap();
            let theirs = theirs.data_bytes().unwrap();
            proptest::prop_assert_eq!(ours.len(), rw * rh * 3);
            let at = |x: usize, y: usize, c: usize| img[(y * w + x) * 3 + c] as u32;
            for v in 0..rh {
                for u in 0..rw {
                    for c in 0..3 {
                        let (x, y) = (x0 + u, y0 + v);
                        let mut sum = 0;
                        for (dy, ky) in [(-1isize, 1u32), (0, 2), (1, 1)] {
                            for (dx, kx) in [(-1isize, 1u32), (0, 2), (1, 1)] {
                                let xx = (x as isize + dx).clamp(0, w as isize - 1) as usize;
                                let yy = (y as isize + dy).clamp(0, h as isize - 1) as usize;
                                sum += kx * ky * at(xx, yy, c);
                            }
                        }
                        let k = (v * rw + u) * 3 + c;
                        let q = sum / 16;
                        let even = if sum % 16 == 8 { q + q % 2 } else { (sum + 8) / 16 };
                        proptest::prop_assert_eq!(ours[k] as u32, even, "({}, {}) channel {}", u, v, c);
                        if (rw, rh) == (w, h) {
                            proptest::prop_assert_eq!(theirs[k] as u32, (sum + 8) / 16, "OpenCV on the whole image");
                        } else {
                            // OpenCV's scalar tail: the last values of a row that its vector
                            // steps leave, halves rounded up there.
                            let tail = 3 * u + c + 3 >= 3 * rw;
                            let up = tail && sum % 16 == 8 && theirs[k] == ours[k] + 1;
                            proptest::prop_assert!(ours[k] == theirs[k] || up, "OpenCV {} at ({}, {}) channel {}", theirs[k], u, v, c);
                        }
                    }
                }
            }
        }
    }

    proptest::proptest! {
        /// The runs are those of a byte-by-byte walk, on rows of stretches of zero and of set
        /// bytes (any non-zero value) of random lengths, long ones included.
        #[test]
        fn runs_are_the_stretches_of_set_bytes(
            stretches in proptest::collection::vec((0usize..40, 1u8..=255), 0..12),
            lead in 0usize..40,
        ) {
            let mut row = vec![0u8; lead];
            for (k, &(len, b)) in stretches.iter().enumerate() {
                row.extend(std::iter::repeat_n(if k % 2 == 0 { b } else { 0 }, len));
            }
            let mut want = Vec::new();
            let mut start = None;
            for (u, &b) in row.iter().chain([&0]).enumerate() {
                match (b != 0, start) {
                    (true, None) => start = Some(u),
                    (false, Some(a)) => {
                        want.push(a..u);
                        start = None;
                    }
                    _ => {}
                }
            }
            // A stale run in the output, which the call clears.
            let mut got = Vec::new();
            got.push(3..4);
            runs_of_set(&row, &mut got);
            proptest::prop_assert_eq!(got, want);
        }
    }
}
