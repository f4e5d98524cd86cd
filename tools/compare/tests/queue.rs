//! The comparison on the bundled objects, re-checked independently: every emitted procedure
//! replayed by `shared::simulate` from its start to its target, its figures recomputed, the
//! chains joined, the totals the sums, and the JSON in the shape.

use compare::{Comparison, Job, Leg, Policy, Setup, compare, queue::load_objects};
use grasp::select::{FingertipSet, GraspSettings, Select};
use planner::PlanOptions;
use shared::{CellConfig, HandConfig, HandFile, Instruction};
use std::path::Path;

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn cell() -> CellConfig {
    CellConfig::from_toml(include_str!("../../../config/cell.toml"), "config/cell.toml").unwrap()
}

/// The shipped settings with a smaller search, so that the test stays fast unoptimised.
fn setup(cell: &CellConfig, sets: Vec<FingertipSet>) -> Setup {
    let hand = HandFile::load(&Path::new(ROOT).join("config/hand.toml")).unwrap();
    let mut base = GraspSettings::from_config(cell, Select::Time).unwrap();
    base.grasps = 2000;
    base.spacing_mm = 2.0;
    base.scan_grasps = 300;
    base.max_candidates = 12;
    Setup {
        sets,
        hand,
        mu: cell.grasp.mu,
        options: PlanOptions {
            time_model: cell.time_model,
            budget: std::time::Duration::from_millis(100),
            snap_mm: planner::half_step_mm(cell),
        },
        report: Policy::report(&base),
        ours: Policy::ours(&base),
        start: HandConfig::new(cell.world.start_theta_deg.clone(), cell.world.start_d_mm.clone()),
    }
}

fn close(a: &HandConfig, b: &HandConfig) -> bool {
    let near = |x: &[f64], y: &[f64]| x.len() == y.len() && x.iter().zip(y).all(|(p, q)| (p - q).abs() < 1e-6);
    near(&a.theta_deg, &b.theta_deg) && near(&a.d_mm, &b.d_mm)
}

/// Everything a reader of the JSON can check about one leg.
fn recheck(name: &str, hand: &HandFile, leg: &Leg, setup: &Setup) {
    let spec = hand.to_spec().unwrap();
    let p = &leg.procedure;
    let configs = shared::simulate(&spec, &leg.start, &p.instructions, Some(&leg.target))
        .unwrap_or_else(|e| panic!("{name}: the procedure does not take start to target: {e}"));
    assert_eq!(configs, p.configs, "{name}: configs");
    if let Some(last) = configs.last() {
        assert!(
            close(last, &leg.target),
            "{name}: reaches {last:?}, not {:?}",
            leg.target
        );
    } else {
        assert!(
            close(&leg.start, &leg.target),
            "{name}: empty procedure, start != target"
        );
    }
    let presses = p
        .instructions
        .iter()
        .filter(|i| matches!(i, Instruction::Press { .. }))
        .count();
    assert_eq!((leg.presses, p.presses), (presses, presses), "{name}: presses");
    let t = setup.options.time_model.duration(&leg.start.theta_deg, &p.instructions);
    assert!(
        (leg.time_s - t).abs() < 1e-9 && (p.time_s - t).abs() < 1e-9,
        "{name}: time"
    );
}

fn recheck_all(c: &Comparison, setup: &Setup) {
    let mut sums = [(0, 0.0); 2];
    for o in &c.objects {
        for (k, leg) in [&o.report, &o.ours].into_iter().enumerate() {
            recheck(&o.name, &o.hand, leg, setup);
            sums[k].0 += leg.presses;
            sums[k].1 += leg.time_s;
        }
    }
    assert_eq!(sums[0].0, c.total.report.presses);
    assert_eq!(sums[1].0, c.total.ours.presses);
    assert!((sums[0].1 - c.total.report.time_s).abs() < 1e-9);
    assert!((sums[1].1 - c.total.ours.time_s).abs() < 1e-9);
}

