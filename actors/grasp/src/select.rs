//! From viable grasps to one hand configuration (report §III-B, "we choose the hand
//! center that requires the shortest procedure").
//!
//! For every grasp within the quality tolerance of the best grasp that has a valid
//! centre, for every fingertip set and thumb assignment: the special centre (if valid)
//! and random centres of the region A give candidates; each candidate's pre-grasp
//! target is planned from the current configuration (refitted to the set's fingertips,
//! [`refit`]), and the winner is the candidate
//! with the shortest modelled time ([`Select::Time`]) or the fewest presses
//! ([`Select::Report`], the report's rule). Ties go to the higher quality, then to the
//! earlier candidate.

use crate::centre::constraints::check_centre;
use crate::centre::keep::keeping_centres;
use crate::centre::penetration::penetration_region;
use crate::centre::region::{Region, feasible_region};
use crate::centre::{CentreProblem, cyclic_order, special_centre, target_config};
use crate::sampling::sample_boundary;
use crate::search::{RobustOptions, ScoredGrasp, SearchOptions, search};
use crate::{Contact, GraspError, GraspObject, Measure, Rejection, Rejections};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use shared::{HandConfig, HandSpec, Limits};

/// What the planner reports for one candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanSummary {
    /// Number of presses.
    pub presses: usize,
    /// Number of moves.
    pub moves: usize,
    /// Modelled duration, seconds.
    pub time_s: f64,
    /// The planner's `--json` object.
    pub procedure: serde_json::Value,
}

/// What no procedure between two configurations can beat: the planner's own bound
/// ([`planner::lower_bound`]).
pub use planner::time::Bound as PlanBound;

/// The adjustment planner as the grasp search needs it (implemented with the
/// `planner` crate by the CLI and the actor).
pub trait Reconfigure: Sync {
    /// A procedure taking `hand` from `start` to `target`, or why there is none.
    fn plan(&self, hand: &HandSpec, start: &HandConfig, target: &HandConfig) -> Result<PlanSummary, String>;

    /// A lower bound on every procedure [`Reconfigure::plan`] can return for the same
    /// arguments, computed without planning. The search plans candidates in the order of
    /// their bounds and skips those whose bound the chosen candidate and the runner-up both
    /// beat; a bound of zero skips nothing.
    fn lower_bound(&self, hand: &HandSpec, start: &HandConfig, target: &HandConfig) -> Result<PlanBound, String>;
}

/// `planner` with a lower bound of zero: every candidate is planned. The baseline the
/// bound's skipping is measured and tested against (the bench, the selection's tests).
pub struct PlanEveryCandidate<'a>(pub &'a dyn Reconfigure);

impl Reconfigure for PlanEveryCandidate<'_> {
    fn plan(&self, hand: &HandSpec, start: &HandConfig, target: &HandConfig) -> Result<PlanSummary, String> {
        self.0.plan(hand, start, target)
    }

    fn lower_bound(&self, _: &HandSpec, _: &HandConfig, _: &HandConfig) -> Result<PlanBound, String> {
        Ok(PlanBound {
            presses: 0,
            time_s: 0.0,
        })
    }
}

/// How the winner is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Select {
    /// Shortest modelled reconfiguration time.
    #[default]
    Time,
    /// Fewest presses (the report's choice, used with the `paper` planner).
    Report,
}

impl Select {
    /// The rule's criteria for a procedure of `presses` presses and `time_s` seconds, first
    /// the one that decides (smaller is better), then the tie-breaker after quality.
    fn criteria(self, presses: usize, time_s: f64) -> (f64, f64) {
        match self {
            Select::Time => (time_s, presses as f64),
            Select::Report => (presses as f64, time_s),
        }
    }
}

/// Which centres a (grasp, fingertip set, thumb assignment) offers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CentreRule {
    /// The special centre (if valid), then random centres of A up to `centres_per_grasp`:
    /// every one is planned and competes.
    #[default]
    SpecialThenRandom,
    /// The report's §III rule: the special centre alone when it is valid ("try them before
    /// moving on to other considerations"); random centres of A only when it is not.
    SpecialFirst,
}

