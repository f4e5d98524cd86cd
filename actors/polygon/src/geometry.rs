//! Small polygon helpers in table millimetres: area, orientation, normals, repair of a
//! self-crossing ring, Douglas–Peucker. (Whether a ring is a valid outline is the cell's one
//! rule, [`shared::Outline::new`].)

use crate::PolygonError;
use crate::error::cv;
use opencv::core::{Point2f, Vector};
use opencv::imgproc;

/// The cell's one signed area (shoelace, counter-clockwise positive): [`shared::signed_area`].
pub use shared::signed_area;

/// The ring, counter-clockwise.
pub fn to_ccw(mut p: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    if signed_area(&p) < 0.0 {
        p.reverse();
    }
    p
}

/// The outward unit normal at each point of a closed ring of dense points (pixel contours, about
/// a pixel apart; either orientation): perpendicular to the chord between its second neighbours
/// on either side, `(t_y, −t_x)` for a counter-clockwise ring; `None` where they coincide.
pub fn outward_normals(ring: &[[f64; 2]]) -> Vec<Option<[f64; 2]>> {
    let n = ring.len();
    let sign = if signed_area(ring) >= 0.0 { 1.0 } else { -1.0 };
    (0..n)
        .map(|i| {
            let (a, b) = (ring[(i + n - 2) % n], ring[(i + 2) % n]);
            let (tx, ty) = (b[0] - a[0], b[1] - a[1]);
            let len = (tx * tx + ty * ty).sqrt();
            (len >= 1e-9).then(|| [sign * ty / len, -sign * tx / len])
        })
        .collect()
}

/// The largest part of a ring that crosses itself: the ring resolved by the non-zero fill rule
/// (exact overlay by `i_overlay`: every crossing becomes a vertex, loops wound the other way
/// drop out) and, of the outer rings that result, the one of largest area, counter-clockwise.
/// A contour moved to sub-pixel edges can cross itself where the object narrows to a pixel or
/// two (two points of a one-pixel neck moved past each other); this keeps the body and drops
/// the pinched-off crumb. `None` when nothing of positive area is left.
pub fn largest_simple_part(p: &[[f64; 2]]) -> Option<Vec<[f64; 2]>> {
    use i_overlay::core::fill_rule::FillRule;
    use i_overlay::float::simplify::SimplifyShape;
    let shapes = p.to_vec().simplify_shape(FillRule::NonZero);
    shapes
        .into_iter()
        .filter_map(|shape| shape.into_iter().next())
        .map(|outer| (signed_area(&outer).abs(), outer))
        .filter(|(a, _)| *a > 0.0)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, outer)| to_ccw(outer))
}

/// Douglas–Peucker simplification of a closed ring with tolerance `eps` (same units as `p`),
/// by OpenCV's `approxPolyDP`.
pub fn douglas_peucker(p: &[[f64; 2]], eps: f64) -> Result<Vec<[f64; 2]>, PolygonError> {
    // Work relative to the first point so f32 keeps sub-micrometre precision.
    let o = p.first().copied().unwrap_or([0.0, 0.0]);
    let curve: Vector<Point2f> = p
        .iter()
        .map(|q| Point2f::new((q[0] - o[0]) as f32, (q[1] - o[1]) as f32))
        .collect();
    let mut out: Vector<Point2f> = Vector::new();
    imgproc::approx_poly_dp(&curve, &mut out, eps, true).map_err(cv("Douglas-Peucker"))?;
    Ok(out.iter().map(|q| [q.x as f64 + o[0], q.y as f64 + o[1]]).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outward_normals_point_out_whatever_the_orientation() {
        let square: Vec<[f64; 2]> = (0..40)
            .map(|k| match k / 10 {
                0 => [k as f64, 0.0],
                1 => [10.0, (k - 10) as f64],
                2 => [(30 - k) as f64, 10.0],
                _ => [0.0, (40 - k) as f64],
            })
            .collect();
        for ring in [square.clone(), square.iter().rev().copied().collect()] {
            let normals = outward_normals(&ring);
            // The middle of each side: its normal points away from the centre (5, 5).
            for (p, n) in ring.iter().zip(&normals).filter(|(p, _)| p[0] == 5.0 || p[1] == 5.0) {
                let n = n.expect("distinct neighbours");
                assert!((p[0] - 5.0) * n[0] + (p[1] - 5.0) * n[1] > 4.9, "{p:?}: {n:?}");
            }
        }
        assert_eq!(outward_normals(&[[1.0, 1.0]; 5]), vec![None; 5]);
    }

    #[test]
    fn square_area_orientation() {
        let sq = vec![[0.0, 0.0], [0.0, 10.0], [10.0, 10.0], [10.0, 0.0]];
        assert_eq!(signed_area(&sq), -100.0);
        let ccw = to_ccw(sq);
        assert_eq!(signed_area(&ccw), 100.0);
    }

    #[test]
    fn a_self_crossing_ring_keeps_its_largest_simple_part() {
        // A 10 x 10 square with a thin loop out of its right side that crosses itself: the
        // loop's two edges swap over before its tip (a 1 mm crumb beyond the crossing).
        let ring = vec![
            [0.0, 0.0],
            [10.0, 0.0],
            [10.0, 4.0],
            [12.0, 6.0],
            [13.0, 6.0],
            [13.0, 4.0],
            [12.0, 4.0],
            [10.0, 6.0],
            [10.0, 10.0],
            [0.0, 10.0],
        ];
        assert!(shared::Outline::new(ring.clone()).is_err());
        let part = largest_simple_part(&ring).unwrap();
        assert!(shared::Outline::new(part.clone()).is_ok(), "{part:?}");
        assert!(signed_area(&part) > 0.0);
        // The square plus the triangle up to the crossing at (11, 5): 100 + 1.
        assert!((signed_area(&part) - 101.0).abs() < 1e-9, "{}", signed_area(&part));
        assert!(largest_simple_part(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]).is_none());
    }

    #[test]
    fn dp_drops_collinear_points_within_tolerance() {
        let mut ring = Vec::new();
        for i in 0..40 {
            ring.push([i as f64 * 0.25 + 500.0, 0.01 * (i % 2) as f64]);
        }
        ring.push([510.0, 10.0]);
        ring.push([500.0, 10.0]);
        let s = douglas_peucker(&ring, 0.1).unwrap();
        assert!(s.len() <= 5, "{s:?}");
        assert!((signed_area(&s).abs() - signed_area(&ring).abs()).abs() < 0.1, "{s:?}");
    }
}
