//! Object outlines: validated simple polygons in table millimetres, and the one offset
//! function that turns an outline into the configuration-space (C-space) outline of a
//! round fingertip (report §III).
//!
//! An [`Outline`] is a simple polygon, counter-clockwise seen from above, in the table
//! frame of the camera calibration. Construction rejects anything a grasp search cannot
//! use: fewer than three vertices, non-finite coordinates, zero-length edges,
//! self-intersections (including an edge doubling back over its neighbour) and areas
//! below [`MIN_OUTLINE_AREA_MM2`]. A clockwise input is reversed (the orientation of a
//! vision contour depends on the image axes); a closing vertex equal to the first one is
//! dropped.
//!
//! [`offset_outline`] offsets an outline outward by the fingertip radius with round joins
//! (the Minkowski sum with a disc, approximated by chords), using `i_overlay`'s outline
//! operation: the fingertip centre touches the object exactly when it lies on this curve.

use i_overlay::mesh::float::outline::offset::OutlineOffset;
use i_overlay::mesh::float::style::{LineJoin, OutlineStyle};
use serde::{Deserialize, Serialize};

/// Smallest area an outline may have, in mm² (anything smaller is noise, not an object).
pub const MIN_OUTLINE_AREA_MM2: f64 = 1.0;

/// Largest coordinate an outline vertex may have, mm (a kilometre: beyond it, products of
/// coordinates lose the precision the intersection tests need, and no table is that large).
pub const MAX_COORD_MM: f64 = 1e6;

/// Shortest edge an outline may have, in mm (shorter edges are repeated vertices).
pub const MIN_EDGE_MM: f64 = 1e-6;

/// Chord tolerance of [`offset_outline`]'s round joins, in mm: every vertex of the
/// offset curve lies within `radius ± OFFSET_TOL_MM` of the outline (the arcs are
/// approximated by chords whose sagitta is at most this).
pub const OFFSET_TOL_MM: f64 = 0.01;

/// Errors of outlines; each names the offending vertex, edge or value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OutlineError {
    /// Fewer than three distinct vertices.
    #[error("outline has {got} vertices: a polygon needs at least 3")]
    TooFewVertices {
        /// Vertices given (after dropping a repeated closing vertex).
        got: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("outline vertex {index} = ({x}, {y}) is not finite")]
    NonFinite {
        /// Index of the vertex in the input.
        index: usize,
        /// Its x coordinate, mm.
        x: f64,
        /// Its y coordinate, mm.
        y: f64,
    },
    /// A coordinate beyond [`MAX_COORD_MM`] (a unit mistake, or garbage).
    #[error("outline vertex {index} = ({x}, {y}) lies beyond ±{max_mm} mm of the table's origin")]
    OutOfRange {
        /// Index of the vertex in the input.
        index: usize,
        /// Its x coordinate, mm.
        x: f64,
        /// Its y coordinate, mm.
        y: f64,
        /// The bound, [`MAX_COORD_MM`].
        max_mm: f64,
    },
    /// Two consecutive vertices coincide (a degenerate edge).
    #[error("outline edge {index} (vertex {index} to the next) has length {length_mm} mm: repeated vertex")]
    DegenerateEdge {
        /// Index of the edge's first vertex.
        index: usize,
        /// Its length, mm.
        length_mm: f64,
    },
    /// Two edges cross, touch or overlap.
    #[error("outline is self-intersecting: edge {edge_a} meets edge {edge_b}")]
    SelfIntersecting {
        /// First edge (index of its first vertex).
        edge_a: usize,
        /// Second edge.
        edge_b: usize,
    },
    /// The enclosed area is below [`MIN_OUTLINE_AREA_MM2`].
    #[error("outline area {area_mm2} mm² is below the minimum {min_mm2} mm²")]
    TooSmall {
        /// Absolute area, mm².
        area_mm2: f64,
        /// The minimum.
        min_mm2: f64,
    },
    /// The offset radius is not a positive finite number.
    #[error("offset radius {radius_mm} mm: must be a positive finite number")]
    BadRadius {
        /// The radius given.
        radius_mm: f64,
    },
    /// The polygon library returned something other than one simple polygon.
    #[error("offsetting by {radius_mm} mm failed: {reason}")]
    OffsetFailed {
        /// The radius.
        radius_mm: f64,
        /// What came back.
        reason: String,
    },
}

