//! A writer process killed with SIGKILL at seeded instants: every append it had
//! acknowledged is recovered, the journal verifies, and a reserved hand sequence number
//! is never handed out again.

use journal_store::{JournalStore, OpenOptions, ReadView};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

const DIR_ENV: &str = "JOURNAL_KILL_TEST_DIR";

/// Not a test by itself: the writer process the kill test spawns (it runs only with
/// `--ignored` and the directory in the environment).
#[test]
#[ignore = "helper process for killed_writer_loses_no_acknowledged_append"]
fn writer_helper() {
    let dir = std::env::var(DIR_ENV).expect("run by the kill test");
    let (mut j, _) = JournalStore::open(dir.as_ref(), OpenOptions::default()).unwrap();
    j.record_hand_boot(77, "kill-test").unwrap();
    loop {
        let seq = j.reserve_hand_seq(77).unwrap();
        // Printed only once the reservation is durable: this is the acknowledgement.
        println!("ack {seq}");
    }
}

struct KillOnDrop(Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn killed_writer_loses_no_acknowledged_append() {
    let dir = tempfile::tempdir().unwrap();
    let mut acked_max = 0;
    let mut rounds_with_acks = 0;
    for (round, kill_after) in [3usize, 40, 1, 17, 90].into_iter().enumerate() {
        let mut child = KillOnDrop(
            Command::new(std::env::current_exe().unwrap())
                .args([
                    "--ignored",
                    "--exact",
                    "writer_helper",
                    "--nocapture",
                    "--test-threads=1",
                ])
                .env(DIR_ENV, dir.path())
                .stdout(Stdio::piped())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        );
        let stdout = child.0.stdout.take().unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for l in BufReader::new(stdout).lines().map_while(Result::ok) {
                if let Some(n) = l.strip_prefix("ack ")
                    && tx.send(n.parse::<u64>().unwrap()).is_err()
                {
                    break;
                }
            }
        });
        let mut seen = 0;
        while seen < kill_after {
            let seq = rx.recv_timeout(Duration::from_secs(30)).expect("writer acknowledges");
            assert!(
                seq > acked_max,
                "round {round}: sequence number {seq} handed out again (max {acked_max})"
            );
            acked_max = seq;
            seen += 1;
        }
        child.0.kill().unwrap(); // SIGKILL, mid-stream
        child.0.wait().unwrap();
        // Acknowledgements already in the pipe count too.
        while let Ok(seq) = rx.try_recv() {
            acked_max = acked_max.max(seq);
        }
        rounds_with_acks += 1;
        let view = ReadView::open(dir.path()).unwrap();
        assert!(view.finding.is_none(), "round {round}: {:?}", view.finding);
        assert!(
            view.state.hand.next_seq > acked_max,
            "round {round}: acknowledged {acked_max}, journal's next is {}",
            view.state.hand.next_seq
        );
    }
    assert_eq!(rounds_with_acks, 5);
    let (j, _) = JournalStore::open(dir.path(), OpenOptions::default()).unwrap();
    assert!(j.next_hand_seq() > acked_max);
}
