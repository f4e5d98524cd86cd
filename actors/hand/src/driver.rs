//! The hand driver: the host end of `PROTOCOL.md` over a real serial port.
//!
//! * Every command gets the next sequence number, persisted (with the command, for a
//!   turn) in the [`HandMemory`] BEFORE it is written; a lost or damaged line is sent
//!   again under the SAME number, which the firmware answers from its memory, so a
//!   motion never runs twice.
//! * An I/O error or `retries` silent timeouts close the port and reopen it (an unplug
//!   and re-plug); after reopening, the driver identifies first. A boot id different
//!   from the persisted one means the Arduino was reset (the encoder count is lost):
//!   the belief is forgotten and [`DriverError::Reset`] is returned; the interrupted
//!   command is NOT sent to the new firmware.
//! * The port is opened by [`open_port`]: DTR is never written and `HUPCL` is cleared,
//!   so the driver never pulses the Nano's reset line when it closes and reopens the
//!   port; Linux still raises DTR at the first open after a plug-in, which is why the
//!   boot id, not the opening, decides whether the encoder is trusted.
//! * After every turn the thumb encoder is compared with the steps issued: a difference
//!   above `slip_tolerance_mm` is a slip fault ([`DriverError::Slip`]) carrying the
//!   measured belief; during a grasp's closing turn a shortfall up to `grip_travel_mm`
//!   is contact ([`TurnOutcome::Contact`]).

use crate::memory::{HandMemory, MemoryError, MemoryState};
use crate::protocol::{Answer, Command, FirmwareLine, HostLine, IDENTIFY_SEQ, Identity, LineBuffer, TurnEnd};
use crate::{Belief, GuardError, guard};
use shared::{HandSection, HandSpec};
use std::io::{ErrorKind, Read, Write};
use std::time::{Duration, Instant};

/// The driver's settings, from `[hand]` of the cell config.
#[derive(Debug, Clone)]
pub struct DriverConfig {
    /// Serial device path.
    pub port: String,
    /// Baud rate.
    pub baud: u32,
    /// Wait for a reply before sending the same line again.
    pub reply_timeout: Duration,
    /// Resends before reconnecting.
    pub retries: u32,
    /// How long to keep reopening the port.
    pub reconnect_timeout: Duration,
    /// Keep-alive period during a turn.
    pub keepalive: Duration,
    /// Steps per mm expected from the firmware.
    pub steps_per_mm: f64,
    /// Encoder counts per mm expected from the firmware.
    pub counts_per_mm: f64,
    /// Slip tolerance, mm.
    pub slip_tolerance_mm: f64,
    /// Grip travel, mm.
    pub grip_travel_mm: f64,
    /// The firmware's watchdog expected from `ID` (the keep-alive period is chosen
    /// against it).
    pub watchdog: Duration,
}

impl DriverConfig {
    /// From the `[hand]` table.
    pub fn from_section(h: &HandSection) -> Self {
        Self {
            port: h.port.clone(),
            baud: h.baud,
            reply_timeout: Duration::from_millis(h.reply_timeout_ms),
            retries: h.retries,
            reconnect_timeout: Duration::from_millis(h.reconnect_timeout_ms),
            keepalive: Duration::from_millis(h.keepalive_ms),
            steps_per_mm: h.steps_per_mm,
            counts_per_mm: h.encoder_counts_per_mm,
            watchdog: Duration::from_millis(h.watchdog_ms),
            slip_tolerance_mm: h.slip_tolerance_mm,
            grip_travel_mm: h.grip_travel_mm,
        }
    }
}

