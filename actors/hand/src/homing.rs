//! Homing: re-establish every digit's extension (from the limit buttons and the thumb
//! encoder) and the angle of every finger whose angle is unknown (against a known stop
//! felt by the arm), when the configuration is unknown.
//!
//! # The hand's motions (report §II)
//! With no finger pressed, a motor turn moves every digit by the same travel; with
//! finger `f` pressed, `f` stays and every other digit moves. A digit cannot pass its
//! limits: the firmware stops the turn when a limit button becomes pressed, and stops a
//! jammed motor when the encoder stops counting. The thumb encoder measures the travel
//! of every engaged digit (the thumb is always engaged), so once a digit has been seen
//! at a button its extension is known from then on (the driver adds each turn's travel).
//!
//! # Procedure
//! 0. The arm releases whatever it holds; every finger is nudged to verify it engaged
//!    (pressed and released again until it does).
//! 1. Angles: each finger `j` with an unknown angle, in counter-clockwise order, is
//!    pressed and rotated clockwise until the arm feels it stop against digit `j-1`
//!    (known: the thumb at 0°, or a finger homed just before), at `theta_{j-1} + gamma`.
//!    The rotation achieved `a` gives the original angle `theta_{j-1} + gamma - a`; the
//!    arm turns it back by `-a` and releases it.
//! 2. Seek down: a long retracting turn; it stops with at least one digit at its lower
//!    button; every digit whose button is pressed becomes known.
//! 3. For each finger `f` still unknown: press `f`, seek up (every other digit rises
//!    until one reaches its upper button), release `f`, seek down. The others return to
//!    where they were, `f` comes down by the rise `r`: either `f` reaches its lower
//!    button (known) or its margin `m_f` above its lower limit shrank by `r`.
//! 4. The thumb, if still unknown (all fingers are known now). With one finger: hold it
//!    and seek down. Otherwise first make room: while a finger is less than `2x` under
//!    its upper limit, hold the highest one while the rest rise `e` (at most the room of
//!    the others, so nothing jams), then bring everything down `e`. Then lower the thumb
//!    relative to the fingers by `x` per cycle: for fingers `1..n-2` in turn, turn up
//!    `x` and bring everything but that finger back down `x`; then hold finger `n-1` while
//!    the rest come down `x`. Each finger ends where it started, the thumb `x` lower.
//!    Any thumb button seen ends the step.
//!
//! # Why it terminates from every start
//! * Step 0: at most [`MAX_ENGAGE_TRIES`] press/release cycles per finger, then an error.
//! * Step 1: one press and two rotations, each bounded by 360°, per finger.
//! * Steps 2 and 3: each seek is one turn of bounded length (longer than any travel);
//!   in step 3, consecutive cycles for `f` start from the same state of the other digits
//!   (they rise `r` and come back `r`), so `r` is the same every cycle and `m_f` falls by
//!   `r` each time: when `r >= min_rise_mm`, `f` reaches its button within
//!   `travel_f / r + 1` cycles. When `r < min_rise_mm` a digit `g` sits at (or just under)
//!   its upper button: one breaker cycle lowers `g` relative to the rest (press `g`, seek
//!   up, release, seek down), after which the others have room again; a second
//!   degenerate cycle in a row is reported as [`HomingError::Stuck`] (two digits at
//!   their upper buttons and one at its lower one at the same time: no single press can
//!   move anything). The cycle count is also capped.
//! * Step 4: making room ends because each cycle adds `e` to the room of the finger with
//!   the least room, where `e` is the next smallest room (or what is missing): the
//!   smallest room grows at least like a Fibonacci sequence from its first positive value,
//!   and an `e` under `min_rise_mm / 10` is reported as stuck. Then the thumb's margin falls
//!   by `x = min(thumb_step_mm, travel / 4)` per cycle, so it reaches its lower button within
//!   `travel_0 / x + 1` cycles.
//!   Every loop is bounded, so the procedure ends, either with every digit known or
//!   with an error that says which digit could not be homed.

use crate::driver::{Driver, DriverError, RawTurn};
use crate::memory::HandMemory;

/// Press/release cycles tried before a finger is declared not engaging.
pub const MAX_ENGAGE_TRIES: usize = 4;

