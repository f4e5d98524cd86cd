//! Corrupt-journal tests: a flipped byte, a deleted key (gap), garbage, a cut value,
//! an impossible transition; refusal says where, truncation is explicit and loses
//! nothing (the dropped entries are in quarantine byte for byte).

mod common;
use common::{fast, truncating};
use journal_store::{Finding, JournalStore, RECORDS_TREE, ReadView, StoreError};
use shared::journal::{CorruptionKind, Event, Record, RecordError, synth};
use std::path::Path;

const N: u64 = 40;

fn build(dir: &Path) {
    let (mut j, _) = JournalStore::open(dir, fast()).unwrap();
    for e in synth::seeded(N as usize, 7).into_iter().take(N as usize) {
        j.append(e).unwrap();
    }
}

/// Change the stored entries directly in sled, as a disk or a bug would.
fn tamper(dir: &Path, f: impl FnOnce(&sled::Tree)) {
    let db = journal_store::open_sled(dir).unwrap();
    let t = db.open_tree(RECORDS_TREE).unwrap();
    f(&t);
    db.flush().unwrap();
}

fn refused(dir: &Path) -> (Finding, u64) {
    match JournalStore::open(dir, fast()) {
        Err(StoreError::Corrupt {
            finding, bad_entries, ..
        }) => (finding, bad_entries),
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("a corrupted journal was opened"),
    }
}

/// Truncate, check the report, the marker, the quarantine, and that it now opens.
fn truncate_and_check(dir: &Path, found_at: u64, last_good: u64, dropped: u64) {
    let marker_seq = last_good + 1;
    let before = ReadView::open(dir).unwrap();
    let (j, report) = JournalStore::open(dir, truncating()).unwrap();
    let t = report.truncation.expect("truncation reported");
    assert_eq!(
        (t.finding.seq(), t.dropped, t.marker_seq),
        (found_at, dropped, marker_seq)
    );
    assert_eq!(report.records, last_good);
    let marker = j.get(marker_seq).unwrap().unwrap();
    match marker.event {
        Event::JournalTruncated {
            last_good_seq,
            first_bad_seq,
            dropped: d,
            ..
        } => assert_eq!((last_good_seq, first_bad_seq, d), (last_good, found_at, dropped)),
        other => panic!("marker is {other:?}"),
    }
    assert_eq!(j.quarantined().unwrap().len() as u64, dropped);
    assert_eq!(j.state().truncations, 1);
    assert_eq!(before.records.len() as u64, last_good);
    drop(j);
    let (j, report) = JournalStore::open(dir, fast()).unwrap();
    assert_eq!(report.records, marker_seq);
    assert!(report.truncation.is_none());
    assert_eq!(j.quarantined().unwrap().len() as u64, dropped);
}

#[test]
fn flipped_byte_in_a_record_is_refused_at_its_seq_then_truncated() {
    let dir = tempfile::tempdir().unwrap();
    build(dir.path());
    let original = {
        let db = journal_store::open_sled(dir.path()).unwrap();
        db.open_tree(RECORDS_TREE)
            .unwrap()
            .get(Record::key(17))
            .unwrap()
            .unwrap()
            .to_vec()
    };
    tamper(dir.path(), |t| {
        let mut v = original.clone();
        let i = v.len() - 3;
        v[i] ^= 0x04;
        t.insert(Record::key(17), v).unwrap();
    });
    let (finding, bad) = refused(dir.path());
    assert_eq!((finding.seq(), finding.last_good(), bad), (17, 16, N - 16));
    assert!(
        matches!(&finding, Finding::Corrupt(c) if matches!(c.kind, CorruptionKind::Record(RecordError::BadChecksum { .. }))),
        "{finding}"
    );
    let err = JournalStore::open(dir.path(), fast()).err().unwrap().to_string();
    assert!(err.contains("sequence number 17") && err.contains("checksum"), "{err}");
    let view = ReadView::open(dir.path()).unwrap();
    assert_eq!(view.finding.as_ref().map(Finding::seq), Some(17));
    truncate_and_check(dir.path(), 17, 16, N - 16);
    // Nothing lost: the flipped entry itself is kept in quarantine, byte for byte but the flip.
    let (j, _) = JournalStore::open(dir.path(), fast()).unwrap();
    let q = j.quarantined().unwrap();
    assert_eq!(q[0].key, Record::key(17));
    assert_eq!(q[0].value.len(), original.len());
    assert_eq!(q[1].key, Record::key(18));
}

#[test]
fn deleted_key_is_a_gap() {
    let dir = tempfile::tempdir().unwrap();
    build(dir.path());
    tamper(dir.path(), |t| {
        t.remove(Record::key(20)).unwrap();
    });
    let (finding, bad) = refused(dir.path());
    assert_eq!((finding.seq(), finding.last_good(), bad), (21, 19, N - 20));
    assert!(matches!(&finding, Finding::Corrupt(c) if c.kind == CorruptionKind::Gap { expected: 20, found: 21 }));
    truncate_and_check(dir.path(), 21, 19, N - 20);
}

#[test]
fn garbage_value_key_and_cut_value_are_found() {
    let dir = tempfile::tempdir().unwrap();
    build(dir.path());
    tamper(dir.path(), |t| {
        t.insert(Record::key(N + 1), b"\x13\x37 garbage, not a record".to_vec())
            .unwrap();
    });
    let (finding, bad) = refused(dir.path());
    assert_eq!((finding.seq(), bad), (N + 1, 1));
    truncate_and_check(dir.path(), N + 1, N, 1);

    let dir = tempfile::tempdir().unwrap();
    build(dir.path());
    tamper(dir.path(), |t| {
        t.insert(b"zz", b"garbage".to_vec()).unwrap();
    });
    let (finding, _) = refused(dir.path());
    assert!(matches!(&finding, Finding::Corrupt(c) if c.kind == CorruptionKind::BadKey { len: 2 }));
    assert_eq!(finding.seq(), N + 1);

    let dir = tempfile::tempdir().unwrap();
    build(dir.path());
    tamper(dir.path(), |t| {
        let v = t.get(Record::key(N)).unwrap().unwrap();
        t.insert(Record::key(N), v[..v.len() / 2].to_vec()).unwrap();
    });
    let (finding, _) = refused(dir.path());
    assert!(
        matches!(&finding, Finding::Corrupt(c) if matches!(c.kind, CorruptionKind::Record(RecordError::Truncated { .. }))),
        "{finding}"
    );
    assert_eq!(finding.seq(), N);
}

#[test]
fn a_well_formed_impossible_record_is_inconsistent() {
    let dir = tempfile::tempdir().unwrap();
    build(dir.path());
    tamper(dir.path(), |t| {
        // A `done` for a step never started.
        let bogus = Record::new(
            N + 1,
            0,
            Event::InstructionDone {
                job: 999,
                step: 1,
                measured: Default::default(),
            },
        );
        t.insert(Record::key(N + 1), bogus.encode()).unwrap();
    });
    let (finding, _) = refused(dir.path());
    assert!(matches!(finding, Finding::Inconsistent { seq, last_good, .. } if seq == N + 1 && last_good == N));
}

#[test]
fn record_moved_under_another_key_is_found() {
    let dir = tempfile::tempdir().unwrap();
    build(dir.path());
    tamper(dir.path(), |t| {
        let v = t.get(Record::key(5)).unwrap().unwrap();
        t.insert(Record::key(9), v).unwrap();
    });
    let (finding, _) = refused(dir.path());
    assert!(matches!(&finding, Finding::Corrupt(c) if c.kind == CorruptionKind::KeyMismatch { key: 9, inner: 5 }));
}