#[test]
fn bundled_objects_both_policies_rechecked() {
    let cell = cell();
    let sets = FingertipSet::from_sections(
        &HandFile::load(&Path::new(ROOT).join("config/hand.toml"))
            .unwrap()
            .to_spec()
            .unwrap(),
        &cell.grasp.fingertip_sets,
    )
    .unwrap();
    let s = setup(&cell, sets);
    let mut jobs = load_objects(&Path::new(ROOT).join("config/objects"), &cell.polygon).unwrap();
    assert_eq!(jobs.len(), 4);
    // A job polygonization failed on is skipped and moves no hand.
    jobs.insert(
        1,
        Job {
            name: "broken".into(),
            outline: Err("no object found".into()),
        },
    );
    let c = compare(&jobs, &s).unwrap();
    assert_eq!(c.objects.len(), 4, "skipped: {:?}", c.skipped);
    assert_eq!(c.skipped.len(), 1);
    assert_eq!(
        (c.skipped[0].name.as_str(), c.skipped[0].stage.as_str()),
        ("broken", "polygon")
    );
    recheck_all(&c, &s);
    // Both chains start at the same configuration and each object starts where the same
    // policy's previous object ended (the shipped sets shift both limits alike).
    assert!(close(&c.objects[0].report.start, &s.start));
    assert!(close(&c.objects[0].ours.start, &s.start));
    for w in c.objects.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        for (prev, next) in [(&a.report, &b.report), (&a.ours, &b.ours)] {
            if a.fingertip_set == b.fingertip_set {
                assert!(close(&prev.target, &next.start), "{} -> {}", a.name, b.name);
            }
        }
    }
    // The report's policy plans with Algorithm 1, ours by time.
    assert!(
        c.objects
            .iter()
            .all(|o| o.report.procedure.method == planner::Method::Paper)
    );
    assert!(
        c.objects
            .iter()
            .all(|o| o.ours.procedure.method == planner::Method::Time)
    );

    // The JSON shape, and back: a reader can recheck from the JSON alone.
    let v = serde_json::to_value(&c).unwrap();
    let keys = |v: &serde_json::Value| {
        let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
        k.sort();
        k
    };
    assert_eq!(keys(&v), ["objects", "skipped", "total"]);
    let o = &v["objects"][0];
    assert_eq!(keys(o), ["hand", "name", "ours", "report"]);
    for p in ["report", "ours"] {
        assert_eq!(keys(&o[p]), ["presses", "procedure", "start", "target", "time_s"]);
        assert_eq!(keys(&v["total"][p]), ["presses", "time_s"]);
        let hand: HandFile = serde_json::from_value(o["hand"].clone()).unwrap();
        let plan: planner::Plan = serde_json::from_value(o[p]["procedure"].clone()).unwrap();
        let start: HandConfig = serde_json::from_value(o[p]["start"].clone()).unwrap();
        let target: HandConfig = serde_json::from_value(o[p]["target"].clone()).unwrap();
        shared::simulate(&hand.to_spec().unwrap(), &start, &plan.instructions, Some(&target)).unwrap();
    }
    assert!(compare::table(&c).contains("total (4 objects)"));
}

#[test]
fn a_fingertip_change_keeps_the_slide_position() {
    // Only the long tips (limits 20 mm below the hand's): the first object starts 20 mm in.
    let cell = cell();
    let hand = HandFile::load(&Path::new(ROOT).join("config/hand.toml")).unwrap();
    let long: Vec<_> = cell
        .grasp
        .fingertip_sets
        .iter()
        .filter(|s| s.name == "long")
        .cloned()
        .collect();
    let sets = FingertipSet::from_sections(&hand.to_spec().unwrap(), &long).unwrap();
    let s = setup(&cell, sets);
    let apple = load_objects(&Path::new(ROOT).join("config/objects"), &cell.polygon)
        .unwrap()
        .into_iter()
        .filter(|j| j.name == "013_apple")
        .collect::<Vec<_>>();
    let c = compare(&apple, &s).unwrap();
    assert_eq!(c.objects.len(), 1, "skipped: {:?}", c.skipped);
    let shifted: Vec<f64> = s.start.d_mm.iter().map(|d| d - 20.0).collect();
    assert!(close(
        &c.objects[0].report.start,
        &HandConfig::new(s.start.theta_deg.clone(), shifted)
    ));
    assert_eq!(c.objects[0].fingertip_set, "long");
    recheck_all(&c, &s);
}
