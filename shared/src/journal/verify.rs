//! Verification of a sequence of raw stored records.
//!
//! The journal is valid when its keys are exactly `1, 2, …, N` in order, every value
//! decodes ([`Record::decode`]: length, checksum, schema version) and carries the
//! sequence number of its key. [`Verifier`] checks one entry at a time (the store
//! streams its tree through it); [`verify`] runs it over a whole sequence and stops at
//! the first problem, saying at which sequence number it is.

use super::record::{Record, RecordError};

/// What is wrong with a stored entry.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CorruptionKind {
    /// The value does not decode.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// The key is not an 8-byte big-endian sequence number.
    #[error("key of {len} bytes is not a sequence number")]
    BadKey {
        /// Length of the key.
        len: usize,
    },
    /// Sequence numbers were skipped: `expected..found` are missing.
    #[error("gap: sequence number {expected} is missing, next present is {found}")]
    Gap {
        /// The number expected.
        expected: u64,
        /// The number found instead.
        found: u64,
    },
    /// A sequence number at or below one already seen.
    #[error("out of order: sequence number {found} after {previous}")]
    Reordered {
        /// Last good sequence number.
        previous: u64,
        /// The number found.
        found: u64,
    },
    /// The journal holds records and its tip file (journal-store's `tip`, created with the
    /// journal and durable before its first record) is missing: nothing witnesses how many
    /// records were acknowledged, and a `db` file cut short or put back from an older copy
    /// cannot be told from a whole one. The records themselves all verify.
    #[error(
        "the tip file is missing: the journal holds {records} records that verify, but nothing witnesses how many \
         were acknowledged (a db file cut short or put back from an older copy would look the same)"
    )]
    TipMissing {
        /// Records the journal holds.
        records: u64,
    },
    /// Records acknowledged are not stored: the journal's tip file (journal-store's
    /// `tip`) witnesses record `tip`, and the journal ends before it. sled recovers its log
    /// only up to the first stretch that does not verify: a damaged or replaced `db` file.
    #[error(
        "records {first} to {tip} are missing: the tip file witnesses record {tip} as acknowledged, and the \
         journal ends before it (sled recovered its log only this far: the db file is damaged or was replaced)"
    )]
    MissingTail {
        /// The first missing sequence number.
        first: u64,
        /// The last record acknowledged, by the tip file.
        tip: u64,
    },
    /// The record stored at the tip's sequence number is not the one acknowledged.
    #[error(
        "record {seq} has checksum {stored:#010x}, the tip file witnesses {witnessed:#010x} (the db file is damaged \
         or was replaced)"
    )]
    TipMismatch {
        /// The sequence number.
        seq: u64,
        /// The checksum stored in the record.
        stored: u32,
        /// The checksum the tip file holds.
        witnessed: u32,
    },
    /// The record stored under key `seq` says it is another sequence number.
    #[error("the record under key {key} carries sequence number {inner}")]
    KeyMismatch {
        /// The key.
        key: u64,
        /// The sequence number inside the record.
        inner: u64,
    },
}

/// A problem found by verification, and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("journal corrupt at sequence number {seq} (last good record: {last_good}): {kind}")]
pub struct Corruption {
    /// Sequence number where the problem is: the entry's key, or for an unreadable
    /// key the number that was expected there.
    pub seq: u64,
    /// Last good sequence number before it (0: none).
    pub last_good: u64,
    /// What is wrong.
    pub kind: CorruptionKind,
}

/// Streaming verifier: feed entries in stored (key) order.
#[derive(Debug, Clone, Default)]
pub struct Verifier {
    last_good: u64,
}

impl Verifier {
    /// A verifier expecting sequence number 1 first.
    pub fn new() -> Self {
        Self::default()
    }

    /// Last good sequence number so far (0: none).
    pub fn last_good(&self) -> u64 {
        self.last_good
    }

    /// Check one entry given by its raw key bytes (as stored) and value.
    pub fn push_raw(&mut self, key: &[u8], value: &[u8]) -> Result<Record, Corruption> {
        match <[u8; 8]>::try_from(key) {
            Ok(k) => self.push(u64::from_be_bytes(k), value),
            Err(_) => Err(self.corrupt(self.last_good + 1, CorruptionKind::BadKey { len: key.len() })),
        }
    }

    /// Check one entry stored under sequence number `key`.
    pub fn push(&mut self, key: u64, value: &[u8]) -> Result<Record, Corruption> {
        let expected = self.last_good + 1;
        if key > expected {
            return Err(self.corrupt(key, CorruptionKind::Gap { expected, found: key }));
        }
        if key < expected {
            return Err(self.corrupt(
                key,
                CorruptionKind::Reordered {
                    previous: self.last_good,
                    found: key,
                },
            ));
        }
        let record = Record::decode(value).map_err(|e| self.corrupt(key, e.into()))?;
        if record.seq != key {
            return Err(self.corrupt(key, CorruptionKind::KeyMismatch { key, inner: record.seq }));
        }
        self.last_good = key;
        Ok(record)
    }

