//! The cell configuration, `config/cell.toml`: one typed table per concern.
//!
//! Every table is optional in the file and falls back to its documented default, but
//! an unknown table or key is an error that names it, so a typo never passes silently.

use crate::TimeModel;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The whole cell configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct CellConfig {
    /// The planner's time model (`[time_model]`).
    pub time_model: TimeModel,
    /// The planner's own settings (`[planner]`).
    pub planner: PlannerSection,
    /// The grasp search (`[grasp]`, report §III).
    pub grasp: GraspSection,
}

/// `[planner]`: settings of the adjustment planner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerSection {
    /// Time budget of the `exact` and `time` methods, milliseconds. When it runs out
    /// they return the best valid plan found, marked `proven_minimal: false`.
    pub exact_budget_ms: u64,
}

impl Default for PlannerSection {
    fn default() -> Self {
        Self { exact_budget_ms: 200 }
    }
}

/// `[grasp]`: settings of the grasp search and hand-centre selection (report §III).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GraspSection {
    /// Coulomb friction coefficient between fingertip and object (OBJECT.json may override).
    pub mu: f64,
    /// Pre-grasp clearance c, mm: every fingertip this much farther out than at contact.
    pub pregrasp_clearance_mm: f64,
    /// Spacing of the contact samples along the C-space outline, mm.
    pub spacing_mm: f64,
    /// Monte-Carlo placements per search.
    pub grasps: usize,
    /// Quality measure: `epsilon`, `epsilon-inf`, `ellipsoid-volume` or `ellipsoid-min-sv`.
    pub measure: String,
    /// Relative quality band: grasps with `q >= (1 - tol) q_best` compete on time.
    pub quality_tolerance: f64,
    /// Best grasps examined for centres at most.
    pub scan_grasps: usize,
    /// Centres tried per (grasp, fingertip set, thumb assignment).
    pub centres_per_grasp: usize,
    /// Candidates planned at most.
    pub max_candidates: usize,
    /// Tolerance of the polygonal centre region A, mm.
    pub region_tol_mm: f64,
    /// Seed of the Monte-Carlo search.
    pub seed: u64,
    /// Robust quality (the mean over perturbed contacts and mu); off when absent.
    pub robust: Option<RobustSection>,
    /// Fingertip sets to try (empty: the hand's own limits).
    pub fingertip_sets: Vec<FingertipSetSection>,
}

impl Default for GraspSection {
    fn default() -> Self {
        Self {
            mu: 0.5,
            pregrasp_clearance_mm: 5.0,
            spacing_mm: 1.0,
            grasps: 10_000,
            measure: "epsilon".into(),
            quality_tolerance: 0.1,
            scan_grasps: 1000,
            centres_per_grasp: 2,
            max_candidates: 64,
            region_tol_mm: 0.05,
            seed: 1,
            robust: None,
            fingertip_sets: Vec::new(),
        }
    }
}

/// `[grasp.robust]`: noise of the robust quality.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobustSection {
    /// Perturbed copies per grasp.
    pub samples: usize,
    /// Standard deviation of each contact's slide along the outline, mm.
    pub position_sigma_mm: f64,
    /// Standard deviation of mu.
    pub mu_sigma: f64,
}

/// One `[[grasp.fingertip_sets]]` entry: a fingertip type and the limits it gives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FingertipSetSection {
    /// Name printed with the chosen grasp.
    pub name: String,
    /// Thumb extension limits `[lo, hi]` with these fingertips, mm.
    pub thumb_mm: [f64; 2],
    /// Finger extension limits `[lo, hi]`, mm.
    pub finger_mm: [f64; 2],
}

