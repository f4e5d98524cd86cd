//! The serial line protocol of the hand (see `PROTOCOL.md`): a pure codec for both ends.
//!
//! Every line is ASCII, ends with `\n`, and carries a checksum after a `*`, as G-code
//! hosts' numbered lines and NMEA sentences do, but a CRC-16 rather than their XOR byte:
//! an XOR misses every pair of flips of the same bit in two bytes, which at the fault
//! rates the tests inject (0.3% of bytes) lets about one line in six thousand through
//! damaged (and once let a wrong encoder count into the belief). Host lines carry a sequence number `N<seq>`;
//! every reply to a command names the sequence number it answers (`R<seq>`).

use std::fmt::Write as _;

/// Largest line either end accepts, bytes (the firmware's buffer on the Nano).
pub const MAX_LINE: usize = 96;

/// The number `ID` is sent under. Commands are numbered from 1, so a host can identify
/// before it has reserved anything (a fresh journal) and learn where to continue.
pub const IDENTIFY_SEQ: u64 = 0;

/// Checksum of `body` (the bytes before `*`): CRC-16/CCITT-FALSE (polynomial
/// `x^16 + x^12 + x^5 + 1` = 0x1021, initial value 0xFFFF, no reflection, no final XOR;
/// on the Nano, avr-libc's `_crc_xmodem_update` started from 0xFFFF). Its Hamming
/// distance is 4 up to 32751 bits, so every 1, 2 or 3 flipped bits in a line of at most
/// [`MAX_LINE`] bytes, and every burst of up to 16 bits, is detected.
pub fn checksum(body: &[u8]) -> u16 {
    let mut crc = 0xFFFFu16;
    for &b in body {
        crc ^= u16::from(b) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// Append `*HHHH\n` to `body` (the checksum as four upper-case hex digits).
pub fn seal(body: &str) -> String {
    let mut s = String::with_capacity(body.len() + 6);
    s.push_str(body);
    let _ = writeln!(s, "*{:04X}", checksum(body.as_bytes()));
    s
}

/// Why a received line could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// No `*HHHH` trailer, or the checksum does not match. `seq` is the sequence number
    /// if one could still be read (so the firmware can ask for that line again).
    #[error("bad checksum in {line:?}")]
    Checksum {
        /// The line as received (lossy UTF-8).
        line: String,
        /// A sequence number that could be read from the damaged line, if any.
        seq: Option<u64>,
    },
    /// The checksum matches but the content is not a known message.
    #[error("malformed line {line:?}: {why}")]
    Malformed {
        /// The line as received.
        line: String,
        /// What is wrong.
        why: &'static str,
    },
}

/// Check the trailer of a raw line (without the newline) and return its body.
pub fn unseal(raw: &[u8]) -> Result<&str, DecodeError> {
    let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
    let bad = || DecodeError::Checksum {
        line: String::from_utf8_lossy(raw).into_owned(),
        seq: salvage_seq(raw),
    };
    let star = raw.iter().rposition(|&b| b == b'*').ok_or_else(bad)?;
    let (body, tail) = (&raw[..star], &raw[star + 1..]);
    if tail.len() != 4 || !tail.iter().all(|b| b.is_ascii_digit() || (b'A'..=b'F').contains(b)) {
        return Err(bad());
    }
    let tail = std::str::from_utf8(tail).map_err(|_| bad())?;
    let cs = u16::from_str_radix(tail, 16).map_err(|_| bad())?;
    if cs != checksum(body) || !body.is_ascii() {
        return Err(bad());
    }
    std::str::from_utf8(body).map_err(|_| bad())
}

/// Best effort: the digits after a leading `N` or `R` of a damaged line.
fn salvage_seq(raw: &[u8]) -> Option<u64> {
    let (first, rest) = raw.split_first()?;
    if *first != b'N' && *first != b'R' {
        return None;
    }
    let end = rest.iter().position(|b| !b.is_ascii_digit()).unwrap_or(rest.len());
    if end == 0 || rest.get(end) != Some(&b' ') {
        return None;
    }
    std::str::from_utf8(&rest[..end]).ok()?.parse().ok()
}

/// A command from the host. Each is sent with a sequence number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// `ID`: identify the firmware. Always sent as number [`IDENTIFY_SEQ`]: it moves
    /// nothing, so it is never reserved, remembered or refused as stale.
    Identify,
    /// `TURN <steps>`: turn the motor by a signed number of steps (positive extends).
    Turn(i64),
    /// `STOP`: stop the motor now.
    Stop,
    /// `ENC`: read the thumb encoder.
    Encoder,
    /// `BTN`: read the limit buttons.
    Buttons,
}

