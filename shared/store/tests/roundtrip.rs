//! Any sequence of valid events survives encode → store → reopen → verify → fold
//! identically; refused events write nothing; device counters persist.

use journal_store::{Durability, JournalStore, OpenOptions, ReadView, Recovery, StoreError};
use proptest::prelude::*;
use shared::journal::{CellState, Event, OperatorCommand, Record, synth};

fn opts(durability: Durability) -> OpenOptions {
    OpenOptions {
        recovery: Recovery::Refuse,
        durability,
    }
}

fn store_all(dir: &std::path::Path, events: &[Event], durability: Durability) -> Vec<Record> {
    let (mut j, _) = JournalStore::open(dir, opts(durability)).unwrap();
    events.iter().map(|e| j.append(e.clone()).unwrap()).collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    #[test]
    fn valid_events_survive_store_reopen_verify_fold(choices in proptest::collection::vec(any::<u8>(), 0..300)) {
        let events = synth::events_from_choices(&choices);
        let expected_records: Vec<Record> =
            events.iter().enumerate().map(|(i, e)| Record::new(i as u64 + 1, 0, e.clone())).collect();
        let expected = CellState::fold(&expected_records).unwrap();

        let dir = tempfile::tempdir().unwrap();
        let written = store_all(dir.path(), &events, Durability::ProcessCrash);

        let view = ReadView::open(dir.path()).unwrap();
        prop_assert!(view.finding.is_none(), "{:?}", view.finding);
        prop_assert_eq!(&view.records, &written);
        prop_assert_eq!(&view.state, &expected);

        let (j, report) = JournalStore::open(dir.path(), opts(Durability::ProcessCrash)).unwrap();
        prop_assert_eq!(report.records, events.len() as u64);
        prop_assert!(report.truncation.is_none());
        prop_assert_eq!(j.state(), &expected);
        let reread: Vec<Event> = (1..=events.len() as u64).map(|s| j.get(s).unwrap().unwrap().event).collect();
        prop_assert_eq!(reread, events);
    }
}

#[test]
fn power_cut_durability_round_trips_too() {
    let dir = tempfile::tempdir().unwrap();
    let events = synth::seeded(300, 3);
    let written = store_all(dir.path(), &events, Durability::PowerCut);
    let view = ReadView::open(dir.path()).unwrap();
    assert!(view.finding.is_none());
    assert_eq!(view.records, written);
}

#[test]
fn refused_event_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (mut j, _) = JournalStore::open(dir.path(), opts(Durability::ProcessCrash)).unwrap();
    j.append(Event::Operator {
        command: OperatorCommand::Estop,
    })
    .unwrap();
    let e = j.append(Event::JobDone { job: 4 }).unwrap_err();
    assert!(
        matches!(
            e,
            StoreError::Rejected {
                kind: "job_done",
                seq: 2,
                ..
            }
        ),
        "{e}"
    );
    j.append(Event::Operator {
        command: OperatorCommand::Resume,
    })
    .unwrap();
    j.append(Event::HomingStarted { reason: "x".into() }).unwrap();
    let e = j
        .append(Event::HomingDone {
            measured: shared::HandConfig::new(vec![0.0], vec![f64::NAN]),
        })
        .unwrap_err();
    assert!(
        matches!(
            e,
            StoreError::Unencodable {
                kind: "homing_done",
                seq: 4,
                ..
            }
        ),
        "{e}"
    );
    drop(j);
    let (j, report) = JournalStore::open(dir.path(), opts(Durability::ProcessCrash)).unwrap();
    assert_eq!(report.records, 3);
    assert!(!j.state().estopped);
    assert!(j.state().hand.homing);
}

#[test]
fn hand_and_arm_counters_persist_across_reopen_and_boots() {
    let dir = tempfile::tempdir().unwrap();
    {
        let (mut j, _) = JournalStore::open(dir.path(), opts(Durability::PowerCut)).unwrap();
        assert_eq!(j.last_boot_id(), None);
        assert!(j.record_hand_boot(41, "fw 1").unwrap());
        assert_eq!(j.reserve_hand_seq(41).unwrap(), 1);
        assert_eq!(j.reserve_hand_seq(41).unwrap(), 2);
        assert!(matches!(j.reserve_hand_seq(40), Err(StoreError::Rejected { .. })));
        assert!(j.record_arm_boot(7, "sim arm").unwrap());
        assert_eq!(j.reserve_arm_seq(7).unwrap(), 1);
    }
    let (mut j, _) = JournalStore::open(dir.path(), opts(Durability::PowerCut)).unwrap();
    assert_eq!(j.last_boot_id(), Some(41));
    assert_eq!(j.last_arm_boot_id(), Some(7));
    assert_eq!(j.next_hand_seq(), 3);
    assert!(!j.record_hand_boot(41, "fw 1").unwrap(), "same boot id: no reset");
    assert_eq!(j.reserve_hand_seq(41).unwrap(), 3);
    assert!(j.record_hand_boot(42, "fw 1").unwrap(), "new boot id: reset detected");
    assert_eq!(j.reserve_hand_seq(42).unwrap(), 4, "never reused across boot ids");
    assert_eq!(j.reserve_arm_seq(7).unwrap(), 2);
    assert_eq!(j.next_arm_seq(), 3);
}

#[test]
fn a_reader_reads_while_the_writer_holds_the_journal() {
    let dir = tempfile::tempdir().unwrap();
    let (mut j, _) = JournalStore::open(dir.path(), opts(Durability::ProcessCrash)).unwrap();
    j.append(Event::Operator {
        command: OperatorCommand::Run,
    })
    .unwrap();
    let view = ReadView::open(dir.path()).unwrap();
    assert_eq!(view.records.len(), 1);
    j.append(Event::Operator {
        command: OperatorCommand::Stop,
    })
    .unwrap();
    assert_eq!(ReadView::open(dir.path()).unwrap().records.len(), 2);
}

#[test]
fn a_second_open_is_refused_while_the_first_holds_the_journal_and_reads_still_work() {
    let dir = tempfile::tempdir().unwrap();
    let first = store_all(dir.path(), &synth::seeded(5, 3), Durability::ProcessCrash);
    let (held, _) = JournalStore::open(dir.path(), opts(Durability::ProcessCrash)).unwrap();
    let err = JournalStore::open(dir.path(), opts(Durability::ProcessCrash))
        .err()
        .expect("a second writer");
    assert!(matches!(err, StoreError::Held { .. }), "{err}");
    assert!(err.to_string().contains("open in another process"), "{err}");
    assert_eq!(ReadView::open(dir.path()).unwrap().records, first);
    drop(held);
    assert_eq!(
        JournalStore::open(dir.path(), opts(Durability::ProcessCrash))
            .unwrap()
            .1
            .records,
        5
    );
}