/// Errors of the driver; each says what to do next.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DriverError {
    /// The port could not be opened within `reconnect_timeout`.
    #[error("serial port {port}: {message}")]
    Port {
        /// The device path.
        port: String,
        /// The last error.
        message: String,
    },
    /// The firmware's boot id changed: it was reset; the configuration is unknown.
    #[error("the hand's firmware was reset (boot id {old} -> {new:08x}); the configuration is unknown: home the hand")]
    Reset {
        /// The boot id persisted before (`none` on a fresh memory).
        old: String,
        /// The new boot id.
        new: u32,
    },
    /// The firmware's constants differ from the config's.
    #[error("firmware reports {what} = {got}, the config says {want}")]
    Mismatch {
        /// Which constant.
        what: &'static str,
        /// Reported.
        got: f64,
        /// Configured.
        want: f64,
    },
    /// The guard refused the turn.
    #[error("turn refused by the safety guard: {0}")]
    Guard(#[from] GuardError),
    /// The encoder disagrees with the steps issued beyond the tolerance.
    #[error(
        "slip: commanded {commanded_mm:.3} mm, encoder measured {measured_mm:.3} mm; belief updated from the encoder"
    )]
    Slip {
        /// Travel of the steps issued.
        commanded_mm: f64,
        /// Travel measured by the encoder.
        measured_mm: f64,
        /// The measured belief after the turn.
        measured: Box<Belief>,
    },
    /// A limit button contradicts the belief (it came from a journal that disagrees with
    /// the hand).
    #[error(
        "digit {digit} is believed at {believed_mm:.3} mm but its {which} button ({limit_mm} mm) is pressed; home the hand"
    )]
    Disagree {
        /// The digit.
        digit: usize,
        /// Its believed extension.
        believed_mm: f64,
        /// `lower` or `upper`.
        which: &'static str,
        /// That limit.
        limit_mm: f64,
    },
    /// The firmware refused a command.
    #[error("firmware refused {cmd:?}: {why}")]
    Refused {
        /// The command.
        cmd: Command,
        /// Its reason word.
        why: String,
    },
    /// The persisted memory failed.
    #[error(transparent)]
    Memory(#[from] MemoryError),
    /// An answer of an unexpected kind.
    #[error("unexpected answer to {cmd:?}: {answer:?}")]
    Protocol {
        /// The command.
        cmd: Command,
        /// What came back.
        answer: Answer,
    },
}

/// How a turn ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TurnOutcome {
    /// The encoder agrees with the command within the slip tolerance.
    Complete,
    /// The grasp's closing turn stopped short by `shortfall_mm` (within the grip travel).
    Contact {
        /// Commanded minus measured closing travel, mm.
        shortfall_mm: f64,
    },
}

/// What a turn did.
#[derive(Debug, Clone, PartialEq)]
pub struct TurnReport {
    /// Travel asked for, mm.
    pub requested_mm: f64,
    /// Travel commanded (the requested travel rounded to whole steps), mm.
    pub commanded_mm: f64,
    /// Travel measured by the thumb encoder, mm.
    pub measured_mm: f64,
    /// How it ended.
    pub outcome: TurnOutcome,
    /// Sequence numbers of the `TURN` commands used (more than one when a watchdog
    /// stop was resumed).
    pub seqs: Vec<u64>,
}

/// A raw turn's result (homing): steps issued, encoder travel, why it ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawTurn {
    /// Steps issued.
    pub steps: i64,
    /// Encoder counts travelled.
    pub counts: i64,
    /// Why it ended.
    pub end: TurnEnd,
}

/// Open a serial port as the driver does: DTR is never written (the builder's
/// `dtr_on_open` stays unset), and on Unix `HUPCL` is cleared, so that closing the port
/// does not drop DTR and the next open makes no DTR edge (which would reset a Nano). The
/// kernel still raises DTR at the first open after the board is plugged in; the boot id
/// tells whether that reset happened.
pub fn open_port(path: &str, baud: u32, timeout: Duration) -> serialport::Result<Box<dyn serialport::SerialPort>> {
    let builder = serialport::new(path, baud).timeout(timeout);
    #[cfg(unix)]
    {
        let port = builder.open_native()?;
        keep_dtr_on_close(&port)?;
        Ok(Box::new(port))
    }
    #[cfg(not(unix))]
    builder.open()
}

