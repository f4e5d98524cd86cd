//! Property tests of the planners: every plan is replayed by the independent validator,
//! `exact` never uses more moves than `paper`, `time` is never slower than `paper`, no plan
//! beats `planner::lower_bound`, and `exact` agrees with a brute-force search on small
//! instances.

use planner::{Method, PlanError, PlanOptions, Problem, exact, moves, plan};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use shared::{HandConfig, HandSpec, Limits, simulate};
use std::collections::{HashSet, VecDeque};
use std::time::{Duration, Instant};

fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x005e_1fad),
        failure_persistence: None,
        ..Config::default()
    }
}

/// Angles with every neighbouring gap at least gamma: gamma plus a share of the slack.
fn angles(n: usize, gamma: f64) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(0.0f64..1.0, n).prop_map(move |w| {
        let slack = 360.0 - n as f64 * gamma;
        let total: f64 = w.iter().sum::<f64>().max(1e-9);
        let mut theta = vec![0.0];
        for k in 1..n {
            let prev = theta[k - 1];
            theta.push(prev + gamma + slack * w[k - 1] / total);
        }
        theta
    })
}

/// Extensions inside the limits; a fifth of them exactly on a limit.
fn extensions(limits: Vec<Limits>) -> impl Strategy<Value = Vec<f64>> {
    let per: Vec<_> = limits
        .into_iter()
        .map(|l| {
            prop_oneof![
                4 => (l.lo_mm..=l.hi_mm).boxed(),
                1 => Just(l.lo_mm).boxed(),
                1 => Just(l.hi_mm).boxed(),
            ]
        })
        .collect();
    per
}

fn problem(max_digits: usize) -> impl Strategy<Value = Problem> {
    (1..=max_digits)
        .prop_flat_map(|n| {
            let gamma = (20.0f64..=45.0).prop_map(move |g| g.min(360.0 / n as f64));
            let limits = prop::collection::vec((0.0f64..60.0, 30.0f64..180.0), n).prop_map(|v| {
                v.into_iter()
                    .map(|(lo, w)| Limits {
                        lo_mm: lo,
                        hi_mm: lo + w,
                    })
                    .collect::<Vec<_>>()
            });
            (Just(n), gamma, limits)
        })
        .prop_flat_map(|(n, gamma, limits)| {
            (
                Just(HandSpec::new(limits.clone(), gamma).unwrap()),
                angles(n, gamma),
                angles(n, gamma),
                extensions(limits.clone()),
                extensions(limits),
            )
        })
        .prop_map(|(hand, ts, tt, ds, dt)| Problem {
            hand,
            start: HandConfig::new(ts, ds),
            target: HandConfig::new(tt, dt),
        })
}

fn options() -> PlanOptions {
    PlanOptions {
        budget: Duration::from_millis(30),
        ..PlanOptions::default()
    }
}

proptest! {
    #![proptest_config(config(64))]

    #[test]
    fn every_plan_validates_respects_the_bound_and_exact_and_time_beat_paper(p in problem(8)) {
        let mut results = Vec::new();
        for method in [Method::Paper, Method::Exact, Method::Time] {
            match plan(&p, method, &options()) {
                Ok(out) => {
                    let target = planner::orientation::order_target(&p.target);
                    let trace = simulate(&p.hand, &p.start, &out.instructions, Some(&target));
                    prop_assert!(trace.is_ok(), "{method}: {:?}", trace);
                    prop_assert_eq!(trace.unwrap(), out.configs.clone());
                    let bound = planner::lower_bound(&p, &options()).expect("the problem plans");
                    prop_assert!(
                        bound.time_s <= out.time_s + 1e-9 && bound.presses <= out.presses,
                        "{method}: {} presses, {} s beat the bound {:?}", out.presses, out.time_s, bound
                    );
                    results.push(Some(out));
                }
                Err(PlanError::Stuck { .. }) => results.push(None),
                // Only when the report's planner fails too (checked below) may the others.
                Err(PlanError::NotFound { .. }) => results.push(None),
                Err(e) => prop_assert!(false, "{method}: {e}"),
            }
        }
        if let [Some(paper), exact, time] = &results[..] {
            let exact = exact.as_ref().expect("exact finds a plan where paper does");
            let time = time.as_ref().expect("time finds a plan where paper does");
            prop_assert!(exact.moves <= paper.moves, "exact {} > paper {}", exact.moves, paper.moves);
            prop_assert!(time.time_s <= paper.time_s + 1e-9, "time {} > paper {}", time.time_s, paper.time_s);
        }
    }
}

