//! The independent validator: replays a procedure on the hand model.
//!
//! It shares no code with the planners on purpose: the sweep rule is written here
//! again as a distance from a point to an interval, so that a planner bug in
//! [`crate::sweep_is_clear`] cannot hide itself.

use crate::{ANGLE_TOL_DEG, ConfigError, DIST_TOL_MM, HandConfig, HandSpec, Instruction};

/// Where and why a procedure is impossible.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("instruction {step} ({instruction}): {kind}")]
pub struct ProcedureError {
    /// 1-based index of the offending instruction (0: the start or the end itself).
    pub step: usize,
    /// The instruction, as JSON (empty for the start/end checks).
    pub instruction: String,
    /// What is wrong.
    pub kind: ProcedureErrorKind,
}

/// What is wrong with a procedure.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum ProcedureErrorKind {
    /// The start configuration is not valid for the hand.
    #[error("start configuration: {0}")]
    Start(ConfigError),
    /// A finger index outside `1..n-1`.
    #[error("finger {0} does not exist (fingers are 1..n-1; the thumb is never pressed)")]
    NoSuchFinger(usize),
    /// A press while another finger is pressed.
    #[error("finger {held} is already pressed; at most one finger is pressed at a time")]
    AlreadyPressed {
        /// The finger held.
        held: usize,
    },
    /// A release or rotate of a finger that is not the pressed one.
    #[error("finger {finger} is not pressed")]
    NotPressed {
        /// The finger named.
        finger: usize,
    },
    /// A turn takes a digit past its limits.
    #[error("digit {digit} would reach {value:.6} mm, outside its limits [{lo}, {hi}]")]
    OutOfLimits {
        /// Digit index.
        digit: usize,
        /// Where it would be.
        value: f64,
        /// Lower limit.
        lo: f64,
        /// Upper limit.
        hi: f64,
    },
    /// A rotation sweeps within gamma of another digit (or through the thumb).
    #[error(
        "sweeping finger {finger} from {from:.3}° to {to:.3}° comes {clearance:.3}° from digit {other} (gamma {gamma}°)"
    )]
    Sweep {
        /// The rotated finger.
        finger: usize,
        /// Start angle.
        from: f64,
        /// End angle.
        to: f64,
        /// The digit it comes too close to (0 is the thumb, at 0° or 360°).
        other: usize,
        /// The smallest angle between the sweep and that digit.
        clearance: f64,
        /// The hand's gamma.
        gamma: f64,
    },
    /// A non-finite number in an instruction.
    #[error("the instruction holds a number that is not finite")]
    NotFinite,
    /// The procedure ends with a finger still pressed.
    #[error("the procedure ends with finger {0} still pressed")]
    EndsPressed(usize),
    /// The procedure ends away from the target.
    #[error("the procedure ends {mm:.6} mm / {deg:.6}° from the target")]
    MissesTarget {
        /// Largest extension error.
        mm: f64,
        /// Largest angle error.
        deg: f64,
    },
}

/// Replay `steps` from `start` on `hand`; return the configuration after each step.
///
/// Rejects: an invalid start; a press while another finger is pressed; a rotate or
/// release of a finger that is not pressed; a turn that takes any engaged digit
/// outside its closed limits (the motion is linear, so the end points decide); a
/// rotation whose swept interval comes closer than `gamma` to another digit or to the
/// thumb (at 0° and 360°); and, when `target` is given, an end with a finger pressed or
/// farther than 1e-6 mm / 1e-6° from the target.
pub fn simulate(
    hand: &HandSpec,
    start: &HandConfig,
    steps: &[Instruction],
    target: Option<&HandConfig>,
) -> Result<Vec<HandConfig>, ProcedureError> {
    let fail = |step: usize, kind: ProcedureErrorKind| ProcedureError {
        step,
        instruction: if step == 0 {
            String::new()
        } else {
            serde_json::to_string(&steps[step - 1]).unwrap_or_default()
        },
        kind,
    };
    start
        .validate(hand)
        .map_err(|e| fail(0, ProcedureErrorKind::Start(e)))?;
    let n = hand.digits();
    let gamma = hand.gamma_deg();
    let mut q = start.clone();
    let mut pressed: Option<usize> = None;
    let mut trace = Vec::with_capacity(steps.len());
    for (i, ins) in steps.iter().enumerate() {
        let step = i + 1;
        match *ins {
            Instruction::Press { finger } => {
                if finger == 0 || finger >= n {
                    return Err(fail(step, ProcedureErrorKind::NoSuchFinger(finger)));
                }
                if let Some(held) = pressed {
                    return Err(fail(step, ProcedureErrorKind::AlreadyPressed { held }));
                }
                pressed = Some(finger);
            }
            Instruction::Release { finger } => {
                if pressed != Some(finger) {
                    return Err(fail(step, ProcedureErrorKind::NotPressed { finger }));
                }
                pressed = None;
            }
            Instruction::Turn { delta_mm } => {
                if !delta_mm.is_finite() {
                    return Err(fail(step, ProcedureErrorKind::NotFinite));
                }
                for k in 0..n {
                    if pressed == Some(k) {
                        continue;
                    }
                    let value = q.d_mm[k] + delta_mm;
                    let l = hand.limits(k);
                    if value < l.lo_mm - DIST_TOL_MM || value > l.hi_mm + DIST_TOL_MM {
                        return Err(fail(
                            step,
                            ProcedureErrorKind::OutOfLimits {
                                digit: k,
                                value,
                                lo: l.lo_mm,
                                hi: l.hi_mm,
                            },
                        ));
                    }
                    q.d_mm[k] = value;
                }
            }
            Instruction::Rotate { finger, to_deg } => {
                if !to_deg.is_finite() {
                    return Err(fail(step, ProcedureErrorKind::NotFinite));
                }
                if pressed != Some(finger) {
                    return Err(fail(step, ProcedureErrorKind::NotPressed { finger }));
                }
                let from = q.theta_deg[finger];
                let (lo, hi) = (from.min(to_deg), from.max(to_deg));
                // Distance from each other digit to the swept interval; the thumb twice.
                let mut others: Vec<(usize, f64)> =
                    (1..n).filter(|&k| k != finger).map(|k| (k, q.theta_deg[k])).collect();
                others.push((0, 0.0));
                others.push((0, 360.0));
                for (other, phi) in others {
                    let clearance = if phi < lo {
                        lo - phi
                    } else if phi > hi {
                        phi - hi
                    } else {
                        0.0
                    };
                    if clearance < gamma - ANGLE_TOL_DEG {
                        return Err(fail(
                            step,
                            ProcedureErrorKind::Sweep {
                                finger,
                                from,
                                to: to_deg,
                                other,
                                clearance,
                                gamma,
                            },
                        ));
                    }
                }
                q.theta_deg[finger] = to_deg;
            }
        }
        trace.push(q.clone());
    }
    if let Some(t) = target {
        if let Some(f) = pressed {
            return Err(fail(0, ProcedureErrorKind::EndsPressed(f)));
        }
        let (mm, deg) = q.max_difference(t);
        if mm > DIST_TOL_MM || deg > ANGLE_TOL_DEG {
            return Err(fail(0, ProcedureErrorKind::MissesTarget { mm, deg }));
        }
    }
    Ok(trace)
}

