//! The protocol's guarantees end to end, through the world's pseudo-terminal: the
//! firmware's watchdog, a host restarted with a turn in flight, and the encoder check of
//! the grasp's closing turn (contact within the grip travel, slip beyond it).
mod common;
use common::*;
use hand::protocol::{Answer, Command, FirmwareLine, HostLine, LineBuffer, TurnEnd};
use hand::{Belief, DriverError, FileMemory, HandMemory, TurnOutcome};
use shared::HandConfig;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

fn start() -> HandConfig {
    HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0])
}

/// A bare host on the line: write commands, read replies.
struct Raw {
    port: Box<dyn serialport::SerialPort>,
    rx: LineBuffer,
    /// Lines received but not looked at yet (one read can bring several).
    lines: std::collections::VecDeque<Vec<u8>>,
}

impl Raw {
    fn open(r: &Rig) -> Self {
        let port = hand::open_port(&r.section.port, r.section.baud, Duration::from_millis(5)).unwrap();
        Self {
            port,
            rx: LineBuffer::default(),
            lines: Default::default(),
        }
    }

    fn send(&mut self, seq: u64, cmd: Command) {
        let l = HostLine::Command { seq, cmd }.encode();
        self.port.write_all(l.as_bytes()).unwrap();
    }

    /// Read until a reply to `seq` matching `want`, for at most `limit`.
    fn until(&mut self, seq: u64, limit: Duration, want: impl Fn(&Answer) -> bool) -> Answer {
        let t = Instant::now();
        let mut buf = [0u8; 256];
        while t.elapsed() < limit {
            while let Some(raw) = self.lines.pop_front() {
                if let Ok(FirmwareLine::Reply { seq: s, answer }) = FirmwareLine::decode(&raw)
                    && s == seq
                    && want(&answer)
                {
                    return answer;
                }
            }
            let n = match self.port.read(&mut buf) {
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => 0,
                Err(e) => panic!("{e}"),
            };
            self.lines.extend(self.rx.push(&buf[..n]));
        }
        panic!("no matching reply to {seq} within {limit:?}");
    }
}

#[test]
fn the_watchdog_stops_a_move_when_the_host_falls_silent() {
    let r = rig(spec(), start(), "", 30, 1.0); // real time: 10 mm/s
    let mut h = Raw::open(&r);
    h.send(1, Command::Identify);
    h.until(1, Duration::from_secs(2), |a| matches!(a, Answer::Identity(_)));
    let t = Instant::now();
    h.send(2, Command::Turn(3000)); // 30 mm: 3 s at 10 mm/s; then silence
    let a = h.until(2, Duration::from_secs(3), |a| matches!(a, Answer::Done { .. }));
    let took = t.elapsed();
    let Answer::Done { steps, end, .. } = a else {
        unreachable!()
    };
    assert_eq!(end, TurnEnd::Watchdog);
    // watchdog_ms = 300 in the rig: the move ran about 0.3 s, 3 mm, not 30
    assert!(took < Duration::from_millis(900), "{took:?}");
    assert!((100..=900).contains(&steps), "{steps} steps issued");
    let moved = r.world.truth().d_mm[0] - 80.0;
    assert!((moved - steps as f64 / 100.0).abs() < 1e-6, "{moved}");
}