/// A named set of fingertips: extension limits per digit, thumb first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FingertipSet {
    /// Name printed in the output.
    pub name: String,
    /// Limits per digit, thumb first.
    pub limits: Vec<Limits>,
}

/// Settings of a grasp selection run.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspSettings {
    /// Quality measure.
    pub measure: Measure,
    /// Monte-Carlo placements.
    pub grasps: usize,
    /// Boundary sample spacing, mm.
    pub spacing_mm: f64,
    /// Seed.
    pub seed: u64,
    /// Pre-grasp clearance c, mm.
    pub clearance_mm: f64,
    /// Squeeze s: how far past the planned contact every fingertip must be able to close, mm
    /// (constraint (2) of [`crate::centre`]).
    pub squeeze_mm: f64,
    /// Relative quality tolerance: grasps with `q ≥ (1 − tol) q_best` are considered.
    pub quality_tolerance: f64,
    /// Grasps (best first) examined for centres at most.
    pub scan_grasps: usize,
    /// Centres tried per (grasp, set, thumb): the special centre first, then random ones.
    pub centres_per_grasp: usize,
    /// Candidates planned at most.
    pub max_candidates: usize,
    /// Tolerance of the polygonal region A, mm.
    pub region_tol_mm: f64,
    /// Optional robust quality.
    pub robust: Option<RobustOptions>,
    /// Selection rule.
    pub select: Select,
    /// Which centres are candidates.
    pub centres: CentreRule,
}

impl GraspSettings {
    /// The settings of a cell: its `[grasp]` table (robust quality included), chosen by
    /// `select`, centres by [`CentreRule::SpecialThenRandom`], and the squeeze its grasp motion
    /// closes by: `[arm] grasp_open_mm` of travel from the pre-grasp configuration, of which
    /// the clearance `c` brings the fingertips to the planned contact and the rest,
    /// `s = max(0, grasp_open_mm − c)`, goes past it.
    pub fn from_config(cell: &shared::CellConfig, select: Select) -> Result<Self, GraspError> {
        let g = &cell.grasp;
        let measure = g.measure.parse::<Measure>().map_err(|_| GraspError::Setting {
            name: "measure",
            value: g.measure.clone(),
            why: "must be epsilon, epsilon-inf, ellipsoid-volume or ellipsoid-min-sv",
        })?;
        Ok(Self {
            measure,
            grasps: g.grasps,
            spacing_mm: g.spacing_mm,
            seed: g.seed,
            clearance_mm: g.pregrasp_clearance_mm,
            squeeze_mm: (cell.arm.grasp_open_mm - g.pregrasp_clearance_mm).max(0.0),
            quality_tolerance: g.quality_tolerance,
            scan_grasps: g.scan_grasps,
            centres_per_grasp: g.centres_per_grasp,
            max_candidates: g.max_candidates,
            region_tol_mm: g.region_tol_mm,
            robust: g.robust.map(|r| RobustOptions {
                samples: r.samples,
                position_sigma_mm: r.position_sigma_mm,
                mu_sigma: r.mu_sigma,
            }),
            select,
            centres: CentreRule::SpecialThenRandom,
        })
    }

    /// The report's own policy (§III) on these settings: the first grasp of the sorted list
    /// that has a valid centre (no quality band), its special centre when valid (random
    /// centres of A otherwise), the candidate with the fewest presses.
    pub fn report_policy(mut self) -> Self {
        self.quality_tolerance = 0.0;
        self.centres = CentreRule::SpecialFirst;
        self.select = Select::Report;
        self
    }
}

impl GraspSettings {
    /// The centre problem of fingertips `fingertips` (cyclic order) with the thumb at contact
    /// `thumb`, under `limits`, these settings' clearance and squeeze.
    pub fn centre_problem<'a>(
        &self,
        fingertips: &'a [Contact],
        thumb: usize,
        limits: &'a [Limits],
        gamma_deg: f64,
        mu: f64,
    ) -> CentreProblem<'a> {
        CentreProblem {
            fingertips,
            thumb,
            limits,
            gamma_deg,
            clearance_mm: self.clearance_mm,
            squeeze_mm: self.squeeze_mm,
            mu,
        }
    }
}

