//! Motion plans of random procedures in random cells, each checked by the independent
//! validator; face choice when the nearest face is blocked; impossible presses.

use arm::plan::{Cell, PlanError, StepKind};
use arm::validate::validate_plan;
use proptest::prelude::*;
use shared::{ArmSection, CellGeometry, Face, FaceKind, HandConfig, HandSpec, Instruction, PoseMm};

fn hand(n: usize) -> HandSpec {
    HandSpec::uniform(n, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap()
}

/// Angles with every gap at least 45°: the free 360 - 45 n degrees split by weights.
fn angles(n: usize, w: &[f64]) -> Vec<f64> {
    let free = 360.0 - 45.0 * n as f64;
    let total: f64 = w[..n].iter().sum();
    let mut th = vec![0.0];
    for k in 1..n {
        th.push(th[k - 1] + 45.0 + free * w[k - 1] / total);
    }
    th
}

/// A long wall at distance `dist` from the base axis, normal towards the base at `alpha`.
fn wall(alpha_deg: f64, dist: f64) -> Face {
    let (s, c) = alpha_deg.to_radians().sin_cos();
    let foot = [dist * c, dist * s];
    let t = [-s, c];
    Face {
        name: "wall".into(),
        kind: FaceKind::Wall,
        from_mm: [foot[0] - 700.0 * t[0], foot[1] - 700.0 * t[1]],
        to_mm: [foot[0] + 700.0 * t[0], foot[1] + 700.0 * t[1]],
        z_mm: [0.0, 600.0],
        press: true,
    }
}

fn base_box() -> Vec<Face> {
    CellGeometry::default()
        .faces
        .into_iter()
        .filter(|f| f.kind == FaceKind::Base)
        .collect()
}

/// The planner's procedure: the report's method, or the exact one where Algorithm 1
/// finds no path within its limits (`None` when neither finds one in its budget).
fn try_planned(n: usize, start: &HandConfig, target: &HandConfig) -> Option<Vec<Instruction>> {
    let problem = planner::Problem {
        hand: hand(n),
        start: start.clone(),
        target: target.clone(),
    };
    let options = planner::PlanOptions {
        budget: std::time::Duration::from_millis(50),
        ..planner::PlanOptions::default()
    };
    planner::plan(&problem, planner::Method::Paper, &options)
        .or_else(|_| planner::plan(&problem, planner::Method::Exact, &options))
        .ok()
        .map(|p| p.instructions)
}

fn planned(n: usize, start: &HandConfig, target: &HandConfig) -> Vec<Instruction> {
    try_planned(n, start, target).expect("the planner finds a procedure")
}

/// The draws of a random procedure in a random cell.
#[derive(Debug, Clone)]
struct Params {
    n: usize,
    ws: Vec<f64>,
    wt: Vec<f64>,
    ds: Vec<f64>,
    dt: Vec<f64>,
    alpha: f64,
    dist: f64,
    with_base: bool,
    start_angle: f64,
    start_r: f64,
}

prop_compose! {
    fn params()(
        n in 2usize..=4,
        ws in prop::collection::vec(0.05f64..1.0, 4),
        wt in prop::collection::vec(0.05f64..1.0, 4),
        ds in prop::collection::vec(0.0f64..1.0, 4),
        dt in prop::collection::vec(0.0f64..1.0, 4),
        alpha in -180.0f64..180.0,
        dist in 520.0f64..750.0,
        with_base in any::<bool>(),
        start_angle in -150.0f64..150.0,
        start_r in 0.0f64..1.0,
    ) -> Params {
        Params { n, ws, wt, ds, dt, alpha, dist, with_base, start_angle, start_r }
    }
}

/// A random procedure (start and target configurations, the planner's procedure between
/// them) in a random cell (a wall at `dist` whose normal points at the base from
/// `alpha`, with or without the base's box), and a start pose of the arm anywhere on the
/// free side, often behind the base from the wall.
struct Case {
    spec: HandSpec,
    start: HandConfig,
    target: HandConfig,
    procedure: Vec<Instruction>,
    geom: CellGeometry,
    pose: PoseMm,
}

/// The case `p` draws; `None` when the planner finds no procedure (its own limits).
fn case(p: &Params) -> Option<Case> {
    let (n, spec) = (p.n, hand(p.n));
    let d = |u: &[f64]| {
        (0..n)
            .map(|k| {
                let l = spec.limits(k);
                l.lo_mm + u[k] * (l.hi_mm - l.lo_mm)
            })
            .collect::<Vec<_>>()
    };
    let start = HandConfig::new(angles(n, &p.ws), d(&p.ds));
    let target = HandConfig::new(angles(n, &p.wt), d(&p.dt));
    let procedure = try_planned(n, &start, &target)?;
    let mut faces = vec![wall(p.alpha, p.dist)];
    if p.with_base {
        faces.extend(base_box());
    }
    let r = 300.0 + p.start_r * (p.dist - 530.0);
    let (s, c) = (p.alpha + p.start_angle).to_radians().sin_cos();
    Some(Case {
        spec,
        start,
        target,
        procedure,
        geom: CellGeometry {
            faces,
            ..CellGeometry::default()
        },
        pose: PoseMm {
            x_mm: r * c,
            y_mm: r * s,
            z_mm: 450.0,
            yaw_deg: 0.0,
        },
    })
}

proptest! {
    // 24 cases by default; PROPTEST_CASES=N for a longer run
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(24),
        ..ProptestConfig::default()
    })]

    /// Every plan for a random procedure in a random cell passes the validator: every
    /// pose and sweep clear, the pressed knob at the press depth, the rotation keeping
    /// it on the face, the hand at the procedure's configurations.
    #[test]
    fn random_procedures_in_random_cells_validate(p in params()) {
        let c = case(&p);
        prop_assume!(c.is_some(), "the planner found no procedure (its own limits)");
        let Case { spec, start, target, procedure, geom, pose } = c.unwrap();
        let arm = ArmSection::default();
        let cell = Cell { geom: &geom, arm: &arm, hand: &spec };
        let plan = cell.plan_procedure(&pose, &start, &procedure, 10.0).unwrap();
        validate_plan(&cell, &plan, &procedure).unwrap();
        let (dd, dth) = plan.end_hand().max_difference(&target);
        prop_assert!(dd < 1e-6 && dth < 1e-6);
        let presses = procedure.iter().filter(|i| matches!(i, Instruction::Press { .. })).count();
        let press_moves = plan.steps.iter().filter(|s| matches!(s.kind, StepKind::Move { label: arm::plan::Label::Press, .. })).count();
        prop_assert_eq!(presses, press_moves);
    }

    /// A procedure's plan halted anywhere inside one of its moves (an e-stop): the pose
    /// is located on the plan ([`arm::locate`]) with the hand's state there, and the rest
    /// of the procedure planned from that pose and state passes the validator and ends
    /// at the target (a knob left near its face backs off first); inside a rotate, the
    /// rotate planned again from there reaches its angle.
    #[test]
    fn a_plan_halted_inside_any_move_is_replanned_from_there_and_validates(
        p in params(),
        pick in 0.0f64..1.0,
        t in 0.02f64..0.98,
    ) {
        let c = case(&p);
        prop_assume!(c.is_some(), "the planner found no procedure (its own limits)");
        let Case { spec, start, target, procedure, geom, pose } = c.unwrap();
        let arm = ArmSection::default();
        let cell = Cell { geom: &geom, arm: &arm, hand: &spec };
        let plan = cell.plan_procedure(&pose, &start, &procedure, 10.0).unwrap();
        let moves: Vec<usize> = (0..plan.steps.len()).filter(|&i| matches!(plan.steps[i].kind, StepKind::Move { .. })).collect();
        prop_assume!(!moves.is_empty(), "a procedure of motor turns only");
        let k = moves[((pick * moves.len() as f64) as usize).min(moves.len() - 1)];
        let a = if k == 0 { plan.start } else { plan.steps[k - 1].pose };
        let b = plan.steps[k].pose;
        let cut = arm::locate::lerp(&a, &b, t);
        let trace = shared::simulate(&spec, &start, &procedure, None).unwrap();
        let i = plan.steps[k].instruction.expect("an adjustment step");
        // the arm actor records (and locates on) one instruction's plan at a time
        let first = (0..plan.steps.len()).find(|&s| plan.steps[s].instruction == Some(i)).unwrap();
        let last = (0..plan.steps.len()).rfind(|&s| plan.steps[s].instruction == Some(i)).unwrap();
        let sub = plan.slice(first, last);
        let pressed_before = if first == 0 { None } else { plan.steps[first - 1].pressed };
        let at = arm::locate::locate(&cell, &sub, pressed_before, &cut, arm::actor::POSE_TOL).expect("on the plan");
        let near = |p: &PoseMm| {
            let tol = arm::actor::POSE_TOL;
            (p.x_mm - cut.x_mm).abs() < tol && (p.y_mm - cut.y_mm).abs() < tol
                && (p.z_mm - cut.z_mm).abs() < tol && (p.yaw_deg - cut.yaw_deg).abs() < tol
        };
        match at.place {
            arm::locate::Place::Inside { step, fraction } => {
                prop_assert_eq!(step, k - first);
                prop_assert!((fraction - t).abs() < 1e-6, "{} for {}", fraction, t);
            }
            // a short move: the cut is within the tolerance of one of its ends
            other => prop_assert!(near(&a) || near(&b), "{:?} for a cut inside move {}", other, k),
        }
        match (at.pressed, procedure[i]) {
            (Some(j), Instruction::Rotate { finger, to_deg }) => {
                prop_assert_eq!(j, finger);
                let p = cell.plan_held(&cut, &at.hand, j, &procedure[i], 10.0).unwrap();
                prop_assert!((p.end_hand().theta_deg[j] - to_deg).abs() < 1e-9);
            }
            // the very end of the press (within the tolerance): pressed
            (Some(j), Instruction::Press { finger }) if near(&b) => prop_assert_eq!(j, finger),
            (Some(j), other) => prop_assert!(false, "finger {} pressed inside {:?}", j, other),
            (None, ins) => {
                // not pressed: before the press of the episode, or released already
                let from = match ins {
                    Instruction::Press { .. } => i,
                    Instruction::Release { .. } => i + 1,
                    other => return Err(TestCaseError::fail(format!("nothing pressed inside {other:?}"))),
                };
                let before = if from == 0 { &start } else { &trace[from - 1] };
                let (dd, dth) = at.hand.max_difference(before);
                prop_assert!(dd < 1e-9 && dth < 1e-9, "located {:?}, the procedure has {:?}", at.hand, before);
                let rest = &procedure[from..];
                if !rest.is_empty() {
                    let p = cell.plan_procedure(&cut, &at.hand, rest, 10.0).unwrap();
                    validate_plan(&cell, &p, rest).unwrap();
                    let (dd, dth) = p.end_hand().max_difference(&target);
                    prop_assert!(dd < 1e-6 && dth < 1e-6);
                }
            }
        }
    }
}

