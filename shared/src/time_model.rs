//! Modelled duration of an adjustment procedure.

use crate::Instruction;
use serde::{Deserialize, Serialize};

/// The planner's time model (the `[time_model]` table of `config/cell.toml`).
///
/// Duration of a procedure, summed instruction by instruction:
///
/// ```text
/// press j   : press_s (+ switch_s when j differs from the finger pressed before it,
///             the first press of a procedure included: the arm presents another knob)
/// release j : release_s
/// turn x    : |x| / motor_mm_s
/// rotate a  : |a - theta_j| / rotate_deg_s
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeModel {
    /// Bring a knob to the wall and press it, seconds.
    pub press_s: f64,
    /// Release the knob and retract, seconds.
    pub release_s: f64,
    /// Present another finger to the wall, seconds.
    pub switch_s: f64,
    /// Fingertip speed when the motor turns, mm/s.
    pub motor_mm_s: f64,
    /// Speed of a finger's rotation about the hand axis, degrees/s.
    pub rotate_deg_s: f64,
}

/// A time model with a field that is not a positive finite number.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("time_model.{field} = {value}: must be a finite number {rule}")]
pub struct TimeModelError {
    /// The field.
    pub field: &'static str,
    /// The value given.
    pub value: f64,
    /// `> 0` or `>= 0`.
    pub rule: &'static str,
}

impl Default for TimeModel {
    /// The figures of `config/cell.toml` as shipped, derived from the arm's motion model
    /// by `cellctl calibrate-time` (the `[arm]` defaults, the 3-digit `hand.toml`).
    fn default() -> Self {
        Self {
            press_s: 0.95,
            release_s: 0.95,
            switch_s: 2.46,
            motor_mm_s: 10.0,
            rotate_deg_s: 30.0,
        }
    }
}

impl TimeModel {
    /// Check every field: durations `>= 0`, speeds `> 0`.
    pub fn validate(&self) -> Result<(), TimeModelError> {
        for (field, value) in [
            ("press_s", self.press_s),
            ("release_s", self.release_s),
            ("switch_s", self.switch_s),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(TimeModelError {
                    field,
                    value,
                    rule: ">= 0",
                });
            }
        }
        for (field, value) in [("motor_mm_s", self.motor_mm_s), ("rotate_deg_s", self.rotate_deg_s)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(TimeModelError {
                    field,
                    value,
                    rule: "> 0",
                });
            }
        }
        Ok(())
    }

    /// Modelled duration of `steps`, starting from the angles `theta_deg`, in seconds.
    pub fn duration(&self, theta_deg: &[f64], steps: &[Instruction]) -> f64 {
        let mut theta = theta_deg.to_vec();
        let mut last_pressed: Option<usize> = None;
        let mut t = 0.0;
        for ins in steps {
            t += match *ins {
                Instruction::Press { finger } => {
                    let switch = if last_pressed == Some(finger) {
                        0.0
                    } else {
                        self.switch_s
                    };
                    last_pressed = Some(finger);
                    self.press_s + switch
                }
                Instruction::Release { .. } => self.release_s,
                Instruction::Turn { delta_mm } => delta_mm.abs() / self.motor_mm_s,
                Instruction::Rotate { finger, to_deg } => {
                    let dt = (to_deg - theta[finger]).abs() / self.rotate_deg_s;
                    theta[finger] = to_deg;
                    dt
                }
            };
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Instruction::*;

    #[test]
    fn duration_sums_each_instruction() {
        let m = TimeModel {
            press_s: 2.0,
            release_s: 1.0,
            switch_s: 4.0,
            motor_mm_s: 10.0,
            rotate_deg_s: 20.0,
        };
        let steps = [
            Press { finger: 1 },
            Rotate {
                finger: 1,
                to_deg: 100.0,
            },
            Turn { delta_mm: -30.0 },
            Release { finger: 1 },
            Turn { delta_mm: 10.0 },
            Press { finger: 1 },
            Release { finger: 1 },
            Press { finger: 2 },
            Release { finger: 2 },
        ];
        // press 1: 2+4, rotate 60°: 3, turn 3, release 1, turn 1, press 1 again: 2, release 1, press 2: 2+4, release 1
        let t = m.duration(&[0.0, 40.0, 200.0], &steps);
        assert!(
            (t - (6.0 + 3.0 + 3.0 + 1.0 + 1.0 + 2.0 + 1.0 + 6.0 + 1.0)).abs() < 1e-12,
            "{t}"
        );
    }

    #[test]
    fn invalid_fields_are_named() {
        let m = TimeModel {
            motor_mm_s: 0.0,
            ..TimeModel::default()
        };
        assert_eq!(m.validate().unwrap_err().field, "motor_mm_s");
        let m = TimeModel {
            press_s: f64::NAN,
            ..TimeModel::default()
        };
        assert!(m.validate().unwrap_err().to_string().contains("press_s"));
    }
}
