//! The time planner: least modelled reconfiguration time (ours, beyond the report).
//!
//! The report minimises the number of distance moves and then rides rotations on the
//! presses it happens to make (§IV-C). What costs time is different
//! ([`shared::TimeModel`]): a move of kind 0 needs no press at all, a press costs
//! `press_s + release_s` and usually `switch_s`, and the motor and rotation times grow
//! with travel. So this planner searches
//!
//! 1. distance plans: the caller's seeds (the report's plan, the exact one) and every
//!    sequence with `P_min` or `P_min + 1` finger presses (`P_min` = fingers whose
//!    move-basis coordinate is non-zero), with bare motor turns free to sit between
//!    presses, each solved for least motor travel ([`crate::sequence`]); a sequence is
//!    skipped when a lower bound on its time (its presses, a switch per distinct finger, `Σ|c_k|` of motor
//!    travel, every finger's rotation and an extra press per rotating finger it never
//!    presses) cannot beat the best so far;
//! 2. for each, every way of riding rotations on its presses (a press may carry its
//!    finger's rotation when the sweep is clear then, or not, so as not to block
//!    another), the rest done as rotation steps at the end; and the variant that does
//!    all rotations first.
//!
//! Every procedure is timed by [`shared::TimeModel::duration`] and the fastest is kept.
//! Since the report's own procedure is among the candidates when it is seeded, the
//! result is never slower than the report's.

use crate::integrate::Builder;
use crate::moves::{Move, ZERO_MOVE_MM, coefficients};
use crate::orientation::{OrientationError, rotation_order};
use crate::sequence::solve;
use shared::{HandConfig, HandSpec, Instruction, TimeModel};
use std::time::Instant;

/// The fastest procedure found.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeOutcome {
    /// The instructions.
    pub instructions: Vec<Instruction>,
    /// Their modelled duration, s.
    pub time_s: f64,
    /// Whether the whole search space above was covered before the deadline.
    pub complete: bool,
}

/// Finger presses beyond the minimum that the enumeration tries.
pub const EXTRA_PRESSES: usize = 1;

/// What no procedure reaches with less: at least `presses` presses and `time_s` seconds of
/// modelled time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// Presses at least.
    pub presses: usize,
    /// Modelled time at least, s.
    pub time_s: f64,
}

/// A lower bound on every procedure from `start` to `target` (angles already matched), for
/// any method: no search, a few operations per digit.
///
/// With `c` the move-basis coordinates of `target − start` ([`coefficients`]), every finger
/// `j` with `c_j ≠ 0` moves relative to the thumb and must be held for some turn, and every
/// finger whose angle changes must be held while the hand rotates about it: each is pressed
/// (`press_s + release_s`) at least once, and its first press presents another knob
/// (`switch_s`). The motor's travel is at least `Σ_k |c_k|` (the moves of kind `k` add up to
/// `c_k`, the basis being independent), and finger `j`'s rotation at least `|Δθ_j|`. So
///
/// ```text
/// P = |{j ≥ 1 : c_j ≠ 0} ∪ {j : Δθ_j ≠ 0}|
/// t ≥ P (press_s + release_s + switch_s) + Σ_k |c_k| / motor_mm_s + Σ_j |Δθ_j| / rotate_deg_s
/// ```
pub fn lower_bound(model: &TimeModel, start: &HandConfig, target: &HandConfig) -> Bound {
    let c = coefficients(&start.d_mm, &target.d_mm);
    let held: Vec<usize> = (1..c.len()).filter(|&j| c[j].abs() > ZERO_MOVE_MM).collect();
    bound_pressing(model, start, target, &c, &held)
}

