//! How long the cell waits for an answer before it takes its actors for hung, short of the
//! answer timeout: an adjustment step, a measurement, a computation.
//!
//! An actor busy with a request does not come round its loop, so it sends no heartbeat
//! until the request ends: a hung one and one inside a long motion look alike. For an
//! adjustment step the cell knows how long the motion should take, from the planner's
//! time model (`[time_model]`, [`TimeModel::duration`]): with `t` that duration,
//!
//! ```text
//! deadline = factor · t + margin        (never past the answer timeout)
//! ```
//!
//! `factor` (`[cell] step_timeout_factor`, ≥ 1) absorbs a model that is off by that much;
//! `margin` (`[cell] step_timeout_margin_s`, ≥ 2 s) covers what a driver does on its own
//! before it reports a fault (the hand driver's resends and reconnection). A measurement
//! (the reconciliation of a step) moves nothing and gets the margin alone. A computation (the
//! photograph with its polygon, the grasp search, the plan) gets `[cell] compute_timeout_s`.
//! Homing and the grasp motion keep the answer timeout: no model of their duration.

use shared::cell_graph::CellGraph;
use shared::{Instruction, TimeModel};
use std::time::Duration;

/// The deadlines' parameters (see the module's documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Deadlines {
    /// The planner's time model.
    pub time: TimeModel,
    /// Multiplier of the modelled duration.
    pub factor: f64,
    /// Added to it.
    pub margin: Duration,
    /// The deadline of a computation.
    pub compute: Duration,
}

impl Deadlines {
    /// The deadlines of a cell's config: `[cell] step_timeout_factor`,
    /// `step_timeout_margin_s` and `compute_timeout_s` (checked by [`CellGraph::check`]),
    /// `[time_model]`.
    pub fn of_config(cell: &CellGraph, time: &TimeModel) -> Self {
        Self {
            time: *time,
            factor: cell.step_timeout_factor,
            margin: Duration::from_secs_f64(cell.step_timeout_margin_s),
            compute: Duration::from_secs_f64(cell.compute_timeout_s),
        }
    }

    /// The deadline of `instruction` carried out from the angles `theta_deg` (a press
    /// counted with the switch to its finger: the longest it may take).
    pub fn of_step(&self, theta_deg: &[f64], instruction: &Instruction) -> Duration {
        let t = self.time.duration(theta_deg, std::slice::from_ref(instruction));
        self.margin + Duration::from_secs_f64(self.factor * t)
    }

    /// The deadline of a measurement (nothing moves): the margin.
    pub fn of_measure(&self) -> Duration {
        self.margin
    }

    /// The deadline of a computation (photograph and polygon, grasp search, plan).
    pub fn of_compute(&self) -> Duration {
        self.compute
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Instruction::*;

    fn deadline() -> Deadlines {
        Deadlines {
            time: TimeModel {
                press_s: 1.0,
                release_s: 0.5,
                switch_s: 2.0,
                motor_mm_s: 10.0,
                rotate_deg_s: 30.0,
            },
            factor: 3.0,
            margin: Duration::from_secs(10),
            compute: Duration::from_secs(5),
        }
    }

    #[test]
    fn each_step_gets_factor_times_its_modelled_duration_plus_the_margin() {
        let d = deadline();
        let theta = [0.0, 90.0, 200.0];
        // press with its switch: 3 s modelled
        assert_eq!(d.of_step(&theta, &Press { finger: 1 }), Duration::from_secs(19));
        assert_eq!(d.of_step(&theta, &Release { finger: 1 }), Duration::from_secs_f64(11.5));
        // 40 mm at 10 mm/s
        assert_eq!(d.of_step(&theta, &Turn { delta_mm: -40.0 }), Duration::from_secs(22));
        // 90° → 150° at 30°/s
        let r = d.of_step(
            &theta,
            &Rotate {
                finger: 1,
                to_deg: 150.0,
            },
        );
        assert!((r.as_secs_f64() - 16.0).abs() < 1e-9, "{r:?}");
        assert_eq!(d.of_measure(), Duration::from_secs(10));
        assert_eq!(d.of_compute(), Duration::from_secs(5));
    }

    #[test]
    fn the_shipped_config_gives_a_press_well_under_the_answer_timeout() {
        let d = Deadlines::of_config(&CellGraph::default(), &TimeModel::default());
        let press = d.of_step(&[0.0, 120.0], &Press { finger: 1 });
        // 3 × (0.95 + 2.46) + 30 s
        assert!((press.as_secs_f64() - 40.23).abs() < 1e-9, "{press:?}");
    }
}
