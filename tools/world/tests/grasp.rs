//! A real grasp through the world: the bundled apple's true footprint on the table, the
//! simulated arm hosted on the world's hand (loopback protocol, `TcpDriver`), the hand's
//! motor turned by the serial driver through the pty. The arm plans the grasp on the
//! apple's silhouette (what vision sees, larger than the footprint), lowers, the closing
//! turn stops at contact (the driver reports `Contact`), the lift takes the apple off
//! the table when `mu` times the grip force holds its weight, and it is carried to the
//! drop-off and let go there. With a low `mu` the same grasp slips at the lift.

mod common;

use arm::driver::TcpDriver;
use arm::execute::execute;
use arm::grasp::GraspRequest;
use arm::plan::{Cell, GraspStep};
use arm::sim::SimArmOptions;
use common::{rig_physics, spec};
use hand::{Belief, TurnOutcome};
use shared::{ArmSection, CellGeometry, HandConfig};
use std::path::Path;
use std::sync::Arc;
use world::object::{ObjectSpec, ObjectTruth, Physics};

const OBJECTS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/objects");
/// The apple's image pose moved into the pick-up zone.
const AT: [f64; 3] = [400.0, 0.0, 0.0];

/// The apple's silhouette (vision's outline) placed like its footprint.
fn silhouette() -> Vec<[f64; 2]> {
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(Path::new(OBJECTS).join("objects.json")).unwrap()).unwrap();
    let e = doc["images"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["name"] == "apple")
        .unwrap();
    let ring: Vec<[f64; 2]> = serde_json::from_value(e["outline_m"].clone()).unwrap();
    ring.iter()
        .map(|p| [p[0] * 1000.0 + AT[0], p[1] * 1000.0 + AT[1]])
        .collect()
}

struct Run {
    /// The object after each grasp step (the last report of that step).
    after: Vec<(GraspStep, ObjectTruth)>,
    contact_shortfall_mm: Option<f64>,
    placed: ObjectSpec,
}

fn grasp(mu: f64) -> Run {
    // pre-grasp: every fingertip 2 mm (min_gap) + 8 mm (radius) outside the silhouette
    let d0 = 66.0;
    let start = HandConfig::new(vec![0.0, 120.0, 240.0], vec![d0; 3]);
    let physics = Physics {
        mu,
        ..Physics::default()
    };
    let r = rig_physics(spec(), start.clone(), "", 41, 50.0, physics);
    let world = Arc::new(r.world);
    let apple = ObjectSpec::from_metadata(Path::new(OBJECTS), "013_apple.png", 68.0)
        .unwrap()
        .moved(AT);
    world.place_object(&apple).unwrap();
    let (geom, arm) = (CellGeometry::default(), ArmSection::default());
    let sim = world::arm_host::start_arm(
        world.clone(),
        SimArmOptions {
            geom: geom.clone(),
            arm,
            hand: r.spec.clone(),
            start: geom.photo_pose,
            time_scale: 50.0,
            bind: "127.0.0.1:0".into(),
        },
    )
    .unwrap();
    assert_eq!(
        world.arm_pose(),
        Some(geom.photo_pose),
        "the arm's start pose reaches the world"
    );
    let mut hand = hand::Driver::open(
        hand::DriverConfig::from_section(&r.section),
        r.spec.clone(),
        hand::VolatileMemory::default(),
    )
    .unwrap();
    hand.assume(Belief::known(&start, None)).unwrap();
    let cell = Cell {
        geom: &geom,
        arm: &arm,
        hand: &r.spec,
    };
    // the thumb's lower limit is 40: close to 41, past the apple's contacts (about 46)
    let req = GraspRequest {
        centre_mm: [apple.pose[0], apple.pose[1]],
        yaw_deg: 0.0,
        object_mm: silhouette(),
        object_height_mm: apple.height_mm,
        close_mm: Some(d0 - 41.0),
    };
    let plan = cell.plan_grasp(&geom.photo_pose, &start, &req, 10.0).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut arm_driver = TcpDriver::connect(&sim.addr().to_string(), &geom, &dir.path().join("arm.seq")).unwrap();
    let mut shortfall = None;
    let mut motor = |delta: f64| {
        let rep = hand.turn_mm(delta, delta < 0.0).map_err(|e| e.to_string())?;
        if let TurnOutcome::Contact { shortfall_mm } = rep.outcome {
            shortfall = Some(shortfall_mm);
        }
        Ok(())
    };
    let mut after = Vec::new();
    let w = world.clone();
    execute(&plan, &mut arm_driver, &mut motor, &mut |_, s| {
        if let Some(g) = s.grasp {
            after.push((g, w.object().unwrap()));
        }
    })
    .unwrap();
    for (g, o) in &after {
        eprintln!(
            "mu {mu}: after {g:?}: x {:.2} y {:.2} z {:.1} yaw {:.1} held {} slipped {} contacts {:?}",
            o.x_mm, o.y_mm, o.z_mm, o.yaw_deg, o.held, o.slipped, o.contacts
        );
    }
    eprintln!(
        "mu {mu}: closing shortfall {shortfall:?} mm; hand {:?}",
        world.truth().d_mm
    );
    Run {
        after,
        contact_shortfall_mm: shortfall,
        placed: apple,
    }
}

