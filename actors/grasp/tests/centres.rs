//! Every centre the library returns satisfies every constraint (independent checker),
//! seeded runs are reproducible, and impossible cases give clear errors.

mod support;

use grasp::centre::constraints::check_centre;
use grasp::centre::region::feasible_region;
use grasp::centre::{CentreProblem, cyclic_order, special_centre, target_config};
use grasp::sampling::sample_boundary;
use grasp::search::{SearchOptions, search};
use grasp::select::{CentreKind, CentreRule, FingertipSet, GraspSettings, PlanEveryCandidate, Select, find_grasp};
use grasp::{GraspError, GraspObject, Measure, PlannerReconfigure, Rejection};
use rand::SeedableRng;
use shared::{HandConfig, HandSpec, Limits, Outline};
use support::{TravelCost, check_independently};

fn box_object() -> GraspObject {
    let o = Outline::new(vec![[-40.0, -25.0], [40.0, -25.0], [40.0, 25.0], [-40.0, 25.0]]).unwrap();
    GraspObject::new(o, 8.0, 0.5).unwrap()
}

fn hand3() -> HandSpec {
    HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap()
}

fn settings(seed: u64) -> GraspSettings {
    GraspSettings {
        measure: Measure::Epsilon,
        grasps: 3000,
        spacing_mm: 2.0,
        seed,
        clearance_mm: 5.0,
        squeeze_mm: 0.0,
        quality_tolerance: 0.1,
        scan_grasps: 100,
        centres_per_grasp: 4,
        max_candidates: 24,
        region_tol_mm: 0.05,
        robust: None,
        select: Select::Time,
        centres: CentreRule::SpecialThenRandom,
    }
}

/// The chosen candidate of `out` passes the independent check (gamma 45°, clearance 5 mm,
/// mu 0.5: the settings of these tests).
fn check_chosen(out: &grasp::select::GraspOutcome) {
    let c = &out.chosen;
    check_independently(
        &c.contacts,
        c.thumb,
        c.centre,
        &c.target,
        c.yaw_deg,
        &out.limits,
        45.0,
        5.0,
        0.5,
    )
    .unwrap_or_else(|e| panic!("centre {:?}: {e}", c.centre));
}

fn current3() -> HandConfig {
    HandConfig::new(vec![0.0, 120.0, 240.0], vec![100.0, 100.0, 100.0])
}

#[test]
fn every_sampled_centre_passes_the_independent_check() {
    let obj = box_object();
    let hand = hand3();
    let samples = sample_boundary(&obj, 2.0).unwrap();
    let opts = SearchOptions {
        grasps: 2000,
        seed: 7,
        measure: Measure::Epsilon,
        digits: 3,
        sample_step_mm: 2.0,
        robust: None,
    };
    let found = search(&samples, &obj.frame(0.5), &opts);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let (mut checked, mut regions) = (0, 0);
    for g in found.viable.iter().take(30) {
        let contacts = cyclic_order(&g.samples.iter().map(|&i| samples[i]).collect::<Vec<_>>());
        for thumb in 0..3 {
            let problem = CentreProblem {
                fingertips: &contacts,
                thumb,
                limits: hand.all_limits(),
                gamma_deg: 45.0,
                clearance_mm: 5.0,
                squeeze_mm: 0.0,
                mu: 0.5,
            };
            let mut centres = Vec::new();
            if let Some(p) = special_centre(&contacts)
                && check_centre(&problem, p).is_ok()
            {
                centres.push(p);
            }
            if let Ok(region) = feasible_region(&problem, 0.05) {
                regions += 1;
                for _ in 0..20 {
                    let p = region.sample(&mut rng).expect("a non-empty region can be sampled");
                    assert_eq!(
                        check_centre(&problem, p),
                        Ok(()),
                        "sampled centre {p:?} fails the exact check"
                    );
                    centres.push(p);
                }
            }
            for p in centres {
                let (target, yaw) = target_config(&problem, p);
                check_independently(&contacts, thumb, p, &target, yaw, hand.all_limits(), 45.0, 5.0, 0.5)
                    .unwrap_or_else(|e| panic!("centre {p:?}: {e}"));
                checked += 1;
            }
        }
    }
    assert!(regions > 10 && checked > 200, "regions {regions}, centres {checked}");
}

