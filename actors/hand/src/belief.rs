//! What the driver believes about the hand: every digit's extension and angle, each
//! possibly unknown, which finger is pressed, and which fingers' engagement is unverified.

use serde::{Deserialize, Serialize};
use shared::HandConfig;

/// The believed configuration. `None` is "unknown" (after a reset, an interrupted
/// rotation, or on a fresh state directory); homing makes everything known again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Belief {
    /// Angle of each digit, degrees (`theta_deg[0] = Some(0)` always: the thumb is fixed).
    pub theta_deg: Vec<Option<f64>>,
    /// Extension of each digit, millimetres.
    pub d_mm: Vec<Option<f64>>,
    /// The finger held against the wall (disengaged), if any.
    pub pressed: Option<usize>,
    /// Fingers released but not yet verified engaged (a nudge by the arm verifies them).
    pub unverified: Vec<usize>,
}

impl Belief {
    /// Nothing known about a hand of `digits` digits (the thumb's angle is always 0).
    pub fn unknown(digits: usize) -> Self {
        let mut theta_deg = vec![None; digits];
        if digits > 0 {
            theta_deg[0] = Some(0.0);
        }
        Self {
            theta_deg,
            d_mm: vec![None; digits],
            pressed: None,
            unverified: Vec::new(),
        }
    }

    /// A fully known belief from a configuration.
    pub fn known(q: &HandConfig, pressed: Option<usize>) -> Self {
        Self {
            theta_deg: q.theta_deg.iter().map(|&t| Some(t)).collect(),
            d_mm: q.d_mm.iter().map(|&d| Some(d)).collect(),
            pressed,
            unverified: Vec::new(),
        }
    }

    /// Number of digits.
    pub fn digits(&self) -> usize {
        self.d_mm.len()
    }

    /// The configuration, when every angle and extension is known.
    pub fn config(&self) -> Option<HandConfig> {
        Some(HandConfig::new(
            self.theta_deg.iter().copied().collect::<Option<Vec<_>>>()?,
            self.d_mm.iter().copied().collect::<Option<Vec<_>>>()?,
        ))
    }

    /// Forget every extension (a reset of the Arduino: the encoder count is lost; the
    /// angles, which only the arm changes, stay as they were).
    pub fn forget(&mut self) {
        self.d_mm.iter_mut().for_each(|d| *d = None);
    }

    /// Whether digit `k` moves when the motor turns (it is not the pressed finger).
    pub fn engaged(&self, k: usize) -> bool {
        self.pressed != Some(k)
    }

    /// The arm let go of the pressed finger: it is meant to re-engage, but the thumb's
    /// encoder cannot see a finger that did not, so it is unverified (the guard refuses
    /// every turn) until [`Belief::verified`].
    pub fn released(&mut self) -> Option<usize> {
        let j = self.pressed.take()?;
        if !self.unverified.contains(&j) {
            self.unverified.push(j);
        }
        Some(j)
    }

    /// Finger `j` resisted a nudge: it is engaged.
    pub fn verified(&mut self, j: usize) {
        self.unverified.retain(|&f| f != j);
    }

    /// Apply a measured motor travel: every engaged digit moves by `mm`.
    pub fn apply_travel(&mut self, mm: f64) {
        for k in 0..self.digits() {
            if self.engaged(k)
                && let Some(d) = &mut self.d_mm[k]
            {
                *d += mm;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn travel_moves_only_engaged_digits_and_config_needs_everything() {
        let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![50.0, 60.0, 70.0]);
        let mut b = Belief::known(&q, Some(1));
        b.apply_travel(5.0);
        assert_eq!(b.config().unwrap().d_mm, vec![55.0, 60.0, 75.0]);
        b.forget();
        assert!(b.config().is_none());
        assert_eq!(b.d_mm, vec![None; 3]);
        assert_eq!(b.theta_deg[2], Some(240.0));
    }

    #[test]
    fn a_released_finger_is_unverified_until_a_nudge() {
        let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![50.0, 60.0, 70.0]);
        let mut b = Belief::known(&q, Some(2));
        assert_eq!(b.released(), Some(2));
        assert_eq!((b.pressed, b.unverified.clone()), (None, vec![2]));
        assert_eq!(b.released(), None);
        b.verified(2);
        assert!(b.unverified.is_empty());
    }
}