/// A line from the host.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HostLine {
    /// A numbered command.
    Command {
        /// Sequence number.
        seq: u64,
        /// The command.
        cmd: Command,
    },
    /// `KA`: keep-alive (resets the firmware's watchdog; not numbered, never moves anything).
    KeepAlive,
}

impl HostLine {
    /// The line on the wire, checksum and newline included.
    pub fn encode(&self) -> String {
        match *self {
            HostLine::KeepAlive => seal("KA"),
            HostLine::Command { seq, cmd } => seal(&match cmd {
                Command::Identify => format!("N{seq} ID"),
                Command::Turn(s) => format!("N{seq} TURN {s}"),
                Command::Stop => format!("N{seq} STOP"),
                Command::Encoder => format!("N{seq} ENC"),
                Command::Buttons => format!("N{seq} BTN"),
            }),
        }
    }

    /// Decode one received line (without its newline).
    pub fn decode(raw: &[u8]) -> Result<Self, DecodeError> {
        let body = unseal(raw)?;
        let bad = |why| DecodeError::Malformed {
            line: body.to_string(),
            why,
        };
        if body == "KA" {
            return Ok(HostLine::KeepAlive);
        }
        let mut it = body.split(' ');
        let seq = it
            .next()
            .and_then(|t| t.strip_prefix('N'))
            .and_then(|t| t.parse().ok())
            .ok_or_else(|| bad("expected N<seq>"))?;
        let cmd = match (it.next(), it.next()) {
            (Some("ID"), None) => Command::Identify,
            (Some("STOP"), None) => Command::Stop,
            (Some("ENC"), None) => Command::Encoder,
            (Some("BTN"), None) => Command::Buttons,
            (Some("TURN"), Some(n)) => Command::Turn(n.parse().map_err(|_| bad("TURN needs a signed step count"))?),
            _ => return Err(bad("unknown command")),
        };
        if it.next().is_some() {
            return Err(bad("trailing fields"));
        }
        Ok(HostLine::Command { seq, cmd })
    }
}

/// Why a turn ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TurnEnd {
    /// Every step was issued.
    Complete,
    /// A `STOP` command ended it.
    Stopped,
    /// The watchdog ended it: the host fell silent during the move.
    Watchdog,
    /// An engaged digit reached a limit button (the button went from free to pressed).
    Limit,
    /// The encoder stopped counting while steps were issued (a jam or a stall).
    Stall,
}

impl TurnEnd {
    fn word(self) -> &'static str {
        match self {
            TurnEnd::Complete => "complete",
            TurnEnd::Stopped => "stopped",
            TurnEnd::Watchdog => "watchdog",
            TurnEnd::Limit => "limit",
            TurnEnd::Stall => "stall",
        }
    }

    fn parse(w: &str) -> Option<Self> {
        Some(match w {
            "complete" => TurnEnd::Complete,
            "stopped" => TurnEnd::Stopped,
            "watchdog" => TurnEnd::Watchdog,
            "limit" => TurnEnd::Limit,
            "stall" => TurnEnd::Stall,
            _ => return None,
        })
    }
}

/// What the firmware reports about itself (`ID`).
#[derive(Debug, Clone, PartialEq)]
pub struct Identity {
    /// Firmware version, e.g. `1.0.0`.
    pub firmware: String,
    /// Motor steps per millimetre of fingertip travel.
    pub steps_per_mm: f64,
    /// Thumb encoder counts per millimetre of thumb travel.
    pub counts_per_mm: f64,
    /// Random number drawn at every boot (hex): a new value means the Arduino was reset.
    pub boot_id: u32,
    /// The firmware's watchdog: a move stops when no byte arrives for this long, ms.
    pub watchdog_ms: u64,
    /// The highest sequence number this boot has seen (0: none). A host whose memory is
    /// behind it (a fresh state directory) continues above it.
    pub highest_seq: u64,
}

