//! A journal record and its byte encoding.
//!
//! Stored value of one record: `crc32 (4 bytes) ‖ len (4 bytes) ‖ payload`, both
//! big-endian, where the payload is the JSON object
//! `{"seq":…,"t_unix_ms":…,"event":{"version":…,"kind":…,…}}`, `len` its length in
//! bytes, and the CRC-32 (IEEE, `crc32fast`) covers `len ‖ payload`, the sequence
//! number included, so a record moved under another key is detected as well. The length
//! tells a cut record (fewer bytes than declared) from a damaged one. The store keys
//! records by the big-endian `u64` sequence number, so keys sort in sequence order.

use super::event::{EVENT_VERSION, Event, Versioned, VersionedRef};
use serde::{Deserialize, Serialize};

/// Bytes of the header: the checksum and the payload's length.
pub const HEADER_LEN: usize = 8;

/// One journal record: a sequence number (monotonic and gapless from 1), the wall time
/// it was written, and the event.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Sequence number, 1-based, gapless.
    pub seq: u64,
    /// Wall time of the append, milliseconds since the Unix epoch (informative; the
    /// order of the journal is the sequence number's, never the clock's).
    pub t_unix_ms: u64,
    /// What happened.
    pub event: Event,
}

/// Why bytes do not decode into a [`Record`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RecordError {
    /// The value ends early: shorter than its header, or than the length it declares.
    #[error("truncated record ({len} bytes present, {declared} declared)")]
    Truncated {
        /// Bytes present.
        len: usize,
        /// Bytes the header declares (header included; 0 when the header itself is cut).
        declared: usize,
    },
    /// More bytes than the header declares.
    #[error("record of {len} bytes where {declared} are declared")]
    TrailingBytes {
        /// Bytes present.
        len: usize,
        /// Bytes declared (header included).
        declared: usize,
    },
    /// The stored checksum differs from the payload's.
    #[error("checksum mismatch: stored {stored:#010x}, computed {computed:#010x}")]
    BadChecksum {
        /// CRC-32 stored in the value.
        stored: u32,
        /// CRC-32 of the payload present.
        computed: u32,
    },
    /// The checksum holds but the payload is not a record of this schema.
    #[error("undecodable record: {message}")]
    Undecodable {
        /// The decoder's message.
        message: String,
    },
    /// The event was written by a newer schema than this reader knows.
    #[error("event version {version} is newer than this reader's {EVENT_VERSION}")]
    UnsupportedVersion {
        /// Version found.
        version: u32,
    },
}

#[derive(Serialize)]
struct PayloadRef<'a> {
    seq: u64,
    t_unix_ms: u64,
    event: VersionedRef<'a>,
}

#[derive(Deserialize)]
struct Payload {
    seq: u64,
    t_unix_ms: u64,
    event: Versioned,
}

#[derive(Deserialize)]
struct VersionProbe {
    event: VersionOnly,
}

#[derive(Deserialize)]
struct VersionOnly {
    version: u32,
}

impl Record {
    /// A record (not yet encoded).
    pub fn new(seq: u64, t_unix_ms: u64, event: Event) -> Self {
        Self { seq, t_unix_ms, event }
    }

    /// The JSON payload (without the checksum), as checksummed.
    pub fn payload_json(&self) -> String {
        serde_json::to_string(&PayloadRef {
            seq: self.seq,
            t_unix_ms: self.t_unix_ms,
            event: VersionedRef {
                version: EVENT_VERSION,
                event: &self.event,
            },
        })
        .expect("a record always serialises (no maps with non-string keys)")
    }

    /// The stored value: checksum, length, payload.
    pub fn encode(&self) -> Vec<u8> {
        seal(self.payload_json().as_bytes())
    }

    /// The store key of sequence number `seq` (big-endian, so keys sort by sequence).
    pub fn key(seq: u64) -> [u8; 8] {
        seq.to_be_bytes()
    }

    /// The checksum a stored value carries (its first 4 bytes, see [`Record::encode`]), without
    /// checking it; `None` for a value too short to hold one.
    pub fn stored_crc(value: &[u8]) -> Option<u32> {
        Some(u32::from_be_bytes(value.get(..4)?.try_into().expect("4 bytes")))
    }

