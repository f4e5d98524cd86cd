//! The report's distance planner, Algorithm 1 (§IV-B), as written.
//!
//! Configuration space: extensions `d ∈ R^n`, bounded by the limits hypercuboid.
//! Move vectors `m_1 … m_n` are the rows of `M = ones(n) - diag(0, 1, …, 1)`
//! (CREATE_MOVEMENT_VECTORS); in this crate `m_{k+1}` is move *kind* `k`.
//!
//! * CREATE_CUBOID: the `2n` facets, minimum facets first (`d_i = l_i^min`, i = 0…n-1),
//!   then maximum facets.
//! * EMANATE_HYPERPLANES: from the target `d^T` the lines `d^T + t m_a`, from each line the
//!   planes adding another vector, …, up to the `(n-1)`-dimensional hyperplanes
//!   `hp_{n-1}`, each spanned by `n-1` distinct move vectors, one per excluded vector
//!   `x`, with the normal `null([m_k]_{k≠x})` (computed by SVD).
//! * BFS from `d^S`: expanding a node `v` draws the lines `v + t m` for every move vector
//!   but the one that led to `v` (`m'`); a line's coincidence with a hyperplane inside
//!   the cuboid is a pierce `w`, and LAST_STEPS_SEARCH walks from `w` to `d^T` inside the
//!   hyperplane, one tuple vector at a time, every corner inside the cuboid; the first
//!   success ends the search. Otherwise the line's coincidences with the facets that lie
//!   on the cuboid become new nodes, listed facet by facet in CREATE_CUBOID's order.
//!
//! The report does not fix the order of the last steps; we try walking orders
//! lexicographically (first step first). With these orders the planner reproduces the report's worked
//! examples, Fig. 6–8 (tests below). Algorithm 1 leaves the search unbounded; we bound
//! it by a depth and a node count and say so when it gives up.

use crate::moves::{Move, in_box, normalize};
use nalgebra::{DMatrix, DVector};
use shared::HandSpec;
use std::collections::{HashSet, VecDeque};

/// Bounds of the breadth-first search, which Algorithm 1 leaves open.
#[derive(Debug, Clone, Copy)]
pub struct PaperLimits {
    /// Deepest node expanded (moves before the hyperplane pierce).
    pub max_depth: usize,
    /// Most nodes created.
    pub max_nodes: usize,
    /// Give up when this instant passes (checked every 256 nodes); `None` waits.
    pub deadline: Option<std::time::Instant>,
}

impl Default for PaperLimits {
    fn default() -> Self {
        Self {
            max_depth: 8,
            max_nodes: 200_000,
            deadline: None,
        }
    }
}

/// The search ended without a path.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("Algorithm 1 found no path within {depth} levels and {nodes} nodes")]
pub struct PaperError {
    /// Levels searched.
    pub depth: usize,
    /// Nodes created.
    pub nodes: usize,
}

struct Node {
    point: DVector<f64>,
    /// Move kind and step that led here from `parent`.
    via: Option<(usize, f64)>,
    parent: usize,
    depth: usize,
}

