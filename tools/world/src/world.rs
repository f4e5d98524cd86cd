//! The running world: the mechanics and the firmware behind a pseudo-terminal whose
//! slave is linked at the configured port path, served by one thread that throttles the
//! line to the baud rate (10 bits per byte, both directions) and injects the faults.
//!
//! The world's own operations ([`World::press`], [`World::release`], [`World::nudge`],
//! [`World::turn_body`]) are what the arm does to the hand; tests call them directly and
//! the simulated arm ([`crate::arm_host`]) calls the same functions and reports its poses
//! ([`World::arm_moved`]), which move the object on the table ([`crate::object`]).

use crate::firmware::{Executed, Firmware, FirmwareConfig};
use crate::object::{ObjectSpec, ObjectTruth, Physics};
use crate::{FaultSpec, HandTruth, Mechanics, OpError};
use hand::protocol::LineBuffer;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serialport::{SerialPort, TTYPort};
use shared::{HandConfig, HandSection, HandSpec, PoseMm};
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Everything the world needs to start.
#[derive(Debug, Clone)]
pub struct WorldOptions {
    /// The hand.
    pub spec: HandSpec,
    /// The `[hand]` table (port path, baud, firmware constants).
    pub hand: HandSection,
    /// Start configuration.
    pub start: HandConfig,
    /// Simulated motion runs this many times faster than real time.
    pub time_scale: f64,
    /// Fault rates.
    pub faults: FaultSpec,
    /// Seed of every random draw.
    pub seed: u64,
    /// Fingertip speed of the motor, mm/s (the time model's `motor_mm_s`).
    pub motor_mm_s: f64,
    /// The grasp's physical constants (fingertips, friction, grip force).
    pub physics: Physics,
}

/// A world that could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WorldError {
    /// The pseudo-terminal could not be created.
    #[error("pseudo-terminal: {0}")]
    Pty(#[from] serialport::Error),
    /// The port link could not be made.
    #[error("linking {path}: {message}")]
    Link {
        /// The link path.
        path: String,
        /// The error.
        message: String,
    },
    /// Bad options.
    #[error("{0}")]
    Options(String),
}

/// Counters of what the world did (faults injected, bytes carried).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Stats {
    /// Bytes received from the host.
    pub bytes_in: u64,
    /// Bytes sent to the host.
    pub bytes_out: u64,
    /// Bytes garbled.
    pub garbled: u64,
    /// Bytes dropped.
    pub dropped: u64,
    /// Unplugs.
    pub disconnects: u64,
    /// Arduino resets.
    pub resets: u64,
    /// Fingers left loose at a release.
    pub loose: u64,
    /// Turns that stalled.
    pub stalls: u64,
    /// Turns the firmware's watchdog ended: the host fell silent while the motor ran.
    pub watchdog_stops: u64,
}

struct Inner {
    mech: Mechanics,
    fw: Firmware,
    rng: ChaCha8Rng,
    faults: FaultSpec,
    stats: Stats,
    reset_at: Option<Instant>,
}

/// The simulated cell: the hand, the object on the table, the arm's last pose.
pub struct World {
    inner: Arc<Mutex<Inner>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    link: PathBuf,
}

