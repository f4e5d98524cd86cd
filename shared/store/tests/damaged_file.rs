//! Damage to the journal's files themselves, not to its records through sled: a `db` file
//! cut short, zeroed, or with a sector overwritten. sled then recovers a shorter log whose
//! records all verify; the tip file ([`journal_store::TIP_FILE`]) is what tells. Each must
//! be refused (never opened as a shorter journal), read as corrupt by `ReadView`, left
//! untouched by the refusal, and truncated only explicitly, with the damaged file kept.

mod common;
use common::{fast, truncating};
use journal_store::{Finding, JournalStore, ReadView, StoreError, TIP_FILE};
use shared::journal::{CorruptionKind, Event, OperatorCommand, synth};
use std::path::Path;

const N: u64 = 60;

fn build(dir: &Path, seed: u64) {
    let (mut j, _) = JournalStore::open(dir, fast()).unwrap();
    for e in synth::seeded(N as usize, seed).into_iter().take(N as usize) {
        j.append(e).unwrap();
    }
}

fn damage(dir: &Path, how: &str) {
    let path = dir.join("db");
    let mut bytes = std::fs::read(&path).unwrap();
    match how {
        "cut" => bytes.truncate(100),
        "zeroed" => bytes.iter_mut().for_each(|b| *b = 0),
        "halved" => bytes.truncate(bytes.len() / 2),
        "sector" => {
            let at = bytes.len() / 3;
            bytes[at..at + 512].iter_mut().for_each(|b| *b ^= 0xA5);
        }
        other => panic!("no damage {other}"),
    }
    std::fs::write(&path, bytes).unwrap();
}

/// Every file of `dir` with its length and a hash of its bytes.
fn files(dir: &Path) -> Vec<(String, usize, u64)> {
    let mut out: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.file_type().unwrap().is_file())
        .map(|e| {
            let bytes = std::fs::read(e.path()).unwrap();
            let mut h = std::hash::DefaultHasher::new();
            std::hash::Hash::hash(&bytes, &mut h);
            let name = e.file_name().to_string_lossy().into_owned();
            (name, bytes.len(), std::hash::Hasher::finish(&h))
        })
        .collect();
    out.sort();
    out
}

#[test]
fn a_damaged_db_file_is_refused_not_opened_short_and_truncated_only_explicitly() {
    for how in ["cut", "zeroed", "halved", "sector"] {
        let dir = tempfile::tempdir().unwrap();
        build(dir.path(), 7);
        damage(dir.path(), how);
        let damaged = std::fs::read(dir.path().join("db")).unwrap();
        let before = files(dir.path());
        let err = match JournalStore::open(dir.path(), fast()) {
            Err(e @ StoreError::Corrupt { .. }) => e,
            Err(e) => panic!("{how}: unexpected error {e}"),
            Ok((j, _)) => panic!("{how}: opened with {} records of {N}", j.state().last_seq),
        };
        let StoreError::Corrupt { finding, .. } = &err else {
            unreachable!()
        };
        let text = err.to_string();
        println!("{how}: {text}");
        assert!(finding.last_good() < N, "{how}: {text}");
        if let Finding::Corrupt(c) = finding
            && let CorruptionKind::MissingTail { first, tip } = c.kind
        {
            assert_eq!((first, tip), (finding.last_good() + 1, N), "{how}");
            assert!(text.contains(&format!("records {first} to {N} are missing")), "{text}");
        }
        // The refusal wrote nothing.
        assert_eq!(files(dir.path()), before, "{how}: the refused open changed the files");
        let view = ReadView::open(dir.path()).unwrap();
        assert_eq!(view.finding.as_ref(), Some(finding), "{how}");
        // Explicit truncation: the marker says what was found, the damaged file is kept.
        let (j, report) = JournalStore::open(dir.path(), truncating()).unwrap();
        let t = report.truncation.expect("a truncation");
        assert_eq!(&t.finding, finding);
        let marker = j.get(t.marker_seq).unwrap().unwrap();
        let Event::JournalTruncated { reason, .. } = marker.event else {
            panic!("{how}: the marker is {:?}", marker.event)
        };
        if matches!(finding, Finding::Corrupt(c) if matches!(c.kind, CorruptionKind::MissingTail { .. } | CorruptionKind::TipMismatch { .. }))
        {
            let kept = dir.path().join(format!("db.damaged-{}", t.marker_seq));
            assert!(reason.contains(&kept.display().to_string()), "{reason}");
            assert!(
                std::fs::read(&kept).unwrap() == damaged,
                "{how}: the damaged bytes are not kept"
            );
        }
        drop(j);
        let (j, report) = JournalStore::open(dir.path(), fast()).unwrap();
        assert_eq!((report.records, j.state().truncations), (t.marker_seq, 1), "{how}");
    }
}

#[test]
fn another_journals_tip_is_a_mismatch_at_its_record() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    build(a.path(), 7);
    build(b.path(), 8);
    std::fs::copy(b.path().join(TIP_FILE), a.path().join(TIP_FILE)).unwrap();
    match JournalStore::open(a.path(), fast()) {
        Err(StoreError::Corrupt {
            finding: Finding::Corrupt(c),
            bad_entries,
            ..
        }) => {
            assert!(matches!(c.kind, CorruptionKind::TipMismatch { seq: N, .. }), "{c}");
            assert_eq!((c.seq, c.last_good, bad_entries), (N, N - 1, 1));
        }
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("opened under another journal's tip"),
    }
}