/// What the homing procedure needs from the arm (the world's operations in tests, the
/// arm actor in the cell).
pub trait ArmOps {
    /// Press finger `j`'s knob against the wall (it disengages).
    fn press(&mut self, finger: usize) -> Result<(), String>;
    /// Release the knob held (if any).
    fn release(&mut self) -> Result<(), String>;
    /// Nudge finger `j` sideways; `true` when it resists (engaged in the face gears).
    fn nudge(&mut self, finger: usize) -> Result<bool, String>;
    /// Rotate the pressed finger by `delta_deg` about the hand's axis (the arm turns the
    /// body by `-delta_deg`); returns the rotation achieved before a stop was felt.
    fn rotate_pressed(&mut self, delta_deg: f64) -> Result<f64, String>;
}

/// Why homing failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum HomingError {
    /// The driver failed.
    #[error(transparent)]
    Driver(#[from] DriverError),
    /// The arm failed.
    #[error("arm: {0}")]
    Arm(String),
    /// A finger did not re-engage after repeated releases.
    #[error("finger {0} does not re-engage after {MAX_ENGAGE_TRIES} releases")]
    NotEngaging(usize),
    /// The procedure could not move a digit to a button.
    #[error("homing is stuck on digit {digit}: {why}")]
    Stuck {
        /// The digit.
        digit: usize,
        /// Why.
        why: String,
    },
}

/// Settings of the procedure.
#[derive(Debug, Clone, Copy)]
pub struct HomingOptions {
    /// A rise shorter than this counts as degenerate (mm).
    pub min_rise_mm: f64,
    /// Largest thumb step per cycle of step 4 (mm).
    pub thumb_step_mm: f64,
    /// Cap on cycles per digit.
    pub max_cycles: usize,
}

impl Default for HomingOptions {
    fn default() -> Self {
        Self {
            min_rise_mm: 1.0,
            thumb_step_mm: 20.0,
            max_cycles: 400,
        }
    }
}

/// What homing did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HomingReport {
    /// Motor turns issued.
    pub turns: usize,
    /// Presses by the arm.
    pub presses: usize,
    /// Fingers whose angle was re-established.
    pub angles: Vec<usize>,
}

/// Run the procedure; on success the driver's belief is fully known.
pub fn home<M: HandMemory, A: ArmOps>(
    drv: &mut Driver<M>,
    arm: &mut A,
    opts: &HomingOptions,
) -> Result<HomingReport, HomingError> {
    let mut h = Homing {
        drv,
        arm,
        opts: *opts,
        report: HomingReport::default(),
    };
    h.run()?;
    Ok(h.report)
}

struct Homing<'a, M: HandMemory, A: ArmOps> {
    drv: &'a mut Driver<M>,
    arm: &'a mut A,
    opts: HomingOptions,
    report: HomingReport,
}

