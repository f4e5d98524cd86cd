//! Discretising the C-space outline into candidate contacts (report §III-A).
//!
//! Samples are spaced evenly by arc length along the C-space polygon, starting at its
//! first vertex. The normal of a sample `p` is the object's outward normal at the
//! touching point: `n = (p - q) / |p - q|` with `q` the closest point of the object's
//! outline to `p`. On a straight stretch this is the edge normal; on a round join it
//! is radial from the object's corner, as it should be.

use crate::{Contact, GraspError, GraspObject};

/// Samples of the C-space boundary at about `spacing_mm` apart (the exact spacing is
/// the perimeter divided by the sample count, so the samples close up evenly).
pub fn sample_boundary(object: &GraspObject, spacing_mm: f64) -> Result<Vec<Contact>, GraspError> {
    if !(spacing_mm.is_finite() && spacing_mm > 0.0) {
        return Err(GraspError::Spacing(spacing_mm));
    }
    let cs = object.cspace();
    let perimeter = cs.perimeter_mm();
    let count = (perimeter / spacing_mm).ceil().max(3.0) as usize;
    if count > 1_000_000 {
        return Err(GraspError::Spacing(spacing_mm));
    }
    let step = perimeter / count as f64;
    let mut out = Vec::with_capacity(count);
    let (mut edge, mut along) = (0usize, 0.0f64);
    let (mut a, mut b) = cs.edge(0);
    let mut len = dist(a, b);
    for k in 0..count {
        let s = k as f64 * step;
        while along + len < s && edge + 1 < cs.len() {
            along += len;
            edge += 1;
            (a, b) = cs.edge(edge);
            len = dist(a, b);
        }
        let t = ((s - along) / len).clamp(0.0, 1.0);
        let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        out.push(contact_at(object, p));
    }
    Ok(out)
}

/// The contact whose fingertip centre is `p` (on or near the C-space outline).
pub fn contact_at(object: &GraspObject, p: [f64; 2]) -> Contact {
    let o = object.outline();
    let mut best = (f64::INFINITY, p);
    for i in 0..o.len() {
        let (a, b) = o.edge(i);
        let q = closest_on_segment(p, a, b);
        let d = dist(p, q);
        if d < best.0 {
            best = (d, q);
        }
    }
    let q = best.1;
    let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
    let l = dx.hypot(dy);
    Contact {
        x: p[0],
        y: p[1],
        nx: dx / l,
        ny: dy / l,
    }
}

fn closest_on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let len2 = ex * ex + ey * ey;
    let t = (((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / len2).clamp(0.0, 1.0);
    [a[0] + t * ex, a[1] + t * ey]
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::{OFFSET_TOL_MM, Outline};

    fn square_object() -> GraspObject {
        let sq = Outline::new(vec![[-20.0, -20.0], [20.0, -20.0], [20.0, 20.0], [-20.0, 20.0]]).unwrap();
        GraspObject::new(sq, 5.0, 0.5).unwrap()
    }

    #[test]
    fn samples_are_evenly_spaced_with_unit_outward_normals() {
        let obj = square_object();
        let s = sample_boundary(&obj, 2.0).unwrap();
        let expect = (obj.cspace().perimeter_mm() / 2.0).ceil() as usize;
        assert_eq!(s.len(), expect);
        for c in &s {
            assert!(((c.nx * c.nx + c.ny * c.ny) - 1.0).abs() < 1e-9);
            let t = c.touch(5.0);
            assert!(obj.outline().boundary_distance(t) < OFFSET_TOL_MM + 1e-9, "{c:?}");
            // Outward: the normal points away from the centroid side of the touching point.
            assert!(c.nx * t[0] + c.ny * t[1] > 0.0);
        }
    }

    #[test]
    fn normals_are_edge_normals_on_edges_and_radial_on_arcs() {
        let obj = square_object();
        let c = contact_at(&obj, [25.0, 3.0]);
        assert!((c.nx - 1.0).abs() < 1e-12 && c.ny.abs() < 1e-12);
        let h = 0.5f64.sqrt();
        let c = contact_at(&obj, [20.0 + 5.0 * h, 20.0 + 5.0 * h]);
        assert!((c.nx - h).abs() < 1e-9 && (c.ny - h).abs() < 1e-9, "{c:?}");
    }

    #[test]
    fn bad_spacing_is_an_error() {
        let obj = square_object();
        assert!(sample_boundary(&obj, 0.0).is_err());
        assert!(sample_boundary(&obj, f64::NAN).is_err());
    }
}