/// A validated simple polygon, counter-clockwise, vertices in table millimetres.
///
/// ```
/// use shared::Outline;
/// let square = Outline::new(vec![[0.0, 0.0], [0.0, 10.0], [10.0, 10.0], [10.0, 0.0]]).unwrap(); // clockwise in
/// assert_eq!(square.area_mm2(), 100.0);
/// assert_eq!(square.centroid(), [5.0, 5.0]);
/// assert!(shared::Outline::new(vec![[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]]).is_err()); // bow tie
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<[f64; 2]>", into = "Vec<[f64; 2]>")]
pub struct Outline {
    vertices: Vec<[f64; 2]>,
}

impl TryFrom<Vec<[f64; 2]>> for Outline {
    type Error = OutlineError;
    fn try_from(v: Vec<[f64; 2]>) -> Result<Self, Self::Error> {
        Self::new(v)
    }
}

impl From<Outline> for Vec<[f64; 2]> {
    fn from(o: Outline) -> Self {
        o.vertices
    }
}

impl Outline {
    /// Validate a polygon (see the module doc for the rules). A clockwise polygon is
    /// reversed; a last vertex equal to the first is dropped.
    pub fn new(mut vertices: Vec<[f64; 2]>) -> Result<Self, OutlineError> {
        for (index, &[x, y]) in vertices.iter().enumerate() {
            if !(x.is_finite() && y.is_finite()) {
                return Err(OutlineError::NonFinite { index, x, y });
            }
            if x.abs().max(y.abs()) > MAX_COORD_MM {
                return Err(OutlineError::OutOfRange {
                    index,
                    x,
                    y,
                    max_mm: MAX_COORD_MM,
                });
            }
        }
        if vertices.len() > 1 && vertices.first() == vertices.last() {
            vertices.pop();
        }
        let n = vertices.len();
        if n < 3 {
            return Err(OutlineError::TooFewVertices { got: n });
        }
        for i in 0..n {
            let length_mm = dist(vertices[i], vertices[(i + 1) % n]);
            if length_mm < MIN_EDGE_MM {
                return Err(OutlineError::DegenerateEdge { index: i, length_mm });
            }
        }
        if let Some((edge_a, edge_b)) = first_self_intersection(&vertices) {
            return Err(OutlineError::SelfIntersecting { edge_a, edge_b });
        }
        let signed = signed_area(&vertices);
        if signed.abs() < MIN_OUTLINE_AREA_MM2 {
            return Err(OutlineError::TooSmall {
                area_mm2: signed.abs(),
                min_mm2: MIN_OUTLINE_AREA_MM2,
            });
        }
        if signed < 0.0 {
            vertices.reverse();
        }
        Ok(Self { vertices })
    }

