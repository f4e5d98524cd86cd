//! A plan that always exists when any short plan does: one linear program over rounds of
//! every move kind (our fallback for the searches of [`crate::exact`] and [`crate::time`]).
//!
//! Take the kind pattern `P_R = (0, 1, …, n-1)` repeated `R` times. Every kind sequence of
//! length `L <= R` is a subsequence of `P_R` (pick its `t`-th kind from round `t`), and a
//! move of step 0 changes nothing, so every plan of at most `R` moves is a feasible point
//! of the linear program of [`crate::sequence::solve`] on `P_R`. Hence:
//!
//! * if that program is infeasible, **no plan of at most `R` moves exists at all**;
//! * if it is feasible, its optimum (least motor travel `Σ |δ_t|`, a vertex, so most
//!   steps are 0) is a valid plan once the zero steps are dropped and neighbours of one
//!   kind merged ([`crate::moves::normalize`]; two moves of one kind with nothing between
//!   them are one segment on one line, inside the convex box).
//!
//! The plan is not minimal in moves (that is [`crate::exact`]'s job) but it is found in one
//! solve whose size is `R n` steps, where the report's breadth-first search can blow up.

use crate::moves::{Move, ZERO_MOVE_MM, coefficients, normalize};
use crate::sequence::solve;
use shared::HandSpec;

/// Rounds used by the planners' fallback: every plan of up to `n + 4` moves is covered.
pub fn default_rounds(n: usize) -> usize {
    n + 4
}

/// The least-travel plan over `rounds` rounds of every kind, normalised, or `None` when
/// no plan of at most `rounds` moves exists.
pub fn plan_distance(hand: &HandSpec, start: &[f64], target: &[f64], rounds: usize) -> Option<Vec<Move>> {
    let n = hand.digits();
    let c = coefficients(start, target);
    if c.iter().all(|x| x.abs() <= ZERO_MOVE_MM) {
        return Some(Vec::new());
    }
    let kinds: Vec<usize> = if n == 1 {
        vec![0]
    } else {
        (0..rounds).flat_map(|_| 0..n).collect()
    };
    let solved = solve(hand, start, &c, &kinds)?;
    Some(normalize(&solved.moves))
}

/// The fewest rounds `R*` (at most `max_rounds`) whose program is feasible, found by
/// bisection (feasibility is monotone in `R`: `P_R` is a subsequence of `P_{R+1}`), and
/// that program's plan. Since `R* - 1` rounds are infeasible, **every plan has at least
/// `R*` moves**: a lower bound for [`crate::exact`], next to the count of non-zero
/// coordinates. `None` when even `max_rounds` rounds are infeasible.
pub fn fewest_rounds(hand: &HandSpec, start: &[f64], target: &[f64], max_rounds: usize) -> Option<(usize, Vec<Move>)> {
    let mut best = (max_rounds, plan_distance(hand, start, target, max_rounds)?);
    let mut lo = 0; // infeasible (zero rounds reach nothing but the start) unless c = 0
    if best.1.is_empty() {
        return Some((0, best.1));
    }
    while best.0 - lo > 1 {
        let mid = (lo + best.0) / 2;
        match plan_distance(hand, start, target, mid) {
            Some(plan) => best = (mid, plan),
            None => lo = mid,
        }
    }
    Some(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::moves::{apply, in_box};

    fn replay(hand: &HandSpec, start: &[f64], moves: &[Move]) -> Vec<f64> {
        let mut d = start.to_vec();
        for &m in moves {
            apply(&mut d, m);
            assert!(in_box(hand, &d), "{d:?} leaves the box");
        }
        d
    }

    #[test]
    fn reaches_the_target_inside_the_box() {
        let h = HandSpec::uniform(4, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap();
        let (s, t) = ([40.0, 125.0, 35.0, 80.0], [120.0, 35.0, 125.0, 60.0]);
        let m = plan_distance(&h, &s, &t, default_rounds(4)).unwrap();
        let end = replay(&h, &s, &m);
        for (a, b) in end.iter().zip(t) {
            assert!((a - b).abs() < 1e-6, "{end:?} vs {t:?}");
        }
        assert!(m.windows(2).all(|w| w[0].kind != w[1].kind));
    }

    #[test]
    fn one_round_cannot_do_what_needs_two_moves_of_one_kind() {
        // Thumb must go 0 -> 100 while finger 1 stays at 100 in a [0,100] box: kind 1
        // (press finger 1) moves only the thumb, one move suffices.
        let h = HandSpec::uniform(2, [0.0, 100.0], [0.0, 100.0], 45.0).unwrap();
        assert_eq!(plan_distance(&h, &[0.0, 100.0], &[100.0, 100.0], 1).unwrap().len(), 1);
        // Swap the extremes: every plan needs three moves, so one round (two moves) fails.
        assert!(plan_distance(&h, &[0.0, 100.0], &[100.0, 0.0], 1).is_none());
        assert!(plan_distance(&h, &[0.0, 100.0], &[100.0, 0.0], 3).is_some());
        let (r, plan) = fewest_rounds(&h, &[0.0, 100.0], &[100.0, 0.0], 6).unwrap();
        assert_eq!((r, plan.len()), (2, 3));
    }
}
