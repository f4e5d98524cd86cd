//! Errors of the grasp search and the reasons a candidate grasp is rejected.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Why one Monte-Carlo placement did not become a planned candidate. Every placement
/// of a run ends with exactly one reason or with at least one planned candidate, so the
/// counts add up to the number of placements (minus the grasps that were planned) and a
/// user can see why an object has no grasp.
///
/// The variants are in pipeline order (the derived `Ord`): a grasp that fails the centre
/// stage for several fingertip sets or thumb assignments is counted under the reason
/// that got farthest, the maximum of its reasons.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rejection {
    /// Two fingertip discs would overlap (centres closer than 2r).
    FingertipsOverlap,
    /// The friction cones do not positively span the plane of forces.
    ForcesDoNotSpan,
    /// The origin is not strictly inside the hull of the primitive wrenches.
    NoForceClosure,
    /// The same set of samples was drawn again (counted once in the viable list).
    Duplicate,
    /// A force-closure grasp that was not examined for a centre because a better grasp
    /// already has candidates and this one is below its quality tolerance band.
    BelowQualityTolerance,
    /// A force-closure grasp past the `scan_grasps` best ones, not examined.
    ScanLimit,
    /// A force-closure grasp not examined because `max_candidates` were already found.
    CandidateLimit,
    /// No centre satisfies the extension limits, eq. (1)–(2) (the annuli do not meet).
    UnreachableLimits,
    /// No centre inside the fingertips' hull: the grasp cannot be penetrating.
    NotPenetrating,
    /// No centre whose closing directions all lie inside the friction cones.
    ClosingOutsideFrictionCone,
    /// No centre leaves neighbouring digits gamma apart, eq. (3)–(6).
    AngleGap,
    /// The regions of the constraints meet, but no centre of their intersection (eq. 7)
    /// passed the exact check.
    NoValidCentre,
    /// The planner found no procedure from the current configuration.
    PlanningFailed,
    /// Not planned: a lower bound on its procedure's time (presses with the report's rule)
    /// is above what the chosen candidate and the runner-up need, so it could be neither.
    SlowerThanChosen,
}

impl Rejection {
    /// Every reason, in pipeline order.
    pub const ALL: [Rejection; 14] = [
        Rejection::FingertipsOverlap,
        Rejection::ForcesDoNotSpan,
        Rejection::NoForceClosure,
        Rejection::Duplicate,
        Rejection::BelowQualityTolerance,
        Rejection::ScanLimit,
        Rejection::CandidateLimit,
        Rejection::UnreachableLimits,
        Rejection::NotPenetrating,
        Rejection::ClosingOutsideFrictionCone,
        Rejection::AngleGap,
        Rejection::NoValidCentre,
        Rejection::PlanningFailed,
        Rejection::SlowerThanChosen,
    ];

    /// The reason's name as printed and written in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Rejection::FingertipsOverlap => "fingertips_overlap",
            Rejection::ForcesDoNotSpan => "forces_do_not_span",
            Rejection::NoForceClosure => "no_force_closure",
            Rejection::Duplicate => "duplicate",
            Rejection::BelowQualityTolerance => "below_quality_tolerance",
            Rejection::ScanLimit => "scan_limit",
            Rejection::CandidateLimit => "candidate_limit",
            Rejection::UnreachableLimits => "unreachable_limits",
            Rejection::NotPenetrating => "not_penetrating",
            Rejection::ClosingOutsideFrictionCone => "closing_outside_friction_cone",
            Rejection::AngleGap => "angle_gap",
            Rejection::NoValidCentre => "no_valid_centre",
            Rejection::PlanningFailed => "planning_failed",
            Rejection::SlowerThanChosen => "slower_than_chosen",
        }
    }
}

/// Rejections counted by reason.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rejections(pub BTreeMap<Rejection, usize>);

impl Rejections {
    /// Count one rejection.
    pub fn add(&mut self, r: Rejection) {
        *self.0.entry(r).or_default() += 1;
    }

    /// Count `k` rejections of one reason.
    pub fn add_n(&mut self, r: Rejection, k: usize) {
        if k > 0 {
            *self.0.entry(r).or_default() += k;
        }
    }

    /// Add all counts of `other`.
    pub fn merge(&mut self, other: &Rejections) {
        for (&r, &k) in &other.0 {
            *self.0.entry(r).or_default() += k;
        }
    }

    /// The count of one reason.
    pub fn get(&self, r: Rejection) -> usize {
        self.0.get(&r).copied().unwrap_or(0)
    }

    /// Total rejections.
    pub fn total(&self) -> usize {
        self.0.values().sum()
    }
}

impl std::fmt::Display for Rejections {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let parts: Vec<String> = self.0.iter().map(|(r, k)| format!("{}: {k}", r.name())).collect();
        f.write_str(&parts.join(", "))
    }
}

/// Errors of the grasp search; each names the offending input.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GraspError {
    /// The outline is not usable (self-intersecting, degenerate, too small, …).
    #[error("object outline: {0}")]
    Outline(#[from] shared::OutlineError),
    /// Friction coefficient not a finite non-negative number.
    #[error("mu = {0}: the friction coefficient must be a finite number >= 0")]
    Mu(f64),
    /// Sampling spacing not positive or absurdly small for the outline.
    #[error("spacing_mm = {0}: must be a positive number of millimetres (and leave at most 1,000,000 samples)")]
    Spacing(f64),
    /// A hand with one digit cannot grasp.
    #[error("the hand has {0} digit(s): a grasp needs at least 2")]
    TooFewDigits(usize),
    /// Fewer boundary samples than digits.
    #[error("{samples} boundary samples for {digits} digits: use a smaller spacing")]
    TooFewSamples {
        /// Samples.
        samples: usize,
        /// Digits.
        digits: usize,
    },
    /// A setting out of range.
    #[error("grasp setting {name} = {value}: {why}")]
    Setting {
        /// The setting's name.
        name: &'static str,
        /// Its value.
        value: String,
        /// What is wrong.
        why: &'static str,
    },
    /// The current configuration does not fit the hand.
    #[error("current configuration: {0}")]
    Current(#[from] shared::ConfigError),
    /// The current configuration, refitted to each fingertip set, fits none of them.
    #[error("current configuration, refitted to each fingertip set's limits, fits none: {0}")]
    CurrentFitsNoSet(String),
    /// No grasp survived; the reasons are counted.
    #[error("no valid grasp for this object and hand ({considered} placements rejected: {rejections})")]
    NoGrasp {
        /// Monte-Carlo placements, every one of them rejected.
        considered: usize,
        /// Why they were rejected.
        rejections: Rejections,
    },
}
