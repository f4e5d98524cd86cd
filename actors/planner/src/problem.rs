//! The planner's input file, PROBLEM.json.

use crate::{PlanOptions, Problem};
use serde::{Deserialize, Serialize};
use shared::{HandConfig, HandFile, HandSpec, TimeModel};
use std::path::Path;

/// PROBLEM.json: `{"hand": {...}, "start": {...}, "target": {...}, "time_model": {...}?}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemFile {
    /// The hand (the keys of `config/hand.toml`).
    pub hand: HandFile,
    /// Current configuration.
    pub start: HandConfig,
    /// Desired configuration.
    pub target: HandConfig,
    /// Overrides the cell config's `[time_model]` when present.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_model: Option<TimeModel>,
}

/// A problem file that cannot be used; the message names the file and the field.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct ProblemFileError {
    /// The file.
    pub path: String,
    /// What is wrong.
    pub message: String,
}

impl ProblemFile {
    /// Read and parse `path` (the hand is validated; configurations are validated by
    /// [`crate::plan`], which names which one is wrong).
    pub fn load(path: &Path) -> Result<Self, ProblemFileError> {
        let err = |message: String| ProblemFileError {
            path: path.display().to_string(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let file: ProblemFile = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
        file.hand.to_spec().map_err(|e| err(e.to_string()))?;
        if let Some(m) = &file.time_model {
            m.validate().map_err(|e| err(e.to_string()))?;
        }
        Ok(file)
    }

    /// The validated hand.
    pub fn spec(&self) -> HandSpec {
        self.hand.to_spec().expect("validated by load")
    }

    /// The planning problem: the validated hand, `start` and `target`.
    pub fn problem(&self) -> Problem {
        Problem {
            hand: self.spec(),
            start: self.start.clone(),
            target: self.target.clone(),
        }
    }

    /// The planner settings for this file in the cell configured by `cell`:
    /// [`PlanOptions::from_config`], with the file's `time_model` in place of the cell's when
    /// it has one.
    pub fn options(&self, cell: &shared::CellConfig) -> PlanOptions {
        PlanOptions {
            time_model: self.time_model.unwrap_or(cell.time_model),
            ..PlanOptions::from_config(cell)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The report's 3-digit example, with or without a time model of its own.
    fn file(time_model: Option<TimeModel>) -> ProblemFile {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/examples/problem-3d.json");
        ProblemFile {
            time_model,
            ..ProblemFile::load(Path::new(path)).unwrap()
        }
    }

    #[test]
    fn the_files_time_model_overrides_the_cells_and_nothing_else() {
        let mut cell = shared::CellConfig::default();
        cell.planner.exact_budget_ms = 1234;
        let own = TimeModel {
            press_s: 9.0,
            ..cell.time_model
        };
        assert_ne!(own, cell.time_model);
        let with = file(Some(own)).options(&cell);
        assert_eq!(
            with,
            PlanOptions {
                time_model: own,
                ..PlanOptions::from_config(&cell)
            }
        );
        assert_eq!(with.budget.as_millis(), 1234);
        assert_eq!(file(None).options(&cell), PlanOptions::from_config(&cell));
    }

    #[test]
    fn the_problem_is_the_files_hand_start_and_target() {
        let f = file(None);
        let p = f.problem();
        assert_eq!((p.hand, &p.start, &p.target), (f.spec(), &f.start, &f.target));
    }
}
