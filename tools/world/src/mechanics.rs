//! The hand's mechanics (report §II): one motor drives every engaged digit's lead screw
//! through the face gears; a pressed finger is disengaged and stays; a finger that did
//! not re-engage after a release stays too (the thumb's encoder cannot see it). A digit
//! cannot pass its travel limits: at a limit the whole gear train jams (the motor
//! stalls, every engaged digit and the encoder stop) and the limit button is pressed.

use crate::object::{Fingertips, ObjectSpec, ObjectTruth, Physics, Scene};
use serde::{Deserialize, Serialize};
use shared::{HandConfig, HandSpec, PoseMm};

/// Ground truth of the hand, as `cellctl world truth --json` prints it under `"hand"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HandTruth {
    /// Angle of each digit, degrees.
    pub theta_deg: Vec<f64>,
    /// Extension of each digit, mm.
    pub d_mm: Vec<f64>,
    /// The finger held against the wall, if any.
    pub pressed: Option<usize>,
}

impl HandTruth {
    /// The configuration part.
    pub fn to_config(&self) -> HandConfig {
        HandConfig::new(self.theta_deg.clone(), self.d_mm.clone())
    }
}

/// Why a world operation was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OpError {
    /// Not a finger of this hand (fingers are `1..n-1`).
    #[error("finger {0} does not exist (fingers are 1..n-1)")]
    NoSuchFinger(usize),
    /// Another finger is held.
    #[error("finger {0} is already pressed")]
    AlreadyPressed(usize),
    /// A body turn needs a pressed finger.
    #[error("no finger is pressed")]
    NothingPressed,
    /// A non-finite number.
    #[error("not a finite number: {0}")]
    NotFinite(f64),
}

/// The simulated hand.
#[derive(Debug, Clone)]
pub struct Mechanics {
    spec: HandSpec,
    theta_deg: Vec<f64>,
    d_mm: Vec<f64>,
    pressed: Option<usize>,
    /// A finger released but left out of mesh (fault injection).
    loose: Vec<bool>,
    /// A rigid stop below each digit (a grasped object's surface): closing, the digit
    /// cannot go under it, and the train jams there with the buttons free.
    contact_mm: Vec<Option<f64>>,
    /// The object on the table and the arm's pose.
    scene: Scene,
}

impl Mechanics {
    /// A hand at configuration `q` (clamped into the limits), nothing pressed.
    pub fn new(spec: HandSpec, q: &HandConfig) -> Self {
        let n = spec.digits();
        let mut m = Self {
            theta_deg: vec![0.0; n],
            d_mm: vec![0.0; n],
            pressed: None,
            loose: vec![false; n],
            contact_mm: vec![None; n],
            scene: Scene::new(Physics::default()),
            spec,
        };
        m.set(q, None);
        m
    }

    /// Put the hand at `q` with finger `pressed` held (tests: a random unknown start).
    pub fn set(&mut self, q: &HandConfig, pressed: Option<usize>) {
        for k in 0..self.spec.digits() {
            let l = self.spec.limits(k);
            self.d_mm[k] = q.d_mm.get(k).copied().unwrap_or(l.lo_mm).clamp(l.lo_mm, l.hi_mm);
            self.theta_deg[k] = q.theta_deg.get(k).copied().unwrap_or(0.0);
        }
        self.theta_deg[0] = 0.0;
        self.pressed = pressed;
        self.loose.iter_mut().for_each(|l| *l = false);
    }

    /// Put a rigid stop under each digit (`None`: nothing there), as an object between
    /// the digits does when the grasp closes: a stand-in for the object that the
    /// end-to-end issue adds to the world. Entries past the hand's digits are ignored.
    pub fn set_contact(&mut self, contact_mm: &[Option<f64>]) {
        for k in 0..self.spec.digits() {
            self.contact_mm[k] = contact_mm.get(k).copied().flatten();
        }
    }

    /// Replace the grasp's physical constants (the object, if any, is taken away).
    pub fn set_physics(&mut self, physics: Physics) {
        self.scene = Scene::new(physics);
    }

    /// Place the object on the table (see [`Scene::place`]).
    pub fn place_object(&mut self, spec: &ObjectSpec) -> Result<(), String> {
        self.scene.place(spec)
    }

    /// Take the object away.
    pub fn clear_object(&mut self) {
        self.scene.clear();
    }

    /// The arm ended a move at `pose` (see [`Scene::arm_moved`]).
    pub fn arm_moved(&mut self, pose: &PoseMm) {
        let f = Fingertips {
            theta_deg: &self.theta_deg,
            d_mm: &self.d_mm,
        };
        self.scene.arm_moved(pose, f);
    }

