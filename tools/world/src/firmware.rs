//! The Arduino Nano's firmware, emulated: the device end of the hand's protocol
//! (`actors/hand/PROTOCOL.md`). It owns the motor and reads the thumb encoder and the
//! limit buttons of the [`Mechanics`].
//!
//! * Idempotence: the answers to the [`MEMORY`] highest sequence numbers are kept; a
//!   command repeated under a remembered number is answered from memory and never
//!   executed again. A number at least [`MEMORY`] below the highest seen is refused
//!   (`ERR stale`): it could have been answered and forgotten. A number inside the window
//!   that is not remembered was never received, and is executed (a resend of a lost line).
//! * `ID` moves nothing: it is answered afresh under any number (the host uses 0), never
//!   remembered nor refused, and reports the highest number this boot has seen.
//! * After a boot, `TURN` is refused (`ERR boot`, not remembered) until the host has
//!   sent `ID`: a host that missed the reset learns it before anything moves.
//! * The watchdog stops a turn when no byte has arrived for `watchdog`.
//! * A turn ends early when an engaged digit's limit button becomes pressed (`limit`)
//!   or when the encoder has not counted for [`STALL_COUNTS`] counts' worth of steps
//!   (`stall`).

use crate::Mechanics;
use hand::protocol::{Answer, Command, DecodeError, FirmwareLine, HostLine, Identity, TurnEnd};
use rand::Rng;
#[cfg(test)]
use rand::SeedableRng;
use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Answers remembered for repeated sequence numbers.
pub const MEMORY: usize = 32;
/// A turn whose encoder has not counted for this many counts' worth of steps is stalled.
pub const STALL_COUNTS: f64 = 8.0;
/// The firmware's version string.
pub const VERSION: &str = "1.0.0";

/// Constants of the emulated firmware.
#[derive(Debug, Clone, Copy)]
pub struct FirmwareConfig {
    /// Steps per mm.
    pub steps_per_mm: f64,
    /// Encoder counts per mm.
    pub counts_per_mm: f64,
    /// Watchdog.
    pub watchdog: Duration,
    /// Motor speed in steps per second of wall time (time scale applied).
    pub steps_per_s: f64,
    /// Reboot time in wall time (time scale applied).
    pub boot_time: Duration,
}

/// One executed `TURN` (the command log used by tests: each sequence number once).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Executed {
    /// Boot id of the firmware that executed it.
    pub boot_id: u32,
    /// Sequence number.
    pub seq: u64,
    /// Steps commanded.
    pub steps: i64,
}

#[derive(Debug, Clone)]
struct Turning {
    seq: u64,
    target: i64,
    issued: i64,
    start: Instant,
    lo0: u16,
    hi0: u16,
    last_count: i64,
    steps_since_count: i64,
    stall_after: Option<i64>,
}

/// The firmware's state.
#[derive(Debug)]
pub struct Firmware {
    cfg: FirmwareConfig,
    boot_id: u32,
    /// Thumb extension at boot: the encoder counts from there.
    base_mm: f64,
    highest: Option<u64>,
    memory: BTreeMap<u64, Answer>,
    identified: bool,
    turn: Option<Turning>,
    last_rx: Instant,
    booting_until: Option<Instant>,
    announce_boot: bool,
    log: Vec<Executed>,
}

impl Firmware {
    /// A freshly booted firmware.
    pub fn new(cfg: FirmwareConfig, mech: &Mechanics, boot_id: u32, now: Instant) -> Self {
        Self {
            cfg,
            boot_id,
            base_mm: mech.thumb_mm(),
            highest: None,
            memory: BTreeMap::new(),
            identified: false,
            turn: None,
            last_rx: now,
            booting_until: None,
            announce_boot: false,
            log: Vec::new(),
        }
    }

    /// The current boot id.
    pub fn boot_id(&self) -> u32 {
        self.boot_id
    }

    /// Every `TURN` executed so far (across resets).
    pub fn log(&self) -> &[Executed] {
        &self.log
    }

    /// Whether a turn is running.
    pub fn moving(&self) -> bool {
        self.turn.is_some()
    }

    /// The encoder count since boot.
    pub fn encoder(&self, mech: &Mechanics) -> i64 {
        ((mech.thumb_mm() - self.base_mm) * self.cfg.counts_per_mm + 1e-9).floor() as i64
    }

