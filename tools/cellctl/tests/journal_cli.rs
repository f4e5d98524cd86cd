//! `cellctl journal DIR …` end to end: list, show, verify, export, tail -f, and verify
//! on a corrupted journal saying where.

use journal_store::{Durability, JournalStore, OpenOptions, RECORDS_TREE, Recovery};
use shared::journal::{Event, OperatorCommand, Record, synth};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn cellctl(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .arg("journal")
        .arg(dir)
        .args(args)
        .output()
        .unwrap()
}

fn store(dir: &Path) -> JournalStore {
    let opts = OpenOptions {
        recovery: Recovery::Refuse,
        durability: Durability::ProcessCrash,
    };
    JournalStore::open(dir, opts).unwrap().0
}

fn text(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn list_show_verify_export() {
    let dir = tempfile::tempdir().unwrap();
    let events = synth::seeded(60, 5);
    {
        let mut j = store(dir.path());
        for e in &events {
            j.append(e.clone()).unwrap();
        }
    }
    let n = events.len();
    let o = cellctl(dir.path(), &["list"]);
    assert!(o.status.success(), "{o:?}");
    assert_eq!(text(&o).lines().count(), n);
    assert!(text(&o).lines().next().unwrap().trim_start().starts_with("1  "));

    let o = cellctl(dir.path(), &["show", "3"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["seq"], 3);
    assert_eq!(v["event"]["kind"], events[2].kind());
    assert!(!cellctl(dir.path(), &["show", "9999"]).status.success());

    let o = cellctl(dir.path(), &["verify"]);
    assert!(o.status.success(), "{o:?}");
    assert!(text(&o).contains(&format!("{n} records")), "{}", text(&o));
    let next = text(&o)
        .lines()
        .find_map(|l| l.strip_prefix("next action on resume: "))
        .map(str::to_owned);
    let next: serde_json::Value = serde_json::from_str(&next.expect("a next action line")).unwrap();
    let records: Vec<_> = events
        .iter()
        .enumerate()
        .map(|(i, e)| Record::new(i as u64 + 1, 0, e.clone()))
        .collect();
    let folded = shared::journal::CellState::fold(&records).unwrap();
    assert_eq!(next, serde_json::to_value(folded.next_action()).unwrap());

    let o = cellctl(dir.path(), &["export", "--json"]);
    let all: Vec<serde_json::Value> = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(all.len(), n);
    assert_eq!(all[n - 1]["seq"], n as u64);
    let o = cellctl(dir.path(), &["export"]);
    assert_eq!(text(&o).lines().count(), n);

    let o = cellctl(dir.path(), &["tail", "-n", "5"]);
    assert_eq!(text(&o).lines().count(), 5);
}

#[test]
fn verify_says_where_a_corrupted_journal_breaks() {
    let dir = tempfile::tempdir().unwrap();
    {
        let mut j = store(dir.path());
        for e in synth::seeded(30, 9).into_iter().take(30) {
            j.append(e).unwrap();
        }
    }
    {
        let db = journal_store::open_sled(dir.path()).unwrap();
        let t = db.open_tree(RECORDS_TREE).unwrap();
        let mut v = t.get(Record::key(12)).unwrap().unwrap().to_vec();
        v[20] ^= 0x10;
        t.insert(Record::key(12), v).unwrap();
        db.flush().unwrap();
    }
    let o = cellctl(dir.path(), &["verify"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("sequence number 12") && err.contains("last good record: 11"),
        "{err}"
    );
    let o = cellctl(dir.path(), &["list"]);
    assert!(!o.status.success());
    assert_eq!(text(&o).lines().count(), 11);
    // `cellctl status` says so too, first, and fails: the state it shows is the good records' only.
    let o = Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .args(["status", "--state"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        text(&o).starts_with("JOURNAL DOES NOT VERIFY: journal corrupt at sequence number 12"),
        "{}",
        text(&o)
    );

    let o = cellctl(dir.path(), &["truncate"]);
    assert!(o.status.success(), "{o:?}");
    assert!(
        text(&o).contains("moved 19 entries to quarantine, marker journal_truncated at seq 12"),
        "{}",
        text(&o)
    );
    let o = cellctl(dir.path(), &["verify"]);
    assert!(o.status.success(), "{o:?}");
    assert!(
        text(&o).contains("12 records") && text(&o).contains("1 truncation"),
        "{}",
        text(&o)
    );
    let o = cellctl(dir.path(), &["show", "12"]);
    assert!(text(&o).contains("journal_truncated"));
}

/// `cellctl status --json` on a journal that cannot be read at all (no `db`, an unreadable
/// tip) still prints its one JSON object, every field null but why, and fails.
#[test]
fn status_json_of_an_unreadable_journal_is_still_one_object() {
    let dir = tempfile::tempdir().unwrap();
    {
        let mut j = store(dir.path());
        j.append(Event::Operator {
            command: OperatorCommand::Stop,
        })
        .unwrap();
    }
    std::fs::write(dir.path().join(journal_store::TIP_FILE), b"garbage").unwrap();
    let empty = tempfile::tempdir().unwrap();
    for (state, why) in [(dir.path(), "tip file"), (empty.path(), "no `db` file")] {
        let o = Command::new(env!("CARGO_BIN_EXE_cellctl"))
            .args(["status", "--json", "--state"])
            .arg(state)
            .output()
            .unwrap();
        assert!(!o.status.success(), "{state:?}");
        let v: serde_json::Value = serde_json::from_str(&text(&o)).unwrap_or_else(|e| panic!("{e}: {o:?}"));
        assert!(v["journal_error"].as_str().is_some_and(|e| e.contains(why)), "{v}");
        assert!(v["state"].is_null() && v["hand"].is_null(), "{v}");
        assert_eq!(v["actors"], serde_json::json!({}));
    }
}

/// Kills the child on drop, so a failing test never leaves `tail -f` running.
struct KillOnDrop(Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn tail_follow_prints_new_records_while_the_writer_holds_the_journal() {
    let dir = tempfile::tempdir().unwrap();
    let mut j = store(dir.path());
    j.append(Event::Operator {
        command: OperatorCommand::Run,
    })
    .unwrap();
    let mut child = KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_cellctl"))
            .arg("journal")
            .arg(dir.path())
            .args(["tail", "-f", "--poll-ms", "50"])
            .stdout(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let (tx, rx) = std::sync::mpsc::channel();
    let stdout = child.0.stdout.take().unwrap();
    std::thread::spawn(move || {
        for l in BufReader::new(stdout).lines() {
            if tx.send(l.unwrap()).is_err() {
                break;
            }
        }
    });
    let first = rx.recv_timeout(Duration::from_secs(20)).unwrap();
    assert!(first.contains("operator"), "{first}");
    j.append(Event::Operator {
        command: OperatorCommand::Stop,
    })
    .unwrap();
    j.append(Event::JobAccepted {
        job: 1,
        object: "005_tomato_soup_can".into(),
        fingertip_set: "soft".into(),
        object_height_mm: None,
    })
    .unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    let mut seen = Vec::new();
    while seen.len() < 2 && Instant::now() < deadline {
        if let Ok(l) = rx.recv_timeout(Duration::from_millis(200)) {
            seen.push(l);
        }
    }
    assert_eq!(seen.len(), 2, "{seen:?}");
    assert!(
        seen[0].trim_start().starts_with("2 ") && seen[1].contains("005_tomato_soup_can"),
        "{seen:?}"
    );
}