impl FingertipSet {
    /// The `[[grasp.fingertip_sets]]` of a cell config as limits for `hand`'s digits.
    pub fn from_sections(
        hand: &HandSpec,
        sections: &[shared::FingertipSetSection],
    ) -> Result<Vec<FingertipSet>, GraspError> {
        sections
            .iter()
            .map(|s| {
                let spec =
                    HandSpec::uniform(hand.digits(), s.thumb_mm, s.finger_mm, hand.gamma_deg()).map_err(|e| {
                        GraspError::Setting {
                            name: "fingertip_sets",
                            value: format!("{} ({e})", s.name),
                            why: "limits must be valid for the hand",
                        }
                    })?;
                Ok(FingertipSet {
                    name: s.name.clone(),
                    limits: spec.all_limits().to_vec(),
                })
            })
            .collect()
    }

    /// `sets` split into the fingertips on `hand` (the sets whose limits are the hand's,
    /// [`same_limits`]) and the others.
    pub fn mounted(hand: &HandSpec, sets: Vec<FingertipSet>) -> (Vec<FingertipSet>, Vec<FingertipSet>) {
        sets.into_iter()
            .partition(|s| same_limits(&s.limits, hand.all_limits()))
    }
}

/// Whether two lists of digit limits are the same fingertips: as many digits, each bound
/// within [`shared::DIST_TOL_MM`].
pub fn same_limits(a: &[Limits], b: &[Limits]) -> bool {
    let close = |x: f64, y: f64| (x - y).abs() <= shared::DIST_TOL_MM;
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(a, b)| close(a.lo_mm, b.lo_mm) && close(a.hi_mm, b.hi_mm))
}

/// `config`, whose extensions lie within the limits `from` (per digit, thumb first), as the
/// same hand with fingertips of limits `to`. A fingertip change moves each digit's tip, not
/// the carriage the motor drives, so each digit keeps its height above its lower limit:
/// `d'_k = d_k − L_from,k + L_to,k` (angles unchanged; a digit whose lower limit is the same
/// keeps its `d` to the bit). The result is not validated (with
/// a shorter travel it may not fit `to`: [`refit_checked`]).
///
/// # Panics
/// When `config`, `from` and `to` do not have the same number of digits.
pub fn refit(config: &HandConfig, from: &[Limits], to: &[Limits]) -> HandConfig {
    assert!(
        config.d_mm.len() == from.len() && from.len() == to.len(),
        "refit: a configuration of {} digits between limits of {} and {}",
        config.d_mm.len(),
        from.len(),
        to.len()
    );
    let d_mm = config
        .d_mm
        .iter()
        .zip(from.iter().zip(to))
        .map(|(&d, (old, new))| {
            if old.lo_mm == new.lo_mm {
                d
            } else {
                d - old.lo_mm + new.lo_mm
            }
        })
        .collect();
    HandConfig::new(config.theta_deg.clone(), d_mm)
}

/// [`refit`] to the hand `to`, and whether the result fits it (its limits and angles).
pub fn refit_checked(config: &HandConfig, from: &[Limits], to: &HandSpec) -> Result<HandConfig, shared::ConfigError> {
    let q = refit(config, from, to.all_limits());
    q.validate(to)?;
    Ok(q)
}

/// How a candidate's centre was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CentreKind {
    /// The special centre (circumcentre, midpoint, least-squares centre).
    Special,
    /// A random point of the region A.
    Random,
    /// A centre at which one finger keeps its current angle and extension relative to the
    /// thumb, so that it needs no press ([`crate::centre::keep`]).
    KeepsFinger,
}

impl CentreKind {
    /// The name printed and written in JSON.
    pub fn name(self) -> &'static str {
        match self {
            CentreKind::Special => "special",
            CentreKind::Random => "random",
            CentreKind::KeepsFinger => "keeps_finger",
        }
    }
}

/// One planned candidate.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// Rank of the grasp in the viable list.
    pub grasp_rank: usize,
    /// Contacts in counter-clockwise order around the centre.
    pub contacts: Vec<Contact>,
    /// Quality.
    pub quality: f64,
    /// Fingertip set index.
    pub set: usize,
    /// Index of the thumb's contact.
    pub thumb: usize,
    /// The centre.
    pub centre: [f64; 2],
    /// How it was found.
    pub kind: CentreKind,
    /// Pre-grasp target configuration.
    pub target: HandConfig,
    /// Hand yaw, degrees.
    pub yaw_deg: f64,
    /// The plan from the current configuration.
    pub plan: PlanSummary,
}

