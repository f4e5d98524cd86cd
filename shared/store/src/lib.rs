//! The cell's journal on disk: an append-only, checksummed, power-cut-durable store of
//! [`shared::journal`] records in sled 0.34.7.
//!
//! * [`JournalStore::open`] verifies the whole journal and folds it into a
//!   [`CellState`]; a corrupted or inconsistent journal is refused with an error that
//!   says at which sequence number, unless [`Recovery::TruncateAtLastGood`] is asked for,
//!   in which case the bad tail is moved to a quarantine tree (never deleted) and a
//!   `journal_truncated` marker event is appended and reported.
//! * [`JournalStore::append`] checks the event against the fold (an impossible
//!   transition is refused before anything is written), inserts it under its
//!   big-endian sequence number, flushes sled and then fdatasyncs sled's files (see
//!   [`Durability`] for the exact guarantee).
//! * Device counters for the drivers: [`JournalStore::reserve_hand_seq`],
//!   [`JournalStore::last_boot_id`], and the arm's equivalents.
//! * [`ReadView`] reads a journal without writing to it, even while the cell holds it
//!   open (it reads a copy), for `cellctl journal`.
//!
//! ```
//! use journal_store::{JournalStore, OpenOptions};
//! use shared::journal::Event;
//! let dir = tempfile::tempdir().unwrap();
//! let (mut j, _report) = JournalStore::open(dir.path(), OpenOptions::default()).unwrap();
//! j.record_hand_boot(0xB007, "hand-fw 1.0").unwrap();
//! assert_eq!(j.reserve_hand_seq(0xB007).unwrap(), 1);
//! j.append(Event::JobAccepted { job: 1, object: "003_cracker_box".into(), fingertip_set: "soft".into(), object_height_mm: None }).unwrap();
//! drop(j);
//! let (j, report) = JournalStore::open(dir.path(), OpenOptions::default()).unwrap();
//! assert_eq!(report.records, 3);
//! assert_eq!(j.state().queue.len(), 1);
//! assert_eq!(j.last_boot_id(), Some(0xB007));
//! ```
#![deny(missing_docs)]

mod durability;
mod error;
mod read_view;
mod scan;
mod store;
mod tip;

pub use durability::Durability;
pub use error::StoreError;
pub use read_view::ReadView;
pub use scan::Finding;
pub use shared::journal::CellState;
pub use store::{
    DB_FILE, JournalStore, LOCK_FILE, LOCK_WAIT, OpenOptions, OpenReport, QUARANTINE_TREE, Quarantined, RECORDS_TREE,
    Recovery, Truncation, holds_journal, open_sled,
};
pub use tip::{TIP_FILE, Unreadable};
