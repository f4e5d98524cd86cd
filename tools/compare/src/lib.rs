//! The comparison that matters to users (issue 8): the same queue of objects taken through
//! polygon → grasp choice → adjustment procedure twice, from the same start configuration,
//! once with the report's own policy and once with ours, counting presses and modelled
//! reconfiguration time per object and over the queue.
//!
//! * **The report's policy** ([`Policy::report`]): §III as written — the first grasp of the
//!   quality-sorted list that has a valid hand centre, its special centre when that is valid
//!   (random centres of the region A otherwise), the candidate with the fewest presses
//!   ([`grasp::select::GraspSettings::report_policy`]); every candidate planned by
//!   Algorithm 1 and the report's integration policy ([`planner::Method::Paper`]).
//! * **Ours** ([`Policy::ours`]): every grasp within `quality_tolerance` of that grasp,
//!   the special and random centres of each, every candidate planned by least modelled time
//!   ([`planner::Method::Time`]), the candidate with the shortest modelled time.
//!
//! Both chains start at [`Setup::start`]; each object then starts from the configuration
//! the same policy's previous object reached (report §V: "usually the last configuration
//! used"). Every reported time is [`shared::TimeModel::duration`] of the procedure under the
//! one time model of [`Setup::options`].
//!
//! **Fingertip sets.** The report changed fingertips by object size (§V); one object's
//! hand must be the same for both policies (it is one `hand` in the JSON), so the set is
//! chosen once per object: the first set, in configured order, with which the report's
//! policy finds a grasp. Ours then uses that set too. A fingertip change keeps each digit's
//! slide position: `d − L_min` of every digit is kept (exact for sets that shift both
//! limits by the same amount, as the shipped ones do); the change itself is not timed (it
//! is the same manual step for both policies).
//!
//! An object that either policy cannot grasp is listed in [`Comparison::skipped`] with the
//! stage and the reason; neither hand moves for it, so both chains stay comparable.
#![deny(missing_docs)]

pub mod queue;

use grasp::select::{CentreRule, FingertipSet, GraspSettings, Select, find_grasp};
use grasp::{GraspObject, PlannerReconfigure};
use planner::{Method, Plan, PlanOptions};
use serde::Serialize;
use shared::{HandConfig, HandFile, HandSpec, Limits, Outline};

/// One object of the queue: its name and its outline (table mm, counter-clockwise), or
/// why polygonization gave none.
#[derive(Debug, Clone)]
pub struct Job {
    /// Name (the image's file stem).
    pub name: String,
    /// The outline, or the polygonization error.
    pub outline: Result<Vec<[f64; 2]>, String>,
}

/// A grasp-and-planning policy.
#[derive(Debug, Clone)]
pub struct Policy {
    /// Planner method of every candidate.
    pub method: Method,
    /// Grasp search and selection.
    pub settings: GraspSettings,
}

impl Policy {
    /// The report's policy on `base`'s search settings (see the crate docs).
    pub fn report(base: &GraspSettings) -> Self {
        Self {
            method: Method::Paper,
            settings: base.clone().report_policy(),
        }
    }

    /// Our policy on `base`'s search settings (see the crate docs).
    pub fn ours(base: &GraspSettings) -> Self {
        let mut settings = base.clone();
        settings.select = Select::Time;
        settings.centres = CentreRule::SpecialThenRandom;
        Self {
            method: Method::Time,
            settings,
        }
    }
}

/// What a comparison run needs.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The hand: digits, gamma, fingertip radius and the limits `start` is given in.
    pub hand: HandFile,
    /// Fingertip sets to choose from, in order (empty: the hand's own limits only).
    pub sets: Vec<FingertipSet>,
    /// Friction coefficient.
    pub mu: f64,
    /// Time model and planner budget of every procedure.
    pub options: PlanOptions,
    /// The report's policy.
    pub report: Policy,
    /// Ours.
    pub ours: Policy,
    /// Where both chains start, in the limits of `hand`.
    pub start: HandConfig,
}

/// One object under one policy: the procedure and the configurations it joins.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Leg {
    /// Presses of the procedure.
    pub presses: usize,
    /// Its modelled duration, s.
    pub time_s: f64,
    /// The configuration it starts from.
    pub start: HandConfig,
    /// The configuration it reaches (the pre-grasp target, fingers in counter-clockwise order).
    pub target: HandConfig,
    /// The planner's `--json` object.
    pub procedure: Plan,
    /// Quality of the chosen grasp (not in the JSON).
    #[serde(skip)]
    pub quality: f64,
}