fn last(run: &Run, step: GraspStep) -> &ObjectTruth {
    &run.after.iter().rev().find(|(g, _)| *g == step).unwrap().1
}

#[test]
fn the_apple_is_squeezed_lifted_carried_and_let_go_at_the_drop_off() {
    let run = grasp(0.5);
    // the footprint is smaller than the silhouette the grasp was planned on: the close
    // stops at contact, short of the planned 25 mm
    let s = run.contact_shortfall_mm.expect("the closing turn ends at contact");
    assert!(s > 1.0 && s < 20.0, "shortfall {s} mm");
    let closed = last(&run, GraspStep::Close);
    assert!(!closed.held && closed.contacts.len() >= 2, "{closed:?}");
    // pushed a little while the digits closed, still on the table
    let moved = (closed.x_mm - run.placed.pose[0]).hypot(closed.y_mm - run.placed.pose[1]);
    assert!(moved < 5.0 && closed.z_mm == 0.0, "{moved} {closed:?}");
    let lifted = last(&run, GraspStep::Lift);
    assert!(lifted.held && !lifted.slipped && lifted.z_mm > 50.0, "{lifted:?}");
    assert_eq!(
        (lifted.x_mm, lifted.y_mm),
        (closed.x_mm, closed.y_mm),
        "a vertical lift"
    );
    // carried to the drop-off (0, 550, yaw 90): the apple's offset from the hand centre turned with it
    let geom = CellGeometry::default();
    let placed = last(&run, GraspStep::Place);
    assert!(placed.held, "{placed:?}");
    // the hand centre of the grasp is the apple's placed position (the request's centre)
    let (dx, dy) = (closed.x_mm - run.placed.pose[0], closed.y_mm - run.placed.pose[1]);
    let yaw = geom.drop_off.yaw_deg.to_radians();
    let expect = [
        geom.drop_off.x_mm + dx * yaw.cos() - dy * yaw.sin(),
        geom.drop_off.y_mm + dx * yaw.sin() + dy * yaw.cos(),
    ];
    assert!(
        (placed.x_mm - expect[0]).abs() < 1e-6 && (placed.y_mm - expect[1]).abs() < 1e-6,
        "{placed:?} vs {expect:?}"
    );
    assert!((placed.yaw_deg - (run.placed.pose[2] + 90.0)).abs() < 1e-6);
    let opened = last(&run, GraspStep::Open);
    assert!(!opened.held && !opened.slipped && opened.z_mm == 0.0, "{opened:?}");
    assert!((opened.x_mm - expect[0]).abs() < 1e-6, "dropped where it was carried");
}

