//! What the driver must remember across host restarts: the last boot id it saw, the
//! next sequence number, and the turn in flight. Each change is persisted BEFORE the
//! line it concerns is sent, so a restarted host never reuses a number (which the
//! firmware would answer from its memory instead of moving) and never sends an
//! interrupted move again under a fresh number without knowing.
//!
//! [`HandMemory`] is the seam: four durable facts, each one event of the cell's journal
//! (`HandIdentified`, `HandSeqReserved`, a skip ahead, the settlement of a pending turn),
//! folded by [`MemoryState`]'s pure methods. Until the journal store backs it,
//! [`FileMemory`] keeps the folded state in a small JSON file (write, fsync, rename,
//! fsync of the folder); [`VolatileMemory`] keeps it in memory (tests, tools that must
//! not persist).

use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The persisted state of the driver (the fold of the [`HandMemory`] events).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MemoryState {
    /// Boot id of the firmware at the last identify, if any.
    pub boot_id: Option<u32>,
    /// Next sequence number to reserve (starts at 1, gapless, never reused: monotonic
    /// across host restarts and firmware resets).
    pub next_seq: u64,
    /// A turn sent but whose final reply was not seen: `(seq, line)`.
    pub pending: Option<(u64, String)>,
}

impl Default for MemoryState {
    fn default() -> Self {
        Self {
            boot_id: None,
            next_seq: 1,
            pending: None,
        }
    }
}

impl MemoryState {
    /// The firmware identified itself with `boot_id`; a new boot forgets the pending
    /// turn (the new firmware never saw it).
    pub fn identified(&mut self, boot_id: u32) {
        if self.boot_id != Some(boot_id) {
            self.pending = None;
        }
        self.boot_id = Some(boot_id);
    }

    /// Reserve `seq` (it must be [`MemoryState::next_seq`]); `turn` is the line of a
    /// `TURN`, kept as pending until [`MemoryState::settle`].
    pub fn reserve(&mut self, seq: u64, turn: Option<&str>) -> Result<(), String> {
        if seq != self.next_seq {
            return Err(format!(
                "sequence number {seq} reserved out of order (next is {})",
                self.next_seq
            ));
        }
        self.next_seq = seq + 1;
        if let Some(line) = turn {
            self.pending = Some((seq, line.to_string()));
        }
        Ok(())
    }

    /// Continue from `next_seq` when it is ahead (the firmware has seen higher numbers:
    /// another host's, or a memory that was lost); never goes back.
    pub fn skip_to(&mut self, next_seq: u64) {
        self.next_seq = self.next_seq.max(next_seq);
    }

    /// The pending turn `seq` got its final answer (or was given up): no longer pending.
    pub fn settle(&mut self, seq: u64) {
        if self.pending.as_ref().is_some_and(|p| p.0 == seq) {
            self.pending = None;
        }
    }
}

/// Durable storage of the driver's sequence numbers and boot id. Every method returns
/// only once the fact would survive a power cut. The cell's journal implements it with
/// one event per method; [`FileMemory`] is the stand-in until then.
pub trait HandMemory: Send {
    /// The state as last persisted (the default on a fresh store).
    fn load(&mut self) -> Result<MemoryState, MemoryError>;
    /// The firmware identified itself with boot id `boot_id` and version `firmware`
    /// (journal: `HandIdentified`).
    fn identified(&mut self, boot_id: u32, firmware: &str) -> Result<(), MemoryError>;
    /// The firmware has seen numbers up to `next_seq - 1`: continue from `next_seq`
    /// (called only when that is ahead of the stored next number).
    fn skip(&mut self, next_seq: u64) -> Result<(), MemoryError>;
    /// Sequence number `seq` is taken, for the `TURN` line `turn` if it is one (journal:
    /// `HandSeqReserved`). Called before the line is sent.
    fn reserve(&mut self, seq: u64, turn: Option<&str>) -> Result<(), MemoryError>;
    /// The pending turn `seq` is settled (its `DONE` was seen, or it was given up).
    fn settle(&mut self, seq: u64) -> Result<(), MemoryError>;
}

/// A memory that cannot be read or written, or an event refused by its rules.
#[derive(Debug, thiserror::Error)]
#[error("hand memory {path}: {message}")]
pub struct MemoryError {
    /// The file (or store) concerned.
    pub path: String,
    /// What went wrong.
    pub message: String,
}

/// [`HandMemory`] in a JSON file, replaced atomically at every change.
#[derive(Debug, Clone)]
pub struct FileMemory {
    path: PathBuf,
    state: Option<MemoryState>,
}

