//! The append-only journal store: open (verify, fold, optionally truncate), append,
//! device counters.

use crate::StoreError;
use crate::durability::{Durability, Syncer};
use crate::scan::{Finding, scan};
use crate::tip::{Mark, Tip};
use shared::journal::{CellState, Corruption, CorruptionKind, Event, Record};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Name of the sled tree holding the records (key: big-endian `u64` sequence number).
pub const RECORDS_TREE: &str = "records";
/// Name of the sled tree holding entries moved out by a truncation (key: the marker's
/// sequence number, big-endian, followed by the entry's original key).
pub const QUARANTINE_TREE: &str = "quarantine";

/// What to do when the journal does not verify on open.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Recovery {
    /// Refuse to open, with an error that says where ([`StoreError::Corrupt`]).
    #[default]
    Refuse,
    /// Keep the records up to the last good one, move every entry after it to the
    /// quarantine tree, and append a `journal_truncated` marker event; reported in
    /// [`OpenReport::truncation`].
    TruncateAtLastGood,
}

/// How to open a journal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct OpenOptions {
    /// Corrupted journal policy.
    pub recovery: Recovery,
    /// Durability of appends.
    pub durability: Durability,
}

/// An explicit truncation done on open.
#[derive(Debug, Clone, PartialEq)]
pub struct Truncation {
    /// What verification found.
    pub finding: Finding,
    /// Entries moved to quarantine.
    pub dropped: u64,
    /// Sequence number of the `journal_truncated` marker appended.
    pub marker_seq: u64,
}

/// What opening found.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenReport {
    /// Good records folded (the marker of a truncation not included).
    pub records: u64,
    /// The truncation, when one was asked for and needed.
    pub truncation: Option<Truncation>,
    /// sled snapshot files an explicit repair renamed (`set-aside.snap.<lsn>`, kept) because
    /// sled could not read the directory with them: it then recovered from its log alone.
    pub snapshots_set_aside: Vec<PathBuf>,
}

/// An entry moved out of the journal by a truncation, kept byte for byte.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Quarantined {
    /// Sequence number of the truncation's marker event.
    pub marker_seq: u64,
    /// The entry's original key.
    pub key: Vec<u8>,
    /// The entry's value as it was stored.
    pub value: Vec<u8>,
}

/// An open journal: the sled database, the fold of its records, and the syncer.
pub struct JournalStore {
    dir: PathBuf,
    db: sled::Db,
    records: sled::Tree,
    durability: Durability,
    syncer: Syncer,
    tip: Tip,
    /// The directory's lock ([`LOCK_FILE`]), released on drop.
    _lock: std::fs::File,
    state: CellState,
    poisoned: bool,
}

fn now_unix_ms() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as u64)
}

/// Name of the journal directory's lock file.
pub const LOCK_FILE: &str = "lock";

/// sled's data file in a journal directory: the journal exists once it does.
pub const DB_FILE: &str = "db";

/// Whether `dir` holds a journal (sled's [`DB_FILE`]): what [`JournalStore::open`] would
/// otherwise create, and what a reader needs.
pub fn holds_journal(dir: &Path) -> bool {
    dir.join(DB_FILE).is_file()
}

/// Take the exclusive lock of the journal directory `dir` (created if missing), waiting up to
/// [`LOCK_WAIT`]; held by the open file returned.
fn lock_dir(dir: &Path) -> Result<std::fs::File, StoreError> {
    let io = StoreError::io;
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let path = dir.join(LOCK_FILE);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(io(&path))?;
    let deadline = Instant::now() + LOCK_WAIT;
    loop {
        match file.try_lock() {
            Ok(()) => return Ok(file),
            Err(std::fs::TryLockError::WouldBlock) if Instant::now() < deadline => {
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(std::fs::TryLockError::WouldBlock) => return Err(StoreError::Held { lock: path }),
            Err(std::fs::TryLockError::Error(e)) => return Err(io(&path)(e)),
        }
    }
}

/// Rename sled's snapshot files in `dir` to `set-aside.<name>` (kept: a name sled does not
/// take for a snapshot, nor remove; synced with the directory); their new paths.
fn set_snapshots_aside(dir: &Path) -> Result<Vec<PathBuf>, StoreError> {
    let io = StoreError::io;
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io(dir))? {
        let entry = entry.map_err(io(dir))?;
        if crate::read_view::is_snapshot(&entry.file_name()) {
            let to = dir.join(format!("set-aside.{}", entry.file_name().to_string_lossy()));
            std::fs::rename(entry.path(), &to).map_err(io(&to))?;
            out.push(to);
        }
    }
    std::fs::File::open(dir).and_then(|d| d.sync_all()).map_err(io(dir))?;
    out.sort();
    Ok(out)
}