impl World {
    /// Start the world: create the pseudo-terminal, link it at `[hand] port`, serve it.
    pub fn start(opts: WorldOptions) -> Result<Self, WorldError> {
        arm::sim::check_time_scale(opts.time_scale).map_err(WorldError::Options)?;
        if opts.start.d_mm.len() != opts.spec.digits() {
            return Err(WorldError::Options(format!(
                "the start configuration has {} digits, the hand {}",
                opts.start.d_mm.len(),
                opts.spec.digits()
            )));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
        let mut mech = Mechanics::new(opts.spec.clone(), &opts.start);
        mech.set_physics(opts.physics);
        let now = Instant::now();
        let fcfg = FirmwareConfig {
            steps_per_mm: opts.hand.steps_per_mm,
            counts_per_mm: opts.hand.encoder_counts_per_mm,
            watchdog: Duration::from_millis(opts.hand.watchdog_ms),
            steps_per_s: opts.motor_mm_s * opts.hand.steps_per_mm * opts.time_scale,
            boot_time: Duration::from_secs_f64(1.5 / opts.time_scale),
        };
        let fw = Firmware::new(fcfg, &mech, rng.r#gen(), now);
        let inner = Arc::new(Mutex::new(Inner {
            mech,
            fw,
            rng,
            faults: opts.faults,
            stats: Stats::default(),
            reset_at: None,
        }));
        let link = PathBuf::from(&opts.hand.port);
        let pty = Pty::open(&link)?;
        let stop = Arc::new(AtomicBool::new(false));
        let byte_time = Duration::from_secs_f64(10.0 / opts.hand.baud as f64);
        let thread = {
            let (inner, stop, link) = (inner.clone(), stop.clone(), link.clone());
            std::thread::Builder::new()
                .name("world-serial".into())
                .spawn(move || serve(inner, stop, link, pty, byte_time))
                .map_err(|e| WorldError::Options(e.to_string()))?
        };
        Ok(Self {
            inner,
            stop,
            thread: Some(thread),
            link,
        })
    }

    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The port path the world links its pseudo-terminal at.
    pub fn port(&self) -> &Path {
        &self.link
    }

    /// Ground truth of the hand.
    pub fn truth(&self) -> HandTruth {
        self.lock().mech.truth()
    }

    /// Every `TURN` the firmware executed, across resets.
    pub fn command_log(&self) -> Vec<Executed> {
        self.lock().fw.log().to_vec()
    }

    /// Fault and traffic counters.
    pub fn stats(&self) -> Stats {
        self.lock().stats
    }

    /// Whether the motor runs a `TURN` now.
    pub fn turning(&self) -> bool {
        self.lock().fw.turning()
    }

    /// The firmware's boot id.
    pub fn boot_id(&self) -> u32 {
        self.lock().fw.boot_id()
    }

    /// Replace the fault rates (tests switch faults off for their final check).
    pub fn set_faults(&self, faults: FaultSpec) {
        self.lock().faults = faults;
    }

    /// Put the hand at `q` with `pressed` held, as if it had been left there (tests).
    pub fn place(&self, q: &HandConfig, pressed: Option<usize>) {
        self.lock().mech.set(q, pressed);
    }

    /// Put a rigid stop under each digit (a grasped object's surface; `None`: nothing),
    /// see [`Mechanics::set_contact`].
    pub fn set_contact(&self, contact_mm: &[Option<f64>]) {
        self.lock().mech.set_contact(contact_mm);
    }

    /// Place the object on the table for a job (replacing any), not held.
    pub fn place_object(&self, spec: &ObjectSpec) -> Result<(), String> {
        self.lock().mech.place_object(spec)
    }

    /// Take the object away.
    pub fn clear_object(&self) {
        self.lock().mech.clear_object();
    }

    /// Ground truth of the object (`None`: nothing placed).
    pub fn object(&self) -> Option<ObjectTruth> {
        self.lock().mech.object()
    }

    /// The arm ended a move at `pose` (table frame): a held object follows or slips, a
    /// lift takes a squeezed object off the table if the friction holds.
    pub fn arm_moved(&self, pose: &PoseMm) {
        self.lock().mech.arm_moved(pose);
    }

    /// The arm's pose last reported by [`World::arm_moved`].
    pub fn arm_pose(&self) -> Option<PoseMm> {
        self.lock().mech.arm_pose()
    }

    /// Reset the Arduino now.
    pub fn reset_arduino(&self) {
        let mut g = self.lock();
        let id = g.rng.r#gen();
        let Inner { mech, fw, stats, .. } = &mut *g;
        fw.reset(mech, id, Instant::now());
        stats.resets += 1;
    }

    /// The arm presses finger `j`'s knob against the wall.
    pub fn press(&self, j: usize) -> Result<(), OpError> {
        self.lock().mech.press(j)
    }

    /// The arm lets go of the knob it holds (if any); returns the finger released.
    pub fn release(&self) -> Option<usize> {
        let mut g = self.lock();
        let p = g.faults.noengage;
        let loose = p > 0.0 && g.rng.gen_bool(p);
        let r = g.mech.release(loose);
        if r.is_some() && loose {
            g.stats.loose += 1;
        }
        r
    }

    /// The arm nudges finger `j` sideways: `true` if it resists (engaged).
    pub fn nudge(&self, j: usize) -> Result<bool, OpError> {
        self.lock().mech.nudge(j)
    }

    /// The arm turns the body about the hand's axis by `body_deg` with the pressed finger
    /// held; returns the turn achieved (see [`Mechanics::turn_body`]).
    pub fn turn_body(&self, body_deg: f64) -> Result<f64, OpError> {
        self.lock().mech.turn_body(body_deg)
    }
}

impl Drop for World {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let _ = std::fs::remove_file(&self.link);
    }
}

/// The pseudo-terminal pair: the master is the firmware's end; the slave is kept open
/// here too so that the host closing and reopening its end is not a hang-up.
struct Pty {
    master: TTYPort,
    _slave: TTYPort,
}

impl Pty {
    fn open(link: &Path) -> Result<Self, WorldError> {
        let (mut master, slave) = TTYPort::pair()?;
        master.set_timeout(Duration::from_millis(1))?;
        let name = slave
            .name()
            .ok_or_else(|| WorldError::Options("the slave has no name".into()))?;
        let err = |e: std::io::Error| WorldError::Link {
            path: link.display().to_string(),
            message: e.to_string(),
        };
        if let Some(dir) = link.parent() {
            std::fs::create_dir_all(dir).map_err(err)?;
        }
        let tmp = link.with_extension("new");
        let _ = std::fs::remove_file(&tmp);
        std::os::unix::fs::symlink(&name, &tmp).map_err(err)?;
        std::fs::rename(&tmp, link).map_err(err)?;
        Ok(Self { master, _slave: slave })
    }
}

/// The serial thread: read, throttle, decode, execute, advance the motor, write.
impl Inner {
    /// A byte as the line delivers it, in either direction: dropped with probability
    /// `faults.drop`, else one of its low seven bits flipped with probability
    /// `faults.garble` (seeded, counted in the stats).
    fn on_the_line(&mut self, b: u8) -> Option<u8> {
        let (drop, flip) = (self.faults.drop, self.faults.garble);
        if drop > 0.0 && self.rng.gen_bool(drop) {
            self.stats.dropped += 1;
            return None;
        }
        if flip > 0.0 && self.rng.gen_bool(flip) {
            self.stats.garbled += 1;
            return Some(b ^ (1 << self.rng.gen_range(0..7)));
        }
        Some(b)
    }
}

fn serve(inner: Arc<Mutex<Inner>>, stop: Arc<AtomicBool>, link: PathBuf, pty: Pty, byte_time: Duration) {
    let mut pty = Some(pty);
    let mut unplugged_until: Option<Instant> = None;
    let mut incoming: VecDeque<(Instant, u8)> = VecDeque::new();
    let mut outgoing: VecDeque<(Instant, Vec<u8>)> = VecDeque::new();
    let mut last_in = Instant::now();
    let mut last_out = Instant::now();
    let mut lines = LineBuffer::default();
    let mut buf = [0u8; 512];
    while !stop.load(Ordering::SeqCst) {
        let now = Instant::now();
        // the cable
        if let Some(t) = unplugged_until {
            if now < t {
                std::thread::sleep(Duration::from_millis(1));
                advance(&inner, &mut Vec::new(), now);
                continue;
            }
            match Pty::open(&link) {
                Ok(p) => pty = Some(p),
                Err(_) => {
                    std::thread::sleep(Duration::from_millis(5));
                    continue;
                }
            }
            unplugged_until = None;
            incoming.clear();
            outgoing.clear();
            lines.clear();
            let mut g = inner.lock().unwrap_or_else(|e| e.into_inner());
            if g.faults.disconnect_resets {
                // the first open after a plug-in raises DTR: the Nano reboots
                let id = g.rng.r#gen();
                let Inner { mech, fw, stats, .. } = &mut *g;
                fw.reset(mech, id, Instant::now());
                stats.resets += 1;
            }
        }
        let Some(p) = pty.as_mut() else { break };
        // wait for bytes, at most until the next byte or line falls due
        let next_due = [incoming.front().map(|x| x.0), outgoing.front().map(|x| x.0)]
            .into_iter()
            .flatten()
            .min();
        let wait = next_due
            .map(|t| t.saturating_duration_since(now))
            .unwrap_or(Duration::from_millis(1))
            .clamp(Duration::from_micros(20), Duration::from_millis(1));
        let _ = p.master.set_timeout(wait);
        if let Ok(n) = p.master.read(&mut buf)
            && n > 0
        {
            let t_read = Instant::now();
            let mut g = inner.lock().unwrap_or_else(|e| e.into_inner());
            g.stats.bytes_in += n as u64;
            for &b0 in &buf[..n] {
                let Some(b) = g.on_the_line(b0) else { continue };
                // the byte's last bit arrives one byte time after the previous one
                last_in = last_in.max(t_read) + byte_time;
                incoming.push_back((last_in, b));
            }
        }
        let now = Instant::now();
        let mut replies = Vec::new();
        let mut unplug = None;
        {
            let mut g = inner.lock().unwrap_or_else(|e| e.into_inner());
            while incoming.front().is_some_and(|x| x.0 <= now) {
                let (_, b) = incoming.pop_front().unwrap_or((now, 0));
                if g.fw.booting(now) {
                    continue;
                }
                g.fw.heard(now);
                for raw in lines.push(&[b]) {
                    let Inner {
                        mech,
                        fw,
                        rng,
                        faults,
                        stats,
                        reset_at,
                    } = &mut *g;
                    let stall_at = (faults.stall > 0.0 && rng.gen_bool(faults.stall)).then(|| rng.gen_range(0.0..1.0));
                    if stall_at.is_some() && raw.windows(4).any(|w| w == b"TURN") {
                        stats.stalls += 1;
                    }
                    replies.extend(fw.handle(&raw, mech, stall_at, now));
                    if raw.first() == Some(&b'N') {
                        if faults.reset > 0.0 && rng.gen_bool(faults.reset) && reset_at.is_none() {
                            *reset_at = Some(now + Duration::from_micros(rng.gen_range(0..30_000)));
                        }
                        if faults.disconnect > 0.0 && rng.gen_bool(faults.disconnect) {
                            unplug = Some(Duration::from_millis(faults.disconnect_ms));
                        }
                    }
                }
            }
        }
        advance(&inner, &mut replies, now);
        // queue the replies, paced at the baud rate, damaged as configured
        if !replies.is_empty() {
            let mut g = inner.lock().unwrap_or_else(|e| e.into_inner());
            for l in replies {
                let mut bytes = Vec::new();
                for b0 in l.encode().into_bytes() {
                    let Some(b) = g.on_the_line(b0) else { continue };
                    bytes.push(b);
                }
                let t = Instant::now();
                last_out = last_out.max(t) + byte_time * bytes.len() as u32;
                outgoing.push_back((last_out, bytes));
            }
        }
        let now = Instant::now();
        while outgoing.front().is_some_and(|x| x.0 <= now) {
            let (_, bytes) = outgoing.pop_front().unwrap_or((now, Vec::new()));
            let _ = p.master.set_timeout(Duration::from_millis(5));
            if p.master.write_all(&bytes).is_ok() {
                inner.lock().unwrap_or_else(|e| e.into_inner()).stats.bytes_out += bytes.len() as u64;
            }
        }
        if let Some(d) = unplug {
            pty = None;
            let _ = std::fs::remove_file(&link);
            unplugged_until = Some(Instant::now() + d);
            inner.lock().unwrap_or_else(|e| e.into_inner()).stats.disconnects += 1;
        }
    }
}

/// Advance the motor and fire a scheduled reset.
fn advance(inner: &Arc<Mutex<Inner>>, out: &mut Vec<hand::protocol::FirmwareLine>, now: Instant) {
    let mut g = inner.lock().unwrap_or_else(|e| e.into_inner());
    let Inner {
        mech,
        fw,
        rng,
        faults,
        stats,
        reset_at,
    } = &mut *g;
    if reset_at.is_some_and(|t| now >= t) {
        *reset_at = None;
        fw.reset(mech, rng.r#gen(), now);
        stats.resets += 1;
    }
    let lines = fw.advance(mech, faults.miss, rng, now);
    stats.watchdog_stops += lines
        .iter()
        .filter(|l| {
            matches!(
                l,
                hand::protocol::FirmwareLine::Reply {
                    answer: hand::protocol::Answer::Done {
                        end: hand::protocol::TurnEnd::Watchdog,
                        ..
                    },
                    ..
                }
            )
        })
        .count() as u64;
    out.extend(lines);
}