impl FileMemory {
    /// A memory kept at `path` (its folder is created when needed).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self {
            path: path.into(),
            state: None,
        }
    }

    fn err(&self, e: impl std::fmt::Display) -> MemoryError {
        MemoryError {
            path: self.path.display().to_string(),
            message: e.to_string(),
        }
    }

    /// Apply `f` to the state and write it; the cached state changes only when the
    /// write succeeded, so a failed write never leaves memory and file apart.
    fn update(&mut self, f: impl FnOnce(&mut MemoryState) -> Result<(), String>) -> Result<(), MemoryError> {
        let mut s = match self.state.clone() {
            Some(s) => s,
            None => self.load()?,
        };
        f(&mut s).map_err(|m| self.err(m))?;
        self.write(&s)?;
        self.state = Some(s);
        Ok(())
    }

    fn write(&self, state: &MemoryState) -> Result<(), MemoryError> {
        let dir = self
            .path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir).map_err(|e| self.err(e))?;
        let tmp = self.path.with_extension("tmp");
        let text = serde_json::to_string(state).map_err(|e| self.err(e))?;
        let mut f = std::fs::File::create(&tmp).map_err(|e| self.err(e))?;
        f.write_all(text.as_bytes()).map_err(|e| self.err(e))?;
        f.sync_all().map_err(|e| self.err(e))?;
        std::fs::rename(&tmp, &self.path).map_err(|e| self.err(e))?;
        std::fs::File::open(dir)
            .and_then(|d| d.sync_all())
            .map_err(|e| self.err(e))?;
        Ok(())
    }
}

impl HandMemory for FileMemory {
    fn load(&mut self) -> Result<MemoryState, MemoryError> {
        let s = match std::fs::read_to_string(&self.path) {
            Ok(t) => serde_json::from_str(&t).map_err(|e| self.err(e))?,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => MemoryState::default(),
            Err(e) => return Err(self.err(e)),
        };
        self.state = Some(s.clone());
        Ok(s)
    }

    fn identified(&mut self, boot_id: u32, _firmware: &str) -> Result<(), MemoryError> {
        self.update(|s| {
            s.identified(boot_id);
            Ok(())
        })
    }

    fn skip(&mut self, next_seq: u64) -> Result<(), MemoryError> {
        self.update(|s| {
            s.skip_to(next_seq);
            Ok(())
        })
    }

    fn reserve(&mut self, seq: u64, turn: Option<&str>) -> Result<(), MemoryError> {
        self.update(|s| s.reserve(seq, turn))
    }

    fn settle(&mut self, seq: u64) -> Result<(), MemoryError> {
        self.update(|s| {
            s.settle(seq);
            Ok(())
        })
    }
}

/// [`HandMemory`] in memory only (for tools that must not persist, and tests).
#[derive(Debug, Clone, Default)]
pub struct VolatileMemory(pub MemoryState);

impl HandMemory for VolatileMemory {
    fn load(&mut self) -> Result<MemoryState, MemoryError> {
        Ok(self.0.clone())
    }
    fn identified(&mut self, boot_id: u32, _firmware: &str) -> Result<(), MemoryError> {
        self.0.identified(boot_id);
        Ok(())
    }
    fn skip(&mut self, next_seq: u64) -> Result<(), MemoryError> {
        self.0.skip_to(next_seq);
        Ok(())
    }
    fn reserve(&mut self, seq: u64, turn: Option<&str>) -> Result<(), MemoryError> {
        self.0.reserve(seq, turn).map_err(|message| MemoryError {
            path: "(volatile)".into(),
            message,
        })
    }
    fn settle(&mut self, seq: u64) -> Result<(), MemoryError> {
        self.0.settle(seq);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_memory_round_trips_and_starts_empty() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub/mem.json");
        let mut m = FileMemory::new(&p);
        assert_eq!(m.load().unwrap(), MemoryState::default());
        m.identified(0xabc, "1.0.0").unwrap();
        m.reserve(1, None).unwrap();
        m.reserve(2, Some("N2 TURN 5*00")).unwrap();
        let want = MemoryState {
            boot_id: Some(0xabc),
            next_seq: 3,
            pending: Some((2, "N2 TURN 5*00".into())),
        };
        assert_eq!(FileMemory::new(&p).load().unwrap(), want);
        // a new boot drops the pending turn; settling clears it
        m.settle(2).unwrap();
        assert_eq!(FileMemory::new(&p).load().unwrap().pending, None);
        m.reserve(3, Some("N3 TURN 5*00")).unwrap();
        m.identified(0xdef, "1.0.0").unwrap();
        let s = FileMemory::new(&p).load().unwrap();
        assert_eq!((s.boot_id, s.next_seq, s.pending), (Some(0xdef), 4, None));
    }

    #[test]
    fn numbers_are_gapless_and_a_refused_one_changes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("mem.json");
        let mut m = FileMemory::new(&p);
        m.reserve(1, None).unwrap();
        for bad in [1, 3, 0] {
            let e = m.reserve(bad, None).unwrap_err().to_string();
            assert!(e.contains("out of order") && e.contains("mem.json"), "{e}");
        }
        assert_eq!(FileMemory::new(&p).load().unwrap().next_seq, 2);
        m.skip(40).unwrap();
        m.skip(10).unwrap();
        assert_eq!(FileMemory::new(&p).load().unwrap().next_seq, 40, "skips never go back");
        let mut v = VolatileMemory::default();
        assert!(v.reserve(2, None).is_err());
        v.reserve(1, None).unwrap();
        assert_eq!(v.load().unwrap().next_seq, 2);
    }

    #[test]
    fn corrupt_memory_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("mem.json");
        std::fs::write(&p, "{not json").unwrap();
        let e = FileMemory::new(&p).load().unwrap_err().to_string();
        assert!(e.contains("mem.json"), "{e}");
        // and nothing is written over it
        assert!(FileMemory::new(&p).reserve(1, None).is_err());
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "{not json");
    }
}