/// Copy sled's `db` file of `dir`, byte for byte and synced, to `db.damaged-<marker_seq>`
/// beside it; the copy's path.
fn keep_damaged_db(dir: &Path, marker_seq: u64) -> Result<PathBuf, StoreError> {
    let from = dir.join(DB_FILE);
    let to = dir.join(format!("db.damaged-{marker_seq}"));
    let io = StoreError::io;
    std::fs::copy(&from, &to).map_err(io(&from))?;
    std::fs::File::open(&to).and_then(|f| f.sync_all()).map_err(io(&to))?;
    Ok(to)
}

/// How long [`JournalStore::open`] waits for the directory's lock ([`LOCK_FILE`]) and for sled's.
pub const LOCK_WAIT: Duration = Duration::from_secs(2);

/// Open sled, waiting up to [`LOCK_WAIT`] for its lock: after a `JournalStore` (or a
/// `sled::Db`) is dropped, sled's background threads may hold the lock file open for a few
/// more milliseconds. A journal held by a running cell is still refused (after the wait).
/// Tools and tests that open a journal's sled directly use this too.
pub fn open_sled(dir: &Path) -> sled::Result<sled::Db> {
    let deadline = Instant::now() + LOCK_WAIT;
    loop {
        match sled::Config::new().path(dir).open() {
            Err(e) if e.to_string().contains("could not acquire lock") && Instant::now() < deadline => {
                std::thread::sleep(Duration::from_millis(10));
            }
            other => return other,
        }
    }
}

impl JournalStore {
    /// Open (or create) the journal in `dir`: verify every record and fold it. On a
    /// problem, refuse or truncate as `options.recovery` says.
    pub fn open(dir: &Path, options: OpenOptions) -> Result<(Self, OpenReport), StoreError> {
        let sled_err = |source| StoreError::sled(dir, source);
        // The directory's own lock, held for the store's life: nothing appends between the
        // check on a copy below and sled's open in place.
        let lock = lock_dir(dir)?;
        // An existing journal is verified on a snapshot copy: sled writes on open, even to
        // a damaged file (it rewrites what it cannot read), and a refused journal must be
        // left as it was. Opened in place, sled recovers the same bytes the same way, so the
        // copy's fold is the journal's.
        let mut kept = None;
        let mut set_aside = Vec::new();
        let checked = if holds_journal(dir) {
            let checked = match crate::read_view::scan_copy(dir, false, |_| {}) {
                // sled refuses the directory: a snapshot pointing past a damaged log. An
                // explicit repair tries the log alone and, if sled reads it, sets the
                // snapshots aside (renamed, kept) so that sled opens it in place the same way.
                Err(StoreError::SledCorrupt { .. }) if options.recovery == Recovery::TruncateAtLastGood => {
                    let checked = crate::read_view::scan_copy(dir, true, |_| {})?;
                    set_aside = set_snapshots_aside(dir)?;
                    checked
                }
                other => other?,
            };
            if let Some(finding) = &checked.finding {
                if options.recovery == Recovery::Refuse {
                    return Err(StoreError::Corrupt {
                        dir: dir.to_path_buf(),
                        finding: finding.clone(),
                        bad_entries: checked.bad_keys.len() as u64,
                    });
                }
                if finding.is_file_damage() {
                    // What sled no longer reads may still be in the file's bytes: kept as
                    // they are, before sled rewrites them.
                    kept = Some(keep_damaged_db(dir, finding.last_good() + 1)?);
                }
            }
            Some(checked)
        } else {
            None
        };
        let witnessed = crate::tip::read(dir)?;
        let db = open_sled(dir).map_err(sled_err)?;
        let records = db.open_tree(RECORDS_TREE).map_err(sled_err)?;
        let scanned = match checked {
            Some(c) => c,
            // A new journal (no tip either): nothing to check.
            None => scan(dir, &records, None, |_| {})?,
        };
        let tip = match witnessed {
            Some((generation, _)) => Tip::open(dir, generation)?,
            // A new journal, or one from before the tip file: witnessed from here on.
            None => Tip::create(dir, scanned.last)?,
        };
        let syncer = Syncer::new(dir)?;
        let mut store = Self {
            dir: dir.to_path_buf(),
            db,
            records,
            durability: options.durability,
            syncer,
            tip,
            _lock: lock,
            state: scanned.state,
            poisoned: false,
        };
        let mut report = OpenReport {
            records: scanned.records,
            truncation: None,
            snapshots_set_aside: set_aside,
        };
        if let Some(finding) = scanned.finding {
            let dropped = scanned.bad_keys.len() as u64;
            let marker_seq = store.state.next_seq();
            let mut reason = finding.to_string();
            if let Some(kept) = &kept {
                reason = format!("{reason}; the damaged db file is kept as {}", kept.display());
            }
            if !report.snapshots_set_aside.is_empty() {
                let names: Vec<String> = report
                    .snapshots_set_aside
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect();
                reason = format!(
                    "{reason}; sled's snapshots, which it could not read, set aside as {}",
                    names.join(", ")
                );
            }
            store.quarantine(marker_seq, &scanned.bad_keys)?;
            store.append(Event::JournalTruncated {
                last_good_seq: finding.last_good(),
                first_bad_seq: finding.seq(),
                dropped,
                reason,
            })?;
            // The tip goes back to the marker: durable now, or the next open would find the
            // journal short of the old tip again.
            store.tip.sync()?;
            report.truncation = Some(Truncation {
                finding,
                dropped,
                marker_seq,
            });
        }
        store.make_durable()?;
        Ok((store, report))
    }