/// The body of a reply to a numbered command.
#[derive(Debug, Clone, PartialEq)]
pub enum Answer {
    /// Reply to `ID`.
    Identity(Identity),
    /// A `TURN` was accepted and the motor is moving.
    Accepted,
    /// A `TURN` ended: steps issued, encoder count at the end, why it ended.
    Done {
        /// Steps issued (signed, as commanded).
        steps: i64,
        /// Encoder count after the move (absolute since boot).
        encoder: i64,
        /// Why it ended.
        end: TurnEnd,
    },
    /// Reply to `STOP` (and to commands with nothing to say).
    Ok,
    /// Reply to `ENC`: the encoder count since boot.
    Encoder(i64),
    /// Reply to `BTN`: bit `k` of `lo` / `hi` is digit `k`'s button at its lower / upper
    /// travel limit.
    Buttons {
        /// Lower-limit buttons.
        lo: u16,
        /// Upper-limit buttons.
        hi: u16,
    },
    /// The command was refused: `stale` (sequence number older than the firmware's
    /// memory), `busy` (a turn is running), `range` (argument out of range).
    Error(String),
}

/// A line from the firmware.
#[derive(Debug, Clone, PartialEq)]
pub enum FirmwareLine {
    /// The answer to command `seq`.
    Reply {
        /// Sequence number answered.
        seq: u64,
        /// The answer.
        answer: Answer,
    },
    /// `RS <seq>` or `RS -`: a line arrived with a bad checksum; send it again.
    Resend(Option<u64>),
    /// `KA <seq> <steps>` or `KA -`: reply to a keep-alive; progress of the running turn.
    Progress(Option<(u64, i64)>),
    /// `BOOT <id>`: sent once after every reset.
    Boot(u32),
}

impl FirmwareLine {
    /// The line on the wire.
    pub fn encode(&self) -> String {
        let body = match self {
            FirmwareLine::Resend(Some(s)) => format!("RS {s}"),
            FirmwareLine::Resend(None) => "RS -".to_string(),
            FirmwareLine::Progress(Some((s, n))) => format!("KA {s} {n}"),
            FirmwareLine::Progress(None) => "KA -".to_string(),
            FirmwareLine::Boot(id) => format!("BOOT {id:08x}"),
            FirmwareLine::Reply { seq, answer } => {
                let a = match answer {
                    Answer::Identity(i) => format!(
                        "ID {} {} {} {:08x} {} {}",
                        i.firmware, i.steps_per_mm, i.counts_per_mm, i.boot_id, i.watchdog_ms, i.highest_seq
                    ),
                    Answer::Accepted => "ACK".to_string(),
                    Answer::Done { steps, encoder, end } => format!("DONE {steps} {encoder} {}", end.word()),
                    Answer::Ok => "OK".to_string(),
                    Answer::Encoder(c) => format!("ENC {c}"),
                    Answer::Buttons { lo, hi } => format!("BTN {lo:04x} {hi:04x}"),
                    Answer::Error(w) => format!("ERR {w}"),
                };
                format!("R{seq} {a}")
            }
        };
        seal(&body)
    }