fn three_finger_case() -> (HandSpec, HandConfig, Vec<Instruction>) {
    let spec = hand(3);
    let start = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let target = HandConfig::new(vec![0.0, 100.0, 200.0], vec![60.0, 90.0, 70.0]);
    let procedure = planned(3, &start, &target);
    (spec, start, procedure)
}

#[test]
fn a_blocked_nearest_wall_makes_the_arm_use_another() {
    let (spec, start, procedure) = three_finger_case();
    let arm = ArmSection::default();
    // the south wall is nearest to the start pose; a post (a fixture's two faces, not
    // pressable) stands 100 mm in front of it where the hand would press
    let mut geom = CellGeometry {
        faces: vec![wall(-90.0, 600.0), wall(180.0, 600.0)],
        ..CellGeometry::default()
    };
    geom.faces[1].name = "west".into();
    let pose = PoseMm {
        x_mm: 0.0,
        y_mm: -330.0,
        z_mm: 450.0,
        yaw_deg: 0.0,
    };
    let cell = Cell {
        geom: &geom,
        arm: &arm,
        hand: &spec,
    };
    let free = cell.plan_procedure(&pose, &start, &procedure, 10.0).unwrap();
    let first_press = |plan: &arm::plan::MotionPlan| {
        plan.steps
            .iter()
            .find(|s| matches!(s.kind, StepKind::Move { touch: Some(_), .. }))
            .map(|s| match s.kind {
                StepKind::Move {
                    touch: Some((_, f)), ..
                } => f,
                _ => unreachable!(),
            })
    };
    assert_eq!(first_press(&free), Some(0), "the nearest wall when nothing blocks it");
    for (i, (a, b)) in [([-20.0, -500.0], [20.0, -500.0]), ([20.0, -520.0], [-20.0, -520.0])]
        .into_iter()
        .enumerate()
    {
        geom.faces.push(Face {
            name: format!("post{i}"),
            kind: FaceKind::Fixture,
            from_mm: a,
            to_mm: b,
            z_mm: [0.0, 600.0],
            press: false,
        });
    }
    let cell = Cell {
        geom: &geom,
        arm: &arm,
        hand: &spec,
    };
    let plan = cell.plan_procedure(&pose, &start, &procedure, 10.0).unwrap();
    assert_eq!(first_press(&plan), Some(1), "the west wall instead");
    validate_plan(&cell, &plan, &procedure).unwrap();
}