/// Clear `HUPCL` (hang up, i.e. drop DTR, on the last close) on an open port.
#[cfg(unix)]
fn keep_dtr_on_close(port: &serialport::TTYPort) -> serialport::Result<()> {
    use nix::sys::termios::{ControlFlags, SetArg, tcgetattr, tcsetattr};
    use std::os::fd::AsRawFd;
    let err = |e: nix::Error| {
        serialport::Error::new(
            serialport::ErrorKind::Io(ErrorKind::Other),
            format!("clearing HUPCL: {e}"),
        )
    };
    let fd = port.as_raw_fd();
    let mut t = tcgetattr(fd).map_err(err)?;
    if t.control_flags.contains(ControlFlags::HUPCL) {
        t.control_flags.remove(ControlFlags::HUPCL);
        tcsetattr(fd, SetArg::TCSANOW, &t).map_err(err)?;
    }
    Ok(())
}

/// The hand driver over a serial port.
pub struct Driver<M: HandMemory> {
    cfg: DriverConfig,
    hand: HandSpec,
    memory: M,
    state: MemoryState,
    port: Option<Box<dyn serialport::SerialPort>>,
    rx: LineBuffer,
    identity: Option<Identity>,
    belief: Belief,
    /// Encoder count (this boot) that the belief's extensions correspond to.
    encoder: Option<i64>,
    /// A boot id change seen by the last identify: `(persisted, new)`.
    reset_seen: Option<(Option<u32>, u32)>,
    /// Whether the boot id at open equalled the persisted one.
    boot_matched: bool,
}

enum Wait {
    Answer(Answer),
    Lost,
}

impl<M: HandMemory> Driver<M> {
    /// Open the port, identify the firmware, and compare its boot id with the memory.
    ///
    /// Returns the driver with an unknown belief (set it with [`Driver::assume`] from the
    /// journal when [`Driver::boot_matched`] is true, or home the hand).
    pub fn open(cfg: DriverConfig, hand: HandSpec, mut memory: M) -> Result<Self, DriverError> {
        let state = memory.load()?;
        let digits = hand.digits();
        let mut d = Self {
            cfg,
            hand,
            memory,
            state,
            port: None,
            rx: LineBuffer::default(),
            identity: None,
            belief: Belief::unknown(digits),
            encoder: None,
            reset_seen: None,
            boot_matched: false,
        };
        d.connect()?;
        d.boot_matched = d.reset_seen.take().is_none();
        Ok(d)
    }

    /// Whether the firmware's boot id at open equalled the one persisted before (only then
    /// is the encoder count continuous with the journal's belief).
    pub fn boot_matched(&self) -> bool {
        self.boot_matched
    }

    /// The firmware's identity (last identify).
    pub fn identity(&self) -> Option<&Identity> {
        self.identity.as_ref()
    }

    /// The current belief.
    pub fn belief(&self) -> &Belief {
        &self.belief
    }

    /// The hand.
    pub fn hand(&self) -> &HandSpec {
        &self.hand
    }

    /// The driver's settings.
    pub fn config(&self) -> &DriverConfig {
        &self.cfg
    }

    /// Replace the belief (from the journal, or from homing) and take the current encoder
    /// count as its reference.
    pub fn assume(&mut self, belief: Belief) -> Result<(), DriverError> {
        let c = self.read_encoder()?;
        self.belief = belief;
        self.encoder = Some(c);
        Ok(())
    }

    /// Mutable access to the belief's non-motor parts (pressed finger, angles,
    /// verification), which the arm changes.
    pub fn belief_mut(&mut self) -> &mut Belief {
        &mut self.belief
    }

    /// The encoder resolution, mm per count.
    pub fn resolution_mm(&self) -> f64 {
        1.0 / self.cfg.counts_per_mm
    }