    /// Decode one received line (without its newline).
    pub fn decode(raw: &[u8]) -> Result<Self, DecodeError> {
        let body = unseal(raw)?;
        let bad = |why| DecodeError::Malformed {
            line: body.to_string(),
            why,
        };
        let f: Vec<&str> = body.split(' ').collect();
        let int = |s: &str| s.parse::<i64>().map_err(|_| bad("expected an integer"));
        let hex32 = |s: &str| u32::from_str_radix(s, 16).map_err(|_| bad("expected hex"));
        let hex16 = |s: &str| u16::from_str_radix(s, 16).map_err(|_| bad("expected hex"));
        match f.as_slice() {
            ["RS", "-"] => return Ok(FirmwareLine::Resend(None)),
            ["RS", s] => return Ok(FirmwareLine::Resend(Some(s.parse().map_err(|_| bad("RS seq"))?))),
            ["KA", "-"] => return Ok(FirmwareLine::Progress(None)),
            ["KA", s, n] => {
                return Ok(FirmwareLine::Progress(Some((
                    s.parse().map_err(|_| bad("KA seq"))?,
                    int(n)?,
                ))));
            }
            ["BOOT", id] => return Ok(FirmwareLine::Boot(hex32(id)?)),
            _ => {}
        }
        let seq = f
            .first()
            .and_then(|t| t.strip_prefix('R'))
            .and_then(|t| t.parse().ok())
            .ok_or_else(|| bad("expected R<seq>"))?;
        let answer = match &f[1..] {
            ["ID", fw, spm, cpm, boot, wd, hi] => Answer::Identity(Identity {
                firmware: fw.to_string(),
                steps_per_mm: spm.parse().map_err(|_| bad("steps/mm"))?,
                counts_per_mm: cpm.parse().map_err(|_| bad("counts/mm"))?,
                boot_id: hex32(boot)?,
                watchdog_ms: wd.parse().map_err(|_| bad("watchdog ms"))?,
                highest_seq: hi.parse().map_err(|_| bad("highest seq"))?,
            }),
            ["ACK"] => Answer::Accepted,
            ["DONE", s, e, w] => Answer::Done {
                steps: int(s)?,
                encoder: int(e)?,
                end: TurnEnd::parse(w).ok_or_else(|| bad("DONE reason"))?,
            },
            ["OK"] => Answer::Ok,
            ["ENC", c] => Answer::Encoder(int(c)?),
            ["BTN", lo, hi] => Answer::Buttons {
                lo: hex16(lo)?,
                hi: hex16(hi)?,
            },
            ["ERR", w] => Answer::Error(w.to_string()),
            _ => return Err(bad("unknown reply")),
        };
        Ok(FirmwareLine::Reply { seq, answer })
    }
}

/// Accumulates bytes into lines (either end). Overlong lines are cut and reported as
/// damaged so that a lost newline cannot glue two commands together.
#[derive(Debug, Default)]
pub struct LineBuffer {
    buf: Vec<u8>,
}

impl LineBuffer {
    /// Feed bytes; return every complete line (without `\n`).
    pub fn push(&mut self, bytes: &[u8]) -> Vec<Vec<u8>> {
        let mut out = Vec::new();
        for &b in bytes {
            if b == b'\n' {
                out.push(std::mem::take(&mut self.buf));
            } else if self.buf.len() < MAX_LINE {
                self.buf.push(b);
            } else {
                out.push(std::mem::take(&mut self.buf));
            }
        }
        out
    }

