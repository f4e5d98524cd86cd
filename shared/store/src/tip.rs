//! The journal's tip: a witness, outside sled's log, of the last record acknowledged.
//!
//! sled recovers its log up to the first stretch that does not verify and drops the rest
//! without a word: a `db` file damaged on disk (a flipped sector, a file cut short, a
//! zeroed file, an older copy put back) opens as a *shorter* journal whose remaining
//! records all verify. Per-record checksums cannot see that, so after every acknowledged
//! append the store writes the record's sequence number and CRC-32 to the file `tip`
//! beside sled's files, and on open the journal must reach it: record `seq` stored, with
//! that checksum ([`check`]). A journal that falls short is refused like any other
//! corrupted journal (`CorruptionKind::MissingTail`, `CorruptionKind::TipMismatch`).
//!
//! The tip is a *lower bound*: it is written only once its record is durable, so whatever
//! of it reaches the disk names a record that is there. It is not synced on every append
//! (that would double an append's cost): a power cut may leave it a few seconds behind
//! (the kernel's write-back interval), which only narrows what is checked. A truncation,
//! which lowers it on purpose, syncs it.
//!
//! Format: two slots of [`SLOT`] bytes (at 0 and at 512, so that a torn sector spoils at
//! most one), each `magic ‖ generation ‖ seq ‖ crc32 of the record ‖ crc32 of the slot`,
//! big-endian; writes alternate slots, in place, and the reader takes the slot that
//! verifies with the highest generation. A write torn by a power cut leaves the other slot
//! with the previous tip.

use crate::StoreError;
use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

/// Name of the tip file in the journal directory.
pub const TIP_FILE: &str = "tip";

/// Bytes of a slot: magic (8), generation (8), seq (8), record crc (4), slot crc (4).
const SLOT: usize = 32;
/// Offset of the second slot (another sector than the first).
const SECOND: u64 = 512;
const MAGIC: &[u8; 8] = b"HCJTIP01";

/// What the tip witnesses: the last acknowledged record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Mark {
    /// Its sequence number (0: no record yet).
    pub seq: u64,
    /// The CRC-32 stored in its value ([`shared::journal::Record::stored_crc`]).
    pub crc: u32,
}

impl Mark {
    /// The mark of a stored record value.
    pub fn of(seq: u64, value: &[u8]) -> Self {
        Self {
            seq,
            crc: shared::journal::Record::stored_crc(value).unwrap_or(0),
        }
    }
}

/// The open tip file.
pub(crate) struct Tip {
    path: PathBuf,
    file: File,
    generation: u64,
}

fn encode(generation: u64, m: Mark) -> [u8; SLOT] {
    let mut s = [0u8; SLOT];
    s[..8].copy_from_slice(MAGIC);
    s[8..16].copy_from_slice(&generation.to_be_bytes());
    s[16..24].copy_from_slice(&m.seq.to_be_bytes());
    s[24..28].copy_from_slice(&m.crc.to_be_bytes());
    let crc = crc32fast::hash(&s[..28]);
    s[28..].copy_from_slice(&crc.to_be_bytes());
    s
}

fn decode(s: &[u8]) -> Option<(u64, Mark)> {
    if s.len() < SLOT || &s[..8] != MAGIC || crc32fast::hash(&s[..28]).to_be_bytes() != s[28..SLOT] {
        return None;
    }
    let u64_at = |i: usize| u64::from_be_bytes(s[i..i + 8].try_into().expect("8 bytes"));
    let crc = u32::from_be_bytes(s[24..28].try_into().expect("4 bytes"));
    Some((u64_at(8), Mark { seq: u64_at(16), crc }))
}

/// Why a tip file cannot be read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Unreadable {
    /// Neither slot verifies.
    NoSlot {
        /// The file's length.
        len: u64,
    },
}

impl std::fmt::Display for Unreadable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Unreadable::NoSlot { len } => write!(f, "neither of its slots verifies ({len} bytes)"),
        }
    }
}