#[test]
fn an_unreachable_wall_fails_before_anything_moves() {
    let (spec, start, procedure) = three_finger_case();
    let arm = ArmSection::default();
    let geom = CellGeometry {
        faces: vec![wall(0.0, 1200.0)],
        ..CellGeometry::default()
    };
    let cell = Cell {
        geom: &geom,
        arm: &arm,
        hand: &spec,
    };
    let e = cell
        .plan_procedure(&geom.photo_pose, &start, &procedure, 10.0)
        .unwrap_err();
    let PlanError::PressImpossible {
        instruction, reasons, ..
    } = &e
    else {
        panic!("{e}")
    };
    let first_press = procedure
        .iter()
        .position(|i| matches!(i, Instruction::Press { .. }))
        .unwrap();
    assert_eq!(*instruction, first_press + 1);
    let text = e.to_string();
    assert!(text.contains("wall") && text.contains("arm.reach_mm"), "{text}");
    assert_eq!(reasons.len(), 1, "{reasons:?}");
    // no face at all
    let geom = CellGeometry {
        faces: vec![],
        ..CellGeometry::default()
    };
    let cell = Cell {
        geom: &geom,
        arm: &arm,
        hand: &spec,
    };
    let e = cell
        .plan_procedure(&geom.photo_pose, &start, &procedure, 10.0)
        .unwrap_err();
    assert!(e.to_string().contains("no face with press = true"), "{e}");
    // a bad procedure is named as such
    let e = cell
        .plan_procedure(&geom.photo_pose, &start, &[Instruction::Release { finger: 1 }], 10.0)
        .unwrap_err();
    assert!(matches!(e, PlanError::Procedure(_)), "{e}");
}

