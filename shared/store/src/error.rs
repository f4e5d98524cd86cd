//! Errors of the journal store; each names the directory, file or record concerned.

use crate::scan::Finding;
use shared::journal::TransitionError;
use std::path::PathBuf;

/// Why the store cannot open, read or append.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StoreError {
    /// sled failed (opening, reading, inserting, flushing; a journal open in another
    /// process is reported here as sled's lock error).
    #[error("journal {dir}: sled: {source}")]
    Sled {
        /// The journal directory.
        dir: PathBuf,
        /// sled's error.
        source: sled::Error,
    },
    /// A file system call failed.
    #[error("journal {path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The journal does not verify: the cell refuses to start on it.
    #[error(
        "journal {dir}: {finding}; {bad_entries} stored entries from there on; refusing to open \
         (open with truncation at the last good record, seq {last_good}, to move them to quarantine)",
        last_good = finding.last_good()
    )]
    Corrupt {
        /// The journal directory.
        dir: PathBuf,
        /// What verification found, and where.
        finding: Finding,
        /// Entries from the first bad one to the end.
        bad_entries: u64,
    },
    /// An event was refused by the fold (an impossible transition); nothing was written.
    #[error("journal {dir}: {kind} refused as record {seq}: {error}")]
    Rejected {
        /// The journal directory.
        dir: PathBuf,
        /// The event's kind.
        kind: &'static str,
        /// The sequence number it would have had.
        seq: u64,
        /// Why.
        error: TransitionError,
    },
    /// An event that does not read back identically after encoding (a non-finite
    /// number, for instance); nothing was written.
    #[error("journal {dir}: {kind} refused as record {seq}: it does not decode back identically (non-finite number?)")]
    Unencodable {
        /// The journal directory.
        dir: PathBuf,
        /// The event's kind.
        kind: &'static str,
        /// The sequence number it would have had.
        seq: u64,
    },
    /// An earlier write failed after the event was folded: the in-memory state may be
    /// ahead of the disk, so the store refuses further appends (reopen it).
    #[error("journal {dir}: an earlier write failed; reopen the journal")]
    Poisoned {
        /// The journal directory.
        dir: PathBuf,
    },
}