/// Plan the extensions from `start` to `target` with Algorithm 1; the returned moves are
/// normalised (no zero moves, no two neighbours of one kind).
pub fn plan_distance(
    hand: &HandSpec,
    start: &[f64],
    target: &[f64],
    limits: PaperLimits,
) -> Result<Vec<Move>, PaperError> {
    let n = hand.digits();
    if start
        .iter()
        .zip(target)
        .all(|(a, b)| (a - b).abs() <= crate::moves::ZERO_MOVE_MM)
    {
        return Ok(Vec::new());
    }
    if n == 1 {
        return Ok(normalize(&[Move {
            kind: 0,
            delta_mm: target[0] - start[0],
        }]));
    }
    let m: Vec<DVector<f64>> = (0..n)
        .map(|k| DVector::from_vec(crate::moves::move_vector(n, k)))
        .collect();
    let basis = DMatrix::from_columns(&m);
    let basis_lu = basis.clone().lu();
    let t = DVector::from_column_slice(target);
    // hp_{n-1}: one geometric hyperplane per excluded vector x, normal = null space of the others.
    let normals: Vec<DVector<f64>> = (0..n).map(|x| null_vector(&m, x)).collect();
    // Facets in CREATE_CUBOID's order: all minimum facets, then all maximum facets.
    let facets: Vec<(usize, f64)> = (0..n)
        .map(|i| (i, hand.limits(i).lo_mm))
        .chain((0..n).map(|i| (i, hand.limits(i).hi_mm)))
        .collect();

    let mut nodes = vec![Node {
        point: DVector::from_column_slice(start),
        via: None,
        parent: 0,
        depth: 0,
    }];
    let mut seen: HashSet<(Vec<i64>, usize)> = HashSet::new();
    let mut queue = VecDeque::from([0usize]);
    let mut deepest = 0;
    while let Some(idx) = queue.pop_front() {
        let depth = nodes[idx].depth;
        deepest = deepest.max(depth);
        let v = nodes[idx].point.clone();
        let came_by = nodes[idx].via.map(|(k, _)| k);
        let lines: Vec<usize> = (0..n).filter(|&k| Some(k) != came_by).collect();
        // HP pierces: coincidence of each line with each hyperplane, kept inside the cuboid.
        for &dir in &lines {
            for (x, nu) in normals.iter().enumerate() {
                let denom = nu.dot(&m[dir]);
                if denom.abs() < 1e-12 {
                    continue; // parallel
                }
                let step = nu.dot(&(&t - &v)) / denom;
                let w = &v + &m[dir] * step;
                if !in_box(hand, w.as_slice()) {
                    continue;
                }
                if let Some(tail) = last_steps(hand, &m, &basis_lu, &t, &w, x) {
                    let mut path = retrace(&nodes, idx);
                    path.push(Move {
                        kind: dir,
                        delta_mm: step,
                    });
                    path.extend(tail);
                    return Ok(normalize(&path));
                }
            }
        }
        if depth >= limits.max_depth {
            continue;
        }
        // Facet pierces become new nodes, facet by facet.
        for &(axis, bound) in &facets {
            for &dir in &lines {
                let slope = m[dir][axis];
                if slope == 0.0 {
                    continue;
                }
                let step = (bound - v[axis]) / slope;
                if step.abs() <= crate::moves::ZERO_MOVE_MM {
                    continue;
                }
                let mut p = &v + &m[dir] * step;
                p[axis] = bound; // exactly on the facet
                if !in_box(hand, p.as_slice()) {
                    continue;
                }
                let key = (p.iter().map(|x| (x * 1e6).round() as i64).collect(), dir);
                if !seen.insert(key) {
                    continue;
                }
                let late =
                    nodes.len().is_multiple_of(256) && limits.deadline.is_some_and(|d| std::time::Instant::now() >= d);
                if late || nodes.len() >= limits.max_nodes {
                    return Err(PaperError {
                        depth: deepest,
                        nodes: nodes.len(),
                    });
                }
                nodes.push(Node {
                    point: p,
                    via: Some((dir, step)),
                    parent: idx,
                    depth: depth + 1,
                });
                queue.push_back(nodes.len() - 1);
            }
        }
    }
    Err(PaperError {
        depth: deepest,
        nodes: nodes.len(),
    })
}

