//! A straightforward general-purpose 3-D convex hull (textbook incremental algorithm),
//! kept as the benchmark baseline and as the test oracle of the specialised quality
//! code in [`crate::quality`].
//!
//! Start from a non-degenerate tetrahedron, then add the points one by one: the faces
//! a point sees are removed and the horizon edges are joined to the point. Points
//! within `EPS` of the current hull are skipped, so coplanar points do not create
//! slivers. Inputs whose points are (nearly) coplanar have no 3-D hull: `None`.

use crate::wrench::{Wrench, cross, dot, sub};

const EPS: f64 = 1e-12;

/// A hull facet: outward unit normal `n` and offset `h = n · p` for any point `p` on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Facet {
    /// Outward unit normal.
    pub n: Wrench,
    /// Plane offset (signed distance of the plane from the origin along `n`).
    pub h: f64,
}

struct Face {
    v: [usize; 3],
    n: Wrench,
    h: f64,
}

fn face(p: &[Wrench], v: [usize; 3]) -> Face {
    let c = cross(sub(p[v[1]], p[v[0]]), sub(p[v[2]], p[v[0]]));
    let l = dot(c, c).sqrt();
    let n = [c[0] / l, c[1] / l, c[2] / l];
    Face {
        v,
        n,
        h: dot(n, p[v[0]]),
    }
}

/// The facets of the convex hull of `points`, or `None` if the points span less than
/// three dimensions.
pub fn convex_hull(points: &[Wrench]) -> Option<Vec<Facet>> {
    let m = points.len();
    if m < 4 {
        return None;
    }
    let i0 = 0;
    let i1 = (0..m).max_by(|&a, &b| norm2(sub(points[a], points[i0])).total_cmp(&norm2(sub(points[b], points[i0]))))?;
    if norm2(sub(points[i1], points[i0])) < EPS {
        return None;
    }
    let line = sub(points[i1], points[i0]);
    let i2 = (0..m).max_by(|&a, &b| {
        norm2(cross(line, sub(points[a], points[i0]))).total_cmp(&norm2(cross(line, sub(points[b], points[i0]))))
    })?;
    let nrm = cross(line, sub(points[i2], points[i0]));
    if norm2(nrm) < EPS {
        return None;
    }
    let i3 = (0..m).max_by(|&a, &b| {
        dot(nrm, sub(points[a], points[i0]))
            .abs()
            .total_cmp(&dot(nrm, sub(points[b], points[i0])).abs())
    })?;
    let vol = dot(nrm, sub(points[i3], points[i0]));
    if vol.abs() < EPS * norm2(nrm).sqrt() {
        return None;
    }
    // Orient the tetrahedron's faces outward.
    let (a, b, c, d) = if vol > 0.0 { (i0, i2, i1, i3) } else { (i0, i1, i2, i3) };
    let mut faces = vec![
        face(points, [a, b, c]),
        face(points, [a, d, b]),
        face(points, [b, d, c]),
        face(points, [c, d, a]),
    ];
    for (k, &p) in points.iter().enumerate() {
        if [i0, i1, i2, i3].contains(&k) {
            continue;
        }
        let visible: Vec<bool> = faces.iter().map(|f| dot(f.n, p) - f.h > EPS).collect();
        if !visible.iter().any(|&v| v) {
            continue;
        }
        let mut horizon = Vec::new();
        for (fi, f) in faces.iter().enumerate() {
            if !visible[fi] {
                continue;
            }
            for e in 0..3 {
                let (u, w) = (f.v[e], f.v[(e + 1) % 3]);
                let shared_with_visible = faces
                    .iter()
                    .enumerate()
                    .any(|(gi, g)| visible[gi] && (0..3).any(|q| g.v[q] == w && g.v[(q + 1) % 3] == u));
                if !shared_with_visible {
                    horizon.push((u, w));
                }
            }
        }
        let mut keep = Vec::with_capacity(faces.len() + horizon.len());
        for (fi, f) in faces.into_iter().enumerate() {
            if !visible[fi] {
                keep.push(f);
            }
        }
        for (u, w) in horizon {
            keep.push(face(points, [u, w, k]));
        }
        faces = keep;
    }
    Some(faces.into_iter().map(|f| Facet { n: f.n, h: f.h }).collect())
}

/// Ferrari–Canny radius from the hull: the smallest facet offset when the origin is
/// strictly inside every facet, else 0.
pub fn ball_radius(points: &[Wrench]) -> f64 {
    match convex_hull(points) {
        Some(facets) => {
            let r = facets.iter().map(|f| f.h).fold(f64::INFINITY, f64::min);
            if r > 0.0 { r } else { 0.0 }
        }
        None => 0.0,
    }
}

fn norm2(a: Wrench) -> f64 {
    dot(a, a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_hull_has_unit_offsets() {
        let mut pts = Vec::new();
        for x in [-1.0, 1.0] {
            for y in [-1.0, 1.0] {
                for z in [-1.0, 1.0] {
                    pts.push([x, y, z]);
                }
            }
        }
        pts.push([0.2, 0.1, -0.3]); // interior point, skipped
        let f = convex_hull(&pts).unwrap();
        assert_eq!(f.len(), 12); // two triangles per square face
        assert!(f.iter().all(|f| (f.h - 1.0).abs() < 1e-12));
        assert!((ball_radius(&pts) - 1.0).abs() < 1e-12);
        let shifted: Vec<Wrench> = pts.iter().map(|p| [p[0] + 3.0, p[1], p[2]]).collect();
        assert_eq!(ball_radius(&shifted), 0.0);
    }

    #[test]
    fn flat_sets_have_no_hull() {
        let pts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
        assert!(convex_hull(&pts).is_none());
        assert_eq!(ball_radius(&pts), 0.0);
    }
}
