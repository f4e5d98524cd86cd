//! Every job's figures, read off the journal's records (the table at the end of a run
//! and `cellctl status`).

use shared::journal::{Event, Record};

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
}

/// Every job's figures from the journal's records.
pub fn job_summaries(records: &[Record]) -> Vec<JobSummary> {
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
            Event::PlanMade { job, .. } => {
                let i = at(*job, &mut v);
                v[i].plans += 1;
            }
            Event::InstructionStarted { job, .. } => {
                let i = at(*job, &mut v);
                v[i].started += 1;
            }
            Event::InstructionDone { job, .. } => {
                let i = at(*job, &mut v);
                v[i].done += 1;
            }
            Event::InstructionReconciled { job, .. } => {
                let i = at(*job, &mut v);
                v[i].reconciled += 1;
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
    v
}
