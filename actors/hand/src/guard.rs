//! The safety guard, independent of the planner: before any turn it checks, under the
//! configuration the driver believes, that no engaged digit would leave its limits.
//!
//! It shares no code with the planner or the validator on purpose (like
//! `shared::simulate`, it is a second opinion): a turn by `delta_mm` moves every engaged
//! digit `k` from `d_k` to `d_k + delta_mm` linearly, so the end points decide, and it is
//! refused if any `d_k + delta_mm` leaves `[lo_k, hi_k]` (report §II: every digit's
//! fingertip is confined between the two buttons of its block).

use crate::Belief;
use shared::HandSpec;

/// Why the guard refused a turn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GuardError {
    /// An engaged digit's extension is unknown: the turn could take it anywhere.
    #[error("digit {digit}'s extension is unknown; home the hand before turning")]
    Unknown {
        /// The digit.
        digit: usize,
    },
    /// A finger was released but not verified engaged: the encoder cannot tell whether it moves.
    #[error("finger {finger} was released but its engagement is not verified")]
    Unverified {
        /// The finger.
        finger: usize,
    },
    /// The turn would take a digit past a limit.
    #[error(
        "turning {delta_mm:+.3} mm would take digit {digit} from {from_mm:.3} to {to_mm:.3} mm, outside [{lo_mm}, {hi_mm}] mm"
    )]
    OutOfLimits {
        /// The digit.
        digit: usize,
        /// The commanded travel.
        delta_mm: f64,
        /// Where it is believed to be.
        from_mm: f64,
        /// Where it would end.
        to_mm: f64,
        /// Its lower limit.
        lo_mm: f64,
        /// Its upper limit.
        hi_mm: f64,
    },
    /// The belief does not describe this hand, or the travel is not a number.
    #[error("{0}")]
    Invalid(String),
}

/// Check a turn of `delta_mm` under `belief`; `tol_mm` is allowed past each limit
/// (the encoder's resolution).
pub fn check_turn(hand: &HandSpec, belief: &Belief, delta_mm: f64, tol_mm: f64) -> Result<(), GuardError> {
    if !delta_mm.is_finite() {
        return Err(GuardError::Invalid(format!("turn of {delta_mm} mm")));
    }
    if belief.digits() != hand.digits() {
        return Err(GuardError::Invalid(format!(
            "belief has {} digits, the hand {}",
            belief.digits(),
            hand.digits()
        )));
    }
    if let Some(&finger) = belief.unverified.first() {
        return Err(GuardError::Unverified { finger });
    }
    for k in 0..hand.digits() {
        if !belief.engaged(k) {
            continue;
        }
        let from_mm = belief.d_mm[k].ok_or(GuardError::Unknown { digit: k })?;
        let to_mm = from_mm + delta_mm;
        let l = hand.limits(k);
        if to_mm < l.lo_mm - tol_mm || to_mm > l.hi_mm + tol_mm {
            return Err(GuardError::OutOfLimits {
                digit: k,
                delta_mm,
                from_mm,
                to_mm,
                lo_mm: l.lo_mm,
                hi_mm: l.hi_mm,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::HandConfig;

    fn hand() -> HandSpec {
        HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap()
    }

    #[test]
    fn refuses_leaving_limits_and_names_the_digit() {
        let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![100.0, 60.0, 120.0]);
        let b = Belief::known(&q, None);
        assert!(check_turn(&hand(), &b, 5.0, 0.0).is_ok());
        let e = check_turn(&hand(), &b, 10.0, 0.0).unwrap_err();
        assert!(matches!(e, GuardError::OutOfLimits { digit: 2, .. }), "{e}");
        assert!(e.to_string().contains("digit 2"), "{e}");
        let e = check_turn(&hand(), &b, -30.0, 0.0).unwrap_err();
        assert!(matches!(e, GuardError::OutOfLimits { digit: 1, .. }), "{e}");
    }

    #[test]
    fn a_pressed_finger_does_not_move_so_it_is_not_checked() {
        let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![100.0, 60.0, 120.0]);
        let b = Belief::known(&q, Some(2));
        assert!(check_turn(&hand(), &b, 15.0, 0.0).is_ok());
        assert!(check_turn(&hand(), &b, 25.0, 0.0).is_err());
    }

    #[test]
    fn unknown_or_unverified_digits_refuse_every_turn() {
        let mut b = Belief::unknown(3);
        assert_eq!(check_turn(&hand(), &b, 0.1, 0.0), Err(GuardError::Unknown { digit: 0 }));
        let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![100.0, 60.0, 100.0]);
        b = Belief::known(&q, None);
        b.unverified.push(1);
        assert_eq!(
            check_turn(&hand(), &b, 0.1, 0.0),
            Err(GuardError::Unverified { finger: 1 })
        );
        assert!(check_turn(&hand(), &b, f64::NAN, 0.0).is_err());
    }
}
