//! The hand: number of digits, extension limits per digit, minimum angular gap.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// Closed interval of extensions `[lo_mm, hi_mm]` of one digit, in millimetres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    /// Smallest extension (fingertip closest to the hand centre).
    pub lo_mm: f64,
    /// Largest extension.
    pub hi_mm: f64,
}

impl Limits {
    /// Whether `d_mm` lies in the closed interval, allowing [`crate::DIST_TOL_MM`].
    pub fn contains(&self, d_mm: f64) -> bool {
        d_mm >= self.lo_mm - crate::DIST_TOL_MM && d_mm <= self.hi_mm + crate::DIST_TOL_MM
    }
}

/// A validated hand: `digits` in `1..=8`, one [`Limits`] per digit (thumb first),
/// and the minimum angle `gamma_deg` between neighbouring digits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandSpec {
    digits: usize,
    limits: Vec<Limits>,
    gamma_deg: f64,
}

/// Errors of hand specifications; each names the field and the value.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum HandError {
    /// `digits` outside `1..=8`.
    #[error("hand.digits = {0}: a hand has 1 to 8 digits")]
    Digits(usize),
    /// An interval whose ends are not finite, start below 0 or are not ordered.
    #[error("hand.{field} = [{lo}, {hi}]: limits must be finite with 0 <= lo < hi")]
    Limits {
        /// Which field (`thumb_mm`, `finger_mm`, `limits_mm[i]`).
        field: String,
        /// Lower end given.
        lo: f64,
        /// Upper end given.
        hi: f64,
    },
    /// Both `limits_mm` and `thumb_mm` / `finger_mm`: two sets of limits.
    #[error(
        "hand: limits_mm and thumb_mm / finger_mm are both given; give the limits one way (limits_mm per digit, or \
         thumb_mm and finger_mm)"
    )]
    Contradictory,
    /// `limits_mm` has the wrong number of entries.
    #[error("hand.limits_mm has {got} entries, expected one per digit ({digits})")]
    LimitsCount {
        /// Entries given.
        got: usize,
        /// Digits of the hand.
        digits: usize,
    },
    /// A required field is missing.
    #[error("hand.{0} is missing")]
    Missing(&'static str),
    /// `gamma_deg` out of range or too large for the number of digits.
    #[error("hand.gamma_deg = {gamma}: must be in (0, 360/digits] = (0, {max}] for {digits} digits")]
    Gamma {
        /// Value given.
        gamma: f64,
        /// Largest value that leaves room for all digits.
        max: f64,
        /// Digits of the hand.
        digits: usize,
    },
    /// `fingertip_radius_mm` not positive.
    #[error("hand.fingertip_radius_mm = {0}: must be a positive number of millimetres")]
    FingertipRadius(f64),
    /// The file could not be read or parsed.
    #[error("{path}: {message}")]
    File {
        /// Path of the file.
        path: String,
        /// What went wrong.
        message: String,
    },
}

impl HandSpec {
    /// A hand from explicit per-digit limits (thumb first).
    pub fn new(limits: Vec<Limits>, gamma_deg: f64) -> Result<Self, HandError> {
        let digits = limits.len();
        if !(1..=8).contains(&digits) {
            return Err(HandError::Digits(digits));
        }
        for (i, l) in limits.iter().enumerate() {
            check_interval(&format!("limits_mm[{i}]"), [l.lo_mm, l.hi_mm])?;
        }
        let max = 360.0 / digits as f64;
        if !(gamma_deg.is_finite() && gamma_deg > 0.0 && gamma_deg <= max + 1e-9) {
            return Err(HandError::Gamma {
                gamma: gamma_deg,
                max,
                digits,
            });
        }
        Ok(Self {
            digits,
            limits,
            gamma_deg,
        })
    }

    /// A hand whose fingers share one interval and whose thumb has its own.
    pub fn uniform(digits: usize, thumb_mm: [f64; 2], finger_mm: [f64; 2], gamma_deg: f64) -> Result<Self, HandError> {
        if !(1..=8).contains(&digits) {
            return Err(HandError::Digits(digits));
        }
        check_interval("thumb_mm", thumb_mm)?;
        check_interval("finger_mm", finger_mm)?;
        let mut limits = vec![Limits {
            lo_mm: thumb_mm[0],
            hi_mm: thumb_mm[1],
        }];
        limits.extend((1..digits).map(|_| Limits {
            lo_mm: finger_mm[0],
            hi_mm: finger_mm[1],
        }));
        Self::new(limits, gamma_deg)
    }

    /// Number of digits `n` (thumb included).
    pub fn digits(&self) -> usize {
        self.digits
    }

    /// Limits of digit `i`.
    pub fn limits(&self, i: usize) -> Limits {
        self.limits[i]
    }

    /// All limits, thumb first.
    pub fn all_limits(&self) -> &[Limits] {
        &self.limits
    }

    /// Minimum angle between neighbouring digits, degrees.
    pub fn gamma_deg(&self) -> f64 {
        self.gamma_deg
    }
}

fn check_interval(field: &str, [lo, hi]: [f64; 2]) -> Result<(), HandError> {
    if lo.is_finite() && hi.is_finite() && lo < hi && lo >= 0.0 {
        Ok(())
    } else {
        Err(HandError::Limits {
            field: field.to_string(),
            lo,
            hi,
        })
    }
}

