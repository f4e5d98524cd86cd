//! The arm driver: one trait, one implementation of the line protocol, used both for a
//! bridge to a real controller and for the simulated arm (the same client, another
//! address).
//!
//! Sequence numbers live in a small file ([`SeqStore`]): each number is written and
//! synced *before* its request is sent, so after a crash or restart the driver goes on
//! above every number it ever used; a request resent after a lost connection keeps its
//! number, and the controller answers it from its cache instead of moving twice.

use crate::motion::Speed;
use crate::protocol::{Command, Reply, Request};
use crate::workspace;
use shared::{CellGeometry, PoseMm};
use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// What a driver can tell or do.
pub trait ArmDriver {
    /// Move to `pose` (table frame) in a straight line at `speed`; returns when the move
    /// has ended, with the pose reached and the controller's duration.
    fn move_to(&mut self, pose: &PoseMm, speed: Speed) -> Result<Reached, DriverError>;
    /// The current pose (table frame).
    fn pose(&mut self) -> Result<PoseMm, DriverError>;
    /// Stop where it is; the pose (table frame).
    fn stop(&mut self) -> Result<PoseMm, DriverError>;
    /// The current pose and whether a move is running (one a crashed predecessor began,
    /// which the controller finishes). A controller that cannot tell says `false`.
    fn pose_moving(&mut self) -> Result<(PoseMm, bool), DriverError> {
        Ok((self.pose()?, false))
    }
    /// The pose once no move runs, waiting up to `within` for a running one to end (after a
    /// crash the controller finishes the move the dead actor began; after a `stop` the arm
    /// comes to rest): the pose and whether a move still ran when the wait ended.
    fn settled_pose(&mut self, within: Duration) -> Result<(PoseMm, bool), DriverError> {
        let t0 = std::time::Instant::now();
        loop {
            let (pose, moving) = self.pose_moving()?;
            if !moving || t0.elapsed() > within {
                return Ok((pose, moving));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    /// [`ArmDriver::move_to`], unless `halted()` says no (then [`DriverError::Halted`]
    /// and nothing is sent). A driver that numbers its requests decides and numbers the
    /// move in one step, so that a `stop` sent from another thread after `halted()` turned
    /// true carries a higher number than any move it let through: the controller then
    /// cuts that move, or refuses it as stale if the stop came first.
    fn move_unless(&mut self, pose: &PoseMm, speed: Speed, halted: &dyn Fn() -> bool) -> Result<Reached, DriverError> {
        if halted() {
            return Err(DriverError::Halted);
        }
        self.move_to(pose, speed)
    }
}

/// The end of a move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reached {
    /// Pose reached, table frame.
    pub pose: PoseMm,
    /// Controller's duration of the move, seconds.
    pub duration_s: f64,
    /// Cut short by a stop.
    pub stopped: bool,
}

/// A driver failure.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DriverError {
    /// The connection failed and could not be re-established.
    #[error("arm controller at {addr}: {source}")]
    Io {
        /// Address.
        addr: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The sequence-number file could not be read or written.
    #[error("sequence file {path}: {message}")]
    SeqFile {
        /// Path.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// The controller refused the command.
    #[error("arm controller refused request {seq}: {message}")]
    Refused {
        /// Sequence number.
        seq: u64,
        /// Its reason.
        message: String,
    },
    /// A reply that is not of the protocol.
    #[error("arm controller: bad reply line {line:?}: {message}")]
    BadReply {
        /// The line.
        line: String,
        /// Why.
        message: String,
    },
    /// Not sent: an e-stop came after the request this move belongs to.
    #[error("e-stopped: the move was not started")]
    Halted,
}

/// The persisted, strictly increasing sequence number.
#[derive(Debug)]
pub struct SeqStore {
    path: PathBuf,
    last: u64,
}

impl SeqStore {
    /// Open (or create, starting at 0) the file at `path`.
    pub fn open(path: &Path) -> Result<Self, DriverError> {
        let err = |message: String| DriverError::SeqFile {
            path: path.display().to_string(),
            message,
        };
        let last = match std::fs::read_to_string(path) {
            Ok(t) => t
                .trim()
                .parse()
                .map_err(|e| err(format!("holds {:?}, not a number: {e}", t.trim())))?,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => 0,
            Err(e) => return Err(err(e.to_string())),
        };
        Ok(Self {
            path: path.to_path_buf(),
            last,
        })
    }

    /// The last number handed out.
    pub fn last(&self) -> u64 {
        self.last
    }

    /// Hand out the next number, at least `floor + 1`, after it is on disk (written to a
    /// temporary file, synced, renamed over the old one).
    pub fn next(&mut self, floor: u64) -> Result<u64, DriverError> {
        let n = self.last.max(floor) + 1;
        let err = |e: std::io::Error| DriverError::SeqFile {
            path: self.path.display().to_string(),
            message: e.to_string(),
        };
        let tmp = self.path.with_extension("tmp");
        {
            let mut f = std::fs::File::create(&tmp).map_err(err)?;
            writeln!(f, "{n}").map_err(err)?;
            f.sync_all().map_err(err)?;
        }
        std::fs::rename(&tmp, &self.path).map_err(err)?;
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty())
            && let Ok(d) = std::fs::File::open(dir)
        {
            let _ = d.sync_all();
        }
        self.last = n;
        Ok(n)
    }
}

/// The protocol client over TCP.
pub struct TcpDriver {
    addr: String,
    geom: CellGeometry,
    seq: Arc<Mutex<SeqStore>>,
    conn: Option<(BufReader<TcpStream>, TcpStream)>,
    /// How long a reply to `pose`/`stop`/`hello` may take.
    pub reply_timeout: Duration,
    /// How long a move may take before the driver gives up on it.
    pub move_timeout: Duration,
}

impl TcpDriver {
    /// Connect to `addr`, persisting sequence numbers in `seq_file`; `geom` gives the
    /// table -> base transform. Greets the controller and skips above its last number.
    pub fn connect(addr: &str, geom: &CellGeometry, seq_file: &Path) -> Result<Self, DriverError> {
        let mut d = Self {
            addr: addr.to_string(),
            geom: geom.clone(),
            seq: Arc::new(Mutex::new(SeqStore::open(seq_file)?)),
            conn: None,
            reply_timeout: Duration::from_secs(2),
            move_timeout: Duration::from_secs(120),
        };
        d.request(Command::Hello {})?;
        Ok(d)
    }

    /// The last sequence number used.
    pub fn last_seq(&self) -> u64 {
        self.seq.lock().expect("seq store").last()
    }

    fn io(&self, source: std::io::Error) -> DriverError {
        DriverError::Io {
            addr: self.addr.clone(),
            source,
        }
    }

    fn connection(&mut self) -> Result<&mut (BufReader<TcpStream>, TcpStream), DriverError> {
        if self.conn.is_none() {
            let s = TcpStream::connect(&self.addr).map_err(|e| self.io(e))?;
            s.set_nodelay(true).map_err(|e| self.io(e))?;
            let r = BufReader::new(s.try_clone().map_err(|e| self.io(e))?);
            self.conn = Some((r, s));
        }
        Ok(self.conn.as_mut().expect("just connected"))
    }

    fn exchange(&mut self, line: &str, seq: u64, timeout: Duration) -> Result<Reply, std::io::Error> {
        let io = |e: DriverError| match e {
            DriverError::Io { source, .. } => source,
            other => std::io::Error::other(other.to_string()),
        };
        let (reader, writer) = self.connection().map_err(io)?;
        writer.set_read_timeout(Some(timeout))?;
        writer.write_all(line.as_bytes())?;
        writer.write_all(b"\n")?;
        loop {
            let mut text = String::new();
            if reader.read_line(&mut text)? == 0 {
                return Err(std::io::ErrorKind::UnexpectedEof.into());
            }
            let reply: Reply = serde_json::from_str(text.trim())
                .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, format!("{text:?}: {e}")))?;
            if reply.seq == seq {
                return Ok(reply);
            }
            // a late reply to an earlier request: skip it
        }
    }