/// One object under both policies.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectComparison {
    /// Name.
    pub name: String,
    /// The hand with the object's fingertip set (a PROBLEM.json `hand` object).
    pub hand: HandFile,
    /// The report's policy.
    pub report: Leg,
    /// Ours.
    pub ours: Leg,
    /// Name of the fingertip set (not in the JSON; `hand` holds its limits).
    #[serde(skip)]
    pub fingertip_set: String,
}

/// An object left out of the comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Skipped {
    /// Name.
    pub name: String,
    /// `polygon`, `object`, `grasp (report)`, `grasp (ours)` or `fingertip change`.
    pub stage: String,
    /// Why.
    pub error: String,
}

/// Presses and modelled time summed over the queue.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Total {
    /// Presses.
    pub presses: usize,
    /// Modelled time, s.
    pub time_s: f64,
}

impl Total {
    /// Add `other`'s presses and time.
    pub fn add(&mut self, other: Total) {
        self.presses += other.presses;
        self.time_s += other.time_s;
    }
}

/// Both totals.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Totals {
    /// The report's policy.
    pub report: Total,
    /// Ours.
    pub ours: Total,
}

/// The whole comparison (the `--json` output of `cellctl compare`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Objects both policies grasped, in queue order.
    pub objects: Vec<ObjectComparison>,
    /// Sums over `objects`.
    pub total: Totals,
    /// Objects left out, with the reason (an addition to the shape).
    pub skipped: Vec<Skipped>,
}

impl Comparison {
    /// Relative cut of the modelled time, percent: `100 (1 − ours / report)`.
    pub fn cut_percent(&self) -> f64 {
        cut_percent(self.total.report.time_s, self.total.ours.time_s)
    }
}

/// One seed's totals in a [`SeedSweep`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SeedTotals {
    /// `[grasp] seed`.
    pub seed: u64,
    /// The queue's totals with that seed.
    pub total: Totals,
    /// Their cut, percent.
    pub cut_percent: f64,
}

/// The same queue compared with several grasp-search seeds (`cellctl compare --seeds`): a
/// single seed's cut swings by about ±9 points (which near-best grasps the search draws decides
/// which finger-keeping centres exist), so the figure to quote is the pooled one.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeedSweep {
    /// Each seed's totals, in the order given.
    pub seeds: Vec<SeedTotals>,
    /// The totals summed over the seeds.
    pub pooled: Totals,
    /// The cut of the pooled times, percent.
    pub pooled_cut_percent: f64,
    /// Mean of the seeds' cuts, percent.
    pub mean_cut_percent: f64,
    /// Sample standard deviation of the seeds' cuts, percent (0 with one seed).
    pub sd_cut_percent: f64,
    /// Smallest and largest of the seeds' cuts, percent.
    pub range_cut_percent: [f64; 2],
}

impl SeedSweep {
    /// Pool `(seed, totals)` pairs (at least one).
    pub fn new(seeds: &[(u64, Totals)]) -> Self {
        assert!(!seeds.is_empty(), "a sweep needs a seed");
        let seeds: Vec<SeedTotals> = seeds
            .iter()
            .map(|&(seed, total)| SeedTotals {
                seed,
                total,
                cut_percent: cut_percent(total.report.time_s, total.ours.time_s),
            })
            .collect();
        let mut pooled = Totals::default();
        for s in &seeds {
            pooled.report.add(s.total.report);
            pooled.ours.add(s.total.ours);
        }
        let cuts: Vec<f64> = seeds.iter().map(|s| s.cut_percent).collect();
        let n = cuts.len() as f64;
        let mean = cuts.iter().sum::<f64>() / n;
        let var = if cuts.len() > 1 {
            cuts.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / (n - 1.0)
        } else {
            0.0
        };
        Self {
            pooled_cut_percent: cut_percent(pooled.report.time_s, pooled.ours.time_s),
            mean_cut_percent: mean,
            sd_cut_percent: var.sqrt(),
            range_cut_percent: [
                cuts.iter().copied().fold(f64::INFINITY, f64::min),
                cuts.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ],
            pooled,
            seeds,
        }
    }
}

/// `100 (1 − ours / report)`, 0 when the report's time is 0.
pub fn cut_percent(report_s: f64, ours_s: f64) -> f64 {
    if report_s > 0.0 {
        100.0 * (1.0 - ours_s / report_s)
    } else {
        0.0
    }
}

/// A setup that cannot run.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// The hand file is not a valid hand.
    #[error("hand: {0}")]
    Hand(#[from] shared::HandError),
    /// The start configuration does not fit the hand.
    #[error("start configuration: {0}")]
    Start(shared::ConfigError),
}

/// Where one policy's hand is: its configuration and the limits it is in.
#[derive(Debug, Clone)]
struct HandState {
    config: HandConfig,
    limits: Vec<Limits>,
}