    /// Turn the motor so that every engaged digit moves by `delta_mm` (guarded, checked).
    ///
    /// `closing`: this is the grasp's closing turn (negative travel; contact expected).
    /// A watchdog stop (the line was silent too long) is resumed under a new sequence
    /// number for the remaining travel.
    pub fn turn_mm(&mut self, delta_mm: f64, closing: bool) -> Result<TurnReport, DriverError> {
        // the closing turn is meant to stop at contact, but it is checked as if nothing
        // were there: an empty grasp must not drive a digit into its limit either
        guard::check_turn(&self.hand, &self.belief, delta_mm, self.resolution_mm())?;
        let total_steps = (delta_mm * self.cfg.steps_per_mm).round() as i64;
        let (mut steps, mut counts, mut seqs) = (0i64, 0i64, Vec::new());
        loop {
            let (seq, raw) = self.turn_raw_seq(total_steps - steps)?;
            seqs.push(seq);
            steps += raw.steps;
            counts += raw.counts;
            if raw.end != TurnEnd::Watchdog || steps == total_steps {
                break;
            }
        }
        // compare with what was asked for: a turn cut short (stall, limit) is a fault too
        let commanded_mm = total_steps as f64 / self.cfg.steps_per_mm;
        let measured_mm = counts as f64 / self.cfg.counts_per_mm;
        let diff = commanded_mm - measured_mm;
        let outcome = if diff.abs() <= self.cfg.slip_tolerance_mm {
            TurnOutcome::Complete
        } else if closing && commanded_mm < 0.0 && -diff > 0.0 && -diff <= self.cfg.grip_travel_mm {
            TurnOutcome::Contact { shortfall_mm: -diff }
        } else {
            return Err(DriverError::Slip {
                commanded_mm,
                measured_mm,
                measured: Box::new(self.belief.clone()),
            });
        };
        Ok(TurnReport {
            requested_mm: delta_mm,
            commanded_mm,
            measured_mm,
            outcome,
            seqs,
        })
    }

    /// Turn by `steps` without the guard or the slip check (homing seeks the limits on
    /// purpose); the belief still moves by what the encoder measured.
    pub fn turn_raw(&mut self, steps: i64) -> Result<RawTurn, DriverError> {
        self.turn_raw_seq(steps).map(|(_, r)| r)
    }

    fn turn_raw_seq(&mut self, steps: i64) -> Result<(u64, RawTurn), DriverError> {
        let before = match self.encoder {
            Some(c) => c,
            None => self.read_encoder()?,
        };
        let (seq, answer) = self.transact(Command::Turn(steps))?;
        let (issued, enc, end) = match answer {
            Answer::Done { steps, encoder, end } => (steps, encoder, end),
            other => {
                return Err(DriverError::Protocol {
                    cmd: Command::Turn(steps),
                    answer: other,
                });
            }
        };
        let counts = enc - before;
        self.belief.apply_travel(self.travel_mm(issued, counts));
        self.encoder = Some(enc);
        Ok((
            seq,
            RawTurn {
                steps: issued,
                counts,
                end,
            },
        ))
    }

    /// The travel of a turn: the steps issued when the encoder agrees with them within
    /// its quantisation (every step moved: exact), otherwise what the encoder measured.
    pub fn travel_mm(&self, steps: i64, counts: i64) -> f64 {
        let by_steps = steps as f64 / self.cfg.steps_per_mm;
        let by_encoder = counts as f64 / self.cfg.counts_per_mm;
        if (by_steps - by_encoder).abs() <= 1.5 / self.cfg.counts_per_mm {
            by_steps
        } else {
            by_encoder
        }
    }