/// The chosen grasp, with what is needed to explain and draw it.
#[derive(Debug, Clone)]
pub struct GraspOutcome {
    /// The winner.
    pub chosen: Candidate,
    /// Name of the fingertip set used.
    pub fingertip_set: String,
    /// Limits of the set used, thumb first.
    pub limits: Vec<Limits>,
    /// The configuration the chosen procedure starts from: the current one refitted to the
    /// set used ([`refit`]; the current one itself for the hand's own fingertips).
    pub start: HandConfig,
    /// The region A of the winner's grasp and thumb assignment.
    pub region: Option<Region>,
    /// Candidates planned.
    pub candidates_considered: usize,
    /// Candidates not planned because their lower bound ([`Reconfigure::lower_bound`]) was
    /// beaten by both the chosen candidate and the runner-up.
    pub candidates_skipped: usize,
    /// Viable (force-closure) grasps found by the search.
    pub viable_grasps: usize,
    /// Best quality among them.
    pub best_quality: f64,
    /// Placements that did not become a planned candidate, one reason each:
    /// `rejections.total() + planned_grasps` is the number of placements.
    pub rejections: Rejections,
    /// Grasps with at least one planned candidate.
    pub planned_grasps: usize,
    /// The best viable grasps (at most [`LISTED`]), best first: the list of the report.
    pub top: Vec<ListedGrasp>,
    /// Why this candidate won, in words.
    pub reason: String,
}

/// A candidate before planning.
struct Pending {
    rank: usize,
    contacts: Vec<Contact>,
    quality: f64,
    set: usize,
    thumb: usize,
    centre: [f64; 2],
    kind: CentreKind,
}

/// What the centre stage needs to turn one viable grasp into candidates.
struct CentreSearch<'a> {
    object: &'a GraspObject,
    hand: &'a HandSpec,
    sets: &'a [FingertipSet],
    settings: &'a GraspSettings,
    samples: &'a [Contact],
    /// The current configuration refitted to each set ([`refit`]); `None`: it does not fit.
    currents: &'a [Option<HandConfig>],
}

impl CentreSearch<'_> {
    /// The candidates of grasp `rank`: per fingertip set and thumb assignment the special
    /// centre if valid, then random centres of the region A (stream `(rank, set, thumb)`
    /// of the run's seed), up to `centres_per_grasp`; with [`CentreRule::SpecialThenRandom`]
    /// also every valid centre that keeps a finger as it is in the current configuration
    /// ([`crate::centre::keep`]). `Err`: none, for the farthest reason.
    fn candidates(&self, rank: usize, g: &ScoredGrasp) -> Result<Vec<Pending>, Rejection> {
        let (n, settings) = (g.samples.len(), self.settings);
        let contacts = cyclic_order(&g.samples.iter().map(|&i| self.samples[i]).collect::<Vec<_>>());
        // The grasp's own constraints first (no fingertip set or thumb changes them): a grasp
        // no centre penetrates needs no region built per set and thumb.
        if n >= 3 {
            penetration_region(&contacts, self.object.mu())?;
        }
        let mut out = Vec::new();
        let mut farthest: Option<Rejection> = None;
        for (si, set) in self.sets.iter().enumerate() {
            let Some(current) = &self.currents[si] else {
                continue;
            };
            for thumb in 0..n {
                let problem =
                    settings.centre_problem(&contacts, thumb, &set.limits, self.hand.gamma_deg(), self.object.mu());
                let mut centres = Vec::new();
                if let Some(p) = special_centre(&contacts)
                    && check_centre(&problem, p).is_ok()
                {
                    centres.push((p, CentreKind::Special));
                }
                let special_only = settings.centres == CentreRule::SpecialFirst && !centres.is_empty();
                // Whether any centre is valid: the special one, or the region A not empty.
                let mut some_valid = !centres.is_empty();
                if centres.len() < settings.centres_per_grasp && !special_only {
                    match feasible_region(&problem, settings.region_tol_mm) {
                        Err(r) => farthest = farthest.max(Some(r)),
                        Ok(region) => {
                            some_valid = true;
                            let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
                            rng.set_stream(((rank * self.sets.len() + si) * n + thumb) as u64);
                            let mut misses = 0;
                            while centres.len() < settings.centres_per_grasp && misses < 4 * settings.centres_per_grasp
                            {
                                match region.sample(&mut rng) {
                                    Some(p) if check_centre(&problem, p).is_ok() => {
                                        centres.push((p, CentreKind::Random))
                                    }
                                    _ => misses += 1,
                                }
                            }
                            if centres.is_empty() {
                                farthest = farthest.max(Some(Rejection::NoValidCentre));
                            }
                        }
                    }
                }
                // (Where A is empty no centre is valid, to within its tolerance.)
                if settings.centres == CentreRule::SpecialThenRandom && some_valid {
                    for (p, _) in keeping_centres(&problem, current) {
                        if check_centre(&problem, p).is_ok() {
                            centres.push((p, CentreKind::KeepsFinger));
                        }
                    }
                }
                out.extend(centres.into_iter().map(|(centre, kind)| Pending {
                    rank,
                    contacts: contacts.clone(),
                    quality: g.quality,
                    set: si,
                    thumb,
                    centre,
                    kind,
                }));
            }
        }
        if out.is_empty() {
            Err(farthest.unwrap_or(Rejection::NoValidCentre))
        } else {
            Ok(out)
        }
    }
}