/// [`lower_bound`] over the procedures whose distance plan presses `fingers` (in order,
/// repeats allowed; `c` the move-basis coordinates): those presses, one more per rotating
/// finger they never press, a switch per distinct finger.
fn bound_pressing(model: &TimeModel, start: &HandConfig, target: &HandConfig, c: &[f64], fingers: &[usize]) -> Bound {
    let rotating: Vec<usize> = (1..start.theta_deg.len())
        .filter(|&j| (start.theta_deg[j] - target.theta_deg[j]).abs() > shared::ANGLE_TOL_DEG)
        .collect();
    let extra = rotating.iter().filter(|j| !fingers.contains(j)).count();
    let presses = fingers.len() + extra;
    let distinct = fingers
        .iter()
        .enumerate()
        .filter(|&(i, j)| !fingers[..i].contains(j))
        .count()
        + extra;
    let travel: f64 = c.iter().map(|x| x.abs()).sum();
    let rotation: f64 = rotating
        .iter()
        .map(|&j| (start.theta_deg[j] - target.theta_deg[j]).abs())
        .sum();
    Bound {
        presses,
        time_s: presses as f64 * (model.press_s + model.release_s)
            + distinct as f64 * model.switch_s
            + travel / model.motor_mm_s
            + rotation / model.rotate_deg_s,
    }
}

/// Search the fastest procedure from `start` to `target` (angles already matched).
pub fn plan_time(
    hand: &HandSpec,
    model: &TimeModel,
    start: &HandConfig,
    target: &HandConfig,
    seeds: &[Vec<Move>],
    deadline: Instant,
) -> Result<Option<TimeOutcome>, OrientationError> {
    let mut search = Search {
        hand,
        model,
        start,
        target,
        best: None,
        deadline,
        timed_out: false,
        leaves: 0,
        c: coefficients(&start.d_mm, &target.d_mm),
    };
    for seed in seeds {
        search.integrate(seed)?;
    }
    search.enumerate()?;
    Ok(search.best.map(|(instructions, time_s)| TimeOutcome {
        instructions,
        time_s,
        complete: !search.timed_out,
    }))
}

struct Search<'a> {
    hand: &'a HandSpec,
    model: &'a TimeModel,
    start: &'a HandConfig,
    target: &'a HandConfig,
    best: Option<(Vec<Instruction>, f64)>,
    deadline: Instant,
    timed_out: bool,
    leaves: u64,
    c: Vec<f64>,
}