    /// After a host restart with the same boot id: ask the firmware (under the same
    /// sequence number, so nothing moves again) how the turn that was in flight when the
    /// host died ended. `None` when nothing was pending, the boot changed (the new
    /// firmware never saw it), or the firmware no longer remembers it (`stale`). If the
    /// line never reached the firmware, the turn runs now, once, as it was guarded when
    /// it was first sent. The belief is not changed: the caller applies the returned
    /// `DONE` (steps and encoder) to the belief it restores from the journal.
    pub fn pending_outcome(&mut self) -> Result<Option<(u64, Answer)>, DriverError> {
        let Some((seq, line)) = self.state.pending.clone() else {
            return Ok(None);
        };
        if !self.boot_matched {
            self.settle(seq)?;
            return Ok(None);
        }
        let cmd = match HostLine::decode(line.as_bytes()) {
            Ok(HostLine::Command { cmd, .. }) => cmd,
            _ => Command::Stop,
        };
        let r = self.exchange(seq, cmd, &format!("{line}\n"));
        self.settle(seq)?;
        match r {
            Ok(a) => Ok(Some((seq, a))),
            Err(DriverError::Refused { .. }) => Ok(None),
            Err(e) => Err(e),
        }
    }

    /// Check the believed extensions against the limit buttons: a pressed button must
    /// belong to a digit believed at that limit (within two encoder counts) or unknown.
    /// Run it when the belief comes from the journal: a disagreement means homing.
    pub fn check_buttons(&mut self) -> Result<(), DriverError> {
        let (lo, hi) = self.read_buttons()?;
        let tol = 2.0 * self.resolution_mm();
        for k in 0..self.hand.digits() {
            let Some(d) = self.belief.d_mm[k] else { continue };
            let l = self.hand.limits(k);
            for (mask, which, limit_mm) in [(lo, "lower", l.lo_mm), (hi, "upper", l.hi_mm)] {
                if mask & (1 << k) != 0 && (d - limit_mm).abs() > tol {
                    return Err(DriverError::Disagree {
                        digit: k,
                        believed_mm: d,
                        which,
                        limit_mm,
                    });
                }
            }
        }
        Ok(())
    }

    /// Stop the motor.
    pub fn stop(&mut self) -> Result<(), DriverError> {
        self.transact(Command::Stop).map(|_| ())
    }

    /// Read the encoder count (since the firmware's boot).
    pub fn read_encoder(&mut self) -> Result<i64, DriverError> {
        match self.transact(Command::Encoder)?.1 {
            Answer::Encoder(c) => Ok(c),
            answer => Err(DriverError::Protocol {
                cmd: Command::Encoder,
                answer,
            }),
        }
    }

    /// Read the limit buttons: `(lo, hi)` bit masks, bit `k` for digit `k`.
    pub fn read_buttons(&mut self) -> Result<(u16, u16), DriverError> {
        match self.transact(Command::Buttons)?.1 {
            Answer::Buttons { lo, hi } => Ok((lo, hi)),
            answer => Err(DriverError::Protocol {
                cmd: Command::Buttons,
                answer,
            }),
        }
    }

    /// Send one command and wait for its final answer (for a turn: `DONE`), resending
    /// under the same number and reconnecting as needed.
    fn transact(&mut self, cmd: Command) -> Result<(u64, Answer), DriverError> {
        self.ensure_identified()?;
        let seq = self.state.next_seq;
        let line = HostLine::Command { seq, cmd }.encode();
        let turn = matches!(cmd, Command::Turn(_));
        self.reserve(seq, turn.then(|| line.trim_end()))?; // durable before the line leaves
        let r = self.exchange(seq, cmd, &line);
        // a turn with an answer (or refused) is settled; after a lost port its outcome is
        // unknown and it stays pending (a reset drops it: the new firmware never saw it)
        if turn && matches!(r, Ok(_) | Err(DriverError::Refused { .. })) {
            self.settle(seq)?;
        }
        r.map(|a| (seq, a))
    }

