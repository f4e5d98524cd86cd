//! Errors of the journal store; each names the directory, file or record concerned.

use crate::scan::Finding;
use shared::journal::TransitionError;
use std::path::PathBuf;

impl StoreError {
    /// The [`StoreError::Io`] of a failed call on `path` (for `map_err`).
    pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| StoreError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// A sled error on the journal in `dir`: [`StoreError::SledCorrupt`] for sled's
    /// corruption report, [`StoreError::Sled`] for anything else.
    pub(crate) fn sled(dir: &std::path::Path, source: sled::Error) -> Self {
        match source {
            sled::Error::Corruption { at, .. } => StoreError::SledCorrupt {
                dir: dir.to_path_buf(),
                detail: at.map_or("at an unknown offset".into(), |p| format!("at {p:?}")),
            },
            source => StoreError::Sled {
                dir: dir.to_path_buf(),
                source,
            },
        }
    }
}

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
    /// sled cannot read its own files: it reports corrupted data where its recovery does not
    /// reach (a damaged `conf`, a log it cannot parse). Nothing was opened or written.
    #[error(
        "journal {dir}: sled cannot read its files, it reports corrupted data ({detail}): the db or conf file is \
         damaged beyond what sled recovers; nothing was opened or changed (restore the directory from a backup; or \
         repair it explicitly, `cellctl journal DIR truncate`: sled's snapshots are set aside, kept, and what sled \
         reads of its log from the start is kept; or move the directory aside to start a new journal)"
    )]
    SledCorrupt {
        /// The journal directory.
        dir: PathBuf,
        /// Where sled found it, as sled says.
        detail: String,
    },
    /// Another process has the journal open (the cell, or a tool writing to it).
    #[error("journal lock {lock} is held: the journal is open in another process (the cell?); stop it first")]
    Held {
        /// The lock file.
        lock: PathBuf,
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
         (open with truncation at the last good record, seq {last_good}, {what})",
        last_good = finding.last_good(),
        what = if finding.is_file_damage() {
            "to go on from there; the damaged db file is kept beside it, byte for byte"
        } else {
            "to move them to quarantine"
        }
    )]
    Corrupt {
        /// The journal directory.
        dir: PathBuf,
        /// What verification found, and where.
        finding: Finding,
        /// Entries from the first bad one to the end.
        bad_entries: u64,
    },
    /// The journal's tip file (the witness of its last acknowledged record,
    /// [`crate::tip`]) cannot be read: how far the journal must reach is unknown.
    #[error(
        "journal tip file {path}: {problem}; the journal's length cannot be vouched for, so it is not opened \
         (if its records are known to be complete, remove this file and repair the journal explicitly, `cellctl \
         journal DIR truncate`: nothing is dropped, and the journal is witnessed from there)"
    )]
    TipUnreadable {
        /// The tip file.
        path: PathBuf,
        /// What is wrong with it.
        problem: crate::tip::Unreadable,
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
