//! Reading a journal without writing to it, even while the cell holds it open.
//!
//! sled 0.34 takes an exclusive lock on its directory and writes to it on open
//! (recovery), so a reader neither can nor should open the live directory. A
//! [`ReadView`] copies the directory's files into a temporary directory and opens the
//! copy: what it sees is the journal as of the copy, as a crash at that moment would
//! leave it (sled's recovery drops a half-written tail of its log; the verifier then
//! checks every record that remains).

use crate::StoreError;
use crate::scan::{Finding, Scan, scan};
use crate::store::RECORDS_TREE;
use shared::journal::{CellState, Record};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// A verified, folded snapshot of a journal.
#[derive(Debug, Clone)]
pub struct ReadView {
    /// The good records, in order.
    pub records: Vec<Record>,
    /// The first problem, if the journal does not verify.
    pub finding: Option<Finding>,
    /// Entries from the first bad one to the end.
    pub bad_entries: u64,
    /// The fold of the good records.
    pub state: CellState,
}

/// Whether `name` is one of sled's snapshot files: sled takes every file of its directory
/// whose name starts with `snap.` for one (the last in name order is read, the others are
/// removed when it writes the next).
pub(crate) fn is_snapshot(name: &std::ffi::OsStr) -> bool {
    name.to_str().is_some_and(|n| n.starts_with("snap."))
}

fn copy_dir(from: &Path, to: &Path, skip_snapshots: bool) -> Result<(), StoreError> {
    let io = StoreError::io;
    std::fs::create_dir_all(to).map_err(io(to))?;
    for entry in std::fs::read_dir(from).map_err(io(from))? {
        let entry = entry.map_err(io(from))?;
        let src = entry.path();
        let dst = to.join(entry.file_name());
        let ty = entry.file_type().map_err(io(&src))?;
        if skip_snapshots && is_snapshot(&entry.file_name()) {
            continue;
        }
        if ty.is_dir() {
            copy_dir(&src, &dst, false)?;
        } else if ty.is_file() {
            match std::fs::copy(&src, &dst) {
                Ok(_) => {}
                // sled may remove an old snapshot while we copy.
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(io(&src)(e)),
            }
        }
    }
    Ok(())
}

/// Verify and fold the journal in `dir` (which must hold sled's `db` file) on a snapshot
/// copy, `each` seeing every good record: sled writes to its files on open, even to a
/// damaged `db` file (it rewrites what it cannot read), so a journal is checked this way
/// before anything opens it in place ([`crate::JournalStore::open`]). With `skip_snapshots`
/// the copy leaves sled's snapshot files out: sled then recovers from its log alone (a
/// snapshot that points past a damaged log makes sled refuse the whole directory).
pub(crate) fn scan_copy(dir: &Path, skip_snapshots: bool, each: impl FnMut(&Record)) -> Result<Scan, StoreError> {
    if !crate::holds_journal(dir) {
        return Err(StoreError::Io {
            path: dir.to_path_buf(),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "no sled journal here (no `db` file)"),
        });
    }
    let tmp = tempfile::tempdir().map_err(|source| StoreError::Io {
        path: std::env::temp_dir(),
        source,
    })?;
    let copy = tmp.path().join("journal");
    // The tip first: it is written only after its record is durable, so a tip read before
    // the rest never names a record the copy lacks, however the cell appends meanwhile.
    let tip = crate::tip::read(dir)?;
    copy_dir(dir, &copy, skip_snapshots)?;
    let sled_err = |source| StoreError::sled(dir, source);
    let db = sled::Config::new().path(&copy).open().map_err(sled_err)?;
    let tree = db.open_tree(RECORDS_TREE).map_err(sled_err)?;
    scan(dir, &tree, tip.map(|(_, m)| m), each)
}

impl ReadView {
    /// Snapshot, verify and fold the journal in `dir` (which must exist).
    pub fn open(dir: &Path) -> Result<Self, StoreError> {
        let mut records = Vec::new();
        let s = scan_copy(dir, false, |r| records.push(r.clone()))?;
        Ok(Self {
            records,
            finding: s.finding,
            bad_entries: s.bad_keys.len() as u64,
            state: s.state,
        })
    }

    /// A cheap fingerprint of the journal's files (names, sizes, modification times):
    /// it changes whenever sled writes, so a follower re-reads only then.
    pub fn fingerprint(dir: &Path) -> Result<Vec<(PathBuf, u64, Option<SystemTime>)>, StoreError> {
        let mut out = Vec::new();
        let rd = std::fs::read_dir(dir).map_err(StoreError::io(dir))?;
        for entry in rd.flatten() {
            if let Ok(m) = entry.metadata() {
                out.push((entry.path(), m.len(), m.modified().ok()));
            }
        }
        out.sort();
        Ok(out)
    }
}
