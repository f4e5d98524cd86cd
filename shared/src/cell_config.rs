//! The cell configuration, `config/cell.toml`: one typed table per concern.
//!
//! Every table is optional in the file and falls back to its documented default, but
//! an unknown table or key is an error that names it, so a typo never passes silently.

use crate::{ArmSection, CellGeometry, TimeModel};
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
    /// Frames, table, faces, pick-up zone, drop-off (`[cell_geometry]`).
    pub cell_geometry: CellGeometry,
    /// The arm's workspace, motion limits and the hand's geometry (`[arm]`).
    pub arm: ArmSection,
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
        cfg.cell_geometry.validate().map_err(|e| err(e.to_string()))?;
        cfg.arm.validate().map_err(|e| err(e.to_string()))?;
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
        assert_eq!(cfg.cell_geometry, CellGeometry::default());
        assert_eq!(cfg.arm, ArmSection::default());
        assert_eq!(cfg.time_model, TimeModel::default());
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
        let e = CellConfig::from_toml("[arm.hand]\npress_depth_mm = 0.0\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("arm.hand.press_depth_mm"), "{e}");
    }
}