/// Minimum number of moves on the half-millimetre grid, by breadth-first search over
/// every grid state (any number of grid steps per move), or `None` when the target is
/// unreachable. Independent of the planner: it knows only the move rules.
fn brute_force(hand: &HandSpec, start: &[i64], target: &[i64]) -> Option<usize> {
    let n = start.len();
    let lim: Vec<(i64, i64)> = hand
        .all_limits()
        .iter()
        .map(|l| ((l.lo_mm * 2.0) as i64, (l.hi_mm * 2.0) as i64))
        .collect();
    let mut seen = HashSet::from([start.to_vec()]);
    let mut queue = VecDeque::from([(start.to_vec(), 0usize)]);
    while let Some((d, depth)) = queue.pop_front() {
        if d == target {
            return Some(depth);
        }
        for kind in 0..n {
            for delta in -24i64..=24 {
                if delta == 0 {
                    continue;
                }
                let mut e = d.clone();
                let mut ok = true;
                for i in 0..n {
                    if moves::moves_digit(kind, i) {
                        e[i] += delta;
                        ok &= e[i] >= lim[i].0 && e[i] <= lim[i].1;
                    }
                }
                if ok && seen.insert(e.clone()) {
                    queue.push_back((e, depth + 1));
                }
            }
        }
    }
    None
}

fn small_instance() -> impl Strategy<Value = (HandSpec, Vec<i64>, Vec<i64>)> {
    (2usize..=3)
        .prop_flat_map(|n| {
            // Boxes 4 to 9 mm wide: narrower ones need 10-14 moves for n = 3 and take `exact`
            // seconds to prove (the enumeration grows like 3 * 2^(L-1)).
            let limits = prop::collection::vec((0i64..4, 4i64..10), n);
            (Just(n), limits)
        })
        .prop_flat_map(|(n, limits)| {
            let lims: Vec<(i64, i64)> = limits.iter().map(|&(lo, w)| (lo * 2, (lo + w) * 2)).collect();
            let pick = |l: &Vec<(i64, i64)>| l.iter().map(|&(a, b)| a..=b).collect::<Vec<_>>();
            (Just(n), Just(lims.clone()), pick(&lims), pick(&lims))
        })
        .prop_map(|(_, lims, s, t)| {
            let hand = HandSpec::new(
                lims.iter()
                    .map(|&(a, b)| Limits {
                        lo_mm: a as f64 / 2.0,
                        hi_mm: b as f64 / 2.0,
                    })
                    .collect(),
                45.0,
            )
            .unwrap();
            (hand, s, t)
        })
}

proptest! {
    #![proptest_config(config(128))]

    #[test]
    fn exact_agrees_with_brute_force((hand, s, t) in small_instance()) {
        let sf: Vec<f64> = s.iter().map(|&x| x as f64 / 2.0).collect();
        let tf: Vec<f64> = t.iter().map(|&x| x as f64 / 2.0).collect();
        let brute = brute_force(&hand, &s, &t);
        // Proving a minimum of L moves enumerates ~3 * 2^(L-1) sequences: keep L small.
        prop_assume!(brute.is_none_or(|b| b <= 8));
        let exact = exact::plan_distance(&hand, &sf, &tf, Instant::now() + Duration::from_secs(20), None);
        match (brute, exact) {
            (None, None) => {}
            (Some(b), Some(e)) => {
                prop_assert!(e.proven_minimal);
                // The grid is a subset of the reals: the true minimum is at most b...
                prop_assert!(e.moves.len() <= b, "exact {} > brute {}", e.moves.len(), b);
                // ...and when exact's plan lies on the grid, brute force sees it too.
                let on_grid = e.moves.iter().all(|m| ((m.delta_mm * 2.0).round() - m.delta_mm * 2.0).abs() < 1e-6);
                if on_grid {
                    prop_assert_eq!(e.moves.len(), b);
                }
            }
            (b, e) => prop_assert!(false, "brute {:?} vs exact {:?}", b, e),
        }
    }
}