#[test]
fn chosen_grasp_is_valid_and_reproducible() {
    let obj = box_object();
    let hand = hand3();
    let a = find_grasp(&obj, &hand, &current3(), &[], &settings(11), &TravelCost).unwrap();
    let b = find_grasp(&obj, &hand, &current3(), &[], &settings(11), &TravelCost).unwrap();
    assert_eq!(a.chosen.centre, b.chosen.centre);
    assert_eq!(a.chosen.target, b.chosen.target);
    assert_eq!(a.chosen.contacts, b.chosen.contacts);
    assert_eq!(a.reason, b.reason);
    let c = &a.chosen;
    check_chosen(&a);
    assert!(c.quality >= a.best_quality * 0.9 - 1e-12);
    assert!(
        a.candidates_considered >= 1 && a.reason.contains("shortest modelled"),
        "{}",
        a.reason
    );
    assert!(a.region.is_some());
    // Every placement is accounted for: planned, or rejected once with a reason.
    assert_eq!(
        a.rejections.total() + a.planned_grasps,
        settings(11).grasps,
        "{}",
        a.rejections
    );
    assert!(a.planned_grasps >= 1);
    assert!(a.top.len() == grasp::select::LISTED.min(a.viable_grasps));
    assert!(a.top.windows(2).all(|w| w[0].quality >= w[1].quality));
    assert_eq!(a.top[0].quality, a.best_quality);
}

#[test]
fn report_selection_minimises_presses() {
    let obj = box_object();
    let mut s = settings(5);
    s.select = Select::Report;
    let out = find_grasp(&obj, &hand3(), &current3(), &[], &s, &TravelCost).unwrap();
    assert!(out.reason.contains("fewest presses"), "{}", out.reason);
}

#[test]
fn report_policy_takes_one_grasp_and_its_special_centre_when_valid() {
    // The report's rule: one grasp (no quality band); per thumb assignment the special
    // centre alone when it is valid, random centres only when it is not.
    let hexagon: Vec<[f64; 2]> = (0..6)
        .map(|i| {
            let a = (60.0 * i as f64).to_radians();
            [40.0 * a.cos(), 40.0 * a.sin()]
        })
        .collect();
    let hexagon = GraspObject::new(Outline::new(hexagon).unwrap(), 8.0, 0.5).unwrap();
    let mut specials = 0;
    for (k, obj) in [box_object(), hexagon].into_iter().enumerate() {
        let s = settings(5 + k as u64).report_policy();
        let out = find_grasp(&obj, &hand3(), &current3(), &[], &s, &TravelCost).unwrap();
        assert_eq!(out.planned_grasps, 1);
        assert!(out.candidates_considered <= 3 * s.centres_per_grasp);
        let c = &out.chosen;
        let hand = hand3();
        let problem = s.centre_problem(&c.contacts, c.thumb, hand.all_limits(), hand.gamma_deg(), obj.mu());
        let special_valid = special_centre(&c.contacts).is_some_and(|p| check_centre(&problem, p).is_ok());
        assert_eq!(c.kind == CentreKind::Special, special_valid, "{:?}", c.kind);
        if special_valid {
            assert_eq!(c.centre, special_centre(&c.contacts).unwrap());
            specials += 1;
        }
    }
    assert!(specials >= 1, "neither object exercised the special-centre branch");
}

#[test]
fn two_digit_hand_grasps_on_the_segment() {
    let obj = box_object();
    let hand = HandSpec::uniform(2, [30.0, 120.0], [30.0, 120.0], 45.0).unwrap();
    let cur = HandConfig::new(vec![0.0, 180.0], vec![100.0, 100.0]);
    let out = find_grasp(&obj, &hand, &cur, &[], &settings(2), &TravelCost).unwrap();
    let c = &out.chosen;
    check_chosen(&out);
    assert!((c.target.theta_deg[1] - 180.0).abs() < 1e-6);
}

