//! The [`Reconfigure`] implementation backed by the adjustment planner (report §IV).

use crate::select::{PlanBound, PlanSummary, Reconfigure};
use shared::{HandConfig, HandSpec};

/// Plans with `planner::plan` using a fixed method and options.
#[derive(Debug, Clone)]
pub struct PlannerReconfigure {
    /// Planning method (`paper`, `exact`, `time`).
    pub method: planner::Method,
    /// Time model and budget.
    pub options: planner::PlanOptions,
}

impl Reconfigure for PlannerReconfigure {
    fn plan(&self, hand: &HandSpec, start: &HandConfig, target: &HandConfig) -> Result<PlanSummary, String> {
        let problem = planner::Problem {
            hand: hand.clone(),
            start: start.clone(),
            target: target.clone(),
        };
        let plan = planner::plan(&problem, self.method, &self.options).map_err(|e| e.to_string())?;
        Ok(PlanSummary {
            presses: plan.presses,
            moves: plan.moves,
            time_s: plan.time_s,
            procedure: serde_json::to_value(&plan).map_err(|e| e.to_string())?,
        })
    }

    fn lower_bound(&self, hand: &HandSpec, start: &HandConfig, target: &HandConfig) -> Result<PlanBound, String> {
        let problem = planner::Problem {
            hand: hand.clone(),
            start: start.clone(),
            target: target.clone(),
        };
        planner::lower_bound(&problem, &self.options).map_err(|e| e.to_string())
    }
}