    /// Drop a partial line (after a reconnect).
    pub fn clear(&mut self) {
        self.buf.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strip(s: &str) -> &[u8] {
        s.strip_suffix('\n').unwrap().as_bytes()
    }

    #[test]
    fn host_lines_round_trip() {
        for l in [
            HostLine::KeepAlive,
            HostLine::Command {
                seq: 7,
                cmd: Command::Turn(-1234),
            },
            HostLine::Command {
                seq: 0,
                cmd: Command::Identify,
            },
            HostLine::Command {
                seq: u64::MAX,
                cmd: Command::Buttons,
            },
            HostLine::Command {
                seq: 3,
                cmd: Command::Stop,
            },
            HostLine::Command {
                seq: 4,
                cmd: Command::Encoder,
            },
        ] {
            let w = l.encode();
            assert_eq!(HostLine::decode(strip(&w)).unwrap(), l, "{w}");
        }
    }

    #[test]
    fn firmware_lines_round_trip() {
        let all = [
            FirmwareLine::Boot(0xdeadbeef),
            FirmwareLine::Resend(Some(9)),
            FirmwareLine::Resend(None),
            FirmwareLine::Progress(Some((5, -40))),
            FirmwareLine::Progress(None),
            FirmwareLine::Reply {
                seq: 5,
                answer: Answer::Identity(Identity {
                    firmware: "1.0.0".into(),
                    steps_per_mm: 100.0,
                    counts_per_mm: 50.5,
                    boot_id: 17,
                    watchdog_ms: 500,
                    highest_seq: 41,
                }),
            },
            FirmwareLine::Reply {
                seq: 5,
                answer: Answer::Done {
                    steps: -30,
                    encoder: 99,
                    end: TurnEnd::Watchdog,
                },
            },
            FirmwareLine::Reply {
                seq: 6,
                answer: Answer::Buttons { lo: 0b101, hi: 0x80 },
            },
            FirmwareLine::Reply {
                seq: 6,
                answer: Answer::Error("stale".into()),
            },
            FirmwareLine::Reply {
                seq: 1,
                answer: Answer::Accepted,
            },
            FirmwareLine::Reply {
                seq: 1,
                answer: Answer::Encoder(-5),
            },
            FirmwareLine::Reply {
                seq: 1,
                answer: Answer::Ok,
            },
        ];
        for l in all {
            let w = l.encode();
            assert_eq!(FirmwareLine::decode(strip(&w)).unwrap(), l, "{w}");
        }
    }

    #[test]
    fn every_single_bit_flip_is_detected() {
        let w = HostLine::Command {
            seq: 42,
            cmd: Command::Turn(1500),
        }
        .encode();
        let raw = strip(&w).to_vec();
        for i in 0..raw.len() {
            for bit in 0..7 {
                let mut r = raw.clone();
                r[i] ^= 1 << bit;
                if r[i] == b'\n' {
                    continue;
                }
                assert!(
                    HostLine::decode(&r).is_err(),
                    "flip {i}:{bit} accepted: {:?}",
                    String::from_utf8_lossy(&r)
                );
            }
        }
    }

    #[test]
    fn every_pair_of_bit_flips_is_detected() {
        // an XOR byte would miss the pairs of flips of the same bit in two bytes
        for w in [
            HostLine::Command {
                seq: 4217,
                cmd: Command::Turn(-1500),
            }
            .encode(),
            FirmwareLine::Reply {
                seq: 4217,
                answer: Answer::Done {
                    steps: -1500,
                    encoder: 4625,
                    end: TurnEnd::Complete,
                },
            }
            .encode(),
        ] {
            let raw = strip(&w).to_vec();
            let bits = raw.len() * 7;
            for i in 0..bits {
                for j in i + 1..bits {
                    let mut r = raw.clone();
                    r[i / 7] ^= 1 << (i % 7);
                    r[j / 7] ^= 1 << (j % 7);
                    if r.contains(&b'\n') {
                        continue;
                    }
                    assert!(
                        HostLine::decode(&r).is_err() && FirmwareLine::decode(&r).is_err(),
                        "flips {i}, {j} accepted: {:?}",
                        String::from_utf8_lossy(&r)
                    );
                }
            }
        }
    }

    #[test]
    fn the_checksum_is_crc16_ccitt_false() {
        assert_eq!(checksum(b"123456789"), 0x29B1); // the standard check value
        assert_eq!(checksum(b""), 0xFFFF);
    }

    #[test]
    fn damaged_lines_keep_their_sequence_number_when_readable() {
        let w = HostLine::Command {
            seq: 42,
            cmd: Command::Turn(1500),
        }
        .encode();
        let mut r = strip(&w).to_vec();
        let n = r.len();
        r[n - 7] ^= 0x04;
        match HostLine::decode(&r) {
            Err(DecodeError::Checksum { seq, .. }) => assert_eq!(seq, Some(42)),
            other => panic!("{other:?}"),
        }
    }

    /// The example lines of `PROTOCOL.md` are real: each appears there and decodes.
    #[test]
    fn the_examples_in_protocol_md_decode() {
        let doc = include_str!("../PROTOCOL.md");
        let host = ["N7 TURN -250*B487", "N41 TURN 1250*FA00", "KA*94DC"];
        let firmware = [
            "R7 ACK*221D",
            "R41 ACK*48CB",
            "KA 41 300*8B0A",
            "R41 DONE 1250 4625 complete*C763",
        ];
        for l in host {
            assert!(doc.contains(l), "{l} is not in PROTOCOL.md");
            HostLine::decode(l.as_bytes()).unwrap_or_else(|e| panic!("{l}: {e}"));
        }
        for l in firmware {
            assert!(doc.contains(l), "{l} is not in PROTOCOL.md");
            FirmwareLine::decode(l.as_bytes()).unwrap_or_else(|e| panic!("{l}: {e}"));
        }
    }

    #[test]
    fn line_buffer_splits_and_cuts_overlong_lines() {
        let mut b = LineBuffer::default();
        assert!(b.push(b"N1 I").is_empty());
        assert_eq!(b.push(b"D*0000\nKA"), vec![b"N1 ID*0000".to_vec()]);
        let long = vec![b'x'; MAX_LINE + 3];
        let lines = b.push(&long);
        assert_eq!(lines.len(), 1);
        assert_eq!(lines[0].len(), MAX_LINE);
    }
}
