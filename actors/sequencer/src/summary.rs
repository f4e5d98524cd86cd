//! Every job's figures, read off the journal's records (the table at the end of a run,
//! like the report's §V table, and `cellctl status`).

use shared::TimeModel;
use shared::journal::{Event, GraspPhase, Record};

/// One job's figures, read off the journal.
#[derive(Debug, Default, Clone, serde::Serialize)]
pub struct JobSummary {
    /// Job id.
    pub job: u64,
    /// Object.
    pub object: String,
    /// `done`, `failed: …`, or the stage it is at.
    pub outcome: String,
    /// `plan_made` events (1 + replans).
    pub plans: u32,
    /// Instructions started.
    pub started: u32,
    /// Instructions done.
    pub done: u32,
    /// Instructions reconciled after a crash or a fault.
    pub reconciled: u32,
    /// The chosen grasp's quality.
    pub quality: Option<f64>,
    /// Presses started (every plan's, replans included).
    pub presses: u32,
    /// Modelled reconfiguration time of the first procedure, seconds (`[time_model]`).
    pub modelled_s: Option<f64>,
    /// Executed reconfiguration time: from the first instruction started to the last one
    /// finished, wall clock, seconds (in the simulated world: its time scale applies).
    pub executed_s: Option<f64>,
    /// The grasp motion's close ended at contact (the fingertips stopped short).
    pub contact: Option<bool>,
}

/// Every job's figures from the journal's records; `time` models the procedures.
pub fn job_summaries(records: &[Record], time: &TimeModel) -> Vec<JobSummary> {
    let mut adjust: std::collections::BTreeMap<u64, (u64, u64)> = Default::default();
    let mut v: Vec<JobSummary> = Vec::new();
    let at = |job: u64, v: &mut Vec<JobSummary>| -> usize {
        match v.iter().position(|j| j.job == job) {
            Some(i) => i,
            None => {
                v.push(JobSummary {
                    job,
                    outcome: "queued".into(),
                    ..JobSummary::default()
                });
                v.len() - 1
            }
        }
    };
    for r in records {
        match &r.event {
            Event::JobAccepted { job, object, .. } => {
                let i = at(*job, &mut v);
                v[i].object = object.clone();
            }
            Event::JobStarted { job } => {
                let i = at(*job, &mut v);
                v[i].outcome = "running".into();
            }
            Event::GraspChosen { job, quality, .. } => {
                let i = at(*job, &mut v);
                v[i].quality = Some(*quality);
            }
            Event::PlanMade {
                job,
                start,
                instructions,
                ..
            } => {
                let i = at(*job, &mut v);
                v[i].plans += 1;
                if v[i].modelled_s.is_none() {
                    v[i].modelled_s = Some(time.duration(&start.theta_deg, instructions));
                }
            }
            Event::InstructionStarted { job, instruction, .. } => {
                let i = at(*job, &mut v);
                v[i].started += 1;
                if matches!(instruction, shared::Instruction::Press { .. }) {
                    v[i].presses += 1;
                }
                adjust.entry(*job).or_insert((r.t_unix_ms, r.t_unix_ms));
            }
            Event::InstructionDone { job, .. } => {
                let i = at(*job, &mut v);
                v[i].done += 1;
                adjust.entry(*job).and_modify(|a| a.1 = r.t_unix_ms);
            }
            Event::InstructionReconciled { job, .. } => {
                let i = at(*job, &mut v);
                v[i].reconciled += 1;
                adjust.entry(*job).and_modify(|a| a.1 = r.t_unix_ms);
            }
            Event::GraspDone {
                job,
                phase: GraspPhase::Close,
                detail,
                ..
            } => {
                let i = at(*job, &mut v);
                v[i].contact = Some(detail.starts_with("contact"));
            }
            Event::JobDone { job } => {
                let i = at(*job, &mut v);
                v[i].outcome = "done".into();
            }
            Event::JobFailed { job, reason } => {
                let i = at(*job, &mut v);
                v[i].outcome = format!("failed: {reason}");
            }
            _ => {}
        }
    }
    for j in &mut v {
        j.executed_s = adjust.get(&j.job).map(|(a, b)| (b - a) as f64 / 1000.0);
    }
    v
}