    /// The vertices, counter-clockwise.
    pub fn vertices(&self) -> &[[f64; 2]] {
        &self.vertices
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// Always false (a valid outline has at least three vertices); present for clippy's sake.
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// Edge `i` as `(start, end)`, from vertex `i` to vertex `i + 1` (cyclic).
    pub fn edge(&self, i: usize) -> ([f64; 2], [f64; 2]) {
        let n = self.vertices.len();
        (self.vertices[i % n], self.vertices[(i + 1) % n])
    }

    /// Enclosed area in mm² (shoelace formula, positive).
    pub fn area_mm2(&self) -> f64 {
        signed_area(&self.vertices)
    }

    /// Perimeter in mm.
    pub fn perimeter_mm(&self) -> f64 {
        (0..self.len())
            .map(|i| {
                let (a, b) = self.edge(i);
                dist(a, b)
            })
            .sum()
    }

    /// Area centroid `(1 / 6A) Σ (p_i + p_{i+1}) (p_i × p_{i+1})`, mm. Vertices are taken
    /// relative to the first one, which keeps the sums well conditioned far from the origin.
    pub fn centroid(&self) -> [f64; 2] {
        let o = self.vertices[0];
        let (mut cx, mut cy, mut a2) = (0.0, 0.0, 0.0);
        for i in 0..self.len() {
            let (p, q) = self.edge(i);
            let (px, py, qx, qy) = (p[0] - o[0], p[1] - o[1], q[0] - o[0], q[1] - o[1]);
            let c = px * qy - qx * py;
            a2 += c;
            cx += (px + qx) * c;
            cy += (py + qy) * c;
        }
        [o[0] + cx / (3.0 * a2), o[1] + cy / (3.0 * a2)]
    }

    /// Largest distance from `p` to the outline (attained at a vertex), mm.
    pub fn max_distance_from(&self, p: [f64; 2]) -> f64 {
        self.vertices.iter().map(|&v| dist(v, p)).fold(0.0, f64::max)
    }

    /// Smallest distance from `p` to the boundary, mm (whether `p` is inside or not).
    pub fn boundary_distance(&self, p: [f64; 2]) -> f64 {
        (0..self.len())
            .map(|i| {
                let (a, b) = self.edge(i);
                point_segment_distance(p, a, b)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether `p` lies inside the polygon (crossing rule; points on the boundary may go
    /// either way).
    pub fn contains(&self, p: [f64; 2]) -> bool {
        let mut inside = false;
        for i in 0..self.len() {
            let (a, b) = self.edge(i);
            if (a[1] > p[1]) != (b[1] > p[1]) {
                let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                if x > p[0] {
                    inside = !inside;
                }
            }
        }
        inside
    }
}

/// The configuration-space outline of a disc fingertip of radius `radius_mm`: the
/// outline offset outward by `radius_mm` with round joins (the boundary of the
/// Minkowski sum of the object and the disc), computed by `i_overlay`.
///
/// The arcs around convex corners are approximated by chords so that every vertex of
/// the result lies within `radius_mm ± OFFSET_TOL_MM` of the outline. Enclosed pockets
/// that the offset closes off (holes of the result) are dropped: a fingertip lowered
/// from above could in principle reach them, but a grasp there is not considered.
///
/// For a convex outline of area `A` and perimeter `L` the result has area
/// `A + L r + π r²` (Steiner's formula), up to the chord deficit.
///
/// ```
/// let sq = shared::Outline::new(vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]).unwrap();
/// let c = shared::offset_outline(&sq, 2.0).unwrap();
/// let steiner = 100.0 + 40.0 * 2.0 + std::f64::consts::PI * 4.0;
/// assert!((c.area_mm2() - steiner).abs() < 0.1);
/// ```
pub fn offset_outline(outline: &Outline, radius_mm: f64) -> Result<Outline, OutlineError> {
    if !(radius_mm.is_finite() && radius_mm > 0.0) {
        return Err(OutlineError::BadRadius { radius_mm });
    }
    // Chord angle whose sagitta r (1 - cos(a/2)) equals the tolerance.
    let step = if radius_mm > OFFSET_TOL_MM {
        2.0 * (1.0 - OFFSET_TOL_MM / radius_mm).acos()
    } else {
        std::f64::consts::FRAC_PI_4
    };
    let style = OutlineStyle::new(radius_mm).line_join(LineJoin::Round(step));
    let path: Vec<[f64; 2]> = outline.vertices.clone();
    let shapes = path.outline_as::<i64>(&style);
    let failed = |reason: String| OutlineError::OffsetFailed { radius_mm, reason };
    if shapes.len() != 1 {
        return Err(failed(format!("{} separate shapes instead of one", shapes.len())));
    }
    let outer = shapes
        .into_iter()
        .next()
        .and_then(|s| s.into_iter().next())
        .ok_or_else(|| failed("an empty shape".into()))?;
    Outline::new(without_repeats(outer)).map_err(|e| failed(e.to_string()))
}

/// `ring` without the vertices that repeat their predecessor (closer than [`MIN_EDGE_MM`],
/// the last vertex compared with the first): `i_overlay`'s integer grid mapped back to
/// floats can give two such points where round joins of neighbouring vertices meet.
fn without_repeats(ring: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(ring.len());
    for p in ring {
        if out.last().is_none_or(|&q| dist(p, q) >= MIN_EDGE_MM) {
            out.push(p);
        }
    }
    while out.len() > 1 && dist(out[0], out[out.len() - 1]) < MIN_EDGE_MM {
        out.pop();
    }
    out
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Signed area of the ring `v` (mm², counter-clockwise positive) by the shoelace formula
/// about its first vertex, `A = ½ Σ (v_i − v_0) × (v_{i+1} − v_0)` (the shift keeps the
/// products small far from the origin); 0 for fewer than three vertices.
pub fn signed_area(v: &[[f64; 2]]) -> f64 {
    if v.len() < 3 {
        return 0.0;
    }
    let o = v[0];
    let n = v.len();
    let mut s = 0.0;
    for i in 0..n {
        let (p, q) = (v[i], v[(i + 1) % n]);
        s += (p[0] - o[0]) * (q[1] - o[1]) - (q[0] - o[0]) * (p[1] - o[1]);
    }
    0.5 * s
}

/// Distance from `p` to the segment `[a, b]`: to the foot of the perpendicular when it
/// falls inside the segment, else to the nearer end (a degenerate segment is its point).
pub fn point_segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let len2 = ex * ex + ey * ey;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, [a[0] + t * ex, a[1] + t * ey])
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Whether the closed segments `[p1, p2]` and `[q1, q2]` share a point. Orientation
/// values below `eps` count as collinear.
fn segments_meet(p1: [f64; 2], p2: [f64; 2], q1: [f64; 2], q2: [f64; 2], eps: f64) -> bool {
    let d1 = cross(q1, q2, p1);
    let d2 = cross(q1, q2, p2);
    let d3 = cross(p1, p2, q1);
    let d4 = cross(p1, p2, q2);
    let s = |d: f64| {
        if d > eps {
            1
        } else if d < -eps {
            -1
        } else {
            0
        }
    };
    let (s1, s2, s3, s4) = (s(d1), s(d2), s(d3), s(d4));
    if s1 * s2 < 0 && s3 * s4 < 0 {
        return true;
    }
    let on = |a: [f64; 2], b: [f64; 2], p: [f64; 2]| {
        p[0] >= a[0].min(b[0]) - 1e-12
            && p[0] <= a[0].max(b[0]) + 1e-12
            && p[1] >= a[1].min(b[1]) - 1e-12
            && p[1] <= a[1].max(b[1]) + 1e-12
    };
    (s1 == 0 && on(q1, q2, p1))
        || (s2 == 0 && on(q1, q2, p2))
        || (s3 == 0 && on(p1, p2, q1))
        || (s4 == 0 && on(p1, p2, q2))
}

/// The first pair of edges that meet other than at their shared vertex, if any: the least
/// `(i, j)`, edge `i` before edge `j` (an edge doubling back over its successor, the pair `(i,
/// i + 1)`, before any other pair of edge `i`).
///
/// Two edges can meet only if their bounding boxes overlap (grown by [`BOX_SLACK_MM`], more than
/// the `1e-12` mm slack of the collinear case), so the pairs are found by a sweep along x: the
/// edges in order of their boxes' least x, each tested against the earlier ones whose box still
/// reaches that x and overlaps its own in y. That is O(n log n) plus the pairs tested (a few per
/// edge on a contour, instead of all n² / 2: the self-crossing 600-vertex rings that the vision
/// pipeline's simplification meets took 0.2 ms each to reject), and finds the same pair.
fn first_self_intersection(v: &[[f64; 2]]) -> Option<(usize, usize)> {
    let n = v.len();
    let scale = v.iter().flat_map(|p| [p[0].abs(), p[1].abs()]).fold(1.0, f64::max);
    let eps = 1e-12 * scale * scale;
    let edge = |i: usize| (v[i], v[(i + 1) % n]);
    // Neighbour doubling back: the next edge runs back along this one.
    let doubling_back = (0..n).find(|&i| {
        let ((a, b), c) = (edge(i), v[(i + 2) % n]);
        let (ux, uy, wx, wy) = (b[0] - a[0], b[1] - a[1], c[0] - b[0], c[1] - b[1]);
        (ux * wy - uy * wx).abs() <= eps && ux * wx + uy * wy < 0.0
    });
    // The least pair found so far, as (i, j) with j = i + 1 for a doubling back.
    let mut first = doubling_back.map(|i| (i, i + 1));
    let boxes: Vec<[f64; 4]> = (0..n)
        .map(|i| {
            let (a, b) = edge(i);
            [
                a[0].min(b[0]) - BOX_SLACK_MM,
                a[0].max(b[0]) + BOX_SLACK_MM,
                a[1].min(b[1]) - BOX_SLACK_MM,
                a[1].max(b[1]) + BOX_SLACK_MM,
            ]
        })
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_unstable_by(|&a, &b| boxes[a][0].total_cmp(&boxes[b][0]));
    let mut active: Vec<usize> = Vec::new();
    for &k in &order {
        let bk = boxes[k];
        active.retain(|&e| boxes[e][1] >= bk[0]);
        for &e in &active {
            let (i, j) = (e.min(k), e.max(k));
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            if adjacent || first.is_some_and(|f| f <= (i, j)) || boxes[e][3] < bk[2] || bk[3] < boxes[e][2] {
                continue;
            }
            let ((a, b), (c, d)) = (edge(i), edge(j));
            if segments_meet(a, b, c, d, eps) {
                first = Some((i, j));
            }
        }
        active.push(k);
    }
    first.map(|(i, j)| (i, j % n))
}

/// How much [`first_self_intersection`] grows each edge's bounding box, mm: edges whose boxes
/// are further apart cannot meet.
const BOX_SLACK_MM: f64 = 1e-9;

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    fn square(s: f64) -> Vec<[f64; 2]> {
        vec![[0.0, 0.0], [s, 0.0], [s, s], [0.0, s]]
    }

    #[test]
    fn validation_names_the_problem() {
        assert_eq!(
            Outline::new(vec![[0.0, 0.0], [1.0, 0.0]]).unwrap_err(),
            OutlineError::TooFewVertices { got: 2 }
        );
        let e = Outline::new(vec![[0.0, 0.0], [f64::NAN, 0.0], [0.0, 1.0]]).unwrap_err();
        assert!(matches!(e, OutlineError::NonFinite { index: 1, .. }), "{e}");
        // 1e308 is finite, but its products overflow: said as it is, not as a crossing.
        let e = Outline::new(vec![[0.0, 0.0], [1e308, 0.0], [0.0, 1.0]]).unwrap_err();
        assert!(matches!(e, OutlineError::OutOfRange { index: 1, .. }), "{e}");
        assert!(e.to_string().contains("beyond ±1000000 mm"), "{e}");
        let e = Outline::new(vec![[0.0, 0.0], [10.0, 0.0], [10.0, 0.0], [0.0, 10.0]]).unwrap_err();
        assert!(matches!(e, OutlineError::DegenerateEdge { index: 1, .. }), "{e}");
        let e = Outline::new(vec![[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]]).unwrap_err();
        assert!(matches!(e, OutlineError::SelfIntersecting { .. }), "{e}");
        let e = Outline::new(vec![[0.0, 0.0], [0.5, 0.0], [0.5, 0.5]]).unwrap_err();
        assert!(matches!(e, OutlineError::TooSmall { .. }), "{e}");
        assert!(e.to_string().contains("0.125"), "{e}");
        // Collinear points: the closing edge runs back over the others.
        let e = Outline::new(vec![[0.0, 0.0], [5.0, 0.0], [10.0, 0.0]]).unwrap_err();
        assert!(matches!(e, OutlineError::SelfIntersecting { .. }), "{e}");
        // A sliver: simple but of negligible area.
        let e = Outline::new(vec![[0.0, 0.0], [100.0, 0.0], [50.0, 0.001]]).unwrap_err();
        assert!(matches!(e, OutlineError::TooSmall { .. }), "{e}");
        // A spike: an edge doubling back over its neighbour.
        let e = Outline::new(vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [10.0, 5.0], [0.0, 10.0]]).unwrap_err();
        assert!(matches!(e, OutlineError::SelfIntersecting { .. }), "{e}");
        // A vertex touching a non-adjacent edge.
        let e = Outline::new(vec![
            [0.0, 0.0],
            [10.0, 0.0],
            [5.0, 0.0 + 5.0],
            [10.0, 10.0],
            [5.0, 0.0],
        ])
        .unwrap_err();
        assert!(matches!(e, OutlineError::SelfIntersecting { .. }), "{e}");
    }

    #[test]
    fn clockwise_is_reversed_and_closing_vertex_dropped() {
        let mut cw = square(10.0);
        cw.reverse();
        cw.push(cw[0]);
        let o = Outline::new(cw).unwrap();
        assert_eq!(o.len(), 4);
        assert!(o.area_mm2() > 0.0);
        assert_eq!(o.perimeter_mm(), 40.0);
        assert!(o.contains([5.0, 5.0]) && !o.contains([11.0, 5.0]));
        assert_eq!(o.boundary_distance([5.0, 3.0]), 3.0);
        assert!((o.max_distance_from(o.centroid()) - 50f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn centroid_of_an_l_shape() {
        // Two unit-area squares 2x2: [0,2]x[0,2] and [2,4]x[0,2] plus [0,2]x[2,4].
        let l = Outline::new(vec![
            [0.0, 0.0],
            [4.0, 0.0],
            [4.0, 2.0],
            [2.0, 2.0],
            [2.0, 4.0],
            [0.0, 4.0],
        ])
        .unwrap();
        assert_eq!(l.area_mm2(), 12.0);
        let c = l.centroid();
        let expect = (1.0 + 3.0 + 1.0) / 3.0; // mean of the three square centres
        assert!((c[0] - expect).abs() < 1e-12 && (c[1] - expect).abs() < 1e-12, "{c:?}");
    }

    #[test]
    fn offset_rejects_bad_radius() {
        let o = Outline::new(square(10.0)).unwrap();
        for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(offset_outline(&o, r), Err(OutlineError::BadRadius { .. })));
        }
    }

    #[test]
    fn offset_of_a_concave_notch_closes_it() {
        // A U whose slot (2 mm wide) is narrower than 2r: the offset fills the slot's mouth.
        let u = Outline::new(vec![
            [0.0, 0.0],
            [30.0, 0.0],
            [30.0, 30.0],
            [16.0, 30.0],
            [16.0, 10.0],
            [14.0, 10.0],
            [14.0, 30.0],
            [0.0, 30.0],
        ])
        .unwrap();
        let c = offset_outline(&u, 5.0).unwrap();
        assert!(
            c.contains([15.0, 31.0]),
            "the slot's mouth is inside the C-space outline"
        );
        assert!(c.area_mm2() < u.area_mm2() + u.perimeter_mm() * 5.0);
    }

    /// Random convex polygons: points on an ellipse at sorted random angles.
    fn convex() -> impl Strategy<Value = Vec<[f64; 2]>> {
        (
            prop::collection::vec(0.0..1.0f64, 3..24),
            10.0..80.0f64,
            10.0..80.0f64,
            -200.0..200.0f64,
            -200.0..200.0f64,
        )
            .prop_map(|(mut t, a, b, cx, cy)| {
                t.sort_by(f64::total_cmp);
                t.dedup_by(|x, y| (*x - *y).abs() < 0.02);
                t.iter()
                    .map(|&u| [cx + a * (2.0 * PI * u).cos(), cy + b * (2.0 * PI * u).sin()])
                    .collect()
            })
            .prop_filter("valid", |v: &Vec<[f64; 2]>| Outline::new(v.clone()).is_ok())
    }

    /// Random star-shaped (generally non-convex) polygons.
    fn star() -> impl Strategy<Value = Vec<[f64; 2]>> {
        prop::collection::vec(15.0..60.0f64, 5..30).prop_map(|r| {
            let n = r.len();
            r.iter()
                .enumerate()
                .map(|(i, &ri)| {
                    let t = 2.0 * PI * i as f64 / n as f64;
                    [ri * t.cos(), ri * t.sin()]
                })
                .collect()
        })
    }

    /// Sum of the positive turning angles at the vertices (2π for a convex polygon).
    fn positive_turning(o: &Outline) -> f64 {
        let v = o.vertices();
        let n = v.len();
        (0..n)
            .map(|i| {
                let (a, b, c) = (v[(i + n - 1) % n], v[i], v[(i + 1) % n]);
                let t = (b[1] - a[1]).atan2(b[0] - a[0]);
                let u = (c[1] - b[1]).atan2(c[0] - b[0]);
                let mut d = u - t;
                while d > PI {
                    d -= 2.0 * PI;
                }
                while d < -PI {
                    d += 2.0 * PI;
                }
                d.max(0.0)
            })
            .sum()
    }

    /// The reference for [`first_self_intersection`]: every pair of edges tested, in order.
    fn first_self_intersection_of_all_pairs(v: &[[f64; 2]]) -> Option<(usize, usize)> {
        let n = v.len();
        let scale = v.iter().flat_map(|p| [p[0].abs(), p[1].abs()]).fold(1.0, f64::max);
        let eps = 1e-12 * scale * scale;
        for i in 0..n {
            let (a, b, c) = (v[i], v[(i + 1) % n], v[(i + 2) % n]);
            let (ux, uy, wx, wy) = (b[0] - a[0], b[1] - a[1], c[0] - b[0], c[1] - b[1]);
            if (ux * wy - uy * wx).abs() <= eps && ux * wx + uy * wy < 0.0 {
                return Some((i, (i + 1) % n));
            }
            for j in i + 2..n {
                if !(i == 0 && j == n - 1) && segments_meet(a, b, v[j], v[(j + 1) % n], eps) {
                    return Some((i, j));
                }
            }
        }
        None
    }

    /// Random rings that often cross, touch or run along themselves: vertices on a small
    /// integer grid (collinear edges, vertices on edges, repeated vertices), or anywhere.
    fn tangled() -> impl Strategy<Value = Vec<[f64; 2]>> {
        prop_oneof![
            prop::collection::vec((0..6i32, 0..6i32), 3..40)
                .prop_map(|v| v.into_iter().map(|(x, y)| [x as f64 * 10.0, y as f64 * 10.0]).collect()),
            prop::collection::vec((-50.0..50.0f64, -50.0..50.0f64), 3..60)
                .prop_map(|v| v.into_iter().map(|(x, y)| [x, y]).collect()),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn the_sweep_finds_the_first_pair_that_meets(v in prop_oneof![tangled(), star(), convex()]) {
            prop_assert_eq!(first_self_intersection(&v), first_self_intersection_of_all_pairs(&v));
        }

        #[test]
        fn convex_offset_obeys_steiner(v in convex(), r in 1.0..20.0f64) {
            let o = Outline::new(v).unwrap();
            let c = offset_outline(&o, r).unwrap();
            let steiner = o.area_mm2() + o.perimeter_mm() * r + PI * r * r;
            // Chord deficit: at most (arc length) x sagitta, plus integer rounding.
            let tol = 2.0 * PI * r * OFFSET_TOL_MM + 1e-6 * steiner;
            prop_assert!((c.area_mm2() - steiner).abs() <= tol, "area {} vs {steiner}", c.area_mm2());
            prop_assert!(c.area_mm2() >= o.area_mm2() + o.perimeter_mm() * r);
        }

        #[test]
        fn offset_lies_at_distance_r(v in prop_oneof![convex(), star()], r in 1.0..20.0f64) {
            let o = Outline::new(v).unwrap();
            let c = offset_outline(&o, r).unwrap();
            let tol = OFFSET_TOL_MM + 1e-6;
            for &p in o.vertices() {
                prop_assert!(c.contains(p));
                prop_assert!(c.boundary_distance(p) >= r - tol, "vertex {p:?}: {}", c.boundary_distance(p));
            }
            for &q in c.vertices() {
                let d = o.boundary_distance(q);
                prop_assert!(d >= r - tol && d <= r + tol, "offset vertex {q:?} at {d} from the outline");
            }
            let upper = o.area_mm2() + o.perimeter_mm() * r + 0.5 * r * r * positive_turning(&o);
            prop_assert!(c.area_mm2() <= upper + 1e-6 * upper);
            prop_assert!(c.area_mm2() > o.area_mm2());
        }
    }

    #[test]
    fn an_offset_whose_round_joins_meet_in_one_point_is_an_outline() {
        // The YCB spatula's silhouette (objects.json, centred, 0.1 mm): i_overlay's result had
        // two vertices 7e-15 mm apart, refused as a repeated vertex.
        #[derive(serde::Deserialize)]
        struct File {
            outline_mm: Vec<[f64; 2]>,
        }
        let f: File = serde_json::from_str(include_str!("../../config/examples/object-ycb-spatula.json")).unwrap();
        let o = Outline::new(f.outline_mm).unwrap();
        let c = offset_outline(&o, 8.0).unwrap();
        let v = c.vertices();
        for i in 0..v.len() {
            assert!(dist(v[i], v[(i + 1) % v.len()]) >= MIN_EDGE_MM, "edge {i}");
        }
        assert!(c.area_mm2() > o.area_mm2());
    }

    #[test]
    fn repeated_vertices_are_dropped_the_last_against_the_first_too() {
        let r = without_repeats(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1e-9], [1.0, 1.0], [1e-12, 0.0]]);
        assert_eq!(r, vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]);
    }
}
