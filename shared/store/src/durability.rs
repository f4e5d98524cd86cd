//! Making a flushed sled write survive a power cut.
//!
//! sled 0.34.7's `flush` writes its log buffer with `pwrite` and then calls
//! `sync_file_range(WAIT_BEFORE | WRITE | WAIT_AFTER)` on the written range of its `db`
//! file (upstream sled#1452). That pushes the data pages to the device but neither
//! commits the file's metadata (its size after the log grew, the extent map) nor issues
//! a cache flush to the disk, so a power cut or kernel crash can lose an acknowledged
//! write. It does survive a killed process, the page cache having the data.
//!
//! After sled's flush, [`Syncer::sync`] therefore calls `fdatasync` (`File::sync_data`)
//! on `db`, which writes whatever is still dirty together with the metadata needed to
//! read it back and flushes the device's write cache; on every blob file sled created
//! since the last sync (sled writes values over its blob threshold to `blobs/` without
//! any sync); and `fsync` on the directories whenever their entries changed (new
//! snapshot, new blob), so the new names are durable too. sled fsyncs its snapshot
//! files itself.
//!
//! **Guarantee** ([`Durability::PowerCut`]): once `append` returns `Ok`, the record and
//! everything appended before it survive a power cut or kernel crash, provided the
//! disk honours cache flushes (no lying write cache) and the file system implements
//! `fdatasync` as POSIX says (ext4, xfs and btrfs do). What sled itself recovers from
//! its durable log is sled's responsibility; the store verifies every record's
//! checksum and sequence on open, so a lost or damaged record is detected, never
//! silently accepted.

use crate::StoreError;
use std::collections::BTreeSet;
use std::ffi::OsString;
use std::fs::File;
use std::path::{Path, PathBuf};

/// How durable an acknowledged append is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Durability {
    /// sled flush, then fdatasync of sled's files (see the module documentation): an
    /// acknowledged append survives a power cut. The default, and what the cell uses.
    #[default]
    PowerCut,
    /// sled flush only (`sync_file_range`): survives a killed process, not a power cut.
    /// For benchmarks and tests.
    ProcessCrash,
}

/// fdatasyncs a sled directory's files after sled's flush.
pub(crate) struct Syncer {
    dir: PathBuf,
    db: File,
    entries: BTreeSet<OsString>,
    blobs: BTreeSet<OsString>,
}

fn names(dir: &Path) -> Result<BTreeSet<OsString>, StoreError> {
    match std::fs::read_dir(dir) {
        Ok(rd) => rd
            .map(|e| e.map(|e| e.file_name()).map_err(StoreError::io(dir)))
            .collect(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(BTreeSet::new()),
        Err(e) => Err(StoreError::io(dir)(e)),
    }
}

fn sync_path(path: &Path, data_only: bool) -> Result<(), StoreError> {
    let f = File::open(path).map_err(StoreError::io(path))?;
    if data_only { f.sync_data() } else { f.sync_all() }.map_err(StoreError::io(path))
}

impl Syncer {
    /// Open sled's `db` file in `dir`; the first [`Syncer::sync`] syncs everything.
    pub(crate) fn new(dir: &Path) -> Result<Self, StoreError> {
        let db_path = dir.join(crate::DB_FILE);
        let db = File::open(&db_path).map_err(StoreError::io(&db_path))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            db,
            entries: BTreeSet::new(),
            blobs: BTreeSet::new(),
        })
    }

    /// Make everything sled has flushed durable (call after sled's flush).
    pub(crate) fn sync(&mut self) -> Result<(), StoreError> {
        self.db
            .sync_data()
            .map_err(StoreError::io(&self.dir.join(crate::DB_FILE)))?;
        let blob_dir = self.dir.join("blobs");
        let blobs = names(&blob_dir)?;
        if blobs != self.blobs {
            for name in blobs.difference(&self.blobs) {
                sync_path(&blob_dir.join(name), true)?;
            }
            sync_path(&blob_dir, false)?;
            self.blobs = blobs;
        }
        let entries = names(&self.dir)?;
        if entries != self.entries {
            let conf = self.dir.join("conf");
            if self.entries.is_empty() && conf.exists() {
                sync_path(&conf, true)?;
            }
            sync_path(&self.dir, false)?;
            self.entries = entries;
        }
        Ok(())
    }
}