impl GraspSection {
    /// Check every value; the error names `grasp.<key>` and the value.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("grasp.{name} = {v}: must be a positive number"))
            }
        };
        if !(self.mu.is_finite() && self.mu >= 0.0) {
            return Err(format!("grasp.mu = {}: must be a finite number >= 0", self.mu));
        }
        if !(self.pregrasp_clearance_mm.is_finite() && self.pregrasp_clearance_mm >= 0.0) {
            return Err(format!(
                "grasp.pregrasp_clearance_mm = {}: must be a finite number >= 0",
                self.pregrasp_clearance_mm
            ));
        }
        pos("spacing_mm", self.spacing_mm)?;
        pos("region_tol_mm", self.region_tol_mm)?;
        if !(0.0..1.0).contains(&self.quality_tolerance) {
            return Err(format!(
                "grasp.quality_tolerance = {}: must be in [0, 1)",
                self.quality_tolerance
            ));
        }
        for (name, v) in [
            ("grasps", self.grasps),
            ("scan_grasps", self.scan_grasps),
            ("centres_per_grasp", self.centres_per_grasp),
            ("max_candidates", self.max_candidates),
        ] {
            if v == 0 {
                return Err(format!("grasp.{name} = 0: must be at least 1"));
            }
        }
        const MEASURES: [&str; 4] = ["epsilon", "epsilon-inf", "ellipsoid-volume", "ellipsoid-min-sv"];
        if !MEASURES.contains(&self.measure.as_str()) {
            return Err(format!(
                "grasp.measure = {:?}: expected one of {MEASURES:?}",
                self.measure
            ));
        }
        if let Some(r) = &self.robust {
            if r.samples == 0 {
                return Err("grasp.robust.samples = 0: must be at least 1".into());
            }
            if !(r.position_sigma_mm.is_finite()
                && r.position_sigma_mm >= 0.0
                && r.mu_sigma.is_finite()
                && r.mu_sigma >= 0.0)
            {
                return Err("grasp.robust: sigmas must be finite numbers >= 0".into());
            }
        }
        for (i, set) in self.fingertip_sets.iter().enumerate() {
            for (key, [lo, hi]) in [("thumb_mm", set.thumb_mm), ("finger_mm", set.finger_mm)] {
                if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && lo < hi) {
                    return Err(format!(
                        "grasp.fingertip_sets[{i}] ({}).{key} = [{lo}, {hi}]: limits must be finite with 0 <= lo < hi",
                        set.name
                    ));
                }
            }
        }
        Ok(())
    }
}

/// A cell configuration that cannot be read or is not valid.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct CellConfigError {
    /// The file.
    pub path: String,
    /// What is wrong (names the table and key).
    pub message: String,
}

impl CellConfig {
    /// Parse and validate a cell configuration from TOML text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, CellConfigError> {
        let err = |message: String| CellConfigError {
            path: origin.to_string(),
            message,
        };
        let cfg: CellConfig = toml::from_str(text).map_err(|e| err(e.to_string()))?;
        cfg.time_model.validate().map_err(|e| err(e.to_string()))?;
        cfg.grasp.validate().map_err(err)?;
        Ok(cfg)
    }

    /// Read and validate `path`.
    pub fn load(path: &Path) -> Result<Self, CellConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| CellConfigError {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_toml(&text, &path.display().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_config_parses() {
        let text = include_str!("../../config/cell.toml");
        let cfg = CellConfig::from_toml(text, "config/cell.toml").unwrap();
        assert!(cfg.planner.exact_budget_ms > 0);
        assert!(!cfg.grasp.fingertip_sets.is_empty());
        let e = CellConfig::from_toml("[grasp]\nmu = -1\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("grasp.mu = -1"), "{e}");
        let e = CellConfig::from_toml("[grasp]\nmeasure = \"volume\"\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("grasp.measure"), "{e}");
        let e = CellConfig::from_toml(
            "[[grasp.fingertip_sets]]\nname = \"x\"\nthumb_mm = [5, 1]\nfinger_mm = [0, 1]\n",
            "x.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("fingertip_sets[0] (x).thumb_mm"), "{e}");
    }

    #[test]
    fn typos_and_bad_values_are_named() {
        let e = CellConfig::from_toml("[time_model]\npres_s = 1.0\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("pres_s"), "{e}");
        let e = CellConfig::from_toml("[time_modl]\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("time_modl"), "{e}");
        let e = CellConfig::from_toml(
            "[time_model]\npress_s = 1.0\nrelease_s = 1.0\nswitch_s = 1.0\nmotor_mm_s = -2.0\nrotate_deg_s = 1.0\n",
            "x.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("motor_mm_s = -2"), "{e}");
    }
}