    /// A reset (brown-out, watchdog of the MCU, a DTR pulse): the motor stops, memory and
    /// encoder count are lost, a new boot id is drawn, and nothing is read while it boots.
    pub fn reset(&mut self, mech: &Mechanics, boot_id: u32, now: Instant) {
        self.boot_id = boot_id;
        self.base_mm = mech.thumb_mm();
        self.highest = None;
        self.memory.clear();
        self.identified = false;
        self.turn = None;
        self.booting_until = Some(now + self.cfg.boot_time);
        self.announce_boot = true;
    }

    /// Whether a `TURN` runs.
    pub fn turning(&self) -> bool {
        self.turn.is_some()
    }

    /// Whether the firmware is rebooting (bytes are not read).
    pub fn booting(&self, now: Instant) -> bool {
        self.booting_until.is_some_and(|t| now < t)
    }

    /// A byte arrived (any byte feeds the watchdog).
    pub fn heard(&mut self, now: Instant) {
        self.last_rx = now;
    }

    fn identity(&self) -> Identity {
        Identity {
            firmware: VERSION.into(),
            steps_per_mm: self.cfg.steps_per_mm,
            counts_per_mm: self.cfg.counts_per_mm,
            boot_id: self.boot_id,
            watchdog_ms: self.cfg.watchdog.as_millis() as u64,
            highest_seq: self.highest.unwrap_or(0),
        }
    }

    /// Keep the answer; forget the smallest numbers beyond [`MEMORY`] entries, so that
    /// every answered number inside the window is remembered.
    fn remember(&mut self, seq: u64, a: Answer) {
        self.memory.insert(seq, a);
        while self.memory.len() > MEMORY {
            self.memory.pop_first();
        }
    }

    /// Handle one received line; return the lines to send.
    pub fn handle(
        &mut self,
        raw: &[u8],
        mech: &mut Mechanics,
        stall_at: Option<f64>,
        now: Instant,
    ) -> Vec<FirmwareLine> {
        let line = match HostLine::decode(raw) {
            Ok(l) => l,
            Err(DecodeError::Checksum { seq, .. }) => return vec![FirmwareLine::Resend(seq)],
            Err(_) => return vec![FirmwareLine::Resend(None)],
        };
        let (seq, cmd) = match line {
            HostLine::KeepAlive => {
                return vec![FirmwareLine::Progress(self.turn.as_ref().map(|t| (t.seq, t.issued)))];
            }
            HostLine::Command { seq, cmd } => (seq, cmd),
        };
        if cmd == Command::Identify {
            // moves nothing: answered afresh whatever its number, never remembered
            self.identified = true;
            return vec![FirmwareLine::Reply {
                seq,
                answer: Answer::Identity(self.identity()),
            }];
        }
        if let Some(a) = self.memory.get(&seq) {
            return vec![FirmwareLine::Reply { seq, answer: a.clone() }];
        }
        if self.highest.is_some_and(|h| seq + MEMORY as u64 <= h) {
            return vec![FirmwareLine::Reply {
                seq,
                answer: Answer::Error("stale".into()),
            }];
        }
        if matches!(cmd, Command::Turn(_)) && !self.identified {
            return vec![FirmwareLine::Reply {
                seq,
                answer: Answer::Error("boot".into()),
            }];
        }
        self.highest = Some(self.highest.map_or(seq, |h| h.max(seq)));
        let mut out = Vec::new();
        let answer = match cmd {
            Command::Identify => Answer::Identity(self.identity()),
            Command::Encoder => Answer::Encoder(self.encoder(mech)),
            Command::Buttons => {
                let (lo, hi) = mech.buttons();
                Answer::Buttons { lo, hi }
            }
            Command::Stop => {
                if let Some(done) = self.finish(TurnEnd::Stopped, mech) {
                    out.push(done);
                }
                Answer::Ok
            }
            Command::Turn(_) if self.turn.is_some() => Answer::Error("busy".into()),
            Command::Turn(steps) => {
                self.log.push(Executed {
                    boot_id: self.boot_id,
                    seq,
                    steps,
                });
                let (lo0, hi0) = mech.buttons();
                let count = self.encoder(mech);
                self.turn = Some(Turning {
                    seq,
                    target: steps,
                    issued: 0,
                    start: now,
                    lo0,
                    hi0,
                    last_count: count,
                    steps_since_count: 0,
                    stall_after: stall_at.map(|f| (f * steps.unsigned_abs() as f64) as i64),
                });
                self.last_rx = now;
                if steps == 0 {
                    // accepted and done at once: the memory keeps the `DONE` (a host that
                    // asks again for this number, after a crash, must learn the outcome,
                    // not an `ACK` of a turn that no longer runs)
                    self.remember(seq, Answer::Accepted);
                    let done = self.finish(TurnEnd::Complete, mech);
                    out.push(FirmwareLine::Reply {
                        seq,
                        answer: Answer::Accepted,
                    });
                    out.extend(done);
                    return out;
                }
                Answer::Accepted
            }
        };
        self.remember(seq, answer.clone());
        out.insert(0, FirmwareLine::Reply { seq, answer });
        out
    }