    /// The arm's pose last reported.
    pub fn arm_pose(&self) -> Option<PoseMm> {
        self.scene.arm_pose()
    }

    /// Ground truth of the object (`None`: nothing placed).
    pub fn object(&self) -> Option<ObjectTruth> {
        self.scene.truth(Fingertips {
            theta_deg: &self.theta_deg,
            d_mm: &self.d_mm,
        })
    }

    /// The lowest extension digit `k` can close to: its lower limit or the object.
    fn floor_mm(&self, k: usize) -> f64 {
        let lo = self.spec.limits(k).lo_mm;
        self.contact_mm[k].map_or(lo, |c| c.max(lo))
    }

    /// The hand's description.
    pub fn spec(&self) -> &HandSpec {
        &self.spec
    }

    /// Ground truth.
    pub fn truth(&self) -> HandTruth {
        HandTruth {
            theta_deg: self.theta_deg.clone(),
            d_mm: self.d_mm.clone(),
            pressed: self.pressed,
        }
    }

    /// Whether digit `k` is in mesh with the face gears.
    pub fn engaged(&self, k: usize) -> bool {
        self.pressed != Some(k) && !self.loose[k]
    }

    /// The thumb's extension (its lead screw carries the encoder).
    pub fn thumb_mm(&self) -> f64 {
        self.d_mm[0]
    }

    /// One motor step of `step_mm` in direction `dir` (`+1` extends). Every engaged digit
    /// moves by the same amount, at most up to the nearest limit; returns the travel
    /// (0 when the train is jammed).
    pub fn step(&mut self, dir: i64, step_mm: f64) -> f64 {
        let n = self.spec.digits();
        let mut room = step_mm;
        for k in (0..n).filter(|&k| self.engaged(k)) {
            let l = self.spec.limits(k);
            let r = if dir > 0 {
                l.hi_mm - self.d_mm[k]
            } else {
                self.d_mm[k] - self.floor_mm(k)
            };
            room = room.min(r.max(0.0));
        }
        if room <= 1e-12 {
            return 0.0;
        }
        let delta = if dir > 0 { room } else { -room };
        if dir > 0 {
            self.scene.open();
        } else {
            let next: Vec<f64> = (0..n)
                .map(|k| self.d_mm[k] + if self.engaged(k) { delta } else { 0.0 })
                .collect();
            let f = Fingertips {
                theta_deg: &self.theta_deg,
                d_mm: &next,
            };
            if self.scene.close(f).is_err() {
                return 0.0; // the object is squeezed: the train jams, the buttons free
            }
        }
        for k in 0..n {
            if self.engaged(k) {
                self.d_mm[k] += delta;
                // land exactly on a limit that is within rounding of it
                let l = self.spec.limits(k);
                if (self.d_mm[k] - l.lo_mm).abs() < 1e-9 {
                    self.d_mm[k] = l.lo_mm;
                }
                if (self.d_mm[k] - l.hi_mm).abs() < 1e-9 {
                    self.d_mm[k] = l.hi_mm;
                }
                let f = self.floor_mm(k);
                if (self.d_mm[k] - f).abs() < 1e-9 {
                    self.d_mm[k] = f;
                }
            }
        }
        room
    }

    /// The limit buttons: bit `k` of `lo` (`hi`) is digit `k` at its lower (upper) limit.
    pub fn buttons(&self) -> (u16, u16) {
        let (mut lo, mut hi) = (0u16, 0u16);
        for k in 0..self.spec.digits() {
            let l = self.spec.limits(k);
            if self.d_mm[k] <= l.lo_mm + 1e-9 {
                lo |= 1 << k;
            }
            if self.d_mm[k] >= l.hi_mm - 1e-9 {
                hi |= 1 << k;
            }
        }
        (lo, hi)
    }

    fn finger(&self, j: usize) -> Result<(), OpError> {
        if j == 0 || j >= self.spec.digits() {
            Err(OpError::NoSuchFinger(j))
        } else {
            Ok(())
        }
    }

    /// The arm pushes finger `j`'s knob against the wall: it disengages.
    pub fn press(&mut self, j: usize) -> Result<(), OpError> {
        self.finger(j)?;
        match self.pressed {
            Some(h) if h != j => Err(OpError::AlreadyPressed(h)),
            _ => {
                self.pressed = Some(j);
                self.loose[j] = false;
                Ok(())
            }
        }
    }

    /// The arm lets go: the finger re-engages, unless `stays_loose` (fault injection).
    /// Returns the finger released.
    pub fn release(&mut self, stays_loose: bool) -> Option<usize> {
        let j = self.pressed.take()?;
        self.loose[j] = stays_loose;
        Some(j)
    }

