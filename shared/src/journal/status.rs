//! The fold's part of `cellctl status --json` (issue 7): everything but `actors`, which
//! the supervisor knows and the journal does not.

use super::state::{CellState, RunState, Stage};
use crate::HandConfig;
use serde::Serialize;

/// `{"state", "job", "stage", "step", "steps", "hand", "target"}` of `cellctl status --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Status {
    /// `idle|running|done|failed|stopped|estopped`.
    pub state: RunState,
    /// The current job, or `null`.
    pub job: Option<StatusJob>,
    /// The current job's stage; `done` when the queue is done; otherwise `null`.
    pub stage: Option<Stage>,
    /// The step in flight, else the last step done (1-based; 0 before the first).
    pub step: usize,
    /// Steps of the current plan.
    pub steps: usize,
    /// The believed hand configuration, or `null` when unknown.
    pub hand: Option<StatusHand>,
    /// The current job's target configuration, or `null`.
    pub target: Option<HandConfig>,
}

/// `job` of [`Status`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StatusJob {
    /// Job id.
    pub id: u64,
    /// Object.
    pub object: String,
}

/// `hand` of [`Status`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StatusHand {
    /// Angles, degrees.
    pub theta_deg: Vec<f64>,
    /// Extensions, millimetres.
    pub d_mm: Vec<f64>,
    /// Finger pressed, or `null`.
    pub pressed: Option<usize>,
}

impl CellState {
    /// The status as `cellctl status --json` prints it (without `actors`).
    pub fn status(&self) -> Status {
        let state = self.run_state();
        let job = self.job.as_ref();
        Status {
            state,
            job: job.map(|j| StatusJob {
                id: j.id,
                object: j.object.clone(),
            }),
            stage: job
                .map(|j| j.stage)
                .or((state == RunState::Done).then_some(Stage::Done)),
            step: job.map_or(0, |j| j.in_flight.unwrap_or(j.steps_done)),
            steps: job.map_or(0, |j| j.plan.len()),
            hand: self.hand.config.as_ref().map(|c| StatusHand {
                theta_deg: c.theta_deg.clone(),
                d_mm: c.d_mm.clone(),
                pressed: self.hand.pressed,
            }),
            target: job.and_then(|j| j.target.clone()),
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::journal::{CellState, Event, Record};
    use crate::{HandConfig, Instruction};

    #[test]
    fn status_json_has_the_documented_shape() {
        let c = HandConfig::new(vec![0.0, 180.0], vec![50.0, 150.0]);
        let events = [
            Event::JobAccepted {
                job: 4,
                object: "011_banana".into(),
                fingertip_set: "soft".into(),
                object_height_mm: None,
            },
            Event::JobStarted { job: 4 },
            Event::HomingStarted { reason: "fresh".into() },
            Event::HomingDone { measured: c.clone() },
            Event::FrameUsed {
                job: 4,
                frame: "f".into(),
                width_px: 640,
                height_px: 480,
            },
            Event::PolygonFound {
                job: 4,
                vertices_mm: vec![],
            },
            Event::GraspChosen {
                job: 4,
                target: c.clone(),
                quality: 1.0,
                centre_mm: None,
                yaw_deg: None,
                fingertip_set: None,
            },
            Event::PlanMade {
                job: 4,
                method: "exact".into(),
                start: c.clone(),
                instructions: vec![Instruction::Press { finger: 1 }, Instruction::Release { finger: 1 }],
            },
            Event::InstructionStarted {
                job: 4,
                step: 1,
                instruction: Instruction::Press { finger: 1 },
            },
            Event::InstructionDone {
                job: 4,
                step: 1,
                measured: c,
            },
        ];
        let records: Vec<_> = events
            .into_iter()
            .enumerate()
            .map(|(i, e)| Record::new(i as u64 + 1, 0, e))
            .collect();
        let s = CellState::fold(&records).unwrap();
        let v = serde_json::to_value(s.status()).unwrap();
        assert_eq!(
            v,
            serde_json::json!({
                "state": "running", "job": {"id": 4, "object": "011_banana"}, "stage": "adjust",
                "step": 1, "steps": 2,
                "hand": {"theta_deg": [0.0, 180.0], "d_mm": [50.0, 150.0], "pressed": 1},
                "target": {"theta_deg": [0.0, 180.0], "d_mm": [50.0, 150.0]}
            })
        );
        assert_eq!(
            serde_json::to_value(CellState::new().status()).unwrap()["state"],
            "idle"
        );
    }
}
