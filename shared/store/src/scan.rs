//! Streaming a records tree through the verifier and the fold.

use crate::StoreError;
use crate::tip::Mark;
use shared::journal::{CellState, Corruption, CorruptionKind, Record, TransitionError, Verifier};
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

    /// Whether it is damage to sled's file itself, which per-record checks cannot see: the
    /// journal ends before its tip, or the record at the tip is another one.
    pub fn is_file_damage(&self) -> bool {
        matches!(self, Finding::Corrupt(c) if matches!(
            c.kind,
            CorruptionKind::MissingTail { .. } | CorruptionKind::TipMismatch { .. }
        ))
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
    /// The mark of the last good record ([`Mark::default`] for none).
    pub(crate) last: Mark,
}

/// Verify and fold every entry of `tree`; `each` sees every good record. With `tip` (the
/// journal's tip file, [`crate::tip`]), the journal must also reach it: the record at its
/// sequence number must carry its checksum, and a journal that ends before it is corrupt
/// from the first missing record on. Without one, the journal must hold no record: the tip
/// is created with the journal, durable before its first record, so a journal with records
/// and no tip has lost it, and its length is vouched for by nothing
/// ([`CorruptionKind::TipMissing`], after its last record).
pub(crate) fn scan(
    dir: &Path,
    tree: &sled::Tree,
    tip: Option<Mark>,
    mut each: impl FnMut(&Record),
) -> Result<Scan, StoreError> {
    let mut verifier = Verifier::new();
    let mut out = Scan {
        state: CellState::new(),
        records: 0,
        finding: None,
        bad_keys: Vec::new(),
        last: Mark::default(),
    };
    for item in tree.iter() {
        let (k, v) = item.map_err(|source| StoreError::sled(dir, source))?;
        if out.finding.is_some() {
            out.bad_keys.push(k);
            continue;
        }
        let checked = verifier.push_raw(&k, &v).map_err(Finding::from).and_then(|r| {
            let mark = Mark::of(r.seq, &v);
            if let Some(t) = tip.filter(|t| t.seq == r.seq && t.crc != mark.crc) {
                return Err(Finding::Corrupt(Corruption {
                    seq: r.seq,
                    last_good: out.state.last_seq,
                    kind: CorruptionKind::TipMismatch {
                        seq: r.seq,
                        stored: mark.crc,
                        witnessed: t.crc,
                    },
                }));
            }
            out.state.apply(&r).map(|()| r).map_err(|error| Finding::Inconsistent {
                seq: out.state.next_seq(),
                last_good: out.state.last_seq,
                error,
            })
        });
        match checked {
            Ok(r) => {
                out.records += 1;
                out.last = Mark::of(r.seq, &v);
                each(&r);
            }
            Err(f) => {
                out.finding = Some(f);
                out.bad_keys.push(k);
            }
        }
    }
    if tip.is_none() && out.finding.is_none() && out.records > 0 {
        let last = out.state.last_seq;
        out.finding = Some(Finding::Corrupt(Corruption {
            seq: last + 1,
            last_good: last,
            kind: CorruptionKind::TipMissing { records: out.records },
        }));
    }
    if let Some(t) = tip.filter(|t| out.finding.is_none() && t.seq > out.state.last_seq) {
        let first = out.state.last_seq + 1;
        out.finding = Some(Finding::Corrupt(Corruption {
            seq: first,
            last_good: out.state.last_seq,
            kind: CorruptionKind::MissingTail { first, tip: t.seq },
        }));
    }
    Ok(out)
}