#[cfg(test)]
mod tests {
    use super::*;
    use Instruction::*;

    fn hand() -> HandSpec {
        HandSpec::uniform(3, [0.0, 200.0], [0.0, 200.0], 45.0).unwrap()
    }
    fn start() -> HandConfig {
        HandConfig::new(vec![0.0, 60.0, 110.0], vec![100.0, 100.0, 100.0])
    }

    #[test]
    fn report_orientation_example_needs_finger_two_first() {
        let target = HandConfig::new(vec![0.0, 180.0, 270.0], vec![100.0; 3]);
        let wrong = [
            Press { finger: 1 },
            Rotate {
                finger: 1,
                to_deg: 180.0,
            },
            Release { finger: 1 },
        ];
        let e = simulate(&hand(), &start(), &wrong, None).unwrap_err();
        assert_eq!(e.step, 2);
        assert!(matches!(e.kind, ProcedureErrorKind::Sweep { other: 2, .. }), "{e}");
        let right = [
            Press { finger: 2 },
            Rotate {
                finger: 2,
                to_deg: 270.0,
            },
            Release { finger: 2 },
            Press { finger: 1 },
            Rotate {
                finger: 1,
                to_deg: 180.0,
            },
            Release { finger: 1 },
        ];
        simulate(&hand(), &start(), &right, Some(&target)).unwrap();
    }

    #[test]
    fn press_rules_and_limits_are_enforced() {
        let h = hand();
        let e = simulate(&h, &start(), &[Press { finger: 1 }, Press { finger: 2 }], None).unwrap_err();
        assert_eq!(e.kind, ProcedureErrorKind::AlreadyPressed { held: 1 });
        let e = simulate(
            &h,
            &start(),
            &[Rotate {
                finger: 1,
                to_deg: 50.0,
            }],
            None,
        )
        .unwrap_err();
        assert_eq!(e.kind, ProcedureErrorKind::NotPressed { finger: 1 });
        let e = simulate(&h, &start(), &[Press { finger: 0 }], None).unwrap_err();
        assert_eq!(e.kind, ProcedureErrorKind::NoSuchFinger(0));
        let e = simulate(&h, &start(), &[Turn { delta_mm: 100.5 }], None).unwrap_err();
        assert!(matches!(e.kind, ProcedureErrorKind::OutOfLimits { digit: 0, .. }));
        // A pressed finger does not move, so it may sit beyond what the others allow.
        let trace = simulate(
            &h,
            &start(),
            &[Press { finger: 1 }, Turn { delta_mm: -100.0 }, Release { finger: 1 }],
            None,
        )
        .unwrap();
        assert_eq!(trace[1].d_mm, vec![0.0, 100.0, 0.0]);
        let e = simulate(&h, &start(), &[Press { finger: 1 }], Some(&start())).unwrap_err();
        assert_eq!(e.kind, ProcedureErrorKind::EndsPressed(1));
        let e = simulate(&h, &start(), &[Turn { delta_mm: 1e-3 }], Some(&start())).unwrap_err();
        assert!(matches!(e.kind, ProcedureErrorKind::MissesTarget { .. }));
    }

    #[test]
    fn a_finger_never_passes_the_thumb() {
        let h = HandSpec::uniform(2, [0.0, 200.0], [0.0, 200.0], 45.0).unwrap();
        let s = HandConfig::new(vec![0.0, 300.0], vec![10.0, 10.0]);
        let e = simulate(
            &h,
            &s,
            &[
                Press { finger: 1 },
                Rotate {
                    finger: 1,
                    to_deg: 400.0,
                },
            ],
            None,
        )
        .unwrap_err();
        assert!(matches!(e.kind, ProcedureErrorKind::Sweep { other: 0, .. }));
    }
}