#[test]
fn fingertip_sets_are_tried_and_named() {
    let obj = box_object();
    let hand = hand3();
    let small = FingertipSet {
        name: "small".into(),
        limits: vec![
            Limits {
                lo_mm: 5.0,
                hi_mm: 30.0
            };
            3
        ],
    };
    let large = FingertipSet {
        name: "large".into(),
        limits: vec![
            Limits {
                lo_mm: 30.0,
                hi_mm: 130.0
            };
            3
        ],
    };
    // Extensions of 50 mm: 15–20 mm above the hand's lower limits, within both sets once
    // refitted (20 and 45–50 mm), so both are searched.
    let current = HandConfig::new(vec![0.0, 120.0, 240.0], vec![50.0, 50.0, 50.0]);
    let out = find_grasp(&obj, &hand, &current, &[small, large], &settings(4), &TravelCost).unwrap();
    assert_eq!(out.fingertip_set, "large");
    assert_eq!(
        out.start.d_mm,
        vec![40.0, 45.0, 45.0],
        "the start is the current one refitted to 'large'"
    );
    assert!(out.reason.contains("'large'"));
}

/// The config's two fingertip sets on the 3-digit hand: the standard tips (the hand's own
/// limits) and the long ones, 20 mm nearer the centre over the same travel.
fn standard_and_long() -> (FingertipSet, FingertipSet) {
    let set = |name: &str, thumb, finger| FingertipSet {
        name: name.into(),
        limits: HandSpec::uniform(3, thumb, finger, 45.0).unwrap().all_limits().to_vec(),
    };
    (
        set("standard", [40.0, 120.0], [35.0, 125.0]),
        set("long", [20.0, 100.0], [15.0, 105.0]),
    )
}

#[test]
fn another_fingertip_set_plans_from_the_carriages_where_they_are() {
    // A 30 mm square: the standard tips cannot come near enough to hold it, the long ones can.
    let o = Outline::new(vec![[-15.0, -15.0], [15.0, -15.0], [15.0, 15.0], [-15.0, 15.0]]).unwrap();
    let obj = GraspObject::new(o, 8.0, 0.5).unwrap();
    let (standard, long) = standard_and_long();
    // The thumb 116 mm out with the standard tips: above the long tips' upper limit (100 mm)
    // as a number, 96 mm with the long tips on the same carriage.
    let current = HandConfig::new(vec![0.0, 165.7, 301.2], vec![116.0, 115.5, 79.7]);
    let planner = PlannerReconfigure {
        method: planner::Method::Exact,
        options: planner::PlanOptions::default(),
    };
    let out = find_grasp(
        &obj,
        &hand3(),
        &current,
        &[standard.clone(), long.clone()],
        &settings(1),
        &planner,
    )
    .unwrap();
    assert_eq!(out.fingertip_set, "long");
    let from = &out.start;
    for (d, want) in from.d_mm.iter().zip([96.0, 95.5, 59.7]) {
        assert!((d - want).abs() < 1e-9, "{:?}", from.d_mm);
    }
    // The same fingertips change nothing, to the bit (24.115 − 1.92 + 1.92 is not 24.115).
    let odd = vec![
        Limits {
            lo_mm: 1.92,
            hi_mm: 100.0
        };
        3
    ];
    let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![24.115, 50.0, 60.0]);
    assert_eq!(grasp::select::refit(&q, &odd, &odd), q);
    // The chosen procedure, replayed from there with the long tips' limits, ends at the target.
    let plan: planner::Plan = serde_json::from_value(out.chosen.plan.procedure.clone()).unwrap();
    let long_hand = HandSpec::new(long.limits.clone(), 45.0).unwrap();
    shared::simulate(&long_hand, from, &plan.instructions, Some(&out.chosen.target)).unwrap();
    // A current that no set fits once refitted is an error naming the sets.
    let (mut short, mut shorter) = (long.clone(), long);
    short.limits[0].hi_mm = 60.0;
    shorter.name = "shorter".into();
    shorter.limits[0].hi_mm = 50.0;
    let e = find_grasp(&obj, &hand3(), &current, &[short, shorter], &settings(1), &planner).unwrap_err();
    let e = e.to_string();
    assert!(
        e.contains("current configuration, refitted to each fingertip set's limits, fits none")
            && e.contains("'long': d_mm[0] = 96 is outside digit 0's limits [20, 60] mm")
            && e.contains("'shorter'"),
        "{e}"
    );
}