    fn finish(&mut self, end: TurnEnd, mech: &Mechanics) -> Option<FirmwareLine> {
        let t = self.turn.take()?;
        let answer = Answer::Done {
            steps: t.issued * t.target.signum(),
            encoder: self.encoder(mech),
            end,
        };
        self.remember(t.seq, answer.clone());
        Some(FirmwareLine::Reply { seq: t.seq, answer })
    }

    /// Advance the motor to `now`; `miss` draws missed steps. Returns lines to send.
    pub fn advance<R: Rng>(&mut self, mech: &mut Mechanics, miss: f64, rng: &mut R, now: Instant) -> Vec<FirmwareLine> {
        let mut out = Vec::new();
        if self.announce_boot && !self.booting(now) {
            self.announce_boot = false;
            self.booting_until = None;
            out.push(FirmwareLine::Boot(self.boot_id));
        }
        let Some(t) = self.turn.as_mut() else {
            return out;
        };
        if now.duration_since(self.last_rx) > self.cfg.watchdog {
            out.extend(self.finish(TurnEnd::Watchdog, mech));
            return out;
        }
        let dir = t.target.signum();
        let total = t.target.abs();
        let due = ((now.duration_since(t.start).as_secs_f64() * self.cfg.steps_per_s) as i64).min(total);
        let step_mm = 1.0 / self.cfg.steps_per_mm;
        let stall_steps = (STALL_COUNTS * self.cfg.steps_per_mm / self.cfg.counts_per_mm).ceil() as i64;
        let base = self.base_mm;
        let cpm = self.cfg.counts_per_mm;
        let mut end = None;
        while t.issued < due {
            t.issued += 1;
            let stalled = t.stall_after.is_some_and(|s| t.issued > s);
            if !(stalled || (miss > 0.0 && rng.gen_bool(miss))) {
                mech.step(dir, step_mm);
            }
            let count = ((mech.thumb_mm() - base) * cpm + 1e-9).floor() as i64;
            if count != t.last_count {
                t.last_count = count;
                t.steps_since_count = 0;
            } else {
                t.steps_since_count += 1;
            }
            let (lo, hi) = mech.buttons();
            let newly = if dir > 0 { hi & !t.hi0 } else { lo & !t.lo0 };
            if newly != 0 {
                end = Some(TurnEnd::Limit);
                break;
            }
            if t.steps_since_count > stall_steps {
                end = Some(TurnEnd::Stall);
                break;
            }
        }
        if end.is_none() && t.issued >= total {
            end = Some(TurnEnd::Complete);
        }
        if let Some(e) = end {
            out.extend(self.finish(e, mech));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::{HandConfig, HandSpec};

    fn setup() -> (Firmware, Mechanics, Instant) {
        let spec = HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap();
        let mech = Mechanics::new(spec, &HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]));
        let cfg = FirmwareConfig {
            steps_per_mm: 100.0,
            counts_per_mm: 50.0,
            watchdog: Duration::from_millis(300),
            steps_per_s: 1000.0,
            boot_time: Duration::from_millis(10),
        };
        let now = Instant::now();
        (Firmware::new(cfg, &mech, 7, now), mech, now)
    }

    fn line(seq: u64, cmd: Command) -> Vec<u8> {
        HostLine::Command { seq, cmd }.encode().trim_end().as_bytes().to_vec()
    }

