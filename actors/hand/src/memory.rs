//! What the driver must remember across host restarts: the last boot id it saw and the
//! next sequence number. Persisted BEFORE a command is sent, so a restarted host never
//! reuses a number (which the firmware would answer from its memory instead of moving)
//! and never sends an interrupted move again under a fresh number without knowing.
//!
//! [`FileMemory`] keeps it in a small JSON file (write, fsync, rename, fsync of the
//! folder); the cell's journal implements the same trait later.

use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The persisted state of the driver.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MemoryState {
    /// Boot id of the firmware at the last successful identify, if any.
    pub boot_id: Option<u32>,
    /// Next sequence number to use (monotonic across restarts).
    pub next_seq: u64,
    /// A command sent but whose final reply was not seen: `(seq, line)`.
    pub pending: Option<(u64, String)>,
}

/// Durable storage of [`MemoryState`].
pub trait HandMemory: Send {
    /// The last state stored (default when nothing was ever stored).
    fn load(&mut self) -> Result<MemoryState, MemoryError>;
    /// Store `state` durably; return only once it would survive a power cut.
    fn store(&mut self, state: &MemoryState) -> Result<(), MemoryError>;
}

/// A memory that cannot be read or written.
#[derive(Debug, thiserror::Error)]
#[error("hand memory {path}: {message}")]
pub struct MemoryError {
    /// The file (or store) concerned.
    pub path: String,
    /// What went wrong.
    pub message: String,
}

/// [`HandMemory`] in a JSON file, replaced atomically.
#[derive(Debug, Clone)]
pub struct FileMemory {
    path: PathBuf,
}

impl FileMemory {
    /// A memory kept at `path` (its folder is created when needed).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self { path: path.into() }
    }

    fn err(&self, e: impl std::fmt::Display) -> MemoryError {
        MemoryError {
            path: self.path.display().to_string(),
            message: e.to_string(),
        }
    }
}

impl HandMemory for FileMemory {
    fn load(&mut self) -> Result<MemoryState, MemoryError> {
        match std::fs::read_to_string(&self.path) {
            Ok(t) => serde_json::from_str(&t).map_err(|e| self.err(e)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(MemoryState::default()),
            Err(e) => Err(self.err(e)),
        }
    }

    fn store(&mut self, state: &MemoryState) -> Result<(), MemoryError> {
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

/// [`HandMemory`] in memory only (for tools that must not persist, and tests).
#[derive(Debug, Clone, Default)]
pub struct VolatileMemory(pub MemoryState);

impl HandMemory for VolatileMemory {
    fn load(&mut self) -> Result<MemoryState, MemoryError> {
        Ok(self.0.clone())
    }
    fn store(&mut self, state: &MemoryState) -> Result<(), MemoryError> {
        self.0 = state.clone();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_memory_round_trips_and_starts_empty() {
        let dir = tempfile::tempdir().unwrap();
        let mut m = FileMemory::new(dir.path().join("sub/mem.json"));
        assert_eq!(m.load().unwrap(), MemoryState::default());
        let s = MemoryState {
            boot_id: Some(0xabc),
            next_seq: 17,
            pending: Some((16, "N16 TURN 5*00".into())),
        };
        m.store(&s).unwrap();
        assert_eq!(FileMemory::new(dir.path().join("sub/mem.json")).load().unwrap(), s);
    }

    #[test]
    fn corrupt_memory_is_an_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("mem.json");
        std::fs::write(&p, "{not json").unwrap();
        let e = FileMemory::new(&p).load().unwrap_err().to_string();
        assert!(e.contains("mem.json"), "{e}");
    }
}