#[test]
fn infeasible_hand_reports_the_reasons() {
    let obj = box_object();
    let hand = HandSpec::uniform(3, [0.0, 20.0], [0.0, 20.0], 45.0).unwrap();
    let cur = HandConfig::new(vec![0.0, 120.0, 240.0], vec![10.0, 10.0, 10.0]);
    let e = find_grasp(&obj, &hand, &cur, &[], &settings(1), &TravelCost).unwrap_err();
    match &e {
        GraspError::NoGrasp { rejections, considered } => {
            assert!(rejections.get(Rejection::UnreachableLimits) > 0, "{rejections}");
            assert_eq!(*considered, settings(1).grasps);
            assert_eq!(rejections.total(), *considered, "{rejections}");
        }
        other => panic!("{other}"),
    }
    assert!(e.to_string().contains("unreachable_limits"), "{e}");
}

#[test]
fn bad_inputs_are_clear_errors() {
    let bow = Outline::new(vec![[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]]);
    assert!(bow.unwrap_err().to_string().contains("self-intersecting"));
    let o = Outline::new(vec![[0.0, 0.0], [50.0, 0.0], [50.0, 50.0]]).unwrap();
    assert!(matches!(GraspObject::new(o.clone(), 5.0, -1.0), Err(GraspError::Mu(_))));
    let one = HandSpec::uniform(1, [0.0, 100.0], [0.0, 100.0], 45.0).unwrap();
    let obj = GraspObject::new(o, 5.0, 0.5).unwrap();
    let e = find_grasp(
        &obj,
        &one,
        &HandConfig::new(vec![0.0], vec![50.0]),
        &[],
        &settings(1),
        &TravelCost,
    );
    assert!(matches!(e, Err(GraspError::TooFewDigits(1))));
}

#[test]
fn search_is_reproducible_whatever_the_thread_count() {
    let obj = box_object();
    let samples = sample_boundary(&obj, 2.0).unwrap();
    let opts = SearchOptions {
        grasps: 5000,
        seed: 9,
        measure: Measure::Epsilon,
        digits: 3,
        sample_step_mm: 2.0,
        robust: Some(grasp::search::RobustOptions {
            samples: 4,
            position_sigma_mm: 1.0,
            mu_sigma: 0.05,
        }),
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| search(&samples, &obj.frame(0.5), &opts))
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.viable, two.viable);
    assert_eq!(one.rejections, two.rejections);
    assert_eq!(one.viable.len() + one.rejections.total(), opts.grasps);
    let other = search(&samples, &obj.frame(0.5), &SearchOptions { seed: 10, ..opts });
    assert_ne!(one.viable, other.viable, "another seed, other placements");
}