    /// Send `cmd` with a fresh sequence number; on a broken connection reconnect once
    /// and resend the same line (the controller replays its reply if it had it).
    fn request(&mut self, cmd: Command) -> Result<Reply, DriverError> {
        self.request_unless(cmd, &|| false)
    }

    /// [`TcpDriver::request`], unless `halted()` says no when its number is taken (under
    /// the store's lock, which [`Stopper::stop`] takes too).
    fn request_unless(&mut self, cmd: Command, halted: &dyn Fn() -> bool) -> Result<Reply, DriverError> {
        let seq = {
            let mut store = self.seq.lock().expect("seq store");
            if halted() {
                return Err(DriverError::Halted);
            }
            store.next(0)?
        };
        let timeout = if matches!(cmd, Command::Move { .. }) {
            self.move_timeout
        } else {
            self.reply_timeout
        };
        let line = serde_json::to_string(&Request { seq, cmd }).expect("requests serialise");
        let reply = match self.exchange(&line, seq, timeout) {
            Ok(r) => r,
            Err(e) if e.kind() == std::io::ErrorKind::InvalidData => {
                return Err(DriverError::BadReply {
                    line: e.to_string(),
                    message: "not a reply of the protocol".into(),
                });
            }
            Err(_) => {
                self.conn = None;
                self.exchange(&line, seq, timeout).map_err(|e| {
                    self.conn = None;
                    self.io(e)
                })?
            }
        };
        let mut store = self.seq.lock().expect("seq store");
        if reply.last_seq > store.last() {
            // the controller has seen higher numbers (our file was lost): skip above them
            store.next(reply.last_seq)?;
        }
        drop(store);
        if !reply.ok {
            return Err(DriverError::Refused {
                seq,
                message: reply.error.unwrap_or_default(),
            });
        }
        Ok(reply)
    }

