//! One instruction of an adjustment procedure (report §IV, §V-B).

use serde::{Deserialize, Serialize};

/// One step of an adjustment procedure, as the planner writes it and the arm and hand
/// actors execute it. JSON form: `{"op":"press","finger":j}`, `{"op":"release","finger":j}`,
/// `{"op":"turn","delta_mm":x}`, `{"op":"rotate","finger":j,"to_deg":a}`.
///
/// Fingers are numbered `1..n-1`; the thumb (digit 0) is never pressed. At most one
/// finger is pressed at a time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case", deny_unknown_fields)]
pub enum Instruction {
    /// The arm pushes finger `finger`'s knob against the wall: the finger disengages
    /// from the face gears.
    Press {
        /// Finger index, `1..n-1`.
        finger: usize,
    },
    /// The arm lets go of the knob: the finger re-engages.
    Release {
        /// Finger index, `1..n-1`.
        finger: usize,
    },
    /// The motor turns: every digit not pressed extends by `delta_mm` (negative retracts).
    Turn {
        /// Extension change of every engaged digit, millimetres.
        delta_mm: f64,
    },
    /// The pressed finger is rotated about the hand's axis to the angle `to_deg`.
    Rotate {
        /// Finger index, must be the pressed one.
        finger: usize,
        /// Target angle, degrees counter-clockwise from the thumb.
        to_deg: f64,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_round_trip_uses_the_documented_vocabulary() {
        let all = [
            Instruction::Press { finger: 2 },
            Instruction::Rotate {
                finger: 2,
                to_deg: 120.5,
            },
            Instruction::Turn { delta_mm: -3.25 },
            Instruction::Release { finger: 2 },
        ];
        let text = serde_json::to_string(&all).unwrap();
        assert_eq!(
            text,
            r#"[{"op":"press","finger":2},{"op":"rotate","finger":2,"to_deg":120.5},{"op":"turn","delta_mm":-3.25},{"op":"release","finger":2}]"#
        );
        let back: Vec<Instruction> = serde_json::from_str(&text).unwrap();
        assert_eq!(back, all);
        assert!(serde_json::from_str::<Instruction>(r#"{"op":"press"}"#).is_err());
        assert!(serde_json::from_str::<Instruction>(r#"{"op":"jump","finger":1}"#).is_err());
    }
}