/// Viable grasps listed in a [`GraspOutcome`].
pub const LISTED: usize = 10;

/// One entry of the list of viable grasps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ListedGrasp {
    /// Quality under the run's measure.
    pub quality: f64,
    /// Contacts, counter-clockwise around their centroid.
    pub contacts: Vec<Contact>,
}

/// Search grasps for `object` with `hand` and pick the candidate to execute. `current` is
/// the hand's configuration with its own limits (`hand`'s fingertips); each of `sets` (the
/// hand's own limits when empty) plans from it refitted to that set ([`refit`]), and a set
/// it does not fit is not tried. The chosen target is in the chosen set's limits.
pub fn find_grasp(
    object: &GraspObject,
    hand: &HandSpec,
    current: &HandConfig,
    sets: &[FingertipSet],
    settings: &GraspSettings,
    planner: &dyn Reconfigure,
) -> Result<GraspOutcome, GraspError> {
    let n = hand.digits();
    if n < 2 {
        return Err(GraspError::TooFewDigits(n));
    }
    check_settings(settings)?;
    current.validate(hand)?;
    let own = [FingertipSet {
        name: "hand".into(),
        limits: hand.all_limits().to_vec(),
    }];
    let sets = if sets.is_empty() { &own[..] } else { sets };
    let currents = refit_to_sets(current, hand, sets)?;
    let samples = sample_boundary(object, settings.spacing_mm)?;
    if samples.len() < n {
        return Err(GraspError::TooFewSamples {
            samples: samples.len(),
            digits: n,
        });
    }
    let step = object.cspace().perimeter_mm() / samples.len() as f64;
    let found = search(
        &samples,
        &object.frame(object.mu()),
        &SearchOptions {
            grasps: settings.grasps,
            seed: settings.seed,
            measure: settings.measure,
            digits: n,
            sample_step_mm: step,
            robust: settings.robust,
        },
    );
    let mut rejections = found.rejections.clone();
    let best_quality = found.viable.first().map_or(0.0, |g| g.quality);
    let top = found
        .viable
        .iter()
        .take(LISTED)
        .map(|g| ListedGrasp {
            quality: g.quality,
            contacts: cyclic_order(&g.samples.iter().map(|&i| samples[i]).collect::<Vec<_>>()),
        })
        .collect();

    // Centres, per grasp (best first), set and thumb. Every viable grasp either gets
    // candidates or exactly one rejection. The grasps are examined in parallel batches;
    // the band and the candidate limit are then applied in rank order, exactly as a
    // sequential scan would (results a sequential scan would not have computed are
    // dropped), so the outcome does not depend on the batch size or thread count.
    let centre_search = CentreSearch {
        object,
        hand,
        sets,
        settings,
        samples: &samples,
        currents: &currents,
    };
    let scan = found.viable.len().min(settings.scan_grasps);
    rejections.add_n(Rejection::ScanLimit, found.viable.len() - scan);
    let batch = 2 * rayon::current_num_threads().max(1);
    let mut pending: Vec<Pending> = Vec::new();
    let mut band_floor: Option<f64> = None;
    let mut start = 0;
    while start < scan {
        let end = (start + batch).min(scan);
        let full = pending.len() >= settings.max_candidates;
        let results: Vec<Option<Result<Vec<Pending>, Rejection>>> = (start..end)
            .into_par_iter()
            .map(|rank| {
                let g = &found.viable[rank];
                let skip = full || band_floor.is_some_and(|floor| g.quality < floor);
                (!skip).then(|| centre_search.candidates(rank, g))
            })
            .collect();
        for (rank, result) in (start..end).zip(results) {
            let g = &found.viable[rank];
            if band_floor.is_some_and(|floor| g.quality < floor) {
                rejections.add(Rejection::BelowQualityTolerance);
                continue;
            }
            if pending.len() >= settings.max_candidates {
                rejections.add(Rejection::CandidateLimit);
                continue;
            }
            match result.expect("computed unless a sequential scan would skip it") {
                Ok(found_here) => {
                    pending.extend(found_here);
                    band_floor.get_or_insert(g.quality * (1.0 - settings.quality_tolerance));
                }
                Err(r) => rejections.add(r),
            }
        }
        start = end;
    }
    // The last grasp may overshoot the limit; it keeps at least one candidate.
    pending.truncate(settings.max_candidates);

    // Each candidate's target and the bound on its procedure (cheap: no planning).
    let prepared: Vec<Result<Prepared, Rejection>> = pending
        .par_iter()
        .map(|p| {
            let set = &sets[p.set];
            let hand_set =
                HandSpec::new(set.limits.clone(), hand.gamma_deg()).map_err(|_| Rejection::UnreachableLimits)?;
            let problem = settings.centre_problem(&p.contacts, p.thumb, &set.limits, hand.gamma_deg(), object.mu());
            let (target, yaw_deg) = target_config(&problem, p.centre);
            target.validate(&hand_set).map_err(|_| Rejection::UnreachableLimits)?;
            let current = currents[p.set]
                .as_ref()
                .expect("candidates come from sets the current fits");
            let bound = planner
                .lower_bound(&hand_set, current, &target)
                .map_err(|_| Rejection::PlanningFailed)?;
            Ok(Prepared {
                hand: hand_set,
                target,
                yaw_deg,
                bound,
            })
        })
        .collect();
    let planned = plan_by_bound(&pending, prepared, &currents, settings.select, planner);
    let skipped = planned
        .iter()
        .filter(|r| matches!(r, Err(Rejection::SlowerThanChosen)))
        .count();
    let considered = planned.len() - skipped;
    // A grasp whose candidates all failed is rejected once, for its farthest reason.
    let mut per_grasp: std::collections::BTreeMap<usize, Option<Rejection>> = Default::default();
    let mut ok = Vec::new();
    for (p, r) in pending.iter().zip(planned) {
        // `None`: planned; `Some(r)`: every candidate so far failed, the farthest for `r`
        // (starting from the earliest planning-stage reason).
        let entry = per_grasp.entry(p.rank).or_insert(Some(Rejection::UnreachableLimits));
        match r {
            Ok(c) => {
                *entry = None;
                ok.push(c);
            }
            Err(r) => {
                if let Some(e) = entry {
                    *e = (*e).max(r);
                }
            }
        }
    }
    for r in per_grasp.values().flatten() {
        rejections.add(*r);
    }
    let planned_grasps = per_grasp.values().filter(|r| r.is_none()).count();
    let key = |c: &Candidate| settings.select.criteria(c.plan.presses, c.plan.time_s);
    let Some(best_idx) = (0..ok.len()).min_by(|&a, &b| {
        let (ka, kb) = (key(&ok[a]), key(&ok[b]));
        ka.0.total_cmp(&kb.0)
            .then(ok[b].quality.total_cmp(&ok[a].quality))
            .then(ka.1.total_cmp(&kb.1))
            .then(a.cmp(&b))
    }) else {
        return Err(GraspError::NoGrasp {
            considered: settings.grasps,
            rejections,
        });
    };
    let runner_up = (0..ok.len())
        .filter(|&i| i != best_idx)
        .map(|i| key(&ok[i]).0)
        .fold(f64::INFINITY, f64::min);
    let chosen = ok.swap_remove(best_idx);
    let set = &sets[chosen.set];
    let problem = settings.centre_problem(
        &chosen.contacts,
        chosen.thumb,
        &set.limits,
        hand.gamma_deg(),
        object.mu(),
    );
    let region = feasible_region(&problem, settings.region_tol_mm).ok();
    let what = match settings.select {
        Select::Time => format!(
            "the shortest modelled reconfiguration time, {:.2} s",
            chosen.plan.time_s
        ),
        Select::Report => format!("the fewest presses, {} (the report's rule)", chosen.plan.presses),
    };
    let next = if runner_up.is_finite() {
        match settings.select {
            Select::Time => format!("; the next best candidate needs {runner_up:.2} s"),
            Select::Report => format!("; the next best candidate needs {runner_up} presses"),
        }
    } else {
        "; it was the only candidate".into()
    };
    let reason = format!(
        "grasp #{} of {} viable (quality {:.4}, best {:.4}), fingertip set '{}', thumb at contact {}, {}: {}{next}",
        chosen.grasp_rank + 1,
        found.viable.len(),
        chosen.quality,
        best_quality,
        set.name,
        chosen.thumb,
        match chosen.kind {
            CentreKind::Special => "special centre",
            CentreKind::Random => "random centre",
            CentreKind::KeepsFinger => "centre keeping a finger as it is (no press for it)",
        },
        what,
    );
    Ok(GraspOutcome {
        fingertip_set: set.name.clone(),
        limits: set.limits.clone(),
        start: currents[chosen.set]
            .clone()
            .expect("candidates come from sets the current fits"),
        region,
        candidates_considered: considered,
        candidates_skipped: skipped,
        viable_grasps: found.viable.len(),
        best_quality,
        rejections,
        planned_grasps,
        top,
        reason,
        chosen,
    })
}