    /// Reserve `seq` durably (memory first, then the mirror).
    fn reserve(&mut self, seq: u64, turn: Option<&str>) -> Result<(), DriverError> {
        self.memory.reserve(seq, turn)?;
        self.state.reserve(seq, turn).map_err(|message| {
            DriverError::Memory(MemoryError {
                path: "(driver mirror)".into(),
                message,
            })
        })
    }

    fn settle(&mut self, seq: u64) -> Result<(), DriverError> {
        if self.state.pending.as_ref().is_some_and(|p| p.0 == seq) {
            self.memory.settle(seq)?;
            self.state.settle(seq);
        }
        Ok(())
    }

    fn exchange(&mut self, seq: u64, cmd: Command, line: &str) -> Result<Answer, DriverError> {
        let mut reconnects = 0u32;
        loop {
            match self.attempt(seq, cmd, line) {
                Ok(Wait::Answer(Answer::Error(why))) => return Err(DriverError::Refused { cmd, why }),
                Ok(Wait::Answer(a)) => return Ok(a),
                Ok(Wait::Lost) => {}
                Err(e) => return Err(e),
            }
            // the line is gone or silent: reopen, identify, and resend only to the same boot
            reconnects += 1;
            self.reconnect(reconnects)?;
        }
    }

    /// Write the line and wait; resend on timeout, on `RS`, or on a damaged reply.
    fn attempt(&mut self, seq: u64, cmd: Command, line: &str) -> Result<Wait, DriverError> {
        let turn = matches!(cmd, Command::Turn(_));
        let mut tries = 0u32;
        if self.send(line.as_bytes()).is_err() {
            return Ok(Wait::Lost);
        }
        let mut last_rx = Instant::now();
        let mut last_tx = Instant::now();
        let mut accepted = false;
        loop {
            let lines = match self.receive() {
                Ok(l) => l,
                Err(()) => return Ok(Wait::Lost),
            };
            for raw in lines {
                let Ok(fl) = FirmwareLine::decode(&raw) else {
                    // a damaged reply: ask again under the same number (answered from memory)
                    if self.send(line.as_bytes()).is_err() {
                        return Ok(Wait::Lost);
                    }
                    last_tx = Instant::now();
                    continue;
                };
                last_rx = Instant::now();
                match fl {
                    FirmwareLine::Boot(id) => {
                        // the Arduino was reset: nothing it counted is continuous with the
                        // belief; the next command identifies first (which persists the boot)
                        let old = self.state.boot_id;
                        self.belief.forget();
                        self.encoder = None;
                        self.identity = None;
                        return Err(DriverError::Reset {
                            old: old.map_or("none".into(), |b| format!("{b:08x}")),
                            new: id,
                        });
                    }
                    FirmwareLine::Resend(s) if s.is_none() || s == Some(seq) => {
                        if self.send(line.as_bytes()).is_err() {
                            return Ok(Wait::Lost);
                        }
                        last_tx = Instant::now();
                    }
                    FirmwareLine::Reply { seq: s, answer } if s == seq => match answer {
                        Answer::Accepted if turn => accepted = true,
                        Answer::Error(w) if w == "boot" => {
                            // the firmware rebooted and wants an identify first
                            return Ok(Wait::Lost);
                        }
                        a => return Ok(Wait::Answer(a)),
                    },
                    FirmwareLine::Progress(p) if turn && accepted && p.map(|x| x.0) != Some(seq) => {
                        // the firmware is not running our turn (it ended, or it rebooted and the
                        // BOOT line was lost): ask again under the same number
                        if self.send(line.as_bytes()).is_err() {
                            return Ok(Wait::Lost);
                        }
                        last_tx = Instant::now();
                    }
                    _ => {} // progress, or an old reply: liveness only
                }
            }
            let now = Instant::now();
            if turn && accepted && now - last_tx >= self.cfg.keepalive {
                if self.send(HostLine::KeepAlive.encode().as_bytes()).is_err() {
                    return Ok(Wait::Lost);
                }
                last_tx = now;
            }
            let silent = now - last_rx;
            let waiting = if accepted { now - last_rx } else { now - last_tx };
            if waiting >= self.cfg.reply_timeout {
                tries += 1;
                if tries > self.cfg.retries {
                    return Ok(Wait::Lost);
                }
                if !accepted || silent >= self.cfg.reply_timeout {
                    if self.send(line.as_bytes()).is_err() {
                        return Ok(Wait::Lost);
                    }
                    last_tx = Instant::now();
                    if accepted {
                        last_rx = last_tx; // measure the next silence from this resend
                    }
                }
            } else if accepted && silent < self.cfg.keepalive {
                tries = 0;
            }
        }
    }

