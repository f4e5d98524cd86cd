//! Adjustment planner of the self-adjusting hand (report §IV).
//!
//! Given a hand, its current configuration and a target, [`plan`] returns an adjustment
//! procedure: a list of [`shared::Instruction`]s (press, rotate, turn, release) that the
//! arm and hand execute, already replayed by the independent validator
//! [`shared::simulate`]. Three methods:
//!
//! * [`Method::Paper`]: the report as written: Algorithm 1 for the extensions
//!   ([`paper`]) and the report's integration policy for the angles ([`integrate`]).
//! * [`Method::Exact`]: the proven minimum number of distance moves, least motor travel
//!   among them ([`exact`]), integrated by the report's policy.
//! * [`Method::Time`]: the least modelled reconfiguration time ([`time`]).
//!
//! ```
//! use planner::{Method, PlanOptions, Problem, plan};
//! use shared::{HandConfig, HandSpec};
//! let problem = Problem {
//!     hand: HandSpec::uniform(2, [0.0, 200.0], [20.0, 180.0], 45.0).unwrap(),
//!     start: HandConfig::new(vec![0.0, 180.0], vec![50.0, 150.0]),
//!     target: HandConfig::new(vec![0.0, 180.0], vec![80.0, 60.0]),
//! };
//! let p = plan(&problem, Method::Exact, &PlanOptions::default()).unwrap();
//! assert_eq!(p.moves, 2);
//! assert!(p.proven_minimal);
//! ```
#![deny(missing_docs)]

pub mod actor;
pub mod exact;
pub mod integrate;
pub mod moves;
pub mod orientation;
pub mod paper;
mod problem;
pub mod rounds;
pub mod sequence;
pub mod suite;
pub mod time;

pub use problem::{ProblemFile, ProblemFileError};

use serde::{Deserialize, Serialize};
use shared::{ConfigError, HandConfig, HandSpec, Instruction, TimeModel};
use std::time::{Duration, Instant};

/// Planning method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The report's Algorithm 1 and integration policy.
    Paper,
    /// Proven minimum number of moves.
    Exact,
    /// Least modelled time.
    Time,
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "paper" => Ok(Method::Paper),
            "exact" => Ok(Method::Exact),
            "time" => Ok(Method::Time),
            _ => Err(format!("unknown method {s:?} (paper, exact or time)")),
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Method::Paper => "paper",
            Method::Exact => "exact",
            Method::Time => "time",
        })
    }
}

/// A planning problem: hand, current and desired configurations.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// The hand.
    pub hand: HandSpec,
    /// Current configuration.
    pub start: HandConfig,
    /// Desired configuration (finger entries are matched counter-clockwise).
    pub target: HandConfig,
}

/// Planner settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanOptions {
    /// Time model for `time_s` and for [`Method::Time`].
    pub time_model: TimeModel,
    /// Budget of [`Method::Exact`] and [`Method::Time`].
    pub budget: Duration,
    /// A finger whose extension relative to the thumb's is within this of the target's,
    /// and whose angle is the target's, is left where it is ([`snap_target`]): the motor
    /// cannot correct less than a step. `0` plans to the target exactly.
    pub snap_mm: f64,
}

impl PlanOptions {
    /// The options a cell configuration sets: its `[time_model]`, `[planner]
    /// exact_budget_ms`, and half a motor step (`[hand] steps_per_mm`) as the snap.
    pub fn from_config(cell: &shared::CellConfig) -> Self {
        Self {
            time_model: cell.time_model,
            budget: Duration::from_millis(cell.planner.exact_budget_ms),
            snap_mm: half_step_mm(cell),
        }
    }
}

impl Default for PlanOptions {
    fn default() -> Self {
        Self {
            time_model: TimeModel::default(),
            budget: Duration::from_millis(200),
            snap_mm: 0.0,
        }
    }
}

/// An adjustment procedure and its figures (the `--json` output of `cellctl plan`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The method that made it.
    pub method: Method,
    /// The procedure.
    pub instructions: Vec<Instruction>,
    /// The configuration after each instruction.
    pub configs: Vec<HandConfig>,
    /// Number of distance moves (motor turns).
    pub moves: usize,
    /// Number of presses.
    pub presses: usize,
    /// Modelled duration, s.
    pub time_s: f64,
    /// `exact`: no plan with fewer moves exists; `time`: its whole search space was
    /// covered; `paper`: always false (Algorithm 1 proves nothing).
    pub proven_minimal: bool,
}

/// Why no plan is returned.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// The start configuration is not valid for the hand.
    #[error("start: {0}")]
    Start(ConfigError),
    /// The target configuration is not valid for the hand.
    #[error("target: {0}")]
    Target(ConfigError),
    /// No move at all is legal from the start or into the target.
    #[error(
        "no plan exists: no move is legal at the {which} configuration d_mm = {d_mm:?} (every move would take a digit past a limit)"
    )]
    Stuck {
        /// `start` or `target`.
        which: &'static str,
        /// Its extensions.
        d_mm: Vec<f64>,
    },
    /// The search gave up.
    #[error("{method}: no plan found: {reason}")]
    NotFound {
        /// The method.
        method: Method,
        /// Why.
        reason: String,
    },
    /// A planner produced a procedure the validator rejects (a bug; never returned silently).
    #[error("{method}: internal error, the validator rejects the plan: {error}")]
    Invalid {
        /// The method.
        method: Method,
        /// The validator's verdict.
        error: shared::ProcedureError,
    },
}

