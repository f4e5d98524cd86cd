//! The cell's sequencer: the graph's `sequencer` node
//! ([`SEQUENCER`](shared::cell_graph::SEQUENCER)), the only writer of the journal. It
//! reads the next action off the fold
//! ([`CellState::next_action`](shared::journal::CellState::next_action)), carries it out
//! over the bus with the actors (camera, polygon, grasp, planner, arm, hand), and journals
//! the outcome. `cellctl run` is a thin shell over it (config, journal, supervisor,
//! signals, the operator's output).
//!
//! One job: homing when the hand's configuration is unknown; `job_started`; observe
//! (`observe_request` → camera → frame → polygon actor → `polygon` back: `frame_used`,
//! `polygon_found`); the grasp search from the polygon and the *measured* configuration
//! (`grasp_chosen`); the plan from the fold's last measured configuration and pressed
//! finger, checked by the independent validator ([`shared::simulate`]) before
//! `plan_made`; each instruction write-ahead (`instruction_started` durable before the
//! request goes to the arm or the hand, `instruction_done` with the measured
//! configuration); the grasp motion; `job_done`.
//!
//! Crash-resume: an instruction started and not done is reconciled before anything else
//! moves (a `MEASURE` with the step's request number to the device that got it →
//! `instruction_reconciled`), and the fold asks for a replan of the rest from the
//! measured configuration. An actor that dies ends the wait for its answer; the next
//! action follows from the journal.
#![deny(missing_docs)]

pub mod deadline;
pub mod ports;
mod sequencer;
pub mod summary;

pub use deadline::Deadlines;
pub use ports::Ports;
pub use sequencer::{
    MAX_FAULTS_PER_JOB, MAX_HANGS_IN_A_ROW, OpenPorts, Options, Progress, Sequencer, Supervision, Unsupervised,
};
pub use summary::{JobSummary, job_summaries};
