//! The grasp search as a cell actor, as plain data: a [`PolygonMsg`] (the object's
//! outline and the hand's measured configuration) in, a [`GraspChoice`] out, testable
//! without processes. The process is `grasp-actor` (`src/main.rs`).
//!
//! The settings come from `[grasp]` ([`GraspSettings::from_config`],
//! [`FingertipSet::from_sections`], as for `cellctl grasp`). The choice is by modelled
//! reconfiguration time from the measured configuration, each candidate planned with
//! the planner's exact method.
//!
//! The search uses the fingertips on the hand only: the set of `[[grasp.fingertip_sets]]`
//! whose limits are the hand file's (the cell cannot change fingertips; another set's target
//! would be reached with the wrong tips). When they give no grasp, the other sets are
//! searched too, from the same carriages ([`crate::select::refit`]), and the error says which
//! set would grasp the object: a fingertip change for the operator to make.

use crate::select::{FingertipSet, GraspOutcome, GraspSettings, Select, find_grasp};
use crate::{GraspError, GraspObject, PlannerReconfigure};
use anyhow::Context;
use cell_bus::messages::{ConfigMsg, GraspChoice, PolygonMsg, text};
use planner::{Method, PlanOptions};
use shared::{CellConfig, HandConfig, HandFile, HandSpec, Outline};
use std::path::Path;

/// [`GraspChoice::status`] values.
pub mod status {
    /// A grasp and its target configuration.
    pub const OK: u32 = 0;
    /// No feasible grasp.
    pub const NO_GRASP: u32 = 1;
    /// Failed (bad outline, configuration, settings): see `error`.
    pub const FAILED: u32 = 2;
}

/// Why [`Chooser::find`] has no grasp.
#[derive(Debug, thiserror::Error)]
pub enum ChooseError {
    /// The request is unusable (digits, outline).
    #[error("{0}")]
    Failed(String),
    /// The search's own error ([`GraspError::NoGrasp`]: no feasible grasp).
    #[error(transparent)]
    Grasp(#[from] GraspError),
    /// No grasp with the fingertips on the hand, but one with another set.
    #[error(
        "the fingertips on the hand give no grasp, the fingertip set '{set}' gives one (quality {quality:.4}): mount those fingertips and give the hand file their limits (thumb_mm = {thumb_mm:?}, finger_mm = {finger_mm:?}); with the fingertips on the hand: {error}"
    )]
    OtherFingertips {
        /// The search's error with the mounted fingertips ([`GraspError::NoGrasp`]).
        error: GraspError,
        /// The set that grasps the object.
        set: String,
        /// The quality of its grasp.
        quality: f64,
        /// Its thumb's limits, mm.
        thumb_mm: [f64; 2],
        /// Its fingers' limits, mm (the first finger's).
        finger_mm: [f64; 2],
    },
    /// No grasp with the fingertips on the hand, nor with any other set.
    #[error("{error}; the other fingertip sets ({others}) give none either")]
    NoFingertips {
        /// The search's error with the mounted fingertips ([`GraspError::NoGrasp`]).
        error: GraspError,
        /// The other sets' names, quoted.
        others: String,
    },
}

/// Everything the grasp actor needs.
pub struct Chooser {
    /// The hand.
    pub hand: HandSpec,
    /// Fingertip radius, mm.
    pub fingertip_radius_mm: f64,
    /// Friction coefficient.
    pub mu: f64,
    /// The fingertips on the hand: the set whose limits are the hand's (empty: the hand's
    /// own limits, named "hand").
    pub sets: Vec<FingertipSet>,
    /// The other sets, searched only to say which would grasp an object the mounted
    /// fingertips cannot.
    pub other_sets: Vec<FingertipSet>,
    /// Selection settings.
    pub settings: GraspSettings,
    /// How candidates are planned.
    pub planner: PlannerReconfigure,
}

