//! Planning time per method for n = 2..8 digits on the seeded suite ([`planner::suite`]).
//!
//! `cargo bench -p planner --bench planning` runs criterion on each (method, n) over the
//! first three problems of the suite (a sample plans all three), then prints a summary per
//! n over the whole suite: the median and the worst planning time of
//! one problem, each also as a ratio to `paper` measured in the same run, and the mean
//! moves, presses and modelled time of the plans, again against `paper`'s. The summary is
//! also written to `target/planning-summary.md`. Set `PLANNING_SUITE=N` for N problems
//! per n (default 12).

use criterion::{BenchmarkId, Criterion};
use planner::{Method, PlanOptions, Problem, plan, suite};
use std::fmt::Write as _;
use std::time::{Duration, Instant};

const SEED: u64 = 2026;
const METHODS: [Method; 3] = [Method::Paper, Method::Exact, Method::Time];

fn suite_size() -> usize {
    std::env::var("PLANNING_SUITE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(12)
}

fn options() -> PlanOptions {
    PlanOptions::default()
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("plan");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    for n in 2..=8 {
        let problems = suite::problems(SEED, n, 3);
        for method in METHODS {
            group.bench_with_input(BenchmarkId::new(method.to_string(), n), &problems, |b, ps| {
                b.iter(|| {
                    ps.iter()
                        .map(|p| plan(p, method, &options()).is_ok() as usize)
                        .sum::<usize>()
                })
            });
        }
    }
    group.finish();
}

/// Per-problem figures of one method: planning time and the plan (`None` when
/// the method found none).
struct Row {
    seconds: Vec<f64>,
    plans: Vec<Option<(f64, f64, f64)>>,
    proven: usize,
}

fn measure(problems: &[Problem], method: Method) -> Row {
    let mut row = Row {
        seconds: vec![],
        plans: vec![],
        proven: 0,
    };
    for p in problems {
        let t0 = Instant::now();
        let out = plan(p, method, &options());
        row.seconds.push(t0.elapsed().as_secs_f64());
        match out {
            Ok(plan) => {
                row.plans
                    .push(Some((plan.moves as f64, plan.presses as f64, plan.time_s)));
                row.proven += plan.proven_minimal as usize;
            }
            Err(_) => row.plans.push(None),
        }
    }
    row
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    if s.is_empty() { f64::NAN } else { s[s.len() / 2] }
}

fn worst(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::NAN, f64::max)
}

/// Means of (moves, presses, modelled s) over the problems every method solved.
fn means(row: &Row, common: &[bool]) -> (f64, f64, f64) {
    let solved: Vec<_> = row
        .plans
        .iter()
        .zip(common)
        .filter(|(_, c)| **c)
        .filter_map(|(p, _)| *p)
        .collect();
    let k = solved.len() as f64;
    let sum = solved
        .iter()
        .fold((0.0, 0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1, a.2 + p.2));
    (sum.0 / k, sum.1 / k, sum.2 / k)
}

fn summary() -> String {
    let mut out = String::new();
    let k = suite_size();
    writeln!(
        out,
        "Planning suite: seed {SEED}, {k} problems per n, budget {:?}.",
        options().budget
    )
    .unwrap();
    writeln!(
        out,
        "| n | method | median ms | x paper | worst ms | x paper | mean moves | mean presses | mean modelled s | x paper | proven | no plan |"
    )
    .unwrap();
    writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|---|").unwrap();
    writeln!(out, "(means over the problems that every method solved)").unwrap();
    for n in 2..=8 {
        let problems = suite::problems(SEED, n, k);
        let rows: Vec<Row> = METHODS.iter().map(|&m| measure(&problems, m)).collect();
        let paper = &rows[0];
        let common: Vec<bool> = (0..k).map(|i| rows.iter().all(|r| r.plans[i].is_some())).collect();
        let paper_means = means(paper, &common);
        for (method, row) in METHODS.iter().zip(&rows) {
            let m = means(row, &common);
            writeln!(
                out,
                "| {n} | {method} | {:.3} | {:.2} | {:.3} | {:.2} | {:.2} | {:.2} | {:.1} | {:.3} | {}/{k} | {} |",
                median(&row.seconds) * 1e3,
                median(&row.seconds) / median(&paper.seconds),
                worst(&row.seconds) * 1e3,
                worst(&row.seconds) / worst(&paper.seconds),
                m.0,
                m.1,
                m.2,
                m.2 / paper_means.2,
                row.proven,
                row.plans.iter().filter(|p| p.is_none()).count(),
            )
            .unwrap();
        }
    }
    out
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
    c.final_summary();
    let table = summary();
    println!("{table}");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/planning-summary.md");
    if let Err(e) = std::fs::write(&path, &table) {
        eprintln!("could not write {}: {e}", path.display());
    }
}