impl Search<'_> {
    fn best_time(&self) -> f64 {
        self.best.as_ref().map_or(f64::INFINITY, |b| b.1)
    }

    fn offer(&mut self, instructions: Vec<Instruction>) {
        let t = self.model.duration(&self.start.theta_deg, &instructions);
        if t < self.best_time() - 1e-9 {
            self.best = Some((instructions, t));
        }
    }

    /// Every way of riding rotations on the presses of `moves`, plus rotations-first.
    fn integrate(&mut self, moves: &[Move]) -> Result<(), OrientationError> {
        let gamma = self.hand.gamma_deg();
        let b = Builder::new(&self.start.theta_deg, &self.target.theta_deg, gamma);
        self.ride(moves, 0, b)?;
        let mut first = Builder::new(&self.start.theta_deg, &self.target.theta_deg, gamma);
        for j in rotation_order(&self.start.theta_deg, &self.target.theta_deg, gamma)? {
            first.rotation_step(j);
        }
        for &mv in moves {
            first.distance_move(mv, false);
        }
        self.offer(first.finish()?);
        Ok(())
    }

    fn ride(&mut self, moves: &[Move], i: usize, mut b: Builder<'_>) -> Result<(), OrientationError> {
        if i == moves.len() {
            let instructions = b.finish()?;
            self.offer(instructions);
            return Ok(());
        }
        let mv = moves[i];
        if mv.kind != 0 && b.can_rotate(mv.kind) {
            let mut with = b.clone();
            with.distance_move(mv, true);
            self.ride(moves, i + 1, with)?;
        }
        b.distance_move(mv, false);
        self.ride(moves, i + 1, b)
    }

    fn enumerate(&mut self) -> Result<(), OrientationError> {
        let n = self.hand.digits();
        let needed_fingers = (1..n).filter(|&j| self.c[j].abs() > ZERO_MOVE_MM).count();
        for presses in needed_fingers..=needed_fingers + EXTRA_PRESSES {
            let mut fingers = Vec::with_capacity(presses);
            self.fingers(&mut fingers, presses)?;
            if self.timed_out {
                break;
            }
        }
        Ok(())
    }

    /// Choose the order of finger presses, then where bare motor turns go.
    fn fingers(&mut self, fingers: &mut Vec<usize>, presses: usize) -> Result<(), OrientationError> {
        let n = self.hand.digits();
        if self.timed_out {
            return Ok(());
        }
        if fingers.len() == presses {
            if (1..n).any(|j| self.c[j].abs() > ZERO_MOVE_MM && !fingers.contains(&j)) {
                return Ok(());
            }
            if self.lower_bound(fingers) >= self.best_time() {
                return Ok(());
            }
            // Gaps before, between and after presses; a gap between two presses of one
            // finger must hold a turn (otherwise the two presses are one move).
            let gaps = presses + 1;
            for mask in 0u32..(1 << gaps) {
                let needs_turn = self.c[0].abs() > ZERO_MOVE_MM || presses == 0;
                if needs_turn && mask == 0 && presses > 0 {
                    continue;
                }
                if (1..presses).any(|g| fingers[g - 1] == fingers[g] && mask & (1 << g) == 0) {
                    continue;
                }
                let mut kinds = Vec::with_capacity(2 * presses + 1);
                for g in 0..gaps {
                    if mask & (1 << g) != 0 {
                        kinds.push(0);
                    }
                    if g < presses {
                        kinds.push(fingers[g]);
                    }
                }
                self.leaves += 1;
                if self.leaves.is_multiple_of(32) && Instant::now() >= self.deadline {
                    self.timed_out = true;
                    return Ok(());
                }
                if let Some(sol) = solve(self.hand, &self.start.d_mm, &self.c, &kinds) {
                    let moves = crate::moves::normalize(&sol.moves);
                    self.integrate(&moves)?;
                }
            }
            return Ok(());
        }
        for j in 1..n {
            fingers.push(j);
            self.fingers(fingers, presses)?;
            fingers.pop();
        }
        Ok(())
    }

    /// A lower bound on the time of any procedure whose distance plan presses `fingers`.
    fn lower_bound(&self, fingers: &[usize]) -> f64 {
        bound_pressing(self.model, self.start, self.target, &self.c, fingers).time_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODEL: TimeModel = TimeModel {
        press_s: 1.0,
        release_s: 0.5,
        switch_s: 2.0,
        motor_mm_s: 10.0,
        rotate_deg_s: 20.0,
    };

    #[test]
    fn the_bound_is_met_by_the_one_press_plan_it_describes() {
        // Finger 1 stays while the thumb extends by 10 mm: press 1, turn 10, release 1.
        let start = HandConfig::new(vec![0.0, 90.0], vec![50.0, 50.0]);
        let target = HandConfig::new(vec![0.0, 90.0], vec![60.0, 50.0]);
        let b = lower_bound(&MODEL, &start, &target);
        let plan = [
            Instruction::Press { finger: 1 },
            Instruction::Turn { delta_mm: 10.0 },
            Instruction::Release { finger: 1 },
        ];
        assert_eq!(b.presses, 1);
        assert!(
            (b.time_s - MODEL.duration(&start.theta_deg, &plan)).abs() < 1e-12,
            "{b:?}"
        );
    }

    #[test]
    fn every_finger_held_or_rotated_costs_a_press_and_a_switch() {
        // Finger 1 rotates by 40° (no relative move), finger 2 moves relative to the thumb,
        // finger 3 moves with it (press 2, turn 5): two presses, two switches, 5 mm of travel,
        // 2 s of rotation.
        let start = HandConfig::new(vec![0.0, 60.0, 150.0, 250.0], vec![50.0, 50.0, 50.0, 50.0]);
        let target = HandConfig::new(vec![0.0, 100.0, 150.0, 250.0], vec![55.0, 55.0, 50.0, 55.0]);
        let b = lower_bound(&MODEL, &start, &target);
        assert_eq!(b.presses, 2);
        let want = 2.0 * (1.0 + 0.5 + 2.0) + 5.0 / 10.0 + 40.0 / 20.0;
        assert!((b.time_s - want).abs() < 1e-12, "{} != {want}", b.time_s);
    }
}