    /// A small sideways push on finger `j`: an engaged finger resists (`true`).
    pub fn nudge(&self, j: usize) -> Result<bool, OpError> {
        self.finger(j)?;
        Ok(self.engaged(j))
    }

    /// The arm turns the body about the hand's axis by `body_deg` (counter-clockwise)
    /// while the pressed finger is held: that finger's angle from the thumb changes by
    /// `-body_deg`, until it meets a neighbour at `gamma` (or the thumb at `gamma` /
    /// `360 - gamma`), where the arm feels the stop. Returns the body turn achieved.
    pub fn turn_body(&mut self, body_deg: f64) -> Result<f64, OpError> {
        if !body_deg.is_finite() {
            return Err(OpError::NotFinite(body_deg));
        }
        let j = self.pressed.ok_or(OpError::NothingPressed)?;
        let n = self.spec.digits();
        let g = self.spec.gamma_deg();
        let lo = self.theta_deg[j - 1] + g;
        let hi = if j + 1 < n { self.theta_deg[j + 1] } else { 360.0 } - g;
        let from = self.theta_deg[j];
        let to = (from - body_deg).clamp(lo.min(from), hi.max(from));
        self.theta_deg[j] = to;
        Ok(from - to)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mech() -> Mechanics {
        let spec = HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap();
        Mechanics::new(spec, &HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 40.0, 100.0]))
    }

    #[test]
    fn the_train_jams_at_the_first_limit_with_its_button_pressed() {
        let mut m = mech();
        let mut total = 0.0;
        for _ in 0..1000 {
            total += m.step(-1, 0.01);
        }
        assert!((total - 5.0).abs() < 1e-9, "{total}");
        assert_eq!(m.buttons(), (0b010, 0));
        assert_eq!(m.step(-1, 0.01), 0.0);
        // with finger 1 pressed the others go on until the thumb's limit
        m.press(1).unwrap();
        while m.step(-1, 0.01) > 0.0 {}
        let d = m.truth().d_mm;
        assert!(
            d.iter().zip([40.0, 35.0, 60.0]).all(|(a, b)| (a - b).abs() < 1e-6),
            "{d:?}"
        );
        assert_eq!(m.buttons().0, 0b011);
    }

    #[test]
    fn an_object_stops_the_closing_train_with_the_buttons_free() {
        let close = |m: &mut Mechanics| {
            let mut total = 0.0;
            loop {
                let t = m.step(-1, 0.01);
                if t == 0.0 {
                    return total;
                }
                total += t;
            }
        };
        let mut m = mech();
        m.set_contact(&[None, Some(30.0), None]); // under finger 1's limit: the limit wins
        assert!((close(&mut m) - 5.0).abs() < 1e-9);
        assert_eq!(m.buttons(), (0b010, 0));
        let mut m = mech();
        m.set_contact(&[Some(78.0), None, None]);
        assert!((close(&mut m) - 2.0).abs() < 1e-9, "the thumb stops on the object");
        let d = m.truth().d_mm;
        assert_eq!(d[0], 78.0);
        assert!((d[1] - 38.0).abs() < 1e-9 && (d[2] - 98.0).abs() < 1e-9, "{d:?}");
        assert_eq!(m.buttons(), (0, 0));
        m.set_contact(&[]);
        assert!((close(&mut m) - 3.0).abs() < 1e-9, "nothing there any more");
    }

    #[test]
    fn a_loose_finger_does_not_move_and_does_not_resist_a_nudge() {
        let mut m = mech();
        m.press(2).unwrap();
        m.release(true);
        assert!(!m.nudge(2).unwrap());
        m.step(1, 0.5);
        assert_eq!(m.truth().d_mm, vec![80.5, 40.5, 100.0]); // finger 2 did not move
        m.press(2).unwrap();
        m.release(false);
        assert!(m.nudge(2).unwrap());
    }

    #[test]
    fn body_turns_stop_against_neighbours() {
        let mut m = mech();
        assert_eq!(m.turn_body(10.0), Err(OpError::NothingPressed));
        m.press(2).unwrap();
        assert_eq!(m.press(1), Err(OpError::AlreadyPressed(2)));
        assert_eq!(m.turn_body(30.0).unwrap(), 30.0);
        assert_eq!(m.truth().theta_deg[2], 210.0);
        let a = m.turn_body(360.0).unwrap();
        assert!((a - 45.0).abs() < 1e-9, "{a}");
        assert_eq!(m.truth().theta_deg[2], 165.0);
        let a = m.turn_body(-400.0).unwrap();
        assert!((a + 150.0).abs() < 1e-9, "{a}");
        assert_eq!(m.truth().theta_deg[2], 315.0);
    }
}