    /// A handle that stops the arm from another thread while this driver waits for a
    /// move: it sends `stop` on its own connection, numbered from the same store.
    pub fn stopper(&self) -> Stopper {
        Stopper {
            addr: self.addr.clone(),
            seq: self.seq.clone(),
        }
    }

    fn table_pose(&self, r: &Reply, seq: u64) -> Result<PoseMm, DriverError> {
        let p = r.pose.ok_or_else(|| DriverError::BadReply {
            line: format!("{r:?}"),
            message: format!("reply {seq} carries no pose"),
        })?;
        Ok(workspace::to_table(&self.geom, &p))
    }
}

/// Sends `stop` on a connection of its own (see [`TcpDriver::stopper`]).
#[derive(Debug, Clone)]
pub struct Stopper {
    addr: String,
    seq: Arc<Mutex<SeqStore>>,
}

impl Stopper {
    /// Stop the arm now; returns once the controller has acknowledged.
    pub fn stop(&self) -> Result<(), DriverError> {
        let io = |source| DriverError::Io {
            addr: self.addr.clone(),
            source,
        };
        let seq = self.seq.lock().expect("seq store").next(0)?;
        let mut s = TcpStream::connect(&self.addr).map_err(io)?;
        s.set_read_timeout(Some(Duration::from_secs(2))).map_err(io)?;
        let line = serde_json::to_string(&Request {
            seq,
            cmd: Command::Stop {},
        })
        .expect("requests serialise");
        s.write_all(format!("{line}\n").as_bytes()).map_err(io)?;
        let mut text = String::new();
        BufReader::new(s).read_line(&mut text).map_err(io)?;
        let reply: Reply = serde_json::from_str(text.trim()).map_err(|e| DriverError::BadReply {
            line: text.clone(),
            message: e.to_string(),
        })?;
        if reply.ok {
            Ok(())
        } else {
            Err(DriverError::Refused {
                seq,
                message: reply.error.unwrap_or_default(),
            })
        }
    }
}

impl ArmDriver for TcpDriver {
    fn move_to(&mut self, pose: &PoseMm, speed: Speed) -> Result<Reached, DriverError> {
        self.move_unless(pose, speed, &|| false)
    }

    fn pose(&mut self) -> Result<PoseMm, DriverError> {
        let r = self.request(Command::Pose {})?;
        self.table_pose(&r, r.seq)
    }

    fn stop(&mut self) -> Result<PoseMm, DriverError> {
        let r = self.request(Command::Stop {})?;
        self.table_pose(&r, r.seq)
    }

    fn pose_moving(&mut self) -> Result<(PoseMm, bool), DriverError> {
        let r = self.request(Command::Pose {})?;
        Ok((self.table_pose(&r, r.seq)?, r.moving))
    }

    fn move_unless(&mut self, pose: &PoseMm, speed: Speed, halted: &dyn Fn() -> bool) -> Result<Reached, DriverError> {
        let base = workspace::to_base(&self.geom, pose);
        let r = self.request_unless(Command::Move { pose: base, speed }, halted)?;
        Ok(Reached {
            pose: self.table_pose(&r, r.seq)?,
            duration_s: r.duration_s.unwrap_or(0.0),
            stopped: r.stopped,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sequence_numbers_survive_a_restart_and_never_repeat() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("arm.seq");
        let mut s = SeqStore::open(&path).unwrap();
        assert_eq!(s.next(0).unwrap(), 1);
        assert_eq!(s.next(0).unwrap(), 2);
        drop(s);
        let mut s = SeqStore::open(&path).unwrap();
        assert_eq!(s.last(), 2);
        assert_eq!(s.next(0).unwrap(), 3);
        assert_eq!(s.next(10).unwrap(), 11);
        std::fs::write(&path, "garbage").unwrap();
        let e = SeqStore::open(&path).unwrap_err().to_string();
        assert!(e.contains("arm.seq") && e.contains("garbage"), "{e}");
    }
}