/// Unit normal of the hyperplane spanned by every move vector but `x`: the null space of
/// the `(n-1) x n` matrix of those vectors (its last right-singular vector).
fn null_vector(m: &[DVector<f64>], x: usize) -> DVector<f64> {
    let n = m.len();
    let rows: Vec<_> = m
        .iter()
        .enumerate()
        .filter(|&(k, _)| k != x)
        .map(|(_, v)| v.transpose())
        .collect();
    // Pad with a zero row so the SVD is square and returns all n right-singular vectors.
    let mut a = DMatrix::<f64>::zeros(n, n);
    for (r, row) in rows.iter().enumerate() {
        a.set_row(r, row);
    }
    let svd = a.svd(false, true);
    let v_t = svd.v_t.expect("requested V^T");
    let (imin, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .fold((0, f64::INFINITY), |acc, (i, &s)| if s < acc.1 { (i, s) } else { acc });
    v_t.row(imin).transpose()
}

/// LAST_STEPS_SEARCH: from the pierce `w` on the hyperplane that excludes `x`, walk to the
/// target inside the hyperplane, one remaining vector at a time, every corner in the
/// cuboid. `w - d^T = Σ_{k≠x} γ_k m_k` (solved in the move basis), so each step removes
/// one coordinate `γ_k`; walking orders are tried lexicographically (first step first),
/// which reproduces the report's Fig. 8 (from (60.5, 132, 93.5) along `m_2`, then `m_3`).
fn last_steps(
    hand: &HandSpec,
    m: &[DVector<f64>],
    basis_lu: &nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    t: &DVector<f64>,
    w: &DVector<f64>,
    x: usize,
) -> Option<Vec<Move>> {
    let gamma = basis_lu.solve(&(w - t))?;
    let n = m.len();
    let mut walk = Vec::with_capacity(n - 1);
    let mut used = vec![false; n];
    used[x] = true;
    if dfs(hand, m, &gamma, w.clone(), &mut walk, &mut used) {
        Some(
            walk.iter()
                .map(|&k| Move {
                    kind: k,
                    delta_mm: -gamma[k],
                })
                .collect(),
        )
    } else {
        None
    }
}

fn dfs(
    hand: &HandSpec,
    m: &[DVector<f64>],
    gamma: &DVector<f64>,
    p: DVector<f64>,
    walk: &mut Vec<usize>,
    used: &mut [bool],
) -> bool {
    if walk.len() == m.len() - 1 {
        return true;
    }
    for k in 0..m.len() {
        if used[k] {
            continue;
        }
        let q = &p - &m[k] * gamma[k];
        if !in_box(hand, q.as_slice()) {
            continue;
        }
        used[k] = true;
        walk.push(k);
        if dfs(hand, m, gamma, q, walk, used) {
            return true;
        }
        walk.pop();
        used[k] = false;
    }
    false
}

fn retrace(nodes: &[Node], mut idx: usize) -> Vec<Move> {
    let mut path = Vec::new();
    while let Some((kind, step)) = nodes[idx].via {
        path.push(Move { kind, delta_mm: step });
        idx = nodes[idx].parent;
    }
    path.reverse();
    path
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corners(start: &[f64], moves: &[Move]) -> Vec<Vec<f64>> {
        let mut d = start.to_vec();
        let mut out = vec![d.clone()];
        for &mv in moves {
            crate::moves::apply(&mut d, mv);
            out.push(d.iter().map(|x| (x * 1e6).round() / 1e6).collect());
        }
        out
    }

    #[test]
    fn fig6_two_moves() {
        let h = HandSpec::uniform(2, [0.0, 200.0], [20.0, 180.0], 45.0).unwrap();
        let p = plan_distance(&h, &[50.0, 150.0], &[80.0, 60.0], PaperLimits::default()).unwrap();
        assert_eq!(
            corners(&[50.0, 150.0], &p),
            vec![vec![50.0, 150.0], vec![170.0, 150.0], vec![80.0, 60.0]]
        );
    }

    #[test]
    fn fig7_three_moves() {
        let h = HandSpec::uniform(2, [0.0, 200.0], [20.0, 180.0], 45.0).unwrap();
        let p = plan_distance(&h, &[50.0, 150.0], &[190.0, 40.0], PaperLimits::default()).unwrap();
        assert_eq!(
            corners(&[50.0, 150.0], &p),
            vec![
                vec![50.0, 150.0],
                vec![200.0, 150.0],
                vec![90.0, 40.0],
                vec![190.0, 40.0]
            ]
        );
    }

    #[test]
    fn fig8_four_moves_in_3d() {
        let h = HandSpec::uniform(3, [0.0, 200.0], [0.0, 200.0], 45.0).unwrap();
        let s = [139.0, 71.5, 172.0];
        let p = plan_distance(&h, &s, &[6.0, 90.0, 81.0], PaperLimits::default()).unwrap();
        assert_eq!(
            corners(&s, &p),
            vec![
                vec![139.0, 71.5, 172.0],
                vec![0.0, 71.5, 33.0],
                vec![60.5, 132.0, 93.5],
                vec![48.0, 132.0, 81.0],
                vec![6.0, 90.0, 81.0]
            ]
        );
    }
}