impl HandState {
    /// The configuration with the fingertips of `spec` fitted: each digit keeps `d − L_min`
    /// ([`grasp::select::refit_checked`]).
    fn refit(&self, spec: &HandSpec) -> Result<HandConfig, String> {
        grasp::select::refit_checked(&self.config, &self.limits, spec)
            .map_err(|e| format!("after the fingertip change the configuration does not fit: {e}"))
    }
}

/// Run the queue under both policies.
pub fn compare(jobs: &[Job], setup: &Setup) -> Result<Comparison, CompareError> {
    let base = setup.hand.to_spec()?;
    let radius = setup.hand.fingertip_radius()?;
    setup.start.validate(&base).map_err(CompareError::Start)?;
    let own = FingertipSet {
        name: "hand".into(),
        limits: base.all_limits().to_vec(),
    };
    let sets = if setup.sets.is_empty() {
        vec![own]
    } else {
        setup.sets.clone()
    };
    let start = HandState {
        config: setup.start.clone(),
        limits: base.all_limits().to_vec(),
    };
    let (mut report_at, mut ours_at) = (start.clone(), start);
    let planner = |method| PlannerReconfigure {
        method,
        options: setup.options,
    };
    let (report_planner, ours_planner) = (planner(setup.report.method), planner(setup.ours.method));
    let mut out = Comparison {
        objects: Vec::new(),
        total: Totals::default(),
        skipped: Vec::new(),
    };
    for job in jobs {
        let skip = |stage: &str, error: String| Skipped {
            name: job.name.clone(),
            stage: stage.into(),
            error,
        };
        let object = match &job.outline {
            Err(e) => {
                out.skipped.push(skip("polygon", e.clone()));
                continue;
            }
            Ok(ring) => Outline::new(ring.clone())
                .map_err(|e| e.to_string())
                .and_then(|o| GraspObject::new(o, radius, setup.mu).map_err(|e| e.to_string())),
        };
        let object = match object {
            Ok(o) => o,
            Err(e) => {
                out.skipped.push(skip("object", e));
                continue;
            }
        };
        // The report's policy picks the fingertip set: the first that gives it a grasp.
        let mut why_not = Vec::new();
        let mut chosen = None;
        for set in &sets {
            let spec = HandSpec::new(set.limits.clone(), base.gamma_deg()).expect("validated by FingertipSet");
            let from = match report_at.refit(&spec) {
                Ok(q) => q,
                Err(e) => {
                    why_not.push(format!("set '{}': {e}", set.name));
                    continue;
                }
            };
            let one = std::slice::from_ref(set);
            match find_grasp(&object, &spec, &from, one, &setup.report.settings, &report_planner) {
                Ok(g) => {
                    chosen = Some((set, spec, from, g));
                    break;
                }
                Err(e) => why_not.push(format!("set '{}': {e}", set.name)),
            }
        }
        let Some((set, spec, report_from, report)) = chosen else {
            out.skipped.push(skip("grasp (report)", why_not.join("; ")));
            continue;
        };
        let ours_from = match ours_at.refit(&spec) {
            Ok(q) => q,
            Err(e) => {
                out.skipped
                    .push(skip("fingertip change", format!("set '{}': {e}", set.name)));
                continue;
            }
        };
        let ours = match find_grasp(
            &object,
            &spec,
            &ours_from,
            std::slice::from_ref(set),
            &setup.ours.settings,
            &ours_planner,
        ) {
            Ok(g) => g,
            Err(e) => {
                out.skipped
                    .push(skip("grasp (ours)", format!("set '{}': {e}", set.name)));
                continue;
            }
        };
        let leg = |from: HandConfig, c: &grasp::select::Candidate| -> Leg {
            let procedure: Plan = serde_json::from_value(c.plan.procedure.clone())
                .expect("PlannerReconfigure serialises a planner::Plan");
            Leg {
                presses: procedure.presses,
                time_s: procedure.time_s,
                start: from,
                target: planner::orientation::order_target(&c.target),
                procedure,
                quality: c.quality,
            }
        };
        let (report, ours) = (leg(report_from, &report.chosen), leg(ours_from, &ours.chosen));
        report_at = HandState {
            config: report.target.clone(),
            limits: set.limits.clone(),
        };
        ours_at = HandState {
            config: ours.target.clone(),
            limits: set.limits.clone(),
        };
        for (t, l) in [(&mut out.total.report, &report), (&mut out.total.ours, &ours)] {
            t.add(Total {
                presses: l.presses,
                time_s: l.time_s,
            });
        }
        out.objects.push(ObjectComparison {
            name: job.name.clone(),
            hand: HandFile {
                digits: spec.digits(),
                thumb_mm: None,
                finger_mm: None,
                gamma_deg: spec.gamma_deg(),
                limits_mm: Some(set.limits.iter().map(|l| [l.lo_mm, l.hi_mm]).collect()),
                fingertip_radius_mm: Some(radius),
            },
            report,
            ours,
            fingertip_set: set.name.clone(),
        });
    }
    Ok(out)
}