impl Chooser {
    /// The chooser of a cell: `[grasp]` of `cell` (selection by modelled time, each
    /// candidate planned with the exact method and `cell`'s planner options) and the hand
    /// file `hand_path` (its limits and fingertip radius). The grasp actor and the job
    /// report (`cellctl report`) both build it here, so they choose alike.
    pub fn from_config(cell: &CellConfig, hand_path: &Path) -> anyhow::Result<Self> {
        let file = HandFile::load(hand_path).with_context(|| format!("the hand file {}", hand_path.display()))?;
        let hand = file.to_spec()?;
        let (sets, other_sets) =
            FingertipSet::mounted(&hand, FingertipSet::from_sections(&hand, &cell.grasp.fingertip_sets)?);
        Ok(Chooser {
            sets,
            other_sets,
            settings: GraspSettings::from_config(cell, Select::Time)?,
            fingertip_radius_mm: file
                .fingertip_radius()
                .with_context(|| format!("{}", hand_path.display()))?,
            mu: cell.grasp.mu,
            hand,
            planner: PlannerReconfigure {
                method: Method::Exact,
                options: PlanOptions::from_config(cell),
            },
        })
    }

    /// What the operator should know about the configuration: fingertip sets are configured
    /// but none has the hand file's limits, so the search uses the hand's own limits and the
    /// sets serve only to name one that would grasp an object.
    pub fn warning(&self) -> Option<String> {
        (self.sets.is_empty() && !self.other_sets.is_empty()).then(|| {
            let limits = self.hand.all_limits();
            format!(
                "no [[grasp.fingertip_sets]] entry has the hand file's limits (thumb {:?} mm, first finger {:?} mm): \
                 the grasp search uses the hand's own limits (as set 'hand'); the sets {} are used only to name one \
                 that would grasp an object these fingertips cannot",
                [limits[0].lo_mm, limits[0].hi_mm],
                limits.get(1).map(|l| [l.lo_mm, l.hi_mm]),
                self.other_sets
                    .iter()
                    .map(|s| format!("'{}'", s.name))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
    }

    /// The object of an outline (table mm) with this chooser's fingertip radius and mu,
    /// and the grasp chosen for it from the configuration `current`.
    pub fn find(
        &self,
        outline_mm: Vec<[f64; 2]>,
        current: &HandConfig,
    ) -> Result<(GraspObject, GraspOutcome), ChooseError> {
        if current.digits() != self.hand.digits() {
            return Err(ChooseError::Failed(format!(
                "the current configuration has {} digits, the hand {}",
                current.digits(),
                self.hand.digits()
            )));
        }
        let outline = Outline::new(outline_mm).map_err(|e| ChooseError::Failed(format!("outline: {e}")))?;
        let object = GraspObject::new(outline, self.fingertip_radius_mm, self.mu)?;
        match find_grasp(&object, &self.hand, current, &self.sets, &self.settings, &self.planner) {
            Ok(outcome) => Ok((object, outcome)),
            Err(error @ GraspError::NoGrasp { .. }) if !self.other_sets.is_empty() => {
                let other = find_grasp(
                    &object,
                    &self.hand,
                    current,
                    &self.other_sets,
                    &self.settings,
                    &self.planner,
                );
                let o = match other {
                    Ok(o) => o,
                    Err(GraspError::NoGrasp { .. }) => {
                        let names: Vec<String> = self.other_sets.iter().map(|s| format!("'{}'", s.name)).collect();
                        return Err(ChooseError::NoFingertips {
                            error,
                            others: names.join(", "),
                        });
                    }
                    // (another failure of the other sets, such as a current they do not fit)
                    Err(_) => return Err(error.into()),
                };
                let (thumb, finger) = (o.limits[0], o.limits[1]);
                Err(ChooseError::OtherFingertips {
                    error,
                    set: o.fingertip_set,
                    quality: o.chosen.quality,
                    thumb_mm: [thumb.lo_mm, thumb.hi_mm],
                    finger_mm: [finger.lo_mm, finger.hi_mm],
                })
            }
            Err(e) => Err(e.into()),
        }
    }

    /// The grasp for one request.
    pub fn answer(&self, req: &PolygonMsg) -> GraspChoice {
        let mut out = GraspChoice {
            request_id: req.request_id,
            job: req.job,
            ..GraspChoice::default()
        };
        let fail = |mut out: GraspChoice, status: u32, why: String| {
            out.status = status;
            out.error = text(&why);
            out
        };
        match self.find(req.vertices_mm.iter().copied().collect(), &req.current.to_config()) {
            Ok((_, o)) => match ConfigMsg::try_from(&o.chosen.target) {
                Ok(t) => {
                    out.target = t;
                    out.quality = o.chosen.quality;
                    out.fingertip_set = text(&o.fingertip_set);
                    out.centre_mm = o.chosen.centre;
                    out.yaw_deg = o.chosen.yaw_deg;
                    out
                }
                Err(e) => fail(out, status::FAILED, e.to_string()),
            },
            Err(
                e @ (ChooseError::Grasp(GraspError::NoGrasp { .. })
                | ChooseError::OtherFingertips { .. }
                | ChooseError::NoFingertips { .. }),
            ) => fail(out, status::NO_GRASP, e.to_string()),
            Err(e) => fail(out, status::FAILED, e.to_string()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::select::Select;
    use iceoryx2_bb_container::vector::Vector;
    use planner::{Method, PlanOptions};
    use shared::{HandConfig, simulate};

    fn chooser(grasps: usize) -> Chooser {
        let mut cell = shared::CellConfig::default();
        cell.grasp.grasps = grasps;
        let g = &cell.grasp;
        let hand = HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap();
        let (sets, other_sets) =
            FingertipSet::mounted(&hand, FingertipSet::from_sections(&hand, &g.fingertip_sets).unwrap());
        Chooser {
            sets,
            other_sets,
            settings: GraspSettings::from_config(&cell, Select::Time).unwrap(),
            hand,
            fingertip_radius_mm: 8.0,
            mu: g.mu,
            planner: PlannerReconfigure {
                method: Method::Exact,
                options: PlanOptions::default(),
            },
        }
    }

    fn request(vertices: &[[f64; 2]], current: &HandConfig) -> PolygonMsg {
        let mut m = PolygonMsg {
            request_id: 9,
            job: 4,
            current: ConfigMsg::try_from(current).unwrap(),
            ..PolygonMsg::default()
        };
        for v in vertices {
            m.vertices_mm.push(*v).unwrap();
        }
        m
    }

    #[test]
    fn a_square_gets_a_grasp_whose_target_the_planner_reaches() {
        let c = chooser(2000);
        let current = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
        let sq = [[-30.0, -30.0], [30.0, -30.0], [30.0, 30.0], [-30.0, 30.0]];
        let g = c.answer(&request(&sq, &current));
        assert_eq!(g.status, status::OK, "{}", g.error);
        assert_eq!((g.request_id, g.job, g.target.digits), (9, 4, 3));
        assert!(g.quality > 0.0);
        let target = g.target.to_config();
        let plan = planner::plan(
            &planner::Problem {
                hand: c.hand.clone(),
                start: current.clone(),
                target: target.clone(),
            },
            Method::Exact,
            &PlanOptions::default(),
        )
        .unwrap();
        simulate(&c.hand, &current, &plan.instructions, Some(&target)).unwrap();
    }

    /// The fingertip sets of config/cell.toml for `hand`: those on it and the others.
    fn config_sets(hand: &HandSpec) -> (Vec<FingertipSet>, Vec<FingertipSet>) {
        let cell =
            shared::CellConfig::from_toml(include_str!("../../../config/cell.toml"), "config/cell.toml").unwrap();
        FingertipSet::mounted(
            hand,
            FingertipSet::from_sections(hand, &cell.grasp.fingertip_sets).unwrap(),
        )
    }

    #[test]
    fn the_search_uses_the_fingertips_on_the_hand_and_names_a_set_that_would_grasp() {
        let mut c = chooser(2000);
        // config/cell.toml: the standard set is the hand file's, the long one is not mounted.
        let (on, off) = config_sets(&c.hand);
        assert_eq!(on.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(), ["standard"]);
        assert_eq!(off.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(), ["long"]);
        (c.sets, c.other_sets) = (on, off);
        let current = HandConfig::new(vec![0.0, 165.7, 301.2], vec![116.0, 115.5, 79.7]);
        // A 60 mm square: the fingertips on the hand.
        let sq = [[-30.0, -30.0], [30.0, -30.0], [30.0, 30.0], [-30.0, 30.0]];
        let g = c.answer(&request(&sq, &current));
        assert_eq!(
            (g.status, g.fingertip_set.to_string()),
            (status::OK, "standard".into()),
            "{}",
            g.error
        );
        // A 30 mm square: only the long tips come near enough; the cell cannot mount them.
        let small = [[-15.0, -15.0], [15.0, -15.0], [15.0, 15.0], [-15.0, 15.0]];
        let g = c.answer(&request(&small, &current));
        assert_eq!(g.status, status::NO_GRASP);
        let e = g.error.to_string();
        assert!(
            e.contains("the fingertip set 'long' gives one")
                && e.contains("(thumb_mm = [20.0, 100.0], finger_mm = [15.0, 105.0])")
                && e.contains("no valid grasp for this object and hand"),
            "{e}"
        );
        assert_eq!(c.warning(), None, "the standard set is on the hand");
        // Sets of which none is on the hand: the hand's own limits, and a warning.
        let mut d = chooser(200);
        d.other_sets = c.other_sets.clone();
        let w = d.warning().unwrap();
        assert!(
            w.contains("thumb [40.0, 120.0] mm") && w.contains("the sets 'long' are used only"),
            "{w}"
        );
        // Too large for any set: the error says the other sets were tried.
        let big = [[-160.0, -160.0], [160.0, -160.0], [160.0, 160.0], [-160.0, 160.0]];
        let g = c.answer(&request(&big, &current));
        assert_eq!(g.status, status::NO_GRASP);
        let e = g.error.to_string();
        assert!(
            e.starts_with("no valid grasp") && e.ends_with("; the other fingertip sets ('long') give none either"),
            "{e}"
        );
        // Without other sets, the search's own error.
        c.other_sets.clear();
        let e = c.answer(&request(&small, &current)).error.to_string();
        assert!(e.starts_with("no valid grasp"), "{e}");
    }

    #[test]
    fn the_bundled_strawberry_needs_the_long_fingertips() {
        // Its ground-truth footprint, about 50 mm across, from where the banana's job of the
        // demo leaves the hand: the standard tips cannot hold it, the long ones can.
        let file: serde_json::Value =
            serde_json::from_str(include_str!("../../../config/examples/object-ycb-strawberry.json")).unwrap();
        let outline: Vec<[f64; 2]> = serde_json::from_value(file["outline_mm"].clone()).unwrap();
        let mut c = chooser(2000);
        (c.sets, c.other_sets) = config_sets(&c.hand);
        let current = HandConfig::new(vec![0.0, 175.908, 299.53], vec![111.13, 118.83, 85.37]);
        let g = c.answer(&request(&outline, &current));
        assert_eq!(g.status, status::NO_GRASP);
        assert!(
            g.error.to_string().contains("the fingertip set 'long' gives one"),
            "{}",
            g.error
        );
    }

    #[test]
    fn bad_requests_fail_saying_why() {
        let c = chooser(200);
        let two = HandConfig::new(vec![0.0, 180.0], vec![80.0, 70.0]);
        let g = c.answer(&request(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], &two));
        assert_eq!(g.status, status::FAILED);
        assert!(g.error.to_string().contains("2 digits"), "{}", g.error);
        let three = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
        let g = c.answer(&request(&[[0.0, 0.0], [1.0, 0.0]], &three));
        assert_eq!(g.status, status::FAILED);
        assert!(g.error.to_string().contains("outline"), "{}", g.error);
    }
}
