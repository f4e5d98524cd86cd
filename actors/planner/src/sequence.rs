//! Step sizes for a fixed sequence of move kinds, by linear programming.
//!
//! In the move basis each move changes exactly one coordinate, so a sequence of kinds
//! `k_1 … k_L` reaches the target iff its steps `δ_t` satisfy, for every kind `k`,
//! `Σ_{t: k_t = k} δ_t = c_k` (the target's coordinates, [`crate::moves::coefficients`]),
//! and it is legal iff every partial sum keeps the hand in the limits box:
//!
//! ```text
//!   l_i^min <= d_i^S + Σ_{t <= s, k_t moves i} δ_t <= l_i^max     for every s, i
//! ```
//!
//! (a move is a straight segment and the box is convex, so its end points decide).
//! A kind that occurs once has its step fixed; the others are the LP's variables, and
//! among the feasible steps we take those of least motor travel `Σ |δ_t|`
//! (`u_t >= ±δ_t`, minimise `Σ u_t`).

use crate::moves::{Move, ZERO_MOVE_MM, moves_digit};
use microlp::{ComparisonOp, OptimizationDirection, Problem};
use shared::HandSpec;

/// A solved sequence: its moves and their motor travel `Σ |δ_t|`, mm.
#[derive(Debug, Clone, PartialEq)]
pub struct Solved {
    /// The moves, in order.
    pub moves: Vec<Move>,
    /// Total motor travel, mm.
    pub travel_mm: f64,
}

/// Feasible steps of least motor travel for `kinds` from `start` to the move-basis
/// coordinates `c`, or `None` when the sequence cannot reach the target in the box.
pub fn solve(hand: &HandSpec, start: &[f64], c: &[f64], kinds: &[usize]) -> Option<Solved> {
    let n = start.len();
    let mut count = vec![0usize; n];
    for &k in kinds {
        count[k] += 1;
    }
    if (0..n).any(|k| count[k] == 0 && c[k].abs() > ZERO_MOVE_MM) {
        return None;
    }
    if kinds.iter().all(|&k| count[k] == 1) {
        return simulate_fixed(hand, start, c, kinds);
    }
    solve_lp(hand, start, c, kinds, &count)
}

fn simulate_fixed(hand: &HandSpec, start: &[f64], c: &[f64], kinds: &[usize]) -> Option<Solved> {
    let mut d = start.to_vec();
    let mut moves = Vec::with_capacity(kinds.len());
    for &k in kinds {
        let mv = Move {
            kind: k,
            delta_mm: c[k],
        };
        crate::moves::apply(&mut d, mv);
        if !crate::moves::in_box(hand, &d) {
            return None;
        }
        moves.push(mv);
    }
    let travel_mm = moves.iter().map(|m| m.delta_mm.abs()).sum();
    Some(Solved { moves, travel_mm })
}

fn solve_lp(hand: &HandSpec, start: &[f64], c: &[f64], kinds: &[usize], count: &[usize]) -> Option<Solved> {
    let n = start.len();
    let mut lp = Problem::new(OptimizationDirection::Minimize);
    // Step t is either a constant (kind used once) or an LP variable.
    enum Step {
        Fixed(f64),
        Var(microlp::Variable),
    }
    let steps: Vec<Step> = kinds
        .iter()
        .map(|&k| {
            if count[k] == 1 {
                Step::Fixed(c[k])
            } else {
                let x = lp.add_var(0.0, (f64::NEG_INFINITY, f64::INFINITY));
                let u = lp.add_var(1.0, (0.0, f64::INFINITY));
                lp.add_constraint([(u, 1.0), (x, -1.0)], ComparisonOp::Ge, 0.0);
                lp.add_constraint([(u, 1.0), (x, 1.0)], ComparisonOp::Ge, 0.0);
                Step::Var(x)
            }
        })
        .collect();
    for k in 0..n {
        if count[k] > 1 {
            let terms: Vec<_> = kinds
                .iter()
                .zip(&steps)
                .filter_map(|(&kk, s)| match s {
                    Step::Var(x) if kk == k => Some((*x, 1.0)),
                    _ => None,
                })
                .collect();
            lp.add_constraint(&terms, ComparisonOp::Eq, c[k]);
        }
    }
    // Box constraints on every partial sum, for every digit.
    for i in 0..n {
        let l = hand.limits(i);
        let mut constant = start[i];
        let mut terms: Vec<(microlp::Variable, f64)> = Vec::new();
        for (t, &k) in kinds.iter().enumerate() {
            if !moves_digit(k, i) {
                continue;
            }
            match steps[t] {
                Step::Fixed(v) => constant += v,
                Step::Var(x) => terms.push((x, 1.0)),
            }
            if terms.is_empty() {
                if !l.contains(constant) {
                    return None;
                }
            } else {
                lp.add_constraint(&terms, ComparisonOp::Ge, l.lo_mm - constant);
                lp.add_constraint(&terms, ComparisonOp::Le, l.hi_mm - constant);
            }
        }
    }
    let solution = lp.solve().ok()?.into_solution().ok()?;
    let mut moves: Vec<Move> = kinds
        .iter()
        .zip(&steps)
        .map(|(&k, s)| Move {
            kind: k,
            delta_mm: match s {
                Step::Fixed(v) => *v,
                Step::Var(x) => solution.var_value(*x),
            },
        })
        .collect();
    // Restore each kind's total exactly (the LP meets equalities only within its tolerance).
    for k in 0..n {
        if count[k] > 1 {
            let last = moves.iter().rposition(|m| m.kind == k).expect("kind occurs");
            let others: f64 = moves
                .iter()
                .enumerate()
                .filter(|&(t, m)| m.kind == k && t != last)
                .map(|(_, m)| m.delta_mm)
                .sum();
            moves[last].delta_mm = c[k] - others;
        }
    }
    let mut d = start.to_vec();
    for &mv in &moves {
        crate::moves::apply(&mut d, mv);
        if !crate::moves::in_box(hand, &d) {
            return None;
        }
    }
    let travel_mm = moves.iter().map(|m| m.delta_mm.abs()).sum();
    Some(Solved { moves, travel_mm })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::moves::coefficients;

    #[test]
    fn fixed_sequence_is_simulated() {
        let h = HandSpec::uniform(2, [0.0, 200.0], [20.0, 180.0], 45.0).unwrap();
        let s = [50.0, 150.0];
        let c = coefficients(&s, &[80.0, 60.0]);
        let sol = solve(&h, &s, &c, &[1, 0]).unwrap();
        assert_eq!(
            sol.moves,
            vec![
                Move {
                    kind: 1,
                    delta_mm: 120.0
                },
                Move {
                    kind: 0,
                    delta_mm: -90.0
                }
            ]
        );
        assert!(solve(&h, &s, &c, &[0, 1]).is_none()); // through (-40, 60)
    }

    #[test]
    fn repeated_kinds_are_solved_by_lp() {
        let h = HandSpec::uniform(2, [0.0, 200.0], [20.0, 180.0], 45.0).unwrap();
        let s = [50.0, 150.0];
        let c = coefficients(&s, &[190.0, 40.0]);
        assert!(solve(&h, &s, &c, &[1, 0]).is_none());
        assert!(solve(&h, &s, &c, &[0, 1]).is_none());
        let sol = solve(&h, &s, &c, &[1, 0, 1]).unwrap();
        let total1: f64 = sol.moves.iter().filter(|m| m.kind == 1).map(|m| m.delta_mm).sum();
        assert!((total1 - c[1]).abs() < 1e-12);
    }
}
