//! The planner's time model derived from the arm's motion model agrees with the
//! modelled (and, since the simulated arm runs the motion model, simulated) durations of
//! whole procedures it was not derived from.

use arm::calibrate::{calibrate, errors, sample_procedures};
use arm::plan::Cell;
use shared::{ArmSection, CellGeometry, HandConfig, HandSpec, Instruction};

fn samples(spec: &HandSpec, count: usize, seed: u64) -> Vec<(HandConfig, Vec<Instruction>)> {
    let options = planner::PlanOptions {
        budget: std::time::Duration::from_millis(50),
        ..planner::PlanOptions::default()
    };
    sample_procedures(spec, count, seed, &options)
}

#[test]
fn derived_time_model_is_within_ten_percent_on_unseen_procedures() {
    let spec = HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap();
    let (geom, arm) = (CellGeometry::default(), ArmSection::default());
    let cell = Cell {
        geom: &geom,
        arm: &arm,
        hand: &spec,
    };
    let train = samples(&spec, 30, 1);
    let test = samples(&spec, 30, 2);
    assert!(train.len() >= 20 && test.len() >= 20);
    let cal = calibrate(&cell, &geom.photo_pose, &train, 10.0).unwrap();
    assert!((cal.model.rotate_deg_s - arm.rotate_deg_s).abs() < 1e-9);
    let e = errors(&cell, &geom.photo_pose, &test, &cal.model).unwrap();
    let worst = e.iter().copied().fold(0.0, f64::max);
    let mean = e.iter().sum::<f64>() / e.len() as f64;
    println!(
        "{:?} train worst {:.3} mean {:.3}; test worst {worst:.3} mean {mean:.3}",
        cal.model, cal.worst_error, cal.mean_error
    );
    assert!(
        worst < 0.10,
        "worst relative error {worst:.3} (mean {mean:.3}) with {:?}",
        cal.model
    );
}