#[test]
fn robust_quality_is_the_mean_over_perturbed_copies() {
    let obj = box_object();
    let samples = sample_boundary(&obj, 2.0).unwrap();
    let frame = obj.frame(0.5);
    let nominal = SearchOptions {
        grasps: 2000,
        seed: 4,
        measure: Measure::Epsilon,
        digits: 3,
        sample_step_mm: 2.0,
        robust: None,
    };
    let base = search(&samples, &frame, &nominal);
    let robust = |position_sigma_mm: f64, mu_sigma: f64| {
        let opts = SearchOptions {
            robust: Some(grasp::search::RobustOptions {
                samples: 8,
                position_sigma_mm,
                mu_sigma,
            }),
            ..nominal
        };
        search(&samples, &frame, &opts)
    };
    // No noise: every copy is the grasp itself.
    let quiet = robust(0.0, 0.0);
    assert_eq!(quiet.viable.len(), base.viable.len());
    for (q, b) in quiet.viable.iter().zip(&base.viable) {
        assert!((q.quality - b.quality).abs() <= 1e-12 * b.quality, "{q:?} vs {b:?}");
    }
    // Noise: the same viable placements, most with another (mean) quality.
    let noisy = robust(3.0, 0.2);
    assert_eq!(noisy.viable.len(), base.viable.len());
    let changed = noisy
        .viable
        .iter()
        .filter(|g| {
            let b = base.viable.iter().find(|b| b.samples == g.samples).unwrap();
            (b.quality - g.quality).abs() > 1e-12
        })
        .count();
    assert!(changed > noisy.viable.len() / 2, "{changed} of {}", noisy.viable.len());
    assert!(noisy.viable.iter().all(|g| g.quality.is_finite() && g.quality >= 0.0));
    assert!(
        noisy.viable.windows(2).all(|w| w[0].quality >= w[1].quality),
        "sorted by the robust quality"
    );
}

#[test]
fn selection_is_the_same_whatever_the_thread_count() {
    // The centre stage runs in parallel batches of 2 × threads grasps; the band and the
    // candidate limit are applied in rank order, so the choice and the counts agree.
    let obj = box_object();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| find_grasp(&obj, &hand3(), &current3(), &[], &settings(21), &TravelCost).unwrap())
    };
    let (one, three) = (run(1), run(3));
    assert_eq!(one.chosen.centre, three.chosen.centre);
    assert_eq!(one.chosen.target, three.chosen.target);
    assert_eq!(one.rejections, three.rejections);
    assert_eq!(one.candidates_considered, three.candidates_considered);
    assert_eq!(one.candidates_skipped, three.candidates_skipped);
    assert!(
        one.candidates_skipped > 0,
        "the bound skipped nothing: the test shows nothing"
    );
    assert_eq!(one.reason, three.reason);
}

#[test]
fn skipping_candidates_by_the_planners_bound_never_changes_the_choice() {
    // The cell's planner (`exact`, the shipped time model): candidates are planned in the order
    // of `planner::lower_bound` and skipped once the winner and the runner-up beat it. Planning
    // every candidate must choose the same, for the reason's same words (runner-up included).
    let planner = PlannerReconfigure {
        method: planner::Method::Exact,
        options: planner::PlanOptions::default(),
    };
    for (select, seed) in [(Select::Time, 21), (Select::Time, 5), (Select::Report, 21)] {
        let s = GraspSettings {
            select,
            ..settings(seed)
        };
        let obj = box_object();
        let fast = find_grasp(&obj, &hand3(), &current3(), &[], &s, &planner).unwrap();
        let full = find_grasp(&obj, &hand3(), &current3(), &[], &s, &PlanEveryCandidate(&planner)).unwrap();
        assert_eq!(fast.chosen.centre, full.chosen.centre, "{select:?} {seed}");
        assert_eq!(fast.chosen.target, full.chosen.target);
        assert_eq!(fast.chosen.plan, full.chosen.plan);
        assert_eq!(fast.reason, full.reason);
        assert_eq!(full.candidates_skipped, 0);
        assert_eq!(
            fast.candidates_considered + fast.candidates_skipped,
            full.candidates_considered
        );
        // (With the report's rule the bound counts presses, and most candidates need two.)
        assert!(
            select == Select::Report || fast.candidates_skipped > 0,
            "{select:?} {seed}: nothing skipped of {}",
            full.candidates_considered
        );
        assert_eq!(
            fast.rejections.get(Rejection::SlowerThanChosen) > 0,
            fast.planned_grasps < full.planned_grasps
        );
    }
}