/// The hand as written in `config/hand.toml` or in the `hand` object of a planner
/// problem (JSON): the limits either per digit (`limits_mm`) or as `thumb_mm` and
/// `finger_mm`, never both.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandFile {
    /// Number of digits, thumb included (1..=8).
    pub digits: usize,
    /// Thumb extension limits `[lo, hi]`, millimetres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thumb_mm: Option<[f64; 2]>,
    /// Finger extension limits `[lo, hi]`, millimetres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub finger_mm: Option<[f64; 2]>,
    /// Minimum angular gap between neighbouring digits, degrees (default 45).
    #[serde(default = "default_gamma")]
    pub gamma_deg: f64,
    /// Optional per-digit limits, thumb first.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits_mm: Option<Vec<[f64; 2]>>,
    /// Fingertip radius, millimetres (only in `hand.toml`; the planner does not need it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fingertip_radius_mm: Option<f64>,
}

fn default_gamma() -> f64 {
    45.0
}

impl HandFile {
    /// Validate into a [`HandSpec`].
    pub fn to_spec(&self) -> Result<HandSpec, HandError> {
        if let Some(r) = self.fingertip_radius_mm
            && !(r.is_finite() && r > 0.0)
        {
            return Err(HandError::FingertipRadius(r));
        }
        match &self.limits_mm {
            Some(_) if self.thumb_mm.is_some() || self.finger_mm.is_some() => Err(HandError::Contradictory),
            Some(list) => {
                if !(1..=8).contains(&self.digits) {
                    return Err(HandError::Digits(self.digits));
                }
                if list.len() != self.digits {
                    return Err(HandError::LimitsCount {
                        got: list.len(),
                        digits: self.digits,
                    });
                }
                let mut limits = Vec::with_capacity(list.len());
                for (i, &iv) in list.iter().enumerate() {
                    check_interval(&format!("limits_mm[{i}]"), iv)?;
                    limits.push(Limits {
                        lo_mm: iv[0],
                        hi_mm: iv[1],
                    });
                }
                HandSpec::new(limits, self.gamma_deg)
            }
            None => {
                let thumb = self.thumb_mm.ok_or(HandError::Missing("thumb_mm"))?;
                let finger = match (self.finger_mm, self.digits) {
                    (Some(f), _) => f,
                    (None, 1) => thumb,
                    (None, _) => return Err(HandError::Missing("finger_mm")),
                };
                HandSpec::uniform(self.digits, thumb, finger, self.gamma_deg)
            }
        }
    }

    /// The fingertip radius, required where contacts are computed.
    pub fn fingertip_radius(&self) -> Result<f64, HandError> {
        self.fingertip_radius_mm
            .ok_or(HandError::Missing("fingertip_radius_mm"))
    }

    /// Read a hand from a TOML file (`config/hand.toml`) or a JSON file holding either
    /// the hand object itself or an object with a `hand` key.
    pub fn load(path: &Path) -> Result<Self, HandError> {
        let err = |message: String| HandError::File {
            path: path.display().to_string(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let is_json = path.extension().is_some_and(|e| e == "json") || text.trim_start().starts_with('{');
        let file: HandFile = if is_json {
            let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
            let v = v.get("hand").cloned().unwrap_or(v);
            serde_json::from_value(v).map_err(|e| err(e.to_string()))?
        } else {
            toml::from_str(&text).map_err(|e| err(e.to_string()))?
        };
        file.to_spec().map_err(|e| err(e.to_string()))?;
        Ok(file)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_mm_or_thumb_and_finger_never_both() {
        let f: HandFile = serde_json::from_str(r#"{"digits": 2, "limits_mm": [[0, 200], [20, 180]]}"#).unwrap();
        let s = f.to_spec().unwrap();
        assert_eq!(
            s.limits(1),
            Limits {
                lo_mm: 20.0,
                hi_mm: 180.0
            }
        );
        assert_eq!(s.gamma_deg(), 45.0);
        let both: HandFile = serde_json::from_str(
            r#"{"digits": 2, "thumb_mm": [1, 2], "finger_mm": [3, 4], "limits_mm": [[0, 200], [20, 180]]}"#,
        )
        .unwrap();
        let e = both.to_spec().unwrap_err().to_string();
        assert!(e.contains("limits_mm and thumb_mm / finger_mm are both given"), "{e}");
    }

    #[test]
    fn errors_name_field_and_value() {
        let f: HandFile = serde_json::from_str(r#"{"digits": 3, "thumb_mm": [10, 5], "finger_mm": [0, 4]}"#).unwrap();
        let e = f.to_spec().unwrap_err().to_string();
        assert!(e.contains("thumb_mm") && e.contains("10"), "{e}");
        let f: HandFile = serde_json::from_str(r#"{"digits": 9, "thumb_mm": [0, 5], "finger_mm": [0, 4]}"#).unwrap();
        assert_eq!(f.to_spec().unwrap_err(), HandError::Digits(9));
        let f: HandFile =
            serde_json::from_str(r#"{"digits": 5, "thumb_mm": [0, 5], "finger_mm": [0, 4], "gamma_deg": 80}"#).unwrap();
        assert!(f.to_spec().unwrap_err().to_string().contains("gamma_deg = 80"));
        let e = serde_json::from_str::<HandFile>(r#"{"digits": 2, "thumb": [0, 5]}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("thumb"), "{e}");
    }
}
