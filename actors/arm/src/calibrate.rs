//! The planner's `[time_model]` derived from the arm's motion model.
//!
//! Each sample procedure is planned into arm motions ([`Cell::plan_procedure`]) and
//! every step's modelled duration is attributed to the time model's terms:
//!
//! ```text
//! press_s      = Σ (contact + press moves)            / presses
//! release_s    = Σ (release + retreat moves)          / releases
//! switch_s     = Σ (transit, turn, approach moves)    / presses of another finger than
//!                                                       the one pressed before (the first
//!                                                       press of a procedure included)
//! rotate_deg_s = Σ |rotation| / Σ (rotate moves)       (= arm.rotate_deg_s)
//! motor_mm_s   : the hand's, kept as given
//! ```
//!
//! so that the time model reproduces the total motion time of the samples on average;
//! [`Calibration::worst_error`] says how far single procedures are from it.

use crate::plan::{Cell, Label, PlanError, StepKind};
use rand::{Rng, SeedableRng};
use shared::{HandConfig, HandSpec, Instruction, PoseMm, TimeModel};

/// The calibration's sample procedures: `count` seeded random pairs
/// ([`random_pairs`]) planned with the report's method, each with the configuration it
/// starts from (pairs without a plan are left out). The report's method is
/// deterministic (the exact one depends on its time budget), so a seed always gives the
/// same samples.
pub fn sample_procedures(
    hand: &HandSpec,
    count: usize,
    seed: u64,
    options: &planner::PlanOptions,
) -> Vec<(HandConfig, Vec<Instruction>)> {
    random_pairs(hand, count, seed)
        .into_iter()
        .filter_map(|(start, target)| {
            let problem = planner::Problem {
                hand: hand.clone(),
                start: start.clone(),
                target,
            };
            planner::plan(&problem, planner::Method::Paper, options)
                .ok()
                .map(|p| (start, p.instructions))
        })
        .collect()
}

/// `count` seeded random pairs of valid configurations (start, target) of `hand`: angles
/// with every gap at least gamma, extensions uniform within the limits.
pub fn random_pairs(hand: &HandSpec, count: usize, seed: u64) -> Vec<(HandConfig, HandConfig)> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let n = hand.digits();
    let one = |rng: &mut rand_chacha::ChaCha8Rng| {
        let free = 360.0 - hand.gamma_deg() * n as f64;
        let w: Vec<f64> = (0..n).map(|_| rng.gen_range(0.05..1.0)).collect();
        let total: f64 = w.iter().sum();
        let mut th = vec![0.0];
        for k in 1..n {
            th.push(th[k - 1] + hand.gamma_deg() + free * w[k - 1] / total);
        }
        let d = (0..n)
            .map(|k| {
                let l = hand.limits(k);
                rng.gen_range(l.lo_mm..=l.hi_mm)
            })
            .collect();
        HandConfig::new(th, d)
    };
    (0..count).map(|_| (one(&mut rng), one(&mut rng))).collect()
}

/// The derived model and how well it fits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// The derived time model.
    pub model: TimeModel,
    /// Procedures used.
    pub samples: usize,
    /// Largest `|modelled - planned| / planned` over the samples.
    pub worst_error: f64,
    /// Mean of the same.
    pub mean_error: f64,
}

/// Relative errors of `model` against the arm's plans of `samples`.
pub fn errors(
    cell: &Cell<'_>,
    start: &PoseMm,
    samples: &[(HandConfig, Vec<Instruction>)],
    model: &TimeModel,
) -> Result<Vec<f64>, PlanError> {
    samples
        .iter()
        .map(|(q, proc)| {
            let plan = cell.plan_procedure(start, q, proc, model.motor_mm_s)?;
            let modelled = model.duration(&q.theta_deg, proc);
            Ok((modelled - plan.duration_s).abs() / plan.duration_s.max(1e-9))
        })
        .collect()
}

/// Derive the time model from `samples` (start configuration, procedure), each planned
/// from the arm pose `start`; `motor_mm_s` is the hand's motor speed.
pub fn calibrate(
    cell: &Cell<'_>,
    start: &PoseMm,
    samples: &[(HandConfig, Vec<Instruction>)],
    motor_mm_s: f64,
) -> Result<Calibration, PlanError> {
    let (mut press, mut release, mut switch, mut rot_s, mut rot_deg) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut n_press, mut n_release, mut n_switch) = (0usize, 0usize, 0usize);
    for (q, proc) in samples {
        let plan = cell.plan_procedure(start, q, proc, motor_mm_s)?;
        let mut last = None;
        for ins in proc {
            match *ins {
                Instruction::Press { finger } => {
                    n_press += 1;
                    if last != Some(finger) {
                        n_switch += 1;
                    }
                    last = Some(finger);
                }
                Instruction::Release { .. } => n_release += 1,
                _ => {}
            }
        }
        let mut prev_yaw = start.yaw_deg;
        for s in &plan.steps {
            if let StepKind::Move { label, .. } = s.kind {
                match label {
                    Label::Contact | Label::Press => press += s.duration_s,
                    Label::Release | Label::Retreat | Label::BackOff => release += s.duration_s,
                    Label::Transit | Label::Turn | Label::Approach => switch += s.duration_s,
                    Label::Rotate => {
                        rot_s += s.duration_s;
                        rot_deg += (s.pose.yaw_deg - prev_yaw).abs();
                    }
                    Label::Grasp => {}
                }
            }
            prev_yaw = s.pose.yaw_deg;
        }
    }
    let per = |t: f64, n: usize| if n == 0 { 0.0 } else { t / n as f64 };
    let model = TimeModel {
        press_s: per(press, n_press),
        release_s: per(release, n_release),
        switch_s: per(switch, n_switch),
        motor_mm_s,
        rotate_deg_s: if rot_s > 0.0 {
            rot_deg / rot_s
        } else {
            cell.arm.rotate_deg_s
        },
    };
    let e = errors(cell, start, samples, &model)?;
    Ok(Calibration {
        model,
        samples: samples.len(),
        worst_error: e.iter().copied().fold(0.0, f64::max),
        mean_error: e.iter().sum::<f64>() / e.len().max(1) as f64,
    })
}