    fn sled_err(&self) -> impl FnOnce(sled::Error) -> StoreError + '_ {
        move |source| StoreError::sled(&self.dir, source)
    }

    /// Move `keys` from the records tree to the quarantine tree under `marker_seq`.
    /// Idempotent: a crash half-way leaves the records in place and the next open
    /// quarantines them again under the same keys.
    fn quarantine(&mut self, marker_seq: u64, keys: &[sled::IVec]) -> Result<(), StoreError> {
        let q = self.db.open_tree(QUARANTINE_TREE).map_err(self.sled_err())?;
        for k in keys {
            let v = self.records.get(k).map_err(self.sled_err())?.unwrap_or_default();
            let mut qk = marker_seq.to_be_bytes().to_vec();
            qk.extend_from_slice(k);
            q.insert(qk, v).map_err(self.sled_err())?;
        }
        self.make_durable()?;
        for k in keys {
            self.records.remove(k).map_err(self.sled_err())?;
        }
        self.make_durable()
    }

    fn make_durable(&mut self) -> Result<(), StoreError> {
        self.db.flush().map_err(self.sled_err())?;
        if self.durability == Durability::PowerCut {
            self.syncer.sync()?;
        }
        Ok(())
    }

    /// Append one event: fold it (refused, with nothing written, if it is an impossible
    /// transition), insert it under its sequence number, and make it durable as the
    /// store's [`Durability`] says before returning the record.
    pub fn append(&mut self, event: Event) -> Result<Record, StoreError> {
        if self.poisoned {
            return Err(StoreError::Poisoned { dir: self.dir.clone() });
        }
        let record = Record::new(self.state.next_seq(), now_unix_ms(), event);
        // Never acknowledge a record that would not read back (a NaN, say, encodes as
        // `null`): the journal would then refuse to open.
        let value = record.encode();
        if Record::decode(&value).as_ref() != Ok(&record) {
            return Err(StoreError::Unencodable {
                dir: self.dir.clone(),
                kind: record.event.kind(),
                seq: record.seq,
            });
        }
        // `apply` leaves the state unchanged when it refuses.
        self.state.apply(&record).map_err(|error| StoreError::Rejected {
            dir: self.dir.clone(),
            kind: record.event.kind(),
            seq: record.seq,
            error,
        })?;
        self.poisoned = true;
        let mark = Mark::of(record.seq, &value);
        self.records
            .insert(Record::key(record.seq), value)
            .map_err(self.sled_err())?;
        self.make_durable()?;
        // Only once the record is durable: the tip never names a record that is not.
        self.tip.write(mark)?;
        self.poisoned = false;
        Ok(record)
    }

    /// The fold of the journal.
    pub fn state(&self) -> &CellState {
        &self.state
    }

    /// The journal directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The record with sequence number `seq`, if stored (decoded and checked).
    pub fn get(&self, seq: u64) -> Result<Option<Record>, StoreError> {
        let Some(v) = self.records.get(Record::key(seq)).map_err(self.sled_err())? else {
            return Ok(None);
        };
        let corrupt = |kind| StoreError::Corrupt {
            dir: self.dir.clone(),
            finding: Finding::Corrupt(Corruption {
                seq,
                last_good: seq.saturating_sub(1),
                kind,
            }),
            bad_entries: 1,
        };
        let record = Record::decode(&v).map_err(|e| corrupt(e.into()))?;
        if record.seq != seq {
            return Err(corrupt(CorruptionKind::KeyMismatch {
                key: seq,
                inner: record.seq,
            }));
        }
        Ok(Some(record))
    }

    /// Entries moved out by truncations, in order.
    pub fn quarantined(&self) -> Result<Vec<Quarantined>, StoreError> {
        let q = self.db.open_tree(QUARANTINE_TREE).map_err(self.sled_err())?;
        q.iter()
            .map(|item| {
                let (k, v) = item.map_err(self.sled_err())?;
                let marker = u64::from_be_bytes(k[..8].try_into().expect("quarantine keys start with 8 bytes"));
                Ok(Quarantined {
                    marker_seq: marker,
                    key: k[8..].to_vec(),
                    value: v.to_vec(),
                })
            })
            .collect()
    }

    /// Record the hand's identification. Returns `true` when the boot id differs from
    /// the last one persisted (the hand was reset: the encoder is not to be trusted and
    /// the believed configuration is now unknown).
    pub fn record_hand_boot(&mut self, boot_id: u64, firmware: &str) -> Result<bool, StoreError> {
        let changed = self.state.hand.boot_id != Some(boot_id);
        self.append(Event::HandIdentified {
            boot_id,
            firmware: firmware.to_string(),
        })?;
        Ok(changed)
    }

    /// The hand's last persisted boot id.
    pub fn last_boot_id(&self) -> Option<u64> {
        self.state.hand.boot_id
    }

    /// Reserve the next hand command sequence number for `boot_id` (which must be the
    /// last recorded one). Durable before it returns; numbers are gapless, start at 1,
    /// and are never handed out twice, across restarts and boot ids.
    pub fn reserve_hand_seq(&mut self, boot_id: u64) -> Result<u64, StoreError> {
        let seq = self.state.hand.next_seq;
        self.append(Event::HandSeqReserved { boot_id, seq })?;
        Ok(seq)
    }

    /// The next hand sequence number that [`JournalStore::reserve_hand_seq`] will give.
    pub fn next_hand_seq(&self) -> u64 {
        self.state.hand.next_seq
    }

    /// Record the arm controller's identification; `true` when its boot id changed.
    pub fn record_arm_boot(&mut self, boot_id: u64, controller: &str) -> Result<bool, StoreError> {
        let changed = self.state.arm.boot_id != Some(boot_id);
        self.append(Event::ArmIdentified {
            boot_id,
            controller: controller.to_string(),
        })?;
        Ok(changed)
    }

    /// The arm controller's last persisted boot id.
    pub fn last_arm_boot_id(&self) -> Option<u64> {
        self.state.arm.boot_id
    }

    /// Reserve the next arm command sequence number (as for the hand).
    pub fn reserve_arm_seq(&mut self, boot_id: u64) -> Result<u64, StoreError> {
        let seq = self.state.arm.next_seq;
        self.append(Event::ArmSeqReserved { boot_id, seq })?;
        Ok(seq)
    }

    /// The next arm sequence number.
    pub fn next_arm_seq(&self) -> u64 {
        self.state.arm.next_seq
    }
}
