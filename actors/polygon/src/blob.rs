//! Choice of the object among the blobs of the coarse mask.
//!
//! Connected components (8-connected) of the mask are measured in table mm² through the
//! homography's local area scale. A blob smaller than `min_blob_mm2` is a speck and is never
//! the object. Of the others, **the largest blob whose centroid lies in the pick-up zone** (a
//! disc in table mm, `[polygon] pickup_centre_mm, pickup_radius_mm`) is the object; if none lies
//! in the zone, the one whose centroid is nearest to it. If the chosen blob touches the image
//! border the object is cut and the result is [`PolygonError::CutByBorder`] (never a partial
//! outline). A blob touching the border is not silently skipped in favour of a smaller one.
//!
//! The components are found by runs (`components`): each row's runs of set pixels, joined to
//! the runs of the row above that they touch (8-connected) by union–find. The coarse mask is
//! mostly table, passed over 16 bytes at a time (`image::runs_of_set`); OpenCV's
//! `connectedComponentsWithStats`, which labels every pixel, cost 2.8 M instructions a frame.

use crate::{Homography, PolygonError};
use shared::PolygonSection;

/// One connected component.
#[derive(Debug, Clone, PartialEq)]
pub struct Blob {
    /// Index of the component, in the raster order of its first pixel.
    pub label: usize,
    /// Area in pixels.
    pub area_px: i32,
    /// Approximate area on the table, mm².
    pub area_mm2: f64,
    /// Centroid on the table, mm.
    pub centroid_mm: [f64; 2],
    /// Bounding box `[x, y, w, h]`, pixels.
    pub bbox: [i32; 4],
    /// Which image edge it touches, if any.
    pub touches: Option<&'static str>,
}

/// The chosen blob as a 0/255 mask, and all non-speck candidates.
pub fn choose(
    mask: &[u8],
    width: usize,
    height: usize,
    h: &Homography,
    cfg: &PolygonSection,
) -> Result<(Vec<u8>, Blob, Vec<Blob>), PolygonError> {
    if mask.len() != width * height {
        return Err(PolygonError::BadImage(format!(
            "a mask of {} bytes is not {width}x{height}",
            mask.len()
        )));
    }
    let comps = components(mask, width, height);
    let mut blobs = Vec::new();
    let mut largest = 0.0f64;
    for (l, c) in comps.iter().enumerate() {
        let a = c.area as f64;
        let (cu, cv_) = (c.sum_u as f64 / a, c.sum_v as f64 / a);
        let area_mm2 = a * h.mm2_per_px(cu, cv_);
        largest = largest.max(area_mm2);
        if area_mm2 < cfg.min_blob_mm2 {
            continue;
        }
        let [x0, y0, x1, y1] = c.bounds;
        let touches = if x0 == 0 {
            Some("left")
        } else if y0 == 0 {
            Some("top")
        } else if x1 + 1 >= width {
            Some("right")
        } else if y1 + 1 >= height {
            Some("bottom")
        } else {
            None
        };
        blobs.push(Blob {
            label: l,
            area_px: c.area as i32,
            area_mm2,
            centroid_mm: h.apply(cu, cv_),
            bbox: [x0 as i32, y0 as i32, (x1 - x0 + 1) as i32, (y1 - y0 + 1) as i32],
            touches,
        });
    }
    let dist = |b: &Blob| {
        let (dx, dy) = (
            b.centroid_mm[0] - cfg.pickup_centre_mm[0],
            b.centroid_mm[1] - cfg.pickup_centre_mm[1],
        );
        (dx * dx + dy * dy).sqrt()
    };
    let in_zone = blobs
        .iter()
        .filter(|b| dist(b) <= cfg.pickup_radius_mm)
        .max_by(|a, b| a.area_mm2.total_cmp(&b.area_mm2));
    let chosen = in_zone
        .or_else(|| blobs.iter().min_by(|a, b| dist(a).total_cmp(&dist(b))))
        .cloned()
        .ok_or(PolygonError::EmptyTable {
            min_blob_mm2: cfg.min_blob_mm2,
            largest_mm2: largest,
        })?;
    if let Some(side) = chosen.touches {
        return Err(PolygonError::CutByBorder {
            area_mm2: chosen.area_mm2,
            side,
        });
    }
    let mut out = vec![0u8; width * height];
    for &(v, ref run) in &comps[chosen.label].runs {
        out[v * width + run.start..v * width + run.end].fill(255);
    }
    Ok((out, chosen, blobs))
}

/// One 8-connected component of a mask: its runs and their statistics.
#[derive(Debug, Clone, PartialEq)]
struct Component {
    /// Its runs of set pixels, `(row, columns)`, in raster order.
    runs: Vec<(usize, std::ops::Range<usize>)>,
    /// Pixels.
    area: u64,
    /// Sums of the pixels' columns and rows (the centroid times the area; exact).
    sum_u: u64,
    sum_v: u64,
    /// Least and greatest column and row, `[x0, y0, x1, y1]`.
    bounds: [usize; 4],
}

