//! Execution of a motion plan through an [`ArmDriver`], with the motor turns handed to
//! the hand's driver and every finished step reported (for the journal).

use crate::driver::{ArmDriver, DriverError};
use crate::plan::{MotionPlan, Step, StepKind};

/// Tolerances between the plan's start and the arm's pose before anything moves.
pub const START_TOL_MM: f64 = 1.0;
/// Yaw tolerance of the start check, degrees.
pub const START_TOL_DEG: f64 = 0.5;

/// Why an execution stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExecError {
    /// The arm is not where the plan starts: nothing moved.
    #[error("the arm is at {actual:?}, the plan starts at {planned:?}: nothing moved")]
    NotAtStart {
        /// The arm's pose.
        actual: shared::PoseMm,
        /// The plan's start.
        planned: shared::PoseMm,
    },
    /// The driver failed at a step.
    #[error("step {step}: {source}")]
    Driver {
        /// 1-based step.
        step: usize,
        /// Cause.
        source: DriverError,
    },
    /// A move ended short (stopped) or elsewhere than planned.
    #[error("step {step}: the arm stopped at {reached:?}, short of {planned:?}")]
    Short {
        /// 1-based step.
        step: usize,
        /// Pose reached.
        reached: shared::PoseMm,
        /// Pose planned.
        planned: shared::PoseMm,
    },
    /// The motor turn failed.
    #[error("step {step}: motor turn: {message}")]
    Motor {
        /// 1-based step.
        step: usize,
        /// The hand driver's message.
        message: String,
    },
}

/// What an execution measured.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExecReport {
    /// Steps done.
    pub steps: usize,
    /// Sum of the controller's move durations, seconds.
    pub arm_s: f64,
}

/// Run `plan`: check the start pose, then each step in order. `motor(delta_mm)` turns
/// the hand's motor; `done(index, step)` is called after each step has finished.
pub fn execute(
    plan: &MotionPlan,
    driver: &mut dyn ArmDriver,
    motor: &mut dyn FnMut(f64) -> Result<(), String>,
    done: &mut dyn FnMut(usize, &Step),
) -> Result<ExecReport, ExecError> {
    let actual = driver.pose().map_err(|source| ExecError::Driver { step: 0, source })?;
    let p = plan.start;
    if (actual.x_mm - p.x_mm).hypot(actual.y_mm - p.y_mm) > START_TOL_MM
        || (actual.z_mm - p.z_mm).abs() > START_TOL_MM
        || (actual.yaw_deg - p.yaw_deg).abs() > START_TOL_DEG
    {
        return Err(ExecError::NotAtStart { actual, planned: p });
    }
    let mut report = ExecReport::default();
    for (i, step) in plan.steps.iter().enumerate() {
        match &step.kind {
            StepKind::Move { speed, .. } => {
                let r = driver
                    .move_to(&step.pose, *speed)
                    .map_err(|source| ExecError::Driver { step: i + 1, source })?;
                let q = r.pose;
                if r.stopped
                    || (q.x_mm - step.pose.x_mm).hypot(q.y_mm - step.pose.y_mm) > 0.01
                    || (q.yaw_deg - step.pose.yaw_deg).abs() > 0.01
                {
                    return Err(ExecError::Short {
                        step: i + 1,
                        reached: q,
                        planned: step.pose,
                    });
                }
                report.arm_s += r.duration_s;
            }
            StepKind::Motor { delta_mm } => {
                motor(*delta_mm).map_err(|message| ExecError::Motor { step: i + 1, message })?;
            }
        }
        report.steps += 1;
        done(i, step);
    }
    Ok(report)
}
