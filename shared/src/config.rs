//! A hand configuration `Q = (theta, d)` (report eq. 8) and its validity rules.

use crate::{ANGLE_TOL_DEG, HandSpec};
use serde::{Deserialize, Serialize};

/// One configuration of the hand: the angle of every digit (`theta_deg[0] = 0`, the
/// thumb) and the extension of every digit, in millimetres.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandConfig {
    /// Angle of each digit, degrees, counter-clockwise from the thumb.
    pub theta_deg: Vec<f64>,
    /// Extension of each digit from the hand centre, millimetres.
    pub d_mm: Vec<f64>,
}

/// Why a configuration is not valid for a hand; each names the digit and the value.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum ConfigError {
    /// `theta_deg` or `d_mm` does not have one entry per digit.
    #[error("{field} has {got} entries, the hand has {digits} digits")]
    Length {
        /// `theta_deg` or `d_mm`.
        field: &'static str,
        /// Entries given.
        got: usize,
        /// Digits of the hand.
        digits: usize,
    },
    /// A value is NaN or infinite.
    #[error("{field}[{digit}] = {value} is not a finite number")]
    NotFinite {
        /// `theta_deg` or `d_mm`.
        field: &'static str,
        /// Digit index.
        digit: usize,
        /// Value given.
        value: f64,
    },
    /// The thumb's angle is not 0.
    #[error("theta_deg[0] = {0}: the thumb is fixed at 0°")]
    Thumb(f64),
    /// An extension outside the digit's limits.
    #[error("d_mm[{digit}] = {value} is outside digit {digit}'s limits [{lo}, {hi}] mm")]
    Extension {
        /// Digit index.
        digit: usize,
        /// Value given.
        value: f64,
        /// Lower limit.
        lo: f64,
        /// Upper limit.
        hi: f64,
    },
    /// A finger's angle outside `[0°, 360°)`: angles are measured counter-clockwise from the
    /// thumb, once round.
    #[error("theta_deg[{digit}] = {value}: a finger's angle lies in [0°, 360°), counter-clockwise from the thumb")]
    Angle {
        /// Digit index, as given.
        digit: usize,
        /// Value given.
        value: f64,
    },
    /// Two neighbouring digits closer than gamma (the thumb counts at 0° and 360°).
    #[error(
        "digits {a} and {b} are {gap:.3}° apart, less than gamma = {gamma}° (theta_deg must increase counter-clockwise from the thumb)"
    )]
    Gap {
        /// First digit (counter-clockwise order).
        a: usize,
        /// Next digit (`0` stands for the thumb at 360°).
        b: usize,
        /// Angle between them.
        gap: f64,
        /// The hand's gamma.
        gamma: f64,
    },
}

/// `(θ_0, …, θ_n-1) | (d_0, …, d_n-1)`, degrees and millimetres to three decimals: how
/// the operator's tools print a configuration.
impl std::fmt::Display for HandConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = |v: &[f64]| v.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>().join(", ");
        write!(f, "({}) | ({})", v(&self.theta_deg), v(&self.d_mm))
    }
}

impl HandConfig {
    /// A configuration from its two vectors (not validated; see [`HandConfig::validate`]).
    pub fn new(theta_deg: Vec<f64>, d_mm: Vec<f64>) -> Self {
        Self { theta_deg, d_mm }
    }

    /// Number of digits described.
    pub fn digits(&self) -> usize {
        self.d_mm.len()
    }

    /// Check the configuration against a hand: lengths, thumb at 0°, every extension
    /// inside its limits, angles increasing with every neighbouring pair (the thumb at
    /// both 0° and 360°) at least `gamma` apart.
    pub fn validate(&self, hand: &HandSpec) -> Result<(), ConfigError> {
        self.validate_angles(hand)?;
        for (i, &d) in self.d_mm.iter().enumerate() {
            let l = hand.limits(i);
            if !l.contains(d) {
                return Err(ConfigError::Extension {
                    digit: i,
                    value: d,
                    lo: l.lo_mm,
                    hi: l.hi_mm,
                });
            }
        }
        Ok(())
    }