#[test]
fn a_squeeze_leaves_every_digit_room_to_close_past_the_contact() {
    const R: f64 = 42.0;
    // A round object (an octagon of circumradius R = 42 mm, fingertips of 8 mm), for a hand
    // whose lower limits (40/35 mm) lie near its contacts (measured: the plain search leaves
    // 2.1 mm of room past the contact, the squeezed one 10.7 mm). With a squeeze of 10 mm every digit of the chosen target must be
    // able to close its clearance plus 10 mm and stay within its lower limit; without one the
    // unconstrained search picks a target some digit of which has less room.
    let octagon: Vec<[f64; 2]> = (0..8)
        .map(|i| {
            let a = (45.0 * i as f64 + 22.5).to_radians();
            [R * a.cos(), R * a.sin()]
        })
        .collect();
    let obj = GraspObject::new(Outline::new(octagon).unwrap(), 8.0, 0.5).unwrap();
    let hand = hand3();
    let room = |s: &GraspSettings| {
        let out = find_grasp(&obj, &hand, &current3(), &[], s, &TravelCost).unwrap();
        let c = &out.chosen;
        // The chosen centre passes the exact check with the squeeze.
        let problem = s.centre_problem(&c.contacts, c.thumb, hand.all_limits(), hand.gamma_deg(), obj.mu());
        assert_eq!(check_centre(&problem, c.centre), Ok(()));
        (0..3)
            .map(|k| c.target.d_mm[k] - s.clearance_mm - hand.limits(k).lo_mm)
            .fold(f64::INFINITY, f64::min)
    };
    let plain = settings(11);
    let squeezed = GraspSettings {
        squeeze_mm: 10.0,
        ..settings(11)
    };
    let (r0, r10) = (room(&plain), room(&squeezed));
    assert!(
        r10 >= 10.0 - 1e-6,
        "room past the contact {r10:.3} mm < the 10 mm squeeze"
    );
    assert!(
        r0 < 10.0,
        "the plain search already left {r0:.3} mm: the test shows nothing"
    );
}

#[test]
fn the_squeeze_comes_from_the_cells_closing_travel() {
    let mut cell = shared::CellConfig::default();
    cell.arm.grasp_open_mm = 15.0;
    cell.grasp.pregrasp_clearance_mm = 5.0;
    assert_eq!(
        GraspSettings::from_config(&cell, Select::Time).unwrap().squeeze_mm,
        10.0
    );
    cell.arm.grasp_open_mm = 3.0;
    assert_eq!(GraspSettings::from_config(&cell, Select::Time).unwrap().squeeze_mm, 0.0);
}

#[test]
fn a_centre_keeping_a_finger_as_it_is_saves_its_press() {
    // From the simulated hand's start, (0, 120, 240)°, (80, 70, 90) mm, a generic target
    // changes both finger angles: two presses (the best special or random centre needs
    // 13.68 s, measured). Among the centres of the quality band, those that leave one finger
    // at its current angle and relative extension need one press, and with the cell's
    // planner one of them is the fastest.
    let planner = PlannerReconfigure {
        method: planner::Method::Exact,
        options: planner::PlanOptions::default(),
    };
    let current = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let s = GraspSettings {
        max_candidates: 120,
        ..settings(21)
    };
    let out = find_grasp(&box_object(), &hand3(), &current, &[], &s, &planner).unwrap();
    let c = &out.chosen;
    assert_eq!(c.kind, CentreKind::KeepsFinger, "{}", out.reason);
    assert_eq!(c.plan.presses, 1, "{}", out.reason);
    let kept: Vec<usize> = (1..3)
        .filter(|&j| {
            (c.target.theta_deg[j] - current.theta_deg[j]).abs() < 1e-6
                && ((c.target.d_mm[j] - c.target.d_mm[0]) - (current.d_mm[j] - current.d_mm[0])).abs() < 1e-6
        })
        .collect();
    assert_eq!(kept.len(), 1, "{:?}", c.target);
    check_chosen(&out);
}