/// The validator is not a rubber stamp: tampered plans are rejected, each for its reason.
#[test]
fn the_validator_rejects_tampered_plans() {
    let (spec, start, procedure) = three_finger_case();
    let (geom, arm) = (CellGeometry::default(), ArmSection::default());
    let cell = Cell {
        geom: &geom,
        arm: &arm,
        hand: &spec,
    };
    let plan = cell.plan_procedure(&geom.photo_pose, &start, &procedure, 10.0).unwrap();
    validate_plan(&cell, &plan, &procedure).unwrap();
    let index = |label: arm::plan::Label| {
        plan.steps
            .iter()
            .position(|s| matches!(s.kind, StepKind::Move { label: l, .. } if l == label))
            .unwrap()
    };
    let press = index(arm::plan::Label::Press);
    let rotate = index(arm::plan::Label::Rotate);
    let nudge = |i: usize, f: &dyn Fn(&mut PoseMm)| {
        let mut p = plan.clone();
        for s in &mut p.steps[i..] {
            if s.pose == plan.steps[i].pose {
                f(&mut s.pose);
            }
        }
        f(&mut p.steps[i].pose);
        validate_plan(&cell, &p, &procedure).unwrap_err().to_string()
    };
    // pushed 3 mm deeper than the press depth (the inward normal is the press's direction)
    let (dx, dy) = {
        let (c, p) = (plan.steps[press - 1].pose, plan.steps[press].pose);
        let l = (p.x_mm - c.x_mm).hypot(p.y_mm - c.y_mm);
        ((p.x_mm - c.x_mm) / l, (p.y_mm - c.y_mm) / l)
    };
    let e = nudge(press, &|p| {
        p.x_mm += 3.0 * dx;
        p.y_mm += 3.0 * dy;
    });
    assert!(e.contains("beyond press_depth_mm") || e.contains("mm from face"), "{e}");
    // not pushed in far enough: the finger would not disengage
    let e = nudge(press, &|p| {
        p.x_mm -= 1.0 * dx;
        p.y_mm -= 1.0 * dy;
    });
    assert!(e.contains("knobs pushed in"), "{e}");
    // pressed at a slant: the finger's axis is off the normal
    let e = nudge(press, &|p| p.yaw_deg += 2.0);
    assert!(!e.is_empty(), "{e}");
    // a rotate that ends 5° short leaves the hand away from the procedure
    let mut p = plan.clone();
    p.steps[rotate].pose.yaw_deg -= 5.0;
    assert!(validate_plan(&cell, &p, &procedure).is_err());
    // a move straight across the base axis, and back
    let transit = plan
        .steps
        .iter()
        .find(|s| matches!(s.kind, StepKind::Move { .. }))
        .unwrap();
    let mut p = plan.clone();
    let across = arm::plan::Step {
        pose: PoseMm {
            x_mm: -300.0,
            ..geom.photo_pose
        },
        instruction: Some(0),
        ..transit.clone()
    };
    let back = arm::plan::Step {
        pose: geom.photo_pose,
        ..across.clone()
    };
    p.steps.splice(0..0, [across, back]);
    let e = validate_plan(&cell, &p, &procedure).unwrap_err().to_string();
    assert!(e.starts_with("step 1") && e.contains("arm.reach_mm"), "{e}");
    // a motor step that moves the arm
    let mut p = plan.clone();
    let motor = p
        .steps
        .iter()
        .position(|s| matches!(s.kind, StepKind::Motor { .. }))
        .unwrap();
    p.steps[motor].pose.z_mm += 10.0;
    let e = validate_plan(&cell, &p, &procedure).unwrap_err().to_string();
    assert!(e.contains("motor"), "{e}");
    // a step dropped: an instruction goes missing
    let mut p = plan.clone();
    p.steps.retain(|s| !matches!(s.kind, StepKind::Motor { .. }));
    assert!(validate_plan(&cell, &p, &procedure).is_err());
}

#[test]
fn a_configured_press_face_is_used_even_when_another_is_nearer() {
    let (spec, start, procedure) = three_finger_case();
    let arm = ArmSection::default();
    let geom = CellGeometry {
        press_face: "west_wall".into(),
        ..CellGeometry::default()
    };
    geom.validate().unwrap();
    let cell = Cell {
        geom: &geom,
        arm: &arm,
        hand: &spec,
    };
    let plan = cell.plan_procedure(&geom.photo_pose, &start, &procedure, 10.0).unwrap();
    let west = geom.faces.iter().position(|f| f.name == "west_wall").unwrap();
    assert!(plan.steps.iter().all(|s| match s.kind {
        StepKind::Move {
            touch: Some((_, f)), ..
        } => f == west,
        _ => true,
    }));
    assert!(
        plan.steps
            .iter()
            .any(|s| matches!(s.kind, StepKind::Move { touch: Some(_), .. }))
    );
    validate_plan(&cell, &plan, &procedure).unwrap();
}