    /// The angular half of [`HandConfig::validate`] (lengths and finiteness included).
    pub fn validate_angles(&self, hand: &HandSpec) -> Result<(), ConfigError> {
        let n = hand.digits();
        for (field, v) in [("theta_deg", &self.theta_deg), ("d_mm", &self.d_mm)] {
            if v.len() != n {
                return Err(ConfigError::Length {
                    field,
                    got: v.len(),
                    digits: n,
                });
            }
            if let Some((digit, &value)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(ConfigError::NotFinite { field, digit, value });
            }
        }
        self.check_angle_range()?;
        let gamma = hand.gamma_deg();
        for a in 0..n {
            let b = (a + 1) % n;
            let next = if b == 0 { 360.0 } else { self.theta_deg[b] };
            let gap = next - self.theta_deg[a];
            if n > 1 && gap < gamma - ANGLE_TOL_DEG {
                return Err(ConfigError::Gap { a, b, gap, gamma });
            }
        }
        Ok(())
    }

    /// The thumb at 0° and every finite finger angle in `[0°, 360°)` (no order asked; a
    /// non-finite one is [`ConfigError::NotFinite`]'s): what holds of a configuration before
    /// its fingers are put in order.
    pub fn check_angle_range(&self) -> Result<(), ConfigError> {
        if let Some(&t) = self.theta_deg.first()
            && t.abs() > ANGLE_TOL_DEG
        {
            return Err(ConfigError::Thumb(t));
        }
        match self
            .theta_deg
            .iter()
            .enumerate()
            .skip(1)
            .find(|(_, t)| t.is_finite() && !(0.0..360.0).contains(*t))
        {
            Some((digit, &value)) => Err(ConfigError::Angle { digit, value }),
            None => Ok(()),
        }
    }

    /// Largest difference to `other` in extensions (mm) and angles (degrees).
    pub fn max_difference(&self, other: &HandConfig) -> (f64, f64) {
        let dd = self
            .d_mm
            .iter()
            .zip(&other.d_mm)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let dt = self
            .theta_deg
            .iter()
            .zip(&other.theta_deg)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        (dd, dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hand3() -> HandSpec {
        HandSpec::uniform(3, [0.0, 200.0], [20.0, 180.0], 45.0).unwrap()
    }

    #[test]
    fn valid_configuration_passes() {
        HandConfig::new(vec![0.0, 45.0, 315.0], vec![0.0, 20.0, 180.0])
            .validate(&hand3())
            .unwrap();
    }

    #[test]
    fn rejections_name_the_problem() {
        let h = hand3();
        let e = HandConfig::new(vec![0.0, 40.0, 200.0], vec![0.0, 20.0, 180.0])
            .validate(&h)
            .unwrap_err();
        assert!(matches!(e, ConfigError::Gap { a: 0, b: 1, .. }), "{e}");
        let e = HandConfig::new(vec![0.0, 100.0, 330.0], vec![0.0, 20.0, 180.0])
            .validate(&h)
            .unwrap_err();
        assert!(matches!(e, ConfigError::Gap { a: 2, b: 0, .. }), "{e}");
        let e = HandConfig::new(vec![0.0, 200.0, 100.0], vec![0.0, 20.0, 180.0])
            .validate(&h)
            .unwrap_err();
        assert!(matches!(e, ConfigError::Gap { a: 1, b: 2, .. }), "{e}");
        let e = HandConfig::new(vec![0.0, 100.0, 200.0], vec![0.0, 19.0, 180.0])
            .validate(&h)
            .unwrap_err();
        assert!(e.to_string().contains("d_mm[1] = 19"), "{e}");
        let e = HandConfig::new(vec![1.0, 100.0, 200.0], vec![0.0, 20.0, 180.0])
            .validate(&h)
            .unwrap_err();
        assert_eq!(e, ConfigError::Thumb(1.0));
        let e = HandConfig::new(vec![0.0, 100.0], vec![0.0, 20.0, 180.0])
            .validate(&h)
            .unwrap_err();
        assert!(matches!(e, ConfigError::Length { field: "theta_deg", .. }));
    }
}