/// Plan the adjustment procedure of `problem` with `method`.
pub fn plan(problem: &Problem, method: Method, options: &PlanOptions) -> Result<Plan, PlanError> {
    let hand = &problem.hand;
    let start = &problem.start;
    let target = planned_target(problem, options)?;
    let deadline = Instant::now() + options.budget;
    let gamma = hand.gamma_deg();
    let same_d = start.max_difference(&target).0 <= moves::ZERO_MOVE_MM;
    if !same_d {
        for (which, d) in [("start", &start.d_mm), ("target", &target.d_mm)] {
            if moves::is_stuck(hand, d) {
                return Err(PlanError::Stuck { which, d_mm: d.clone() });
            }
        }
    }
    let paper_moves = |deadline: Option<Instant>| {
        let limits = paper::PaperLimits {
            deadline,
            ..paper::PaperLimits::default()
        };
        paper::plan_distance(hand, &start.d_mm, &target.d_mm, limits)
    };
    // The searches' seed, upper bound and stand-in: the report's plan, always computed in
    // full so that `exact` and `time` are never worse than `paper` (`exact` adds the
    // one-LP plan over rounds of every kind, [`rounds`]).
    let fallbacks = || -> Vec<Vec<moves::Move>> { paper_moves(None).ok().into_iter().collect() };
    let report = |m: &[moves::Move]| {
        integrate::report_policy(&start.theta_deg, &target.theta_deg, gamma, m).map_err(|e| PlanError::NotFound {
            method,
            reason: e.to_string(),
        })
    };
    let (instructions, proven_minimal) = match method {
        Method::Paper => {
            let m = paper_moves(None).map_err(|e| PlanError::NotFound {
                method,
                reason: e.to_string(),
            })?;
            (report(&m)?, false)
        }
        Method::Exact => {
            let fallback = fallbacks().into_iter().min_by_key(Vec::len);
            let out = exact::plan_distance(hand, &start.d_mm, &target.d_mm, deadline, fallback.as_deref()).ok_or_else(
                || PlanError::NotFound {
                    method,
                    reason: format!(
                        "no plan of at most {} moves exists (the linear program over {} rounds of every move kind is infeasible) and none was found within the budget of {} ms",
                        rounds::default_rounds(hand.digits()),
                        rounds::default_rounds(hand.digits()),
                        options.budget.as_millis()
                    ),
                },
            )?;
            (report(&out.moves)?, out.proven_minimal)
        }
        Method::Time => {
            let mut seeds = fallbacks();
            // The fewest-move plan is a good seed; it gets half of what is left.
            let now = Instant::now();
            let exact_deadline = now + deadline.saturating_duration_since(now) / 2;
            let shortest = seeds.iter().min_by_key(|s| s.len()).cloned();
            if let Some(e) = exact::plan_distance(hand, &start.d_mm, &target.d_mm, exact_deadline, shortest.as_deref())
            {
                seeds.push(e.moves);
            }
            let out = time::plan_time(hand, &options.time_model, start, &target, &seeds, deadline)
                .map_err(|e| PlanError::NotFound {
                    method,
                    reason: e.to_string(),
                })?
                .ok_or_else(|| PlanError::NotFound {
                    method,
                    reason: format!(
                        "the budget of {} ms ran out before any plan was found",
                        options.budget.as_millis()
                    ),
                })?;
            (out.instructions, out.complete)
        }
    };
    finish(
        problem,
        &target,
        method,
        instructions,
        proven_minimal,
        &options.time_model,
    )
}

/// What no procedure of any method reaches with less, for `problem` as [`plan`] would plan it
/// (its target matched counter-clockwise and snapped): [`time::lower_bound`]. No search: the
/// grasp search uses it to skip candidates that cannot win.
pub fn lower_bound(problem: &Problem, options: &PlanOptions) -> Result<time::Bound, PlanError> {
    let target = planned_target(problem, options)?;
    Ok(time::lower_bound(&options.time_model, &problem.start, &target))
}

/// The start checked, and the target [`plan`] plans to: checked, its fingers matched
/// counter-clockwise ([`orientation::order_target`]) and snapped ([`snap_target`]).
fn planned_target(problem: &Problem, options: &PlanOptions) -> Result<HandConfig, PlanError> {
    let hand = &problem.hand;
    problem.start.validate(hand).map_err(PlanError::Start)?;
    // named as given, before the fingers are put in order
    problem.target.check_angle_range().map_err(PlanError::Target)?;
    let target = orientation::order_target(&problem.target);
    target.validate(hand).map_err(PlanError::Target)?;
    Ok(snap_target(hand, &problem.start, &target, options.snap_mm))
}