    fn corrupt(&self, seq: u64, kind: CorruptionKind) -> Corruption {
        Corruption {
            seq,
            last_good: self.last_good,
            kind,
        }
    }
}

/// Result of [`verify`].
#[derive(Debug, Clone, PartialEq)]
pub struct Verified {
    /// The good records, in order (all of them when `corruption` is `None`).
    pub records: Vec<Record>,
    /// The first problem, if any.
    pub corruption: Option<Corruption>,
    /// Entries from the first bad one to the end (0 when valid).
    pub bad_entries: usize,
}

/// Verify a sequence of `(key, value)` entries in stored order.
pub fn verify<K: AsRef<[u8]>, V: AsRef<[u8]>>(entries: impl IntoIterator<Item = (K, V)>) -> Verified {
    let mut v = Verifier::new();
    let mut out = Verified {
        records: Vec::new(),
        corruption: None,
        bad_entries: 0,
    };
    for (k, val) in entries {
        if out.corruption.is_some() {
            out.bad_entries += 1;
            continue;
        }
        match v.push_raw(k.as_ref(), val.as_ref()) {
            Ok(r) => out.records.push(r),
            Err(c) => {
                out.corruption = Some(c);
                out.bad_entries = 1;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::journal::{Event, OperatorCommand};

    fn entries(n: u64) -> Vec<([u8; 8], Vec<u8>)> {
        (1..=n)
            .map(|s| {
                let r = Record::new(
                    s,
                    1000 + s,
                    Event::Operator {
                        command: OperatorCommand::Run,
                    },
                );
                (Record::key(s), r.encode())
            })
            .collect()
    }

    #[test]
    fn a_valid_sequence_verifies() {
        let v = verify(entries(5));
        assert_eq!(v.corruption, None);
        assert_eq!(v.records.len(), 5);
        assert_eq!(verify(Vec::<(Vec<u8>, Vec<u8>)>::new()).corruption, None);
    }

    #[test]
    fn bad_checksum_is_found_where_it_is() {
        let mut e = entries(5);
        e[2].1[10] ^= 0x01;
        let v = verify(e);
        let c = v.corruption.unwrap();
        assert_eq!((c.seq, c.last_good), (3, 2));
        assert!(
            matches!(c.kind, CorruptionKind::Record(RecordError::BadChecksum { .. })),
            "{c}"
        );
        assert_eq!(v.records.len(), 2);
        assert_eq!(v.bad_entries, 3);
        assert!(c.to_string().contains("sequence number 3"), "{c}");
    }

    #[test]
    fn gap_and_reorder_and_moved_record() {
        let mut e = entries(5);
        e.remove(2);
        let c = verify(e).corruption.unwrap();
        assert_eq!(c.kind, CorruptionKind::Gap { expected: 3, found: 4 });
        assert_eq!(c.seq, 4);

        let mut e = entries(5);
        e.swap(1, 2);
        let c = verify(e).corruption.unwrap();
        assert_eq!(c.kind, CorruptionKind::Gap { expected: 2, found: 3 });

        let mut e = entries(5);
        e.insert(3, e[1].clone());
        let c = verify(e).corruption.unwrap();
        assert_eq!(c.kind, CorruptionKind::Reordered { previous: 3, found: 2 });

        let mut e = entries(5);
        e[3].1 = e[1].1.clone();
        let c = verify(e).corruption.unwrap();
        assert_eq!(c.kind, CorruptionKind::KeyMismatch { key: 4, inner: 2 });
    }

    #[test]
    fn truncated_and_garbage_values_and_keys() {
        let mut e = entries(4);
        let len = e[3].1.len();
        e[3].1.truncate(len - 7);
        let c = verify(e).corruption.unwrap();
        assert_eq!(c.seq, 4);
        assert!(
            matches!(c.kind, CorruptionKind::Record(RecordError::Truncated { .. })),
            "{c}"
        );

        let mut e: Vec<(Vec<u8>, Vec<u8>)> = entries(3).into_iter().map(|(k, v)| (k.to_vec(), v)).collect();
        e.push((b"junk".to_vec(), b"garbage".to_vec()));
        let c = verify(e).corruption.unwrap();
        assert_eq!((c.seq, c.kind), (4, CorruptionKind::BadKey { len: 4 }));

        let mut e = entries(3);
        e[0].1 = b"\x00\x01\x02\x03 total garbage here".to_vec();
        let c = verify(e).corruption.unwrap();
        assert_eq!((c.seq, c.last_good), (1, 0));
    }
}