#[test]
fn with_low_friction_the_apple_slips_at_the_lift_and_stays_on_the_table() {
    // 68 g: m (g + a) = 0.068 × 10.31 = 0.70 N; three digits at 5 N hold it from mu 0.047
    let run = grasp(0.03);
    assert!(run.contact_shortfall_mm.is_some());
    let closed = last(&run, GraspStep::Close);
    let lifted = last(&run, GraspStep::Lift);
    assert!(!lifted.held && lifted.slipped && lifted.z_mm == 0.0, "{lifted:?}");
    assert_eq!((lifted.x_mm, lifted.y_mm), (closed.x_mm, closed.y_mm));
    let end = last(&run, GraspStep::Retreat);
    assert!(
        !end.held && (end.x_mm - closed.x_mm).abs() < 1e-9,
        "it never left the pick-up zone: {end:?}"
    );
}

#[test]
fn the_hosted_arm_adjusts_the_worlds_hand_press_turn_rotate_release() {
    // the arm's knob pushes and wrist turns act on the world's fingers; the motor turn
    // goes through the serial driver and moves every digit but the pressed one
    let start = HandConfig::new(vec![0.0, 120.0, 240.0], vec![60.0, 60.0, 60.0]);
    let r = rig_physics(spec(), start.clone(), "", 43, 50.0, Physics::default());
    let world = Arc::new(r.world);
    let (geom, arm) = (CellGeometry::default(), ArmSection::default());
    let sim = world::arm_host::start_arm(
        world.clone(),
        SimArmOptions {
            geom: geom.clone(),
            arm,
            hand: r.spec.clone(),
            start: geom.photo_pose,
            time_scale: 50.0,
            bind: "127.0.0.1:0".into(),
        },
    )
    .unwrap();
    let mut hand = hand::Driver::open(
        hand::DriverConfig::from_section(&r.section),
        r.spec.clone(),
        hand::VolatileMemory::default(),
    )
    .unwrap();
    hand.assume(Belief::known(&start, None)).unwrap();
    let cell = Cell {
        geom: &geom,
        arm: &arm,
        hand: &r.spec,
    };
    use shared::Instruction::*;
    let procedure = [
        Press { finger: 1 },
        Turn { delta_mm: 10.0 },
        Rotate {
            finger: 1,
            to_deg: 95.0,
        },
        Release { finger: 1 },
    ];
    let plan = cell.plan_procedure(&geom.photo_pose, &start, &procedure, 10.0).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut arm_driver = TcpDriver::connect(&sim.addr().to_string(), &geom, &dir.path().join("arm.seq")).unwrap();
    let w = world.clone();
    let mut pressed_seen = Vec::new();
    let mut motor = |delta: f64| {
        // the driver believes finger 1 is pressed, as the world says it is
        let t = w.truth();
        hand.assume(Belief::known(&t.to_config(), t.pressed))
            .map_err(|e| e.to_string())?;
        hand.turn_mm(delta, false).map(|_| ()).map_err(|e| e.to_string())
    };
    execute(&plan, &mut arm_driver, &mut motor, &mut |_, _| {
        pressed_seen.push(world.truth().pressed)
    })
    .unwrap();
    assert!(
        pressed_seen.contains(&Some(1)),
        "the knob pushed into the face pressed finger 1"
    );
    let t = world.truth();
    assert_eq!(t.pressed, None, "let go at the end");
    let target = HandConfig::new(vec![0.0, 95.0, 240.0], vec![70.0, 60.0, 70.0]);
    let (dd, dt) = t.to_config().max_difference(&target);
    assert!(dd < 1e-6 && dt < 1e-6, "world's hand {t:?}, target {target:?}");
    assert!(world.nudge(1).unwrap(), "finger 1 re-engaged");
    let p = world.arm_pose().unwrap();
    let end = plan.end_pose();
    assert!((p.x_mm - end.x_mm).abs() < 1e-6 && (p.yaw_deg - end.yaw_deg).abs() < 1e-6);
}