/// A candidate's target configuration, ready to plan.
struct Prepared {
    hand: HandSpec,
    target: HandConfig,
    yaw_deg: f64,
    bound: PlanBound,
}

/// Plan the candidates `pending` (their targets `prepared`) in the order of their lower
/// bounds, skipping every candidate whose bound is above the two best planned so far under
/// `select`'s first criterion ([`Rejection::SlowerThanChosen`]): such a candidate can be
/// neither the winner nor the runner-up the reason names, so the choice is the one planning
/// every candidate would make. Planning runs in parallel batches, and the results are then
/// taken in bound order as a sequential scan would take them (results it would not have
/// computed are dropped), so what is planned does not depend on the thread count. The
/// results are in the order of `pending`.
fn plan_by_bound(
    pending: &[Pending],
    prepared: Vec<Result<Prepared, Rejection>>,
    currents: &[Option<HandConfig>],
    select: Select,
    planner: &dyn Reconfigure,
) -> Vec<Result<Candidate, Rejection>> {
    // The first selection criterion of a plan and of a bound (seconds or presses).
    let first = |presses: usize, time_s: f64| select.criteria(presses, time_s).0;
    let bound_of = |i: usize| {
        let b = prepared[i]
            .as_ref()
            .map(|p| p.bound)
            .expect("only prepared candidates are ordered");
        first(b.presses, b.time_s)
    };
    let mut order: Vec<usize> = (0..pending.len()).filter(|&i| prepared[i].is_ok()).collect();
    order.sort_by(|&a, &b| bound_of(a).total_cmp(&bound_of(b)).then(a.cmp(&b)));
    let mut out: Vec<Option<Result<Candidate, Rejection>>> =
        prepared.iter().map(|p| p.as_ref().err().map(|&r| Err(r))).collect();
    // The two best values of the first criterion among the planned candidates.
    let mut best = [f64::INFINITY; 2];
    let beaten = |best: &[f64; 2], i: usize| bound_of(i) > best[1] + BOUND_SLACK;
    let batch = 2 * rayon::current_num_threads().max(1);
    let mut next = 0;
    while next < order.len() && !beaten(&best, order[next]) {
        let end = (next + batch).min(order.len());
        let results: Vec<Result<Candidate, Rejection>> = order[next..end]
            .par_iter()
            .map(|&i| {
                let (p, prep) = (
                    &pending[i],
                    prepared[i].as_ref().expect("only prepared candidates are ordered"),
                );
                let current = currents[p.set]
                    .as_ref()
                    .expect("candidates come from sets the current fits");
                let plan = planner
                    .plan(&prep.hand, current, &prep.target)
                    .map_err(|_| Rejection::PlanningFailed)?;
                Ok(Candidate {
                    grasp_rank: p.rank,
                    contacts: p.contacts.clone(),
                    quality: p.quality,
                    set: p.set,
                    thumb: p.thumb,
                    centre: p.centre,
                    kind: p.kind,
                    target: prep.target.clone(),
                    yaw_deg: prep.yaw_deg,
                    plan,
                })
            })
            .collect();
        for (&i, r) in order[next..end].iter().zip(results) {
            if beaten(&best, i) {
                break;
            }
            if let Ok(c) = &r {
                let v = first(c.plan.presses, c.plan.time_s);
                if v < best[0] {
                    best = [v, best[0]];
                } else if v < best[1] {
                    best[1] = v;
                }
            }
            out[i] = Some(r);
            next += 1;
        }
    }
    out.into_iter()
        .map(|r| r.unwrap_or(Err(Rejection::SlowerThanChosen)))
        .collect()
}