/// Half a motor step of a cell's hand, mm (`0.5 / [hand] steps_per_mm`): the largest error a
/// turn cannot correct, since the driver rounds every turn to whole steps.
pub fn half_step_mm(cell: &shared::CellConfig) -> f64 {
    0.5 / cell.hand.steps_per_mm
}

/// The target with every finger that needs no rotation (its angle already the target's) and
/// whose extension relative to the thumb's is within `snap_mm` of the target's moved onto the
/// start's relative extension: `d'_i = s_i + (t_0 − s_0)`. Such a finger would otherwise cost a
/// press, a turn of less than `snap_mm` and a release. The result differs from `target` by at
/// most `snap_mm` per digit; if it would leave a limit, `target` is returned unchanged.
///
/// The thumb (digit 0) is never pressed, so it moves with every turn: its travel `t_0 − s_0` is
/// what the procedure's turns add up to, and a finger never pressed moves by the same.
pub fn snap_target(hand: &HandSpec, start: &HandConfig, target: &HandConfig, snap_mm: f64) -> HandConfig {
    let n = target.d_mm.len();
    if snap_mm <= 0.0 || n < 2 || start.d_mm.len() != n {
        return target.clone();
    }
    let travel = target.d_mm[0] - start.d_mm[0];
    let mut out = target.clone();
    for i in 1..n {
        let same_angle = (target.theta_deg[i] - start.theta_deg[i]).abs() <= shared::ANGLE_TOL_DEG;
        let relative = target.d_mm[i] - start.d_mm[i] - travel;
        if same_angle && relative != 0.0 && relative.abs() <= snap_mm {
            out.d_mm[i] = start.d_mm[i] + travel;
        }
    }
    if out.validate(hand).is_ok() {
        out
    } else {
        target.clone()
    }
}

/// Validate a procedure and compute its figures.
fn finish(
    problem: &Problem,
    target: &HandConfig,
    method: Method,
    instructions: Vec<Instruction>,
    proven_minimal: bool,
    model: &TimeModel,
) -> Result<Plan, PlanError> {
    let configs = shared::simulate(&problem.hand, &problem.start, &instructions, Some(target))
        .map_err(|error| PlanError::Invalid { method, error })?;
    let moves = instructions
        .iter()
        .filter(|i| matches!(i, Instruction::Turn { .. }))
        .count();
    let presses = instructions
        .iter()
        .filter(|i| matches!(i, Instruction::Press { .. }))
        .count();
    let time_s = model.duration(&problem.start.theta_deg, &instructions);
    Ok(Plan {
        method,
        instructions,
        configs,
        moves,
        presses,
        time_s,
        proven_minimal,
    })
}

#[cfg(test)]
mod snap_tests {
    use super::*;

    fn hand() -> HandSpec {
        HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap()
    }

    /// A start whose finger 1 already has the target's angle and, relative to the thumb,
    /// its extension to 0.0024 mm (a replan after a crash, from a measured configuration).
    fn problem() -> Problem {
        Problem {
            hand: hand(),
            start: HandConfig::new(vec![0.0, 177.109, 240.0], vec![80.0, 90.9976, 70.0]),
            target: HandConfig::new(vec![0.0, 177.109, 304.448], vec![100.0, 111.0, 90.213]),
        }
    }

    #[test]
    fn a_relative_error_below_half_a_step_costs_no_press() {
        let p = problem();
        let exact = PlanOptions::default();
        let snapped = PlanOptions {
            snap_mm: 0.005,
            ..PlanOptions::default()
        };
        let a = plan(&p, Method::Exact, &exact).unwrap();
        let b = plan(&p, Method::Exact, &snapped).unwrap();
        // exactly: finger 1 is pressed for a 0.0024 mm turn; snapped: only finger 2 is
        assert_eq!(
            (a.presses, b.presses),
            (2, 1),
            "{:?}\n{:?}",
            a.instructions,
            b.instructions
        );
        assert!(b.time_s < a.time_s);
        // the end is within the snap of the target, digit by digit, angles exact
        let end = b.configs.last().unwrap();
        let (mm, deg) = end.max_difference(&p.target);
        assert!(mm <= 0.005 && deg <= shared::ANGLE_TOL_DEG, "{mm} mm, {deg} deg");
    }

    #[test]
    fn the_snap_leaves_rotated_fingers_larger_errors_and_limits_alone() {
        let (h, p) = (hand(), problem());
        let t = snap_target(&h, &p.start, &p.target, 0.005);
        // finger 1 moved onto the thumb's travel; finger 2 (to be rotated) untouched
        assert!((t.d_mm[1] - (90.9976 + 20.0)).abs() < 1e-12, "{t:?}");
        assert_eq!((t.d_mm[0], t.d_mm[2]), (100.0, 90.213));
        // an error above the snap stays
        assert_eq!(snap_target(&h, &p.start, &p.target, 0.002), p.target);
        // a snap that would pass a limit is not made
        let start = HandConfig::new(vec![0.0, 177.109, 304.448], vec![80.0, 34.999, 70.0]);
        let target = HandConfig::new(vec![0.0, 177.109, 304.448], vec![80.0, 35.0, 70.0]);
        assert_eq!(snap_target(&h, &start, &target, 0.005), target);
    }
}
