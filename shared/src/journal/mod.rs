//! The journal's pure core: typed, versioned events, their encoding into checksummed
//! records, the fold of records into the cell's state, and verification of a stored
//! sequence. No I/O here: the durable store is the `journal-store` crate.
//!
//! ```
//! use shared::journal::{CellState, Event, Record, verify};
//! let events = [
//!     Event::JobAccepted { job: 1, object: "003_cracker_box".into(), fingertip_set: "soft".into(), object_height_mm: None },
//!     Event::JobStarted { job: 1 },
//! ];
//! let stored: Vec<_> = events
//!     .into_iter()
//!     .enumerate()
//!     .map(|(i, e)| {
//!         let r = Record::new(i as u64 + 1, 0, e);
//!         (Record::key(r.seq), r.encode())
//!     })
//!     .collect();
//! let checked = verify(stored);
//! assert!(checked.corruption.is_none());
//! let state = CellState::fold(&checked.records).unwrap();
//! assert_eq!(state.job.unwrap().object, "003_cracker_box");
//! ```

mod event;
mod record;
mod resume;
mod state;
mod status;
pub mod synth;
mod verify;

#[cfg(test)]
mod fold_tests;

pub use event::{EVENT_VERSION, Event, FaultKind, GraspPhase, JobId, OperatorCommand};
pub use record::{HEADER_LEN, Record, RecordError};
pub use resume::NextAction;
pub use state::{ArmBelief, CellState, HandBelief, JobState, Outcome, QueuedJob, RunState, Stage, TransitionError};
pub use status::{Status, StatusHand, StatusJob};
pub use verify::{Corruption, CorruptionKind, Verified, Verifier, verify};
