//! From distance moves and target angles to instructions (report §IV-C).
//!
//! A distance move of kind `j >= 1` becomes `press j, [rotate j], turn δ, release j`; a
//! move of kind 0 is a bare `turn δ` (nothing is pressed). A rotation may ride on a
//! press that the distance plan makes anyway, when its sweep is clear at that moment;
//! the rotations left at the end become rotation steps `press j, rotate j, release j`
//! in first-possible first-change order ([`crate::orientation::rotation_order`]).

use crate::moves::Move;
use crate::orientation::{OrientationError, rotation_order};
use shared::{ANGLE_TOL_DEG, Instruction, sweep_is_clear};

/// Builds a procedure instruction by instruction, tracking the finger angles.
#[derive(Debug, Clone)]
pub struct Builder<'a> {
    gamma_deg: f64,
    target_deg: &'a [f64],
    theta_deg: Vec<f64>,
    out: Vec<Instruction>,
}

impl<'a> Builder<'a> {
    /// Start from the angles `start_deg`, aiming at `target_deg`.
    pub fn new(start_deg: &[f64], target_deg: &'a [f64], gamma_deg: f64) -> Self {
        Self {
            gamma_deg,
            target_deg,
            theta_deg: start_deg.to_vec(),
            out: Vec::new(),
        }
    }

    /// Whether finger `j` still has to rotate and could sweep to its target now.
    pub fn can_rotate(&self, j: usize) -> bool {
        (self.theta_deg[j] - self.target_deg[j]).abs() > ANGLE_TOL_DEG
            && sweep_is_clear(&self.theta_deg, j, self.target_deg[j], self.gamma_deg)
    }

    /// Append a distance move; with `rotate`, finger `mv.kind` is also rotated to its
    /// target while it is pressed (the caller checked [`Builder::can_rotate`]).
    pub fn distance_move(&mut self, mv: Move, rotate: bool) {
        if mv.kind == 0 {
            self.out.push(Instruction::Turn { delta_mm: mv.delta_mm });
            return;
        }
        let j = mv.kind;
        self.out.push(Instruction::Press { finger: j });
        if rotate {
            self.rotate(j);
        }
        self.out.push(Instruction::Turn { delta_mm: mv.delta_mm });
        self.out.push(Instruction::Release { finger: j });
    }

    /// Append a rotation step for finger `j`.
    pub fn rotation_step(&mut self, j: usize) {
        self.out.push(Instruction::Press { finger: j });
        self.rotate(j);
        self.out.push(Instruction::Release { finger: j });
    }

    fn rotate(&mut self, j: usize) {
        self.out.push(Instruction::Rotate {
            finger: j,
            to_deg: self.target_deg[j],
        });
        self.theta_deg[j] = self.target_deg[j];
    }

    /// Do the remaining rotations, first-possible first-change, and return the procedure.
    pub fn finish(mut self) -> Result<Vec<Instruction>, OrientationError> {
        for j in rotation_order(&self.theta_deg.clone(), self.target_deg, self.gamma_deg)? {
            self.rotation_step(j);
        }
        Ok(self.out)
    }
}

/// The report's integration policy: follow the distance plan; whenever a finger is
/// pressed, rotate it to its target as well if that sweep is clear at that moment; then
/// do the remaining rotations.
pub fn report_policy(
    start_deg: &[f64],
    target_deg: &[f64],
    gamma_deg: f64,
    moves: &[Move],
) -> Result<Vec<Instruction>, OrientationError> {
    let mut b = Builder::new(start_deg, target_deg, gamma_deg);
    for &mv in moves {
        let rotate = mv.kind != 0 && b.can_rotate(mv.kind);
        b.distance_move(mv, rotate);
    }
    b.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use Instruction::*;

    #[test]
    fn rotation_rides_on_a_distance_press_when_clear() {
        let moves = [
            Move { kind: 1, delta_mm: 5.0 },
            Move {
                kind: 0,
                delta_mm: -5.0,
            },
        ];
        let p = report_policy(&[0.0, 90.0, 200.0], &[0.0, 120.0, 250.0], 45.0, &moves).unwrap();
        assert_eq!(
            p,
            vec![
                Press { finger: 1 },
                Rotate {
                    finger: 1,
                    to_deg: 120.0
                },
                Turn { delta_mm: 5.0 },
                Release { finger: 1 },
                Turn { delta_mm: -5.0 },
                Press { finger: 2 },
                Rotate {
                    finger: 2,
                    to_deg: 250.0
                },
                Release { finger: 2 },
            ]
        );
    }

    #[test]
    fn blocked_rotation_waits_for_the_end() {
        // Finger 1 cannot reach 180 while finger 2 sits at 110.
        let moves = [Move { kind: 1, delta_mm: 5.0 }];
        let p = report_policy(&[0.0, 60.0, 110.0], &[0.0, 180.0, 270.0], 45.0, &moves).unwrap();
        assert_eq!(p[1], Turn { delta_mm: 5.0 });
        assert_eq!(
            &p[3..],
            &[
                Press { finger: 2 },
                Rotate {
                    finger: 2,
                    to_deg: 270.0
                },
                Release { finger: 2 },
                Press { finger: 1 },
                Rotate {
                    finger: 1,
                    to_deg: 180.0
                },
                Release { finger: 1 },
            ]
        );
    }
}