    /// Decode a stored value, checking its checksum and schema version.
    pub fn decode(value: &[u8]) -> Result<Self, RecordError> {
        if value.len() < HEADER_LEN {
            return Err(RecordError::Truncated {
                len: value.len(),
                declared: 0,
            });
        }
        let stored = Self::stored_crc(value).expect("a value of HEADER_LEN bytes");
        let declared = u32::from_be_bytes(value[4..8].try_into().expect("4 bytes")) as usize + HEADER_LEN;
        let computed = crc32fast::hash(&value[4..]);
        if stored != computed {
            // A length that the checksum does not vouch for is only a hint, but a value
            // shorter than it declares is what a cut record looks like.
            return Err(if value.len() < declared {
                RecordError::Truncated {
                    len: value.len(),
                    declared,
                }
            } else {
                RecordError::BadChecksum { stored, computed }
            });
        }
        if value.len() != declared {
            return Err(RecordError::TrailingBytes {
                len: value.len(),
                declared,
            });
        }
        let payload = &value[HEADER_LEN..];
        let undecodable = |e: serde_json::Error| RecordError::Undecodable { message: e.to_string() };
        let probe: VersionProbe = serde_json::from_slice(payload).map_err(undecodable)?;
        if probe.event.version > EVENT_VERSION {
            return Err(RecordError::UnsupportedVersion {
                version: probe.event.version,
            });
        }
        let p: Payload = serde_json::from_slice(payload).map_err(undecodable)?;
        Ok(Record {
            seq: p.seq,
            t_unix_ms: p.t_unix_ms,
            event: p.event.event,
        })
    }

    /// The record as one JSON object `{"seq","t_unix_ms","crc32","event"}` (export form).
    pub fn to_json(&self) -> serde_json::Value {
        let payload = self.payload_json();
        let mut v: serde_json::Value = serde_json::from_str(&payload).expect("own JSON");
        let crc = Self::stored_crc(&seal(payload.as_bytes())).expect("a sealed value");
        v["crc32"] = format!("{crc:08x}").into();
        v
    }
}

/// `crc32 ‖ len ‖ payload`, the CRC over `len ‖ payload`.
fn seal(payload: &[u8]) -> Vec<u8> {
    let len = u32::try_from(payload.len()).expect("a record under 4 GiB");
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(&[0; 4]);
    out.extend_from_slice(&len.to_be_bytes());
    out.extend_from_slice(payload);
    let crc = crc32fast::hash(&out[4..]);
    out[..4].copy_from_slice(&crc.to_be_bytes());
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::HandConfig;

    fn sample() -> Record {
        Record::new(
            7,
            1_700_000_000_123,
            Event::HomingDone {
                measured: HandConfig::new(vec![0.0, 120.0, 240.0], vec![12.5, 80.25, 100.0]),
            },
        )
    }

    #[test]
    fn encode_decode_round_trip() {
        let r = sample();
        assert_eq!(Record::decode(&r.encode()).unwrap(), r);
        assert!(
            r.payload_json()
                .starts_with(r#"{"seq":7,"t_unix_ms":1700000000123,"event":{"version":1,"kind":"homing_done""#)
        );
    }

    #[test]
    fn flipped_byte_is_a_bad_checksum() {
        let mut v = sample().encode();
        let i = v.len() / 2;
        v[i] ^= 0x20;
        assert!(matches!(Record::decode(&v), Err(RecordError::BadChecksum { .. })));
        let mut v = sample().encode();
        v[0] ^= 1;
        assert!(matches!(Record::decode(&v), Err(RecordError::BadChecksum { .. })));
        for i in [v.len() - 1, v.len() - 2, 9] {
            let mut v = sample().encode();
            v[i] ^= 0x04;
            assert!(
                matches!(Record::decode(&v), Err(RecordError::BadChecksum { .. })),
                "byte {i}"
            );
        }
    }

    #[test]
    fn cut_value_is_truncated() {
        let v = sample().encode();
        assert_eq!(
            Record::decode(&v[..3]),
            Err(RecordError::Truncated { len: 3, declared: 0 })
        );
        assert_eq!(
            Record::decode(&v[..v.len() - 5]),
            Err(RecordError::Truncated {
                len: v.len() - 5,
                declared: v.len()
            })
        );
        let mut longer = v.clone();
        longer.push(b' ');
        assert!(matches!(Record::decode(&longer), Err(RecordError::BadChecksum { .. })));
    }

    #[test]
    fn valid_checksum_over_foreign_payload_is_undecodable_or_newer() {
        let seal = |payload: &str| seal(payload.as_bytes());
        let v = seal(r#"{"seq":1,"t_unix_ms":0,"event":{"version":1,"kind":"teleport"}}"#);
        assert!(matches!(Record::decode(&v), Err(RecordError::Undecodable { .. })));
        let v = seal(r#"{"seq":1,"t_unix_ms":0,"event":{"version":9,"kind":"job_started","job":1}}"#);
        assert_eq!(Record::decode(&v), Err(RecordError::UnsupportedVersion { version: 9 }));
    }

    #[test]
    fn export_json_has_the_checksum() {
        let r = sample();
        let v = r.to_json();
        assert_eq!(v["seq"], 7);
        assert_eq!(v["event"]["kind"], "homing_done");
        let crc = u32::from_str_radix(v["crc32"].as_str().unwrap(), 16).unwrap();
        assert_eq!(crc.to_be_bytes(), r.encode()[..4]);
    }
}