    fn send(&mut self, bytes: &[u8]) -> Result<(), ()> {
        let Some(p) = self.port.as_mut() else {
            return Err(());
        };
        p.write_all(bytes).and_then(|_| p.flush()).map_err(|_| {
            self.port = None;
        })
    }

    /// Read what is there (waits at most the port's short timeout).
    fn receive(&mut self) -> Result<Vec<Vec<u8>>, ()> {
        let Some(p) = self.port.as_mut() else {
            return Err(());
        };
        let mut buf = [0u8; 256];
        match p.read(&mut buf) {
            Ok(0) => {
                self.port = None;
                Err(())
            }
            Ok(n) => Ok(self.rx.push(&buf[..n])),
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                ) =>
            {
                Ok(Vec::new())
            }
            Err(_) => {
                self.port = None;
                Err(())
            }
        }
    }

    /// A boot id other than the persisted one: the encoder count is not continuous with
    /// the belief, and a pending turn was never seen by this firmware.
    fn on_new_boot(&mut self, id: u32, firmware: &str) -> Result<(), DriverError> {
        if self.state.boot_id.is_some() {
            self.belief.forget();
        }
        self.encoder = None;
        self.memory.identified(id, firmware)?;
        self.state.identified(id);
        Ok(())
    }

    /// After a `BOOT` line (reported as [`DriverError::Reset`] then), identify the new
    /// firmware before the next command; the reset that identify sees is that one.
    fn ensure_identified(&mut self) -> Result<(), DriverError> {
        if self.identity.is_some() {
            return Ok(());
        }
        let r = match self.port {
            Some(_) => self.identify_once(),
            None => self.connect(),
        };
        match r {
            Ok(()) => {}
            Err(e @ (DriverError::Mismatch { .. } | DriverError::Memory(_))) => return Err(e),
            Err(_) => {
                self.port = None;
                self.connect()?;
            }
        }
        self.reset_seen = None;
        Ok(())
    }

    fn reconnect(&mut self, attempt: u32) -> Result<(), DriverError> {
        self.port = None;
        if attempt > 1 {
            std::thread::sleep(self.cfg.reply_timeout);
        }
        self.connect()?;
        if let Some((old, new)) = self.reset_seen.take() {
            return Err(DriverError::Reset {
                old: old.map_or("none".into(), |b| format!("{b:08x}")),
                new,
            });
        }
        Ok(())
    }

    /// Open the port (retrying until `reconnect_timeout`) and identify.
    fn connect(&mut self) -> Result<(), DriverError> {
        let deadline = Instant::now() + self.cfg.reconnect_timeout;
        loop {
            let opened = open_port(&self.cfg.port, self.cfg.baud, Duration::from_millis(2));
            match opened {
                Ok(p) => {
                    let _ = p.clear(serialport::ClearBuffer::Input);
                    self.port = Some(p);
                    self.rx.clear();
                    match self.identify_once() {
                        Ok(()) => return Ok(()),
                        Err(e @ (DriverError::Mismatch { .. } | DriverError::Memory(_))) => return Err(e),
                        Err(_) => self.port = None,
                    }
                }
                Err(e) if Instant::now() >= deadline => {
                    return Err(DriverError::Port {
                        port: self.cfg.port.clone(),
                        message: e.to_string(),
                    });
                }
                Err(_) => {}
            }
            if Instant::now() >= deadline {
                return Err(DriverError::Port {
                    port: self.cfg.port.clone(),
                    message: "no answer to ID".into(),
                });
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// One identify over the open port (no reconnect inside). `ID` goes under
    /// [`IDENTIFY_SEQ`], unreserved: it moves nothing and the firmware answers it afresh.
    fn identify_once(&mut self) -> Result<(), DriverError> {
        let seq = IDENTIFY_SEQ;
        let line = HostLine::Command {
            seq,
            cmd: Command::Identify,
        }
        .encode();
        let id = loop {
            match self.attempt(seq, Command::Identify, &line) {
                Ok(Wait::Answer(Answer::Identity(i))) => break i,
                Ok(Wait::Answer(answer)) => {
                    return Err(DriverError::Protocol {
                        cmd: Command::Identify,
                        answer,
                    });
                }
                Ok(Wait::Lost) => {
                    return Err(DriverError::Port {
                        port: self.cfg.port.clone(),
                        message: "no answer to ID".into(),
                    });
                }
                Err(DriverError::Reset { .. }) => continue, // a BOOT line just before our ID: ask again
                Err(e) => return Err(e),
            }
        };
        for (what, got, want) in [
            ("steps_per_mm", id.steps_per_mm, self.cfg.steps_per_mm),
            ("encoder_counts_per_mm", id.counts_per_mm, self.cfg.counts_per_mm),
            // a shorter watchdog than configured could stop turns between keep-alives
            (
                "watchdog_ms",
                id.watchdog_ms as f64,
                self.cfg.watchdog.as_millis() as f64,
            ),
        ] {
            if (got - want).abs() > 1e-9 {
                return Err(DriverError::Mismatch { what, got, want });
            }
        }
        if self.state.boot_id != Some(id.boot_id) {
            // a reset (or a fresh memory): the encoder count is not continuous with the belief
            self.reset_seen = Some((self.state.boot_id, id.boot_id));
            self.on_new_boot(id.boot_id, &id.firmware)?;
        }
        if id.highest_seq >= self.state.next_seq {
            // the firmware has seen numbers this memory has not (a fresh state directory,
            // another host): continue above them, or a new move could be swallowed
            self.memory.skip(id.highest_seq + 1)?;
            self.state.skip_to(id.highest_seq + 1);
        }
        self.identity = Some(id);
        Ok(())
    }

    /// The sequence number the next command will use.
    pub fn next_seq(&self) -> u64 {
        self.state.next_seq
    }

    /// The boot id persisted in the memory.
    pub fn persisted_boot(&self) -> Option<u32> {
        self.state.boot_id
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use nix::sys::termios::{ControlFlags, tcgetattr};
    use std::os::fd::AsRawFd;

    #[test]
    fn the_port_is_opened_with_hupcl_cleared_so_closing_keeps_dtr() {
        let (_master, slave) = serialport::TTYPort::pair().unwrap();
        let name = serialport::SerialPort::name(&slave).unwrap();
        let hupcl = |fd| tcgetattr(fd).unwrap().control_flags.contains(ControlFlags::HUPCL);
        // a serial device as the kernel sets it up (`stty hupcl`): DTR drops on close
        let mut t = tcgetattr(slave.as_raw_fd()).unwrap();
        t.control_flags.insert(ControlFlags::HUPCL);
        nix::sys::termios::tcsetattr(slave.as_raw_fd(), nix::sys::termios::SetArg::TCSANOW, &t).unwrap();
        assert!(hupcl(slave.as_raw_fd()));
        let port = open_port(&name, 115_200, Duration::from_millis(5)).unwrap();
        assert!(!hupcl(slave.as_raw_fd()), "HUPCL must be cleared on the line");
        drop(port);
        assert!(!hupcl(slave.as_raw_fd()));
    }
}