/// `current` (within `hand`'s limits) refitted to each set ([`refit`]), `None` for a set it does
/// not fit; an error naming the sets when it fits none.
fn refit_to_sets(
    current: &HandConfig,
    hand: &HandSpec,
    sets: &[FingertipSet],
) -> Result<Vec<Option<HandConfig>>, GraspError> {
    let mut why = Vec::new();
    let currents: Vec<Option<HandConfig>> = sets
        .iter()
        .map(|set| {
            let fits = match HandSpec::new(set.limits.clone(), hand.gamma_deg()) {
                Ok(spec) if spec.digits() == hand.digits() => {
                    refit_checked(current, hand.all_limits(), &spec).map_err(|e| e.to_string())
                }
                Ok(spec) => Err(format!("{} digits, the hand {}", spec.digits(), hand.digits())),
                Err(e) => Err(e.to_string()),
            };
            fits.map_err(|e| why.push(format!("'{}': {e}", set.name))).ok()
        })
        .collect();
    if currents.iter().all(Option::is_none) {
        return Err(GraspError::CurrentFitsNoSet(why.join("; ")));
    }
    Ok(currents)
}

/// How far (seconds or presses) a bound may lie above a planned value and still be planned:
/// the bound and the plan's duration are sums of the same terms in another order.
const BOUND_SLACK: f64 = 1e-9;

