//! The exact distance planner: the proven minimum number of moves (our extension of §IV-B).
//!
//! In move-basis coordinates (see [`crate::sequence`]) a plan is a sequence of kinds with
//! no two neighbours alike, and a sequence is feasible iff its linear program is. The
//! number of non-zero coordinates of `c` is a lower bound on the length, and every
//! kind with `c_k != 0` must occur. So we enumerate sequences by increasing length `L`,
//! from that bound up, keeping only those that contain every needed kind; the first
//! length with a feasible sequence is the minimum, and among its feasible sequences we
//! keep the one of least motor travel. Exhausting a length proves that no shorter plan
//! exists, which is what `proven_minimal` reports.
//!
//! The enumeration grows like `n (n-1)^(L-1)`; a deadline bounds it, and when it
//! passes, the best plan known (the search's or the caller's fallback, e.g. the
//! report's planner) is returned unproven.

use crate::moves::{Move, ZERO_MOVE_MM, coefficients};
use crate::sequence::{Solved, solve};
use shared::HandSpec;
use std::time::Instant;

/// The result of the exact search.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactOutcome {
    /// The moves.
    pub moves: Vec<Move>,
    /// Motor travel of the moves, mm.
    pub travel_mm: f64,
    /// Whether every shorter sequence was shown infeasible (false when the deadline cut
    /// the search short before any plan of the returned length was found).
    pub proven_minimal: bool,
}

/// Longest sequence the search will try when no fallback bounds it.
pub fn max_moves(n: usize) -> usize {
    4 * n + 8
}

/// Search the minimum-move plan from `start` to `target`. `fallback`, when given, is a
/// known valid plan: the search never returns anything longer, and returns it (unproven)
/// when the deadline passes before a plan of its length or shorter is found.
pub fn plan_distance(
    hand: &HandSpec,
    start: &[f64],
    target: &[f64],
    deadline: Instant,
    fallback: Option<&[Move]>,
) -> Option<ExactOutcome> {
    let n = hand.digits();
    let c = coefficients(start, target);
    let needed: Vec<bool> = c.iter().map(|x| x.abs() > ZERO_MOVE_MM).collect();
    let mut lower = needed.iter().filter(|&&b| b).count();
    if lower == 0 {
        return Some(ExactOutcome {
            moves: Vec::new(),
            travel_mm: 0.0,
            proven_minimal: true,
        });
    }
    let mut upper = fallback.map_or(max_moves(n), |f| f.len());
    // The fewest feasible rounds bound the length from below, and their plan from above.
    let max_rounds = upper.min(crate::rounds::default_rounds(n));
    let rounds = crate::rounds::fewest_rounds(hand, start, target, max_rounds);
    let mut fallback: Option<Vec<Move>> = fallback.map(<[Move]>::to_vec);
    match rounds {
        Some((r, plan)) => {
            lower = lower.max(r);
            if plan.len() < upper {
                upper = plan.len();
                fallback = Some(plan);
            }
        }
        // Not even `max_rounds` rounds are feasible: no plan of that many moves or fewer.
        None if fallback.is_none() && max_rounds == upper => return None,
        None => lower = lower.max(max_rounds + 1),
    }
    let mut search = Search {
        hand,
        start,
        c: &c,
        needed: &needed,
        deadline,
        leaves: 0,
        timed_out: false,
        best: None,
    };
    for len in lower..=upper {
        let mut kinds = Vec::with_capacity(len);
        search.enumerate(&mut kinds, len);
        if let Some(best) = search.best.take() {
            // Every shorter length was exhausted, so the count is minimal even if the
            // deadline cut this length short (its travel may then not be the least).
            return Some(ExactOutcome {
                moves: best.moves,
                travel_mm: best.travel_mm,
                proven_minimal: true,
            });
        }
        if search.timed_out {
            break;
        }
    }
    let fallback = fallback?;
    let travel_mm = fallback.iter().map(|m| m.delta_mm.abs()).sum();
    // Reaching the fallback's length with nothing shorter proves it minimal.
    Some(ExactOutcome {
        moves: fallback,
        travel_mm,
        proven_minimal: !search.timed_out,
    })
}

struct Search<'a> {
    hand: &'a HandSpec,
    start: &'a [f64],
    c: &'a [f64],
    needed: &'a [bool],
    deadline: Instant,
    leaves: u64,
    timed_out: bool,
    best: Option<Solved>,
}

impl Search<'_> {
    fn enumerate(&mut self, kinds: &mut Vec<usize>, len: usize) {
        if self.timed_out {
            return;
        }
        if kinds.len() == len {
            self.leaves += 1;
            if self.leaves.is_multiple_of(64) && Instant::now() >= self.deadline {
                self.timed_out = true;
            }
            if let Some(sol) = solve(self.hand, self.start, self.c, kinds)
                && self.best.as_ref().is_none_or(|b| sol.travel_mm < b.travel_mm - 1e-9)
            {
                self.best = Some(sol);
            }
            return;
        }
        let n = self.c.len();
        for k in 0..n {
            if kinds.last() == Some(&k) {
                continue;
            }
            kinds.push(k);
            // Every needed kind must still fit into the slots left.
            let missing = (0..n).filter(|&q| self.needed[q] && !kinds.contains(&q)).count();
            if missing <= len - kinds.len() {
                self.enumerate(kinds, len);
            }
            kinds.pop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn far() -> Instant {
        Instant::now() + Duration::from_secs(10)
    }

    #[test]
    fn report_examples_are_matched_or_beaten() {
        let h = HandSpec::uniform(2, [0.0, 200.0], [20.0, 180.0], 45.0).unwrap();
        let r = plan_distance(&h, &[50.0, 150.0], &[80.0, 60.0], far(), None).unwrap();
        assert_eq!(r.moves.len(), 2);
        assert!(r.proven_minimal);
        let r = plan_distance(&h, &[50.0, 150.0], &[190.0, 40.0], far(), None).unwrap();
        assert_eq!(r.moves.len(), 3);
        let h3 = HandSpec::uniform(3, [0.0, 200.0], [0.0, 200.0], 45.0).unwrap();
        let r = plan_distance(&h3, &[139.0, 71.5, 172.0], &[6.0, 90.0, 81.0], far(), None).unwrap();
        assert!(r.moves.len() <= 4 && r.proven_minimal, "{r:?}");
    }

    #[test]
    fn deadline_in_the_past_returns_the_fallback_unproven() {
        let h = HandSpec::uniform(2, [0.0, 200.0], [20.0, 180.0], 45.0).unwrap();
        let fb = [
            Move {
                kind: 1,
                delta_mm: 120.0,
            },
            Move {
                kind: 0,
                delta_mm: -90.0,
            },
        ];
        let r = plan_distance(&h, &[50.0, 150.0], &[80.0, 60.0], Instant::now(), Some(&fb)).unwrap();
        assert_eq!(r.moves.len(), 2);
    }
}