impl<M: HandMemory, A: ArmOps> Homing<'_, M, A> {
    fn n(&self) -> usize {
        self.drv.hand().digits()
    }

    fn run(&mut self) -> Result<(), HomingError> {
        let n = self.n();
        // 0. nothing held, everything engaged
        self.arm.release().map_err(HomingError::Arm)?;
        self.drv.belief_mut().pressed = None;
        for j in 1..n {
            self.verify(j)?;
        }
        // 1. angles
        for j in 1..n {
            if self.drv.belief().theta_deg[j].is_none() {
                self.home_angle(j)?;
            }
        }
        // 2. seek down
        self.seek(-1)?;
        // 3. fingers
        for f in 1..n {
            self.home_finger(f)?;
        }
        // 4. the thumb
        if self.drv.belief().d_mm[0].is_none() {
            self.home_thumb()?;
        }
        Ok(())
    }

    fn press(&mut self, j: usize) -> Result<(), HomingError> {
        self.arm.press(j).map_err(HomingError::Arm)?;
        self.drv.belief_mut().pressed = Some(j);
        self.report.presses += 1;
        Ok(())
    }

    fn release(&mut self, j: usize) -> Result<(), HomingError> {
        self.arm.release().map_err(HomingError::Arm)?;
        self.drv.belief_mut().released();
        self.verify(j)
    }

    /// Nudge `j`; press and release again until it resists.
    fn verify(&mut self, j: usize) -> Result<(), HomingError> {
        for _ in 0..MAX_ENGAGE_TRIES {
            if self.arm.nudge(j).map_err(HomingError::Arm)? {
                self.drv.belief_mut().verified(j);
                return Ok(());
            }
            self.arm.press(j).map_err(HomingError::Arm)?;
            self.arm.release().map_err(HomingError::Arm)?;
        }
        Err(HomingError::NotEngaging(j))
    }

    fn home_angle(&mut self, j: usize) -> Result<(), HomingError> {
        let prev = self.drv.belief().theta_deg[j - 1].ok_or_else(|| HomingError::Stuck {
            digit: j,
            why: format!("digit {}'s angle is unknown", j - 1),
        })?;
        let stop = prev + self.drv.hand().gamma_deg();
        self.press(j)?;
        let a = self.arm.rotate_pressed(-360.0).map_err(HomingError::Arm)?;
        let back = self.arm.rotate_pressed(-a).map_err(HomingError::Arm)?;
        self.drv.belief_mut().theta_deg[j] = Some(stop + back);
        self.release(j)?;
        self.report.angles.push(j);
        Ok(())
    }

    /// A long turn in direction `dir`, then mark every digit seen at a button.
    fn seek(&mut self, dir: i64) -> Result<RawTurn, HomingError> {
        let hand = self.drv.hand();
        let travel = (0..hand.digits())
            .map(|k| hand.limits(k).hi_mm - hand.limits(k).lo_mm)
            .fold(0.0, f64::max);
        let steps = ((travel + 2.0) * self.drv.config().steps_per_mm).ceil() as i64;
        self.turn(dir * steps)
    }

    fn turn(&mut self, steps: i64) -> Result<RawTurn, HomingError> {
        let r = self.drv.turn_raw(steps)?;
        self.report.turns += 1;
        self.mark()?;
        Ok(r)
    }

    /// Every digit at a button (engaged or not) is at that limit.
    fn mark(&mut self) -> Result<(u16, u16), HomingError> {
        let (lo, hi) = self.drv.read_buttons()?;
        for k in 0..self.n() {
            let l = self.drv.hand().limits(k);
            if lo & (1 << k) != 0 {
                self.drv.belief_mut().d_mm[k] = Some(l.lo_mm);
            } else if hi & (1 << k) != 0 {
                self.drv.belief_mut().d_mm[k] = Some(l.hi_mm);
            }
        }
        Ok((lo, hi))
    }

    fn known(&self, k: usize) -> bool {
        self.drv.belief().d_mm[k].is_some()
    }

    fn mm(&self, r: &RawTurn) -> f64 {
        self.drv.travel_mm(r.steps, r.counts).abs()
    }

    fn home_finger(&mut self, f: usize) -> Result<(), HomingError> {
        let mut degenerate_in_a_row = 0;
        for _ in 0..self.opts.max_cycles {
            if self.known(f) {
                return Ok(());
            }
            self.press(f)?;
            let up = self.seek(1)?;
            self.release(f)?;
            let rise = self.mm(&up);
            self.seek(-1)?;
            if self.known(f) {
                return Ok(());
            }
            if rise >= self.opts.min_rise_mm {
                degenerate_in_a_row = 0;
                continue;
            }
            degenerate_in_a_row += 1;
            if degenerate_in_a_row > 1 {
                break;
            }
            self.breaker(f)?;
        }
        Err(HomingError::Stuck {
            digit: f,
            why: "no room to move it relative to the other digits".into(),
        })
    }

    /// Some engaged digit other than `f` blocks rising: lower it relative to the rest.
    fn breaker(&mut self, f: usize) -> Result<(), HomingError> {
        let (lo, hi) = self.mark()?;
        let n = self.n();
        if let Some(g) = (1..n).find(|&g| g != f && hi & (1 << g) != 0) {
            self.press(g)?;
            self.seek(1)?;
            self.release(g)?;
            self.seek(-1)?;
        } else if let Some(a) = (1..n).find(|&a| a != f && lo & (1 << a) != 0) {
            // the thumb is at its upper button: bring everything but a lower finger down
            self.press(a)?;
            self.seek(-1)?;
            self.release(a)?;
        }
        Ok(())
    }

    /// Whether the thumb has been seen at a button.
    fn thumb_known(&self) -> bool {
        self.known(0)
    }

    fn home_thumb(&mut self) -> Result<(), HomingError> {
        let n = self.n();
        if n == 2 {
            // one finger: hold it, and the thumb alone goes down to its button
            self.press(1)?;
            self.seek(-1)?;
            self.release(1)?;
            return if self.thumb_known() {
                Ok(())
            } else {
                Err(HomingError::Stuck {
                    digit: 0,
                    why: "the thumb did not reach its lower button with the finger held".into(),
                })
            };
        }
        let hand = self.drv.hand().clone();
        let travel = (1..n)
            .map(|f| hand.limits(f).hi_mm - hand.limits(f).lo_mm)
            .fold(f64::INFINITY, f64::min);
        let x_target = self.opts.thumb_step_mm.min(travel / 4.0);
        let spm = self.drv.config().steps_per_mm;
        for _ in 0..self.opts.max_cycles {
            self.seek(-1)?;
            if self.thumb_known() {
                return Ok(());
            }
            if self.compact(2.0 * x_target)? {
                return Ok(());
            }
            let x = (self.min_finger_room(None) / 2.0).min(x_target);
            let xs = (x * spm).floor() as i64;
            // raise fingers 1..n-2 by x in turn (up x, then all but f back down), then hold the
            // last finger while everything else comes down x: fingers end where they were,
            // the thumb x lower
            for f in 1..n - 1 {
                self.turn(xs)?;
                if self.thumb_known() {
                    return Ok(());
                }
                self.press(f)?;
                self.turn(-xs)?;
                self.release(f)?;
                if self.thumb_known() {
                    return Ok(());
                }
            }
            self.press(n - 1)?;
            self.turn(-xs)?;
            self.release(n - 1)?;
            if self.thumb_known() {
                return Ok(());
            }
        }
        Err(HomingError::Stuck {
            digit: 0,
            why: "the thumb never reached a button".into(),
        })
    }

    /// The smallest room to the upper limit among the fingers (all known), `except` one.
    fn min_finger_room(&self, except: Option<usize>) -> f64 {
        let hand = self.drv.hand();
        let b = self.drv.belief();
        (1..self.n())
            .filter(|&f| Some(f) != except)
            .map(|f| hand.limits(f).hi_mm - b.d_mm[f].unwrap_or(hand.limits(f).hi_mm))
            .fold(f64::INFINITY, f64::min)
    }

    /// Lower the fingers (all known) until each has `room` mm below its upper limit:
    /// repeatedly the highest finger `h` is held while the rest rise `e`, then everything
    /// comes down `e` (`h` ends `e` lower, the rest where they were). `e` is bounded by the
    /// rest's room, so nothing jams; the rooms grow at least like a Fibonacci sequence.
    /// Returns `true` when the thumb was seen at a button on the way.
    fn compact(&mut self, room: f64) -> Result<bool, HomingError> {
        let spm = self.drv.config().steps_per_mm;
        for _ in 0..self.opts.max_cycles {
            let hand = self.drv.hand().clone();
            let b = self.drv.belief().clone();
            let Some((h, room_h)) = (1..self.n())
                .map(|f| (f, hand.limits(f).hi_mm - b.d_mm[f].unwrap_or(hand.limits(f).hi_mm)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
            else {
                return Ok(false);
            };
            if room_h >= room - self.opts.min_rise_mm {
                return Ok(false); // close enough: the cycles below use x = room / 2
            }
            let above_lo = b.d_mm[h].unwrap_or(0.0) - hand.limits(h).lo_mm;
            let e = (room - room_h).min(self.min_finger_room(Some(h))).min(above_lo);
            let es = (e * spm).floor() as i64;
            if (es as f64) < self.opts.min_rise_mm * spm / 10.0 {
                return Err(HomingError::Stuck {
                    digit: h,
                    why: format!("finger {h} is {room_h:.3} mm under its upper limit and the others leave no room"),
                });
            }
            self.press(h)?;
            self.turn(es)?;
            self.release(h)?;
            if self.thumb_known() {
                return Ok(true);
            }
            self.turn(-es)?;
            if self.thumb_known() {
                return Ok(true);
            }
        }
        Err(HomingError::Stuck {
            digit: 0,
            why: "compacting the fingers did not converge".into(),
        })
    }
}