#[test]
fn a_host_restarted_with_a_turn_in_flight_learns_its_outcome_without_moving_again() {
    let r = rig(spec(), start(), "", 31, 5.0);
    let path = r.dir.path().join("mem.json");
    let d = r.driver(FileMemory::new(&path));
    let seq = d.next_seq();
    drop(d);
    // what the driver does for a turn, cut after the line left: reserve, persist, write, die
    let line = HostLine::Command {
        seq,
        cmd: Command::Turn(500),
    }
    .encode();
    let mut m = FileMemory::new(&path);
    m.load().unwrap();
    m.reserve(seq, Some(line.trim_end())).unwrap();
    {
        let mut h = Raw::open(&r);
        h.port.write_all(line.as_bytes()).unwrap();
        std::thread::sleep(Duration::from_millis(30));
    }
    std::thread::sleep(Duration::from_millis(150)); // the turn (5 mm at 50 mm/s) ends alone
    let mut d = r.driver(FileMemory::new(&path));
    assert!(d.boot_matched());
    assert!(d.next_seq() > seq, "the restarted host never reuses {seq}");
    let (s, a) = d.pending_outcome().unwrap().expect("the pending turn is remembered");
    assert_eq!(s, seq);
    assert!(
        matches!(
            a,
            Answer::Done {
                steps: 500,
                end: TurnEnd::Complete,
                ..
            }
        ),
        "{a:?}"
    );
    assert_eq!(r.world.command_log().len(), 1, "asked again, executed once");
    assert!((r.world.truth().d_mm[0] - 85.0).abs() < 1e-9);
    assert_eq!(FileMemory::new(&path).load().unwrap().pending, None);
    assert!(d.pending_outcome().unwrap().is_none());
    // and the next move is a new number, executed
    d.assume(Belief::known(&r.world.truth().to_config(), None)).unwrap();
    d.turn_mm(1.0, false).unwrap();
    assert_eq!(r.world.command_log().len(), 2);
}

#[test]
fn the_closing_turn_stopping_on_an_object_is_contact_within_the_grip_travel() {
    let r = rig(spec(), start(), "", 32, 40.0);
    let mut d = r.volatile();
    d.assume(Belief::known(&start(), None)).unwrap();
    // an object 12 mm under the thumb: the closing turn of 25 mm stops 13 mm short
    r.world.set_contact(&[Some(68.0), None, None]);
    let rep = d.turn_mm(-25.0, true).unwrap();
    let TurnOutcome::Contact { shortfall_mm } = rep.outcome else {
        panic!("{rep:?}")
    };
    assert!((shortfall_mm - 13.0).abs() <= 0.05, "{shortfall_mm}");
    let t = r.world.truth();
    assert_eq!(t.d_mm[0], 68.0);
    assert!(close(&t.d_mm, &d.belief().d_mm, 0.02 + 1e-9), "{t:?} {:?}", d.belief());
}

#[test]
fn a_shortfall_beyond_the_grip_travel_or_outside_a_grasp_is_slip() {
    let r = rig(spec(), start(), "", 33, 40.0);
    let mut d = r.volatile();
    d.assume(Belief::known(&start(), None)).unwrap();
    // grip_travel_mm = 20 (default): a 30 mm closing turn stopped after 5 mm is slip
    r.world.set_contact(&[Some(75.0), None, None]);
    match d.turn_mm(-30.0, true) {
        Err(DriverError::Slip {
            commanded_mm,
            measured_mm,
            measured,
        }) => {
            assert_eq!(commanded_mm, -30.0);
            assert!((measured_mm + 5.0).abs() <= 0.05, "{measured_mm}");
            let t = r.world.truth();
            assert!(close(&t.d_mm, &measured.d_mm, 0.02 + 1e-9), "{t:?} {measured:?}");
        }
        other => panic!("{other:?}"),
    }
    // the same stop on a turn that is not the grasp's closing turn is slip too
    d.turn_mm(10.0, false).unwrap();
    r.world.set_contact(&[Some(80.0), None, None]);
    assert!(matches!(d.turn_mm(-6.0, false), Err(DriverError::Slip { .. })));
    // and the guard checks the closing turn against the limits as if nothing were there
    r.world.set_contact(&[]);
    assert!(matches!(d.turn_mm(-60.0, true), Err(DriverError::Guard(_))));
}