#[test]
fn an_unreadable_tip_is_refused_naming_the_file_and_a_missing_one_until_an_explicit_repair() {
    let dir = tempfile::tempdir().unwrap();
    build(dir.path(), 7);
    let tip = dir.path().join(TIP_FILE);
    let good = std::fs::read(&tip).unwrap();
    std::fs::write(&tip, b"not a tip").unwrap();
    for err in [
        JournalStore::open(dir.path(), fast()).err().expect("refused"),
        ReadView::open(dir.path()).expect_err("refused"),
    ] {
        let text = err.to_string();
        assert!(matches!(err, StoreError::TipUnreadable { .. }), "{text}");
        assert!(
            text.contains(&tip.display().to_string()) && text.contains("remove"),
            "{text}"
        );
    }
    std::fs::write(&tip, &good).unwrap();
    assert_eq!(JournalStore::open(dir.path(), fast()).unwrap().1.records, N);
    // Without a tip: its length is vouched for by nothing. Refused untouched, read as
    // corrupt, and taken only by an explicit repair, which drops nothing and witnesses it
    // from there (its marker makes the hand unknown: the cell homes it).
    std::fs::remove_file(&tip).unwrap();
    let before = files(dir.path());
    let refused = JournalStore::open(dir.path(), fast()).err().expect("refused");
    assert!(
        matches!(&refused, StoreError::Corrupt { finding: Finding::Corrupt(c), .. }
            if c.kind == CorruptionKind::TipMissing { records: N } && c.last_good == N),
        "{refused}"
    );
    assert!(refused.to_string().contains("the tip file is missing"), "{refused}");
    assert_eq!(files(dir.path()), before, "the refused open changed the files");
    let view = ReadView::open(dir.path()).unwrap();
    assert_eq!(view.records.len() as u64, N);
    assert!(view.finding.as_ref().is_some_and(|f| f.last_good() == N));
    let (mut j, report) = JournalStore::open(dir.path(), truncating()).unwrap();
    assert_eq!(report.records, N);
    let truncation = report.truncation.expect("a marker");
    assert_eq!((truncation.dropped, truncation.marker_seq), (0, N + 1));
    assert!(tip.is_file());
    assert_eq!(j.state().hand.config, None);
    j.append(Event::Operator {
        command: OperatorCommand::Stop,
    })
    .unwrap();
    drop(j);
    damage(dir.path(), "cut");
    let before = files(dir.path());
    match JournalStore::open(dir.path(), fast()) {
        Err(StoreError::Corrupt { finding, .. }) => assert_eq!(finding.last_good(), 0),
        // sled cannot even read this one (a snapshot names what the cut removed).
        Err(e @ StoreError::SledCorrupt { .. }) => {
            let text = e.to_string();
            assert!(text.contains("nothing was opened or changed"), "{text}");
        }
        Err(e) => panic!("unexpected error {e}"),
        Ok((j, _)) => panic!("opened with {} records", j.state().last_seq),
    }
    assert_eq!(files(dir.path()), before, "the refused open changed the files");
}

#[test]
fn a_snapshot_past_a_cut_log_is_set_aside_by_an_explicit_repair_only() {
    let dir = tempfile::tempdir().unwrap();
    build(dir.path(), 7);
    {
        // Reopened, sled writes a snapshot of where its log ends.
        let (mut j, _) = JournalStore::open(dir.path(), fast()).unwrap();
        j.append(Event::Operator {
            command: OperatorCommand::Stop,
        })
        .unwrap();
    }
    damage(dir.path(), "cut");
    let before = files(dir.path());
    let err = JournalStore::open(dir.path(), fast()).err().expect("refused");
    assert!(matches!(err, StoreError::SledCorrupt { .. }), "{err}");
    assert!(err.to_string().contains("sled's snapshots are set aside"), "{err}");
    assert_eq!(files(dir.path()), before, "the refused open changed the files");
    let snapshots: Vec<String> = before
        .iter()
        .map(|f| f.0.clone())
        .filter(|n| n.starts_with("snap."))
        .collect();
    assert!(!snapshots.is_empty());
    let (j, report) = JournalStore::open(dir.path(), truncating()).unwrap();
    let set_aside: Vec<String> = report
        .snapshots_set_aside
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        set_aside,
        snapshots.iter().map(|n| format!("set-aside.{n}")).collect::<Vec<_>>()
    );
    for name in &set_aside {
        assert!(dir.path().join(name).is_file(), "{name} is not kept");
    }
    let t = report.truncation.expect("a truncation");
    assert_eq!((t.finding.last_good(), t.marker_seq), (0, 1));
    let Event::JournalTruncated { reason, .. } = j.get(1).unwrap().unwrap().event else {
        panic!("no marker")
    };
    assert!(
        reason.contains("set aside as") && reason.contains("db.damaged-1"),
        "{reason}"
    );
    drop(j);
    let (_, report) = JournalStore::open(dir.path(), fast()).unwrap();
    assert_eq!(report.records, 1);
    // sled removes old snapshots as it writes new ones, never the set-aside ones.
    for name in &set_aside {
        assert!(dir.path().join(name).is_file(), "{name} is not kept");
    }
}