fn check_settings(s: &GraspSettings) -> Result<(), GraspError> {
    let bad = |name: &'static str, value: String, why: &'static str| Err(GraspError::Setting { name, value, why });
    if s.grasps == 0 {
        return bad("grasps", "0".into(), "must be at least 1");
    }
    if !(s.clearance_mm.is_finite() && s.clearance_mm >= 0.0) {
        return bad(
            "pregrasp_clearance_mm",
            s.clearance_mm.to_string(),
            "must be a finite number >= 0",
        );
    }
    if !(s.squeeze_mm.is_finite() && s.squeeze_mm >= 0.0) {
        return bad("squeeze_mm", s.squeeze_mm.to_string(), "must be a finite number >= 0");
    }
    if !(0.0..1.0).contains(&s.quality_tolerance) {
        return bad(
            "quality_tolerance",
            s.quality_tolerance.to_string(),
            "must be in [0, 1)",
        );
    }
    if s.centres_per_grasp == 0 || s.max_candidates == 0 || s.scan_grasps == 0 {
        return bad(
            "centres_per_grasp/max_candidates/scan_grasps",
            "0".into(),
            "must be at least 1",
        );
    }
    if !(s.region_tol_mm.is_finite() && s.region_tol_mm > 0.0) {
        return bad(
            "region_tol_mm",
            s.region_tol_mm.to_string(),
            "must be a positive number of mm",
        );
    }
    Ok(())
}
