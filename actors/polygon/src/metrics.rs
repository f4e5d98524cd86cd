//! Accuracy of an outline against ground truth: intersection over union of the two areas
//! (exact polygon boolean operations by the `i_overlay` crate, not rasterised), and the
//! symmetric Hausdorff distance between the two boundaries.

use i_overlay::core::fill_rule::FillRule;
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::float::single::SingleFloatOverlay;

/// Smallest intersection over union an outline must reach (issue 4's accuracy target).
pub const MIN_IOU: f64 = 0.95;

/// Largest symmetric Hausdorff distance an outline may have, mm (issue 4's accuracy target).
pub const MAX_HAUSDORFF_MM: f64 = 3.0;

/// Net area of an `i_overlay` result (outer rings counter-clockwise, holes clockwise).
fn shapes_area(shapes: &[Vec<Vec<[f64; 2]>>]) -> f64 {
    shapes
        .iter()
        .flat_map(|s| s.iter())
        .map(|c| crate::geometry::signed_area(c))
        .sum::<f64>()
        .abs()
}

/// `|A ∩ B| / |A ∪ B|` of two simple rings (any orientation), by exact polygon overlay.
pub fn iou(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let (a, b) = (a.to_vec(), b.to_vec());
    let inter = shapes_area(&a.overlay(&b, OverlayRule::Intersect, FillRule::NonZero));
    let union = shapes_area(&a.overlay(&b, OverlayRule::Union, FillRule::NonZero));
    if union > 0.0 { inter / union } else { 0.0 }
}

/// Largest distance from a point of ring `a`'s boundary (sampled every `step`) to ring `b`'s boundary.
pub fn directed_hausdorff(a: &[[f64; 2]], b: &[[f64; 2]], step: f64) -> f64 {
    let (na, nb) = (a.len(), b.len());
    let mut worst = 0.0f64;
    for i in 0..na {
        let (p, q) = (a[i], a[(i + 1) % na]);
        let len = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
        let k = (len / step).ceil().max(1.0) as usize;
        for s in 0..k {
            let t = s as f64 / k as f64;
            let x = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])];
            let d = (0..nb)
                .map(|j| shared::point_segment_distance(x, b[j], b[(j + 1) % nb]))
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(d);
        }
    }
    worst
}

/// Symmetric Hausdorff distance between the boundaries of two rings, boundaries sampled every 0.1 unit.
pub fn hausdorff(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    directed_hausdorff(a, b, 0.1).max(directed_hausdorff(b, a, 0.1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn square(x: f64, y: f64, s: f64) -> Vec<[f64; 2]> {
        vec![[x, y], [x + s, y], [x + s, y + s], [x, y + s]]
    }

    #[test]
    fn known_overlaps() {
        assert!((iou(&square(0.0, 0.0, 10.0), &square(0.0, 0.0, 10.0)) - 1.0).abs() < 1e-12);
        // Shifted by half: intersection 50, union 150.
        assert!((iou(&square(0.0, 0.0, 10.0), &square(5.0, 0.0, 10.0)) - 1.0 / 3.0).abs() < 1e-9);
        assert_eq!(iou(&square(0.0, 0.0, 1.0), &square(5.0, 5.0, 1.0)), 0.0);
        assert!((hausdorff(&square(0.0, 0.0, 10.0), &square(0.0, 0.0, 12.0)) - 2.0 * 2f64.sqrt()).abs() < 0.01);
    }

    proptest! {
        #[test]
        fn iou_of_nested_squares_is_area_ratio(s in 1.0f64..50.0, k in 0.1f64..1.0, x in -100.0f64..100.0) {
            let outer = square(x, 0.0, s);
            let inner = square(x + 0.5 * s * (1.0 - k), 0.5 * s * (1.0 - k), k * s);
            let got = iou(&outer, &inner);
            prop_assert!((got - k * k).abs() < 1e-6, "{} vs {}", got, k * k);
            let mut rev = inner.clone();
            rev.reverse();
            prop_assert!((iou(&rev, &outer) - got).abs() < 1e-6);
        }
    }
}
