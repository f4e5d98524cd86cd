//! Streaming a records tree through the verifier and the fold.

use crate::StoreError;
use shared::journal::{CellState, Corruption, Record, TransitionError, Verifier};
use std::path::Path;

/// What verification of a stored journal found: a record that does not verify, or one
/// that verifies but that the fold refuses. Both say at which sequence number.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Finding {
    /// A bad checksum, a gap, a reordering, a truncated or undecodable record.
    #[error(transparent)]
    Corrupt(#[from] Corruption),
    /// A well-formed record that is an impossible transition.
    #[error("journal inconsistent at sequence number {seq} (last good record: {last_good}): {error}")]
    Inconsistent {
        /// The record refused.
        seq: u64,
        /// The last good record before it.
        last_good: u64,
        /// Why the fold refused it.
        error: TransitionError,
    },
}

impl Finding {
    /// Sequence number where the problem is.
    pub fn seq(&self) -> u64 {
        match self {
            Finding::Corrupt(c) => c.seq,
            Finding::Inconsistent { seq, .. } => *seq,
        }
    }

    /// Last good sequence number before it (0: none).
    pub fn last_good(&self) -> u64 {
        match self {
            Finding::Corrupt(c) => c.last_good,
            Finding::Inconsistent { last_good, .. } => *last_good,
        }
    }
}

/// Result of scanning a tree.
pub(crate) struct Scan {
    /// The fold of the good records.
    pub(crate) state: CellState,
    /// Good records.
    pub(crate) records: u64,
    /// The first problem.
    pub(crate) finding: Option<Finding>,
    /// Keys from the first bad entry to the end.
    pub(crate) bad_keys: Vec<sled::IVec>,
}

/// Verify and fold every entry of `tree`; `each` sees every good record.
pub(crate) fn scan(dir: &Path, tree: &sled::Tree, mut each: impl FnMut(&Record)) -> Result<Scan, StoreError> {
    let mut verifier = Verifier::new();
    let mut out = Scan {
        state: CellState::new(),
        records: 0,
        finding: None,
        bad_keys: Vec::new(),
    };
    for item in tree.iter() {
        let (k, v) = item.map_err(|source| StoreError::Sled {
            dir: dir.to_path_buf(),
            source,
        })?;
        if out.finding.is_some() {
            out.bad_keys.push(k);
            continue;
        }
        let checked = verifier.push_raw(&k, &v).map_err(Finding::from).and_then(|r| {
            out.state.apply(&r).map(|()| r).map_err(|error| Finding::Inconsistent {
                seq: out.state.next_seq(),
                last_good: out.state.last_seq,
                error,
            })
        });
        match checked {
            Ok(r) => {
                out.records += 1;
                each(&r);
            }
            Err(f) => {
                out.finding = Some(f);
                out.bad_keys.push(k);
            }
        }
    }
    Ok(out)
}
