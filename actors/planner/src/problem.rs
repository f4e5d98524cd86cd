//! The planner's input file, PROBLEM.json.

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
}