/// The 8-connected components of the non-zero pixels of the `w x h` mask, in the raster order
/// of their first pixel: each row's runs joined by union–find to the runs of the row above that
/// touch them (columns `a..b` and `c..d` touch when `c ≤ b` and `a ≤ d`: a shared column or a
/// diagonal step).
fn components(mask: &[u8], w: usize, h: usize) -> Vec<Component> {
    let runs = crate::image::Runs::of(mask, w, h);
    let mut parent: Vec<usize> = (0..runs.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for v in 1..h {
        let above = runs.indices(v - 1);
        let mut k = above.start;
        for i in runs.indices(v) {
            let r = runs.span(i);
            // Runs of the row above wholly left of this one touch no later run either.
            while k < above.end && runs.span(k).end < r.start {
                k += 1;
            }
            let mut j = k;
            while j < above.end && runs.span(j).start <= r.end {
                let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                // The earlier run's root stays: a component's root is its first run.
                parent[a.max(b)] = a.min(b);
                j += 1;
            }
        }
    }
    let mut index = vec![usize::MAX; runs.len()];
    let mut comps: Vec<Component> = Vec::new();
    for (v, i) in (0..h).flat_map(|v| runs.indices(v).map(move |i| (v, i))) {
        let r = root(&mut parent, i);
        if index[r] == usize::MAX {
            index[r] = comps.len();
            comps.push(Component {
                runs: Vec::new(),
                area: 0,
                sum_u: 0,
                sum_v: 0,
                bounds: [usize::MAX, usize::MAX, 0, 0],
            });
        }
        let c = &mut comps[index[r]];
        let cols = runs.span(i);
        let n = cols.len() as u64;
        c.area += n;
        c.sum_u += (cols.start + cols.end - 1) as u64 * n / 2;
        c.sum_v += v as u64 * n;
        c.bounds = [
            c.bounds[0].min(cols.start),
            c.bounds[1].min(v),
            c.bounds[2].max(cols.end - 1),
            c.bounds[3].max(v),
        ];
        c.runs.push((v, cols));
    }
    comps
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::Mat;
    use opencv::imgproc;
    use opencv::prelude::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(96))]

        /// The components are OpenCV's (8-connected): the same pixels, areas, bounding boxes and
        /// centroids, on random masks of specks, diagonal chains and blobs.
        #[test]
        fn the_components_are_opencvs(
            (w, h) in (1usize..48, 1usize..40),
            density in 0.05f64..0.8,
            seed in any::<u64>(),
        ) {
            let mask = crate::image::speckled_mask(w, h, density, seed);
            let comps = components(&mask, w, h);
            let m = crate::image::mask_to_mat(&mask, w, h).unwrap();
            let (mut labels, mut stats, mut centroids) = (Mat::default(), Mat::default(), Mat::default());
            let n = imgproc::connected_components_with_stats(&m, &mut labels, &mut stats, &mut centroids, 8, opencv::core::CV_32S)
                .unwrap() as usize;
            prop_assert_eq!(comps.len(), n - 1);
            let lab = labels.data_typed::<i32>().unwrap();
            for c in &comps {
                // The OpenCV label of the component's first pixel: all of its pixels, and only
                // they, carry it.
                let (v0, ref r0) = c.runs[0];
                let l = lab[v0 * w + r0.start];
                let mut ours = vec![false; w * h];
                for &(v, ref r) in &c.runs {
                    ours[v * w + r.start..v * w + r.end].fill(true);
                }
                for i in 0..w * h {
                    prop_assert_eq!(ours[i], lab[i] == l, "pixel {}", i);
                }
                let s = |k: i32| *stats.at_2d::<i32>(l, k).unwrap() as usize;
                prop_assert_eq!(c.area as usize, s(imgproc::CC_STAT_AREA));
                prop_assert_eq!(
                    c.bounds,
                    [s(imgproc::CC_STAT_LEFT), s(imgproc::CC_STAT_TOP),
                     s(imgproc::CC_STAT_LEFT) + s(imgproc::CC_STAT_WIDTH) - 1,
                     s(imgproc::CC_STAT_TOP) + s(imgproc::CC_STAT_HEIGHT) - 1]
                );
                let a = c.area as f64;
                prop_assert_eq!(c.sum_u as f64 / a, *centroids.at_2d::<f64>(l, 0).unwrap());
                prop_assert_eq!(c.sum_v as f64 / a, *centroids.at_2d::<f64>(l, 1).unwrap());
            }
        }
    }
}