/// Read the tip file of `dir`: the generation and mark of its newest slot that verifies,
/// `None` when there is no tip file; one whose slots all fail is refused
/// ([`StoreError::TipUnreadable`]).
pub(crate) fn read(dir: &Path) -> Result<Option<(u64, Mark)>, StoreError> {
    let path = dir.join(TIP_FILE);
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(StoreError::Io { path, source }),
    };
    let slots = [bytes.get(..SLOT), bytes.get(SECOND as usize..SECOND as usize + SLOT)];
    match slots.into_iter().flatten().filter_map(decode).max_by_key(|(g, _)| *g) {
        Some(best) => Ok(Some(best)),
        None => Err(StoreError::TipUnreadable {
            path,
            problem: Unreadable::NoSlot {
                len: bytes.len() as u64,
            },
        }),
    }
}

impl Tip {
    /// Open the tip file of `dir`, whose newest slot has `generation`.
    pub(crate) fn open(dir: &Path, generation: u64) -> Result<Self, StoreError> {
        let path = dir.join(TIP_FILE);
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(&path)
            .map_err(StoreError::io(&path))?;
        Ok(Self { path, file, generation })
    }

    /// Create the tip file of `dir` holding `mark` in both slots: written and synced under a
    /// temporary name, then renamed, so that a power cut leaves either no tip file or a whole
    /// one (the directory entry is synced by the store's next sync).
    pub(crate) fn create(dir: &Path, mark: Mark) -> Result<Self, StoreError> {
        let (path, tmp) = (dir.join(TIP_FILE), dir.join(format!("{TIP_FILE}.new")));
        let mut bytes = vec![0u8; SECOND as usize + SLOT];
        bytes[..SLOT].copy_from_slice(&encode(0, mark));
        bytes[SECOND as usize..].copy_from_slice(&encode(1, mark));
        std::fs::write(&tmp, &bytes).map_err(StoreError::io(&tmp))?;
        File::open(&tmp)
            .and_then(|f| f.sync_data())
            .map_err(StoreError::io(&tmp))?;
        std::fs::rename(&tmp, &path).map_err(StoreError::io(&path))?;
        // The rename durable too, before any record is appended: a journal with records and
        // no tip has then lost it (`CorruptionKind::TipMissing`), never a power cut.
        File::open(dir)
            .and_then(|d| d.sync_all())
            .map_err(StoreError::io(dir))?;
        Self::open(dir, 1)
    }

    /// Write `mark` to the older slot (not synced; see the module documentation).
    pub(crate) fn write(&mut self, mark: Mark) -> Result<(), StoreError> {
        let generation = self.generation + 1;
        let at = if generation.is_multiple_of(2) { 0 } else { SECOND };
        self.file
            .write_all_at(&encode(generation, mark), at)
            .map_err(StoreError::io(&self.path))?;
        self.generation = generation;
        Ok(())
    }

    /// Make the last write durable.
    pub(crate) fn sync(&self) -> Result<(), StoreError> {
        self.file.sync_data().map_err(StoreError::io(&self.path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_newest_slot_that_verifies_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(TIP_FILE);
        let m = |seq| Mark {
            seq,
            crc: seq as u32 * 7,
        };
        let mut tip = Tip::create(dir.path(), m(3)).unwrap();
        assert_eq!(read(dir.path()).unwrap(), Some((1, m(3))));
        tip.write(m(4)).unwrap();
        tip.write(m(5)).unwrap();
        assert_eq!(read(dir.path()).unwrap(), Some((3, m(5))));
        // The newest slot torn: the previous tip, from the other slot.
        let mut bytes = std::fs::read(&path).unwrap();
        bytes[SECOND as usize + 20] ^= 0xFF;
        std::fs::write(&path, &bytes).unwrap();
        assert_eq!(read(dir.path()).unwrap(), Some((2, m(4))));
        // Both spoiled; none at all.
        bytes[5] ^= 0x01;
        std::fs::write(&path, &bytes).unwrap();
        assert!(matches!(
            read(dir.path()),
            Err(StoreError::TipUnreadable {
                problem: Unreadable::NoSlot { len: 544 },
                ..
            })
        ));
        std::fs::remove_file(&path).unwrap();
        assert_eq!(read(dir.path()).unwrap(), None);
    }
}