#[test]
fn stop_ends_a_running_turn_and_a_repeated_stop_is_answered_from_memory() {
    let r = rig(spec(), start(), "", 34, 1.0);
    let mut h = Raw::open(&r);
    h.send(1, Command::Identify);
    h.until(1, Duration::from_secs(2), |a| matches!(a, Answer::Identity(_)));
    h.send(2, Command::Turn(2000));
    h.until(2, Duration::from_secs(1), |a| *a == Answer::Accepted);
    std::thread::sleep(Duration::from_millis(100));
    h.send(3, Command::Stop);
    h.until(3, Duration::from_secs(1), |a| *a == Answer::Ok);
    let Answer::Done { steps, end, .. } = h.until(2, Duration::from_secs(1), |a| matches!(a, Answer::Done { .. }))
    else {
        unreachable!()
    };
    assert_eq!(end, TurnEnd::Stopped);
    assert!(steps > 0 && steps < 2000, "{steps}");
    let d0 = r.world.truth().d_mm[0];
    // the same STOP and the same TURN again: answered from memory, nothing moves
    h.send(3, Command::Stop);
    h.until(3, Duration::from_secs(1), |a| *a == Answer::Ok);
    h.send(2, Command::Turn(2000));
    h.until(2, Duration::from_secs(1), |a| {
        matches!(
            a,
            Answer::Done {
                end: TurnEnd::Stopped,
                ..
            }
        )
    });
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(r.world.truth().d_mm[0], d0);
    assert_eq!(r.world.command_log().len(), 1);
}

#[test]
fn a_belief_that_the_buttons_contradict_is_a_disagreement() {
    let r = rig(spec(), start(), "", 35, 40.0);
    let truth = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 35.0, 125.0]);
    r.world.place(&truth, None);
    let mut d = r.volatile();
    d.assume(Belief::known(&truth, None)).unwrap();
    d.check_buttons().unwrap();
    // the journal says finger 1 is at 60 mm: its lower button says otherwise
    d.assume(Belief::known(&start(), None)).unwrap();
    match d.check_buttons() {
        Err(DriverError::Disagree {
            digit: 1,
            which: "lower",
            ..
        }) => {}
        other => panic!("{other:?}"),
    }
    let mut b = Belief::known(&truth, None);
    b.d_mm[2] = Some(100.0);
    d.assume(b).unwrap();
    let e = d.check_buttons().unwrap_err().to_string();
    assert!(e.contains("digit 2") && e.contains("upper"), "{e}");
}

#[test]
fn a_host_with_a_fresh_memory_continues_above_the_firmware_s_numbers() {
    let r = rig(spec(), start(), "", 36, 40.0);
    let mut a = r.volatile();
    for _ in 0..40 {
        a.read_encoder().unwrap();
    }
    let last = a.next_seq() - 1;
    drop(a);
    // a wiped state directory: the new host's memory starts at 1, the firmware is at `last`
    let mut b = r.volatile();
    assert!(!b.boot_matched(), "a fresh memory knows no boot id");
    assert_eq!(b.next_seq(), last + 1);
    b.assume(Belief::known(&start(), None)).unwrap();
    let rep = b.turn_mm(2.0, false).unwrap();
    assert_eq!(rep.outcome, TurnOutcome::Complete);
    let log = r.world.command_log();
    assert_eq!(log.len(), 1);
    assert!(log[0].seq > last, "{log:?}");
    assert!(
        (r.world.truth().d_mm[0] - 82.0).abs() < 1e-9,
        "the move was not swallowed"
    );
}

#[test]
fn firmware_constants_that_differ_from_the_config_are_refused_by_name() {
    let r = rig(spec(), start(), "", 37, 40.0);
    for (section, what) in [
        (
            shared::HandSection {
                steps_per_mm: 200.0,
                ..r.section.clone()
            },
            "steps_per_mm",
        ),
        (
            shared::HandSection {
                watchdog_ms: 600,
                ..r.section.clone()
            },
            "watchdog_ms",
        ),
    ] {
        match hand::Driver::open(
            hand::DriverConfig::from_section(&section),
            spec(),
            hand::VolatileMemory::default(),
        ) {
            Err(e @ DriverError::Mismatch { .. }) => assert!(e.to_string().contains(what), "{e}"),
            Err(e) => panic!("{e}"),
            Ok(_) => panic!("{what} accepted"),
        }
    }
}
