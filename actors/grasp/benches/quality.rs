//! Grasp evaluations per second for n = 2, 3, 4 contacts and each measure, the
//! specialised epsilon against the general-purpose incremental hull (same run), and the
//! whole grasp selection (10,000 placements, centres, planning) on the bundled objects, with
//! candidates skipped by the planner's lower bound and, as its baseline, every one planned.
//!
//! The evaluated grasps are force-closure grasps only (the specialised epsilon exits
//! early on the others, so this is its slowest case).

use criterion::{BenchmarkId, Criterion, Throughput, black_box, criterion_group};
use grasp::quality::epsilon::ball_radius_baseline;
use grasp::quality::epsilon_inf::ball_radius_inf_baseline;
use grasp::sampling::sample_boundary;
use grasp::select::{CentreRule, FingertipSet, GraspSettings, PlanEveryCandidate, Reconfigure, Select, find_grasp};
use grasp::{Contact, EdgeWrenches, GraspObject, Measure, ObjectFile, PlannerReconfigure, WrenchFrame};
use rand::SeedableRng;
use shared::{HandConfig, HandSpec, Outline};
use std::time::{Duration, Instant};

fn repo(path: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

/// The hand of `config/hand.toml`.
fn hand_file() -> shared::HandFile {
    shared::HandFile::load(&repo("config/hand.toml")).unwrap()
}

/// A bundled object; the fingertip radius from `config/hand.toml` unless it has its own.
fn load(name: &str) -> GraspObject {
    let path = repo(&format!("config/examples/{name}"));
    let file: ObjectFile = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    GraspObject::new(
        Outline::new(file.outline_mm).unwrap(),
        file.fingertip_radius_mm
            .unwrap_or_else(|| hand_file().fingertip_radius().unwrap()),
        file.mu.unwrap_or(0.5),
    )
    .unwrap()
}

/// 512 force-closure grasps of n contacts on the box.
fn grasps(n: usize) -> (WrenchFrame, Vec<Vec<Contact>>) {
    let obj = load("object-box.json");
    let frame = obj.frame(obj.mu());
    let samples = sample_boundary(&obj, 1.0).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    let mut out = Vec::new();
    while out.len() < 512 {
        let idx = rand::seq::index::sample(&mut rng, samples.len(), n).into_vec();
        let c: Vec<Contact> = idx.iter().map(|&i| samples[i]).collect();
        if grasp::quality::closure::force_closure(&frame, &c).is_ok() {
            out.push(c);
        }
    }
    (frame, out)
}

fn bench_measures(c: &mut Criterion) {
    for n in [2, 3, 4] {
        let (frame, gs) = grasps(n);
        let mut group = c.benchmark_group(format!("quality_n{n}"));
        group.throughput(Throughput::Elements(gs.len() as u64));
        for m in Measure::ALL {
            let imp = m.implementation();
            group.bench_function(BenchmarkId::from_parameter(m.name()), |b| {
                b.iter(|| gs.iter().map(|g| imp.score(&frame, black_box(g))).sum::<f64>())
            });
        }
        group.bench_function("epsilon-baseline-hull", |b| {
            b.iter(|| {
                gs.iter()
                    .map(|g| ball_radius_baseline(EdgeWrenches::new(&frame, black_box(g)).as_slice()))
                    .sum::<f64>()
            })
        });
        group.bench_function("epsilon-inf-baseline-hull", |b| {
            b.iter(|| {
                gs.iter()
                    .map(|g| ball_radius_inf_baseline(EdgeWrenches::new(&frame, black_box(g)).as_slice()))
                    .sum::<f64>()
            })
        });
        group.finish();
    }
}

fn selection_inputs() -> (
    HandSpec,
    HandConfig,
    Vec<FingertipSet>,
    GraspSettings,
    PlannerReconfigure,
) {
    let cell = shared::CellConfig::from_toml(include_str!("../../../config/cell.toml"), "config/cell.toml").unwrap();
    let g = &cell.grasp;
    let hand = hand_file().to_spec().unwrap();
    let sets = FingertipSet::from_sections(&hand, &g.fingertip_sets).unwrap();
    let settings = GraspSettings {
        measure: Measure::Epsilon,
        grasps: 10_000,
        spacing_mm: g.spacing_mm,
        seed: g.seed,
        clearance_mm: g.pregrasp_clearance_mm,
        squeeze_mm: 0.0,
        quality_tolerance: g.quality_tolerance,
        scan_grasps: g.scan_grasps,
        centres_per_grasp: g.centres_per_grasp,
        max_candidates: g.max_candidates,
        region_tol_mm: g.region_tol_mm,
        robust: None,
        select: Select::Time,
        centres: CentreRule::SpecialThenRandom,
    };
    let planner = PlannerReconfigure {
        method: planner::Method::Exact,
        options: planner::PlanOptions::from_config(&cell),
    };
    let current: HandConfig =
        serde_json::from_str(&std::fs::read_to_string(repo("config/examples/current-3d.json")).unwrap()).unwrap();
    (hand, current, sets, settings, planner)
}

fn bench_selection(c: &mut Criterion) {
    let (hand, current, sets, settings, planner) = selection_inputs();
    let every = PlanEveryCandidate(&planner);
    let mut group = c.benchmark_group("grasp_selection_10000");
    group.sample_size(10);
    for name in [
        "object-box.json",
        "object-can.json",
        "object-ycb-banana.json",
        "object-ycb-sugar-box.json",
        "object-ycb-bleach-cleanser.json",
        "object-ycb-spatula.json",
    ] {
        let obj = load(name);
        let runs: [(&str, &dyn Reconfigure); 2] = [("bounded", &planner), ("plan_every_candidate", &every)];
        for (how, p) in runs {
            group.bench_function(BenchmarkId::new(how, name), |b| {
                b.iter(|| find_grasp(&obj, &hand, &current, &sets, &settings, p).unwrap())
            });
        }
    }
    group.finish();
}

/// Evaluations per second of `f` over `gs`, measured for about 0.3 s.
fn rate(gs: &[Vec<Contact>], mut f: impl FnMut(&[Contact]) -> f64) -> f64 {
    let start = Instant::now();
    let mut evals = 0usize;
    let mut acc = 0.0;
    while start.elapsed() < Duration::from_millis(300) {
        for g in gs {
            acc += f(g);
        }
        evals += gs.len();
    }
    black_box(acc);
    evals as f64 / start.elapsed().as_secs_f64()
}

/// The ratios to the baseline, measured in this run (single thread).
fn ratios() {
    println!("\nspecialised vs general-purpose hull (single thread, force-closure grasps):");
    for n in [2, 3, 4] {
        let (frame, gs) = grasps(n);
        let eps = Measure::Epsilon.implementation();
        let inf = Measure::EpsilonInf.implementation();
        let fast = rate(&gs, |g| eps.score(&frame, g));
        let slow = rate(&gs, |g| ball_radius_baseline(EdgeWrenches::new(&frame, g).as_slice()));
        let fast_inf = rate(&gs, |g| inf.score(&frame, g));
        let slow_inf = rate(&gs, |g| {
            ball_radius_inf_baseline(EdgeWrenches::new(&frame, g).as_slice())
        });
        println!(
            "  n={n}: epsilon {:>10.0}/s vs hull {:>9.0}/s (x{:.1}); epsilon-inf {:>9.0}/s vs hull {:>8.0}/s (x{:.1})",
            fast,
            slow,
            fast / slow,
            fast_inf,
            slow_inf,
            fast_inf / slow_inf
        );
    }
}

criterion_group!(benches, bench_measures, bench_selection);

fn main() {
    benches();
    ratios();
    Criterion::default().configure_from_args().final_summary();
}