    #[test]
    fn a_repeated_number_is_answered_from_memory_and_moves_once() {
        let (mut fw, mut m, t0) = setup();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        assert!(matches!(
            fw.handle(&line(1, Command::Turn(100)), &mut m, None, t0)[0],
            FirmwareLine::Reply { answer: Answer::Error(ref w), .. } if w == "boot"
        ));
        fw.handle(&line(2, Command::Identify), &mut m, None, t0);
        fw.handle(&line(3, Command::Turn(100)), &mut m, None, t0);
        let done = fw.advance(&mut m, 0.0, &mut rng, t0 + Duration::from_millis(200));
        assert_eq!(done.len(), 1);
        let again = fw.handle(
            &line(3, Command::Turn(100)),
            &mut m,
            None,
            t0 + Duration::from_millis(250),
        );
        assert_eq!(again, done);
        fw.advance(&mut m, 0.0, &mut rng, t0 + Duration::from_millis(400));
        assert!((m.thumb_mm() - 81.0).abs() < 1e-9);
        assert_eq!(fw.log().len(), 1);
        // a lost line resent after a newer one is executed; a number far behind is stale
        fw.handle(&line(40, Command::Encoder), &mut m, None, t0);
        assert!(matches!(
            fw.handle(&line(4, Command::Encoder), &mut m, None, t0)[0],
            FirmwareLine::Reply { answer: Answer::Error(ref w), .. } if w == "stale"
        ));
        assert!(matches!(
            fw.handle(&line(39, Command::Encoder), &mut m, None, t0)[0],
            FirmwareLine::Reply {
                answer: Answer::Encoder(50),
                ..
            }
        ));
    }

    #[test]
    fn a_zero_step_turn_asked_again_is_answered_done() {
        let (mut fw, mut m, t0) = setup();
        fw.handle(&line(1, Command::Identify), &mut m, None, t0);
        let first = fw.handle(&line(2, Command::Turn(0)), &mut m, None, t0);
        assert!(
            matches!(
                first[0],
                FirmwareLine::Reply {
                    answer: Answer::Accepted,
                    ..
                }
            ),
            "{first:?}"
        );
        let done = first[1].clone();
        assert!(
            matches!(
                done,
                FirmwareLine::Reply {
                    seq: 2,
                    answer: Answer::Done { steps: 0, .. }
                }
            ),
            "{first:?}"
        );
        // a restarted host asks for its pending turn under the same number
        let again = fw.handle(&line(2, Command::Turn(0)), &mut m, None, t0 + Duration::from_millis(5));
        assert_eq!(again, vec![done]);
        assert_eq!(fw.log().len(), 1);
    }

    #[test]
    fn identify_is_never_stale_and_reports_the_highest_number() {
        let (mut fw, mut m, t0) = setup();
        let id = |fw: &mut Firmware, m: &mut Mechanics| match &fw.handle(&line(0, Command::Identify), m, None, t0)[0] {
            FirmwareLine::Reply {
                seq: 0,
                answer: Answer::Identity(i),
            } => i.highest_seq,
            other => panic!("{other:?}"),
        };
        assert_eq!(id(&mut fw, &mut m), 0);
        for seq in 1..=40 {
            fw.handle(&line(seq, Command::Encoder), &mut m, None, t0);
        }
        assert_eq!(id(&mut fw, &mut m), 40);
        assert_eq!(id(&mut fw, &mut m), 40, "asked again: the same, never `stale`");
        fw.reset(&m, 8, t0);
        assert_eq!(id(&mut fw, &mut m), 0);
    }

    #[test]
    fn the_watchdog_stops_a_silent_move_and_a_reset_forgets_everything() {
        let (mut fw, mut m, t0) = setup();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        fw.handle(&line(1, Command::Identify), &mut m, None, t0);
        fw.handle(&line(2, Command::Turn(5000)), &mut m, None, t0);
        let out = fw.advance(&mut m, 0.0, &mut rng, t0 + Duration::from_millis(301));
        assert!(matches!(
            out[0],
            FirmwareLine::Reply {
                answer: Answer::Done {
                    end: TurnEnd::Watchdog,
                    ..
                },
                ..
            }
        ));
        fw.reset(&m, 9, t0);
        assert_eq!(fw.encoder(&m), 0);
        assert!(fw.booting(t0 + Duration::from_millis(5)));
        let out = fw.advance(&mut m, 0.0, &mut rng, t0 + Duration::from_millis(11));
        assert_eq!(out, vec![FirmwareLine::Boot(9)]);
    }
}