/// The text table `cellctl compare` prints: per object the fingertip set, grasp quality,
/// presses and modelled time under each policy and the cut; the totals; the skipped objects.
pub fn table(c: &Comparison) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<24} {:<9} | {:>7} {:>7} {:>8} | {:>7} {:>7} {:>8} | {:>6}",
        "object", "tips", "report q", "presses", "time s", "ours q", "presses", "time s", "cut"
    );
    for o in &c.objects {
        let _ = writeln!(
            s,
            "{:<24} {:<9} | {:>8.3} {:>7} {:>8.2} | {:>7.3} {:>7} {:>8.2} | {:>5.1}%",
            o.name,
            o.fingertip_set,
            o.report.quality,
            o.report.presses,
            o.report.time_s,
            o.ours.quality,
            o.ours.presses,
            o.ours.time_s,
            cut_percent(o.report.time_s, o.ours.time_s)
        );
    }
    let _ = writeln!(
        s,
        "{:<24} {:<9} | {:>8} {:>7} {:>8.2} | {:>7} {:>7} {:>8.2} | {:>5.1}%",
        format!("total ({} objects)", c.objects.len()),
        "",
        "",
        c.total.report.presses,
        c.total.report.time_s,
        "",
        c.total.ours.presses,
        c.total.ours.time_s,
        c.cut_percent()
    );
    for k in &c.skipped {
        let _ = writeln!(s, "skipped {} ({}): {}", k.name, k.stage, k.error);
    }
    s
}

/// The text form of a [`SeedSweep`]: a line per seed, then the pooled totals and the spread.
pub fn sweep_table(w: &SeedSweep) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:>6} | {:>7} {:>9} | {:>7} {:>9} | {:>6}",
        "seed", "presses", "report s", "presses", "ours s", "cut"
    );
    for k in &w.seeds {
        let _ = writeln!(
            s,
            "{:>6} | {:>7} {:>9.2} | {:>7} {:>9.2} | {:>5.1}%",
            k.seed,
            k.total.report.presses,
            k.total.report.time_s,
            k.total.ours.presses,
            k.total.ours.time_s,
            k.cut_percent
        );
    }
    let _ = writeln!(
        s,
        "pooled over {} seeds: report {:.2} s ({} presses), ours {:.2} s ({} presses), {:.1}% less; \
         the seeds' cuts: mean {:.1}%, standard deviation {:.1}, range {:.1}% to {:.1}%",
        w.seeds.len(),
        w.pooled.report.time_s,
        w.pooled.report.presses,
        w.pooled.ours.time_s,
        w.pooled.ours.presses,
        w.pooled_cut_percent,
        w.mean_cut_percent,
        w.sd_cut_percent,
        w.range_cut_percent[0],
        w.range_cut_percent[1]
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn totals(report: (usize, f64), ours: (usize, f64)) -> Totals {
        Totals {
            report: Total {
                presses: report.0,
                time_s: report.1,
            },
            ours: Total {
                presses: ours.0,
                time_s: ours.1,
            },
        }
    }

    #[test]
    fn a_sweep_pools_the_times_and_spreads_the_seeds_cuts() {
        // Cuts of 50 % and 10 %: pooled (100 + 300 − 50 − 270) / 400 = 20 %, mean 30 %.
        let w = SeedSweep::new(&[(3, totals((4, 100.0), (2, 50.0))), (9, totals((6, 300.0), (5, 270.0)))]);
        assert_eq!(w.seeds.iter().map(|s| s.seed).collect::<Vec<_>>(), [3, 9]);
        assert_eq!(w.pooled, totals((10, 400.0), (7, 320.0)));
        assert!((w.pooled_cut_percent - 20.0).abs() < 1e-12);
        assert!((w.mean_cut_percent - 30.0).abs() < 1e-12);
        assert!((w.sd_cut_percent - 800f64.sqrt()).abs() < 1e-9);
        let [lo, hi] = w.range_cut_percent;
        assert!((lo - 10.0).abs() < 1e-9 && (hi - 50.0).abs() < 1e-9, "{lo} {hi}");
        let text = sweep_table(&w);
        assert!(
            text.contains("pooled over 2 seeds") && text.contains("20.0% less"),
            "{text}"
        );
        // One seed: no spread.
        let one = SeedSweep::new(&[(1, totals((2, 10.0), (1, 5.0)))]);
        assert_eq!((one.sd_cut_percent, one.pooled_cut_percent), (0.0, 50.0));
    }
}
