//! Distance moves (report §IV-B): the move vectors, the move-basis coordinates of a
//! displacement, and the feasible step of one move inside the limits box.
//!
//! Moves are numbered by *kind*: kind `0` is the report's `m_1 = (1, …, 1)` (the motor
//! turns with nothing pressed), kind `j >= 1` is `m_{j+1}`, all ones with a 0 at `j`
//! (finger `j` pressed while the motor turns, so it stays put).

use shared::HandSpec;

/// One distance move: the motor turns by `delta_mm` while finger `kind` is pressed
/// (`kind = 0`: nothing pressed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    /// 0 for a plain motor turn, `j` for "finger j pressed".
    pub kind: usize,
    /// Extension change of every digit that moves, mm.
    pub delta_mm: f64,
}

/// Moves shorter than this are dropped as no-ops, mm.
pub const ZERO_MOVE_MM: f64 = 1e-9;

/// The move vector of `kind` in `n` dimensions.
pub fn move_vector(n: usize, kind: usize) -> Vec<f64> {
    (0..n).map(|i| if kind != 0 && i == kind { 0.0 } else { 1.0 }).collect()
}

/// Whether digit `i` moves under a move of `kind`.
#[inline]
pub fn moves_digit(kind: usize, i: usize) -> bool {
    kind == 0 || kind != i
}

/// Apply a move to extensions in place.
pub fn apply(d: &mut [f64], mv: Move) {
    for (i, x) in d.iter_mut().enumerate() {
        if moves_digit(mv.kind, i) {
            *x += mv.delta_mm;
        }
    }
}

/// Coordinates `c` of `target - start` in the move basis: `target - start = Σ_k c_k m_k`.
///
/// Component 0 of every move vector is 1, and component `j >= 1` misses only move `j`, so
/// `Δ_0 = Σ_k c_k` and `Δ_j = Σ_k c_k - c_j`, giving `c_j = Δ_0 - Δ_j` for fingers and
/// `c_0 = Δ_0 - Σ_{j>=1} c_j` for the motor.
pub fn coefficients(start: &[f64], target: &[f64]) -> Vec<f64> {
    let n = start.len();
    let delta: Vec<f64> = target.iter().zip(start).map(|(t, s)| t - s).collect();
    let mut c = vec![0.0; n];
    for j in 1..n {
        c[j] = delta[0] - delta[j];
    }
    c[0] = delta[0] - c[1..].iter().sum::<f64>();
    c
}

/// The interval `[lo, hi]` of steps `delta` that keep every moving digit inside its limits
/// (it always contains 0 when `d` is inside the box).
pub fn step_range(hand: &HandSpec, d: &[f64], kind: usize) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for (i, &x) in d.iter().enumerate() {
        if moves_digit(kind, i) {
            let l = hand.limits(i);
            lo = lo.max(l.lo_mm - x);
            hi = hi.min(l.hi_mm - x);
        }
    }
    (lo, hi)
}

/// Whether `d` lies inside the limits box (closed, with the shared tolerance).
pub fn in_box(hand: &HandSpec, d: &[f64]) -> bool {
    d.iter().enumerate().all(|(i, &x)| hand.limits(i).contains(x))
}

/// Drop no-op moves and merge neighbours of the same kind.
pub fn normalize(moves: &[Move]) -> Vec<Move> {
    let mut out: Vec<Move> = Vec::with_capacity(moves.len());
    for &m in moves {
        if m.delta_mm.abs() <= ZERO_MOVE_MM {
            continue;
        }
        match out.last_mut() {
            Some(last) if last.kind == m.kind => {
                last.delta_mm += m.delta_mm;
                if last.delta_mm.abs() <= ZERO_MOVE_MM {
                    out.pop();
                }
            }
            _ => out.push(m),
        }
    }
    out
}

/// Whether a configuration admits no legal move at all (every kind's step range is a
/// single point): such a configuration can neither be left nor reached.
pub fn is_stuck(hand: &HandSpec, d: &[f64]) -> bool {
    (0..d.len()).all(|k| {
        let (lo, hi) = step_range(hand, d, k);
        hi - lo <= ZERO_MOVE_MM
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coefficients_reconstruct_the_displacement() {
        let s = [139.0, 71.5, 172.0, 10.0];
        let t = [6.0, 90.0, 81.0, 50.0];
        let c = coefficients(&s, &t);
        let mut d = s.to_vec();
        for (k, &ck) in c.iter().enumerate() {
            apply(&mut d, Move { kind: k, delta_mm: ck });
        }
        for (a, b) in d.iter().zip(&t) {
            assert!((a - b).abs() < 1e-9);
        }
    }

    #[test]
    fn thumb_at_one_limit_and_two_fingers_at_the_other_is_stuck() {
        let h = HandSpec::uniform(3, [0.0, 200.0], [0.0, 200.0], 45.0).unwrap();
        assert!(is_stuck(&h, &[0.0, 200.0, 200.0]));
        assert!(!is_stuck(&h, &[0.0, 200.0, 199.0]));
        let h2 = HandSpec::uniform(2, [0.0, 200.0], [0.0, 200.0], 45.0).unwrap();
        assert!(!is_stuck(&h2, &[0.0, 200.0]));
    }

    #[test]
    fn normalize_merges_and_drops() {
        let m = normalize(&[
            Move { kind: 1, delta_mm: 2.0 },
            Move {
                kind: 1,
                delta_mm: -2.0,
            },
            Move { kind: 0, delta_mm: 0.0 },
            Move { kind: 2, delta_mm: 1.0 },
            Move { kind: 2, delta_mm: 1.0 },
        ]);
        assert_eq!(m, vec![Move { kind: 2, delta_mm: 2.0 }]);
    }
}
