//! The simulated arm: a server of the controller protocol (`PROTOCOL.md`) bound to
//! loopback, meant to be hosted by `cellctl world` next to the simulated hand, so that
//! there is one world: the knob the arm pushes into a face is what disengages the
//! finger.
//!
//! The server owns the arm's pose and executes each move on the motion model
//! ([`crate::motion`]) scaled by `time_scale`. It refuses moves outside the workspace and
//! moves whose sweep touches a face ([`crate::collision`], with the hand's true
//! configuration). After a move it derives the hand's contacts from geometry
//! ([`crate::validate::knob_depths`]): a finger knob pushed in by the press depth is
//! pressed ([`HandContact::press`]); the pressed knob no longer pushed in is released;
//! a knob may touch a face when it is held, or squarely at it at the move's end (a
//! contact) or at its start when the move goes straight off the face (backing off);
//! a wrist turn with the centre fixed while a knob is held turns the body about the
//! held finger ([`HandContact::turn_body`]), which may stop against a neighbour.

use crate::collision::{self, Sweep};
use crate::motion::{self, Speed};
use crate::plan::Cell;
use crate::protocol::{Command, Reply, Request};
use crate::validate::{DEPTH_TOL_MM, backs_straight_off, knob_depths};
use crate::workspace;
use shared::{ArmSection, CellGeometry, HandConfig, HandSpec, PoseMm};
use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// The hand as the arm touches it: what the world's hand offers the arm.
pub trait HandContact: Send {
    /// The hand's true configuration and pressed finger.
    fn truth(&self) -> (HandConfig, Option<usize>);
    /// The knob of finger `j` is pushed in: it disengages.
    fn press(&mut self, j: usize) -> Result<(), String>;
    /// The held knob is let go; returns the finger released.
    fn release(&mut self) -> Option<usize>;
    /// The body turns by `body_deg` about the held finger; returns the turn achieved.
    fn turn_body(&mut self, body_deg: f64) -> Result<f64, String>;
    /// The arm is at `pose` (table frame): at start and after every move, once the
    /// contacts above are settled. A world with an object on the table moves a held
    /// object with the hand here.
    fn arm_moved(&mut self, _pose: &PoseMm) {}
}

/// Settings of the simulated arm.
#[derive(Debug, Clone)]
pub struct SimArmOptions {
    /// `[cell_geometry]`.
    pub geom: CellGeometry,
    /// `[arm]`.
    pub arm: ArmSection,
    /// The hand's digits and limits.
    pub hand: HandSpec,
    /// Pose at start (table frame).
    pub start: PoseMm,
    /// Simulated seconds per wall-clock second.
    pub time_scale: f64,
    /// Address to bind, e.g. `127.0.0.1:0` (loopback only).
    pub bind: String,
}

/// Counters of the simulated arm.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SimStats {
    /// Moves executed.
    pub moves: u64,
    /// Of them, moves cut short by a `stop`.
    pub stopped: u64,
    /// Modelled seconds of motion executed.
    pub motion_s: f64,
    /// Requests refused.
    pub refused: u64,
}

struct State {
    pose: PoseMm,
    moving: bool,
    /// The running move's `(seq, request line)`.
    running: Option<(u64, String)>,
    last_seq: u64,
    cache: VecDeque<(u64, String, Reply)>,
    stats: SimStats,
}

struct Shared {
    opts: SimArmOptions,
    state: Mutex<State>,
    stop: AtomicBool,
    shutdown: AtomicBool,
    hand: Arc<Mutex<dyn HandContact>>,
}

/// A running simulated arm; stops serving when dropped.
pub struct SimArm {
    shared: Arc<Shared>,
    addr: SocketAddr,
    thread: Option<JoinHandle<()>>,
}

/// Why the simulated arm could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// Only loopback addresses are served.
    #[error("the simulated arm binds loopback only, not {0}")]
    NotLoopback(String),
    /// Binding failed.
    #[error("cannot bind {addr}: {source}")]
    Bind {
        /// Address.
        addr: String,
        /// Cause.
        source: std::io::Error,
    },
    /// Bad options.
    #[error("{0}")]
    Options(String),
}

/// The time scales the simulated arm accepts, and the world, which runs it at its own: from a
/// thousand times slower than real time to ten thousand times faster. Every modelled duration
/// divided by the scale becomes a `Duration`; a scale of 1e-300 (positive, as once checked)
/// would overflow one with a panic in the middle of a motion.
pub const TIME_SCALE_RANGE: std::ops::RangeInclusive<f64> = 0.001..=10_000.0;

/// `scale` checked against [`TIME_SCALE_RANGE`], the one check of the simulated arm, the
/// world and `cellctl world`: the error names the value and the range.
pub fn check_time_scale(scale: f64) -> Result<(), String> {
    if TIME_SCALE_RANGE.contains(&scale) {
        Ok(())
    } else {
        Err(format!(
            "time_scale = {scale}: must be from {} to {}",
            TIME_SCALE_RANGE.start(),
            TIME_SCALE_RANGE.end()
        ))
    }
}

impl SimArm {
    /// Bind and serve in a background thread.
    pub fn start(opts: SimArmOptions, hand: Arc<Mutex<dyn HandContact>>) -> Result<Self, SimError> {
        check_time_scale(opts.time_scale).map_err(SimError::Options)?;
        let listener = TcpListener::bind(&opts.bind).map_err(|source| SimError::Bind {
            addr: opts.bind.clone(),
            source,
        })?;
        let addr = listener.local_addr().map_err(|source| SimError::Bind {
            addr: opts.bind.clone(),
            source,
        })?;
        if !addr.ip().is_loopback() {
            return Err(SimError::NotLoopback(addr.to_string()));
        }
        listener.set_nonblocking(true).map_err(|source| SimError::Bind {
            addr: opts.bind.clone(),
            source,
        })?;
        let shared = Arc::new(Shared {
            state: Mutex::new(State {
                pose: opts.start,
                moving: false,
                running: None,
                last_seq: 0,
                cache: VecDeque::new(),
                stats: SimStats::default(),
            }),
            opts,
            stop: AtomicBool::new(false),
            shutdown: AtomicBool::new(false),
            hand,
        });
        shared.hand.lock().expect("hand").arm_moved(&shared.opts.start);
        let s = shared.clone();
        let thread = std::thread::spawn(move || {
            while !s.shutdown.load(Ordering::Relaxed) {
                match listener.accept() {
                    Ok((stream, _)) => {
                        let s = s.clone();
                        std::thread::spawn(move || serve(s, stream));
                    }
                    Err(_) => std::thread::sleep(Duration::from_millis(5)),
                }
            }
        });
        Ok(Self {
            shared,
            addr,
            thread: Some(thread),
        })
    }

    /// The address served.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The arm's true pose (table frame).
    pub fn pose(&self) -> PoseMm {
        self.shared.state.lock().expect("sim state").pose
    }

    /// Whether a move is running.
    pub fn moving(&self) -> bool {
        self.shared.state.lock().expect("sim state").moving
    }

    /// Counters.
    pub fn stats(&self) -> SimStats {
        self.shared.state.lock().expect("sim state").stats
    }
}

impl Drop for SimArm {
    fn drop(&mut self) {
        self.shared.shutdown.store(true, Ordering::Relaxed);
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn serve(s: Arc<Shared>, stream: TcpStream) {
    let _ = stream.set_nonblocking(false);
    let _ = stream.set_read_timeout(Some(Duration::from_millis(50)));
    let writer = Arc::new(Mutex::new(match stream.try_clone() {
        Ok(w) => w,
        Err(_) => return,
    }));
    let mut reader = BufReader::new(stream);
    let mut line = String::new();
    while !s.shutdown.load(Ordering::Relaxed) {
        match reader.read_line(&mut line) {
            Ok(0) => return,
            Ok(_) => {}
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => continue,
            Err(_) => return,
        }
        let text = std::mem::take(&mut line);
        let text = text.trim().to_string();
        if text.is_empty() {
            continue;
        }
        let (s2, w2) = (s.clone(), writer.clone());
        let is_move = serde_json::from_str::<Request>(&text).is_ok_and(|r| matches!(r.cmd, Command::Move { .. }));
        let job = move || {
            let reply = handle(&s2, &text);
            let mut out = serde_json::to_string(&reply).expect("replies serialise");
            out.push('\n');
            let _ = w2.lock().expect("writer").write_all(out.as_bytes());
        };
        if is_move {
            std::thread::spawn(job); // keep reading: a stop may come while it runs
        } else {
            job();
        }
    }
}

fn refuse(s: &Shared, seq: u64, error: String) -> Reply {
    let mut st = s.state.lock().expect("sim state");
    st.stats.refused += 1;
    Reply {
        seq,
        ok: false,
        last_seq: st.last_seq,
        error: Some(error),
        pose: Some(workspace::to_base(&s.opts.geom, &st.pose)),
        ..Reply::default()
    }
}

fn handle(s: &Shared, text: &str) -> Reply {
    let req: Request = match serde_json::from_str(text) {
        Ok(r) => r,
        Err(e) => {
            let seq = serde_json::from_str::<serde_json::Value>(text)
                .ok()
                .and_then(|v| v.get("seq").and_then(|x| x.as_u64()))
                .unwrap_or(0);
            return refuse(s, seq, format!("not a request of the protocol: {e}"));
        }
    };
    let geom = &s.opts.geom;
    {
        let mut st = s.state.lock().expect("sim state");
        if st
            .running
            .as_ref()
            .is_some_and(|(q, line)| *q == req.seq && line == text)
        {
            // a resend of the running move (the connection broke): answer when it ends
            drop(st);
            return await_reply(s, req.seq);
        }
        if let Some((_, line, reply)) = st.cache.iter().find(|(q, _, _)| *q == req.seq) {
            if line == text {
                return Reply {
                    last_seq: st.last_seq,
                    ..reply.clone()
                }; // a resend: the same answer, nothing done twice
            }
            let last = st.last_seq;
            drop(st);
            return refuse(
                s,
                req.seq,
                format!("seq {} was used for another request (last {last})", req.seq),
            );
        }
        if req.seq <= st.last_seq && !matches!(req.cmd, Command::Hello {}) {
            let last = st.last_seq;
            drop(st);
            return refuse(
                s,
                req.seq,
                format!("stale seq {}: the last executed is {last}", req.seq),
            );
        }
        let reply = |st: &State| Reply {
            seq: req.seq,
            ok: true,
            pose: Some(workspace::to_base(geom, &st.pose)),
            moving: st.moving,
            last_seq: st.last_seq,
            ..Reply::default()
        };
        match req.cmd {
            Command::Hello {} => return reply(&st),
            Command::Pose {} | Command::Stop {} => {
                if req.cmd == (Command::Stop {}) {
                    s.stop.store(true, Ordering::Relaxed);
                }
                st.last_seq = req.seq;
                let r = reply(&st);
                remember(&mut st, req.seq, text, &r);
                return r;
            }
            Command::Move { .. } if st.moving => {
                drop(st);
                return refuse(s, req.seq, "busy: a move is running".into());
            }
            Command::Move { .. } => {
                st.moving = true;
                st.running = Some((req.seq, text.to_string()));
                st.last_seq = req.seq;
                s.stop.store(false, Ordering::Relaxed);
            }
        }
    }
    let Command::Move { pose, speed } = req.cmd else {
        unreachable!("other commands returned above")
    };
    let result = execute_move(s, &workspace::to_table(geom, &pose), speed);
    let mut st = s.state.lock().expect("sim state");
    st.moving = false;
    st.running = None;
    let reply = match result {
        Ok((duration_s, stopped)) => {
            st.stats.moves += 1;
            st.stats.stopped += u64::from(stopped);
            st.stats.motion_s += duration_s;
            Reply {
                seq: req.seq,
                ok: true,
                pose: Some(workspace::to_base(geom, &st.pose)),
                duration_s: Some(duration_s),
                stopped,
                last_seq: st.last_seq,
                ..Reply::default()
            }
        }
        Err(error) => {
            st.stats.refused += 1;
            Reply {
                seq: req.seq,
                ok: false,
                pose: Some(workspace::to_base(geom, &st.pose)),
                last_seq: st.last_seq,
                error: Some(error),
                ..Reply::default()
            }
        }
    };
    remember(&mut st, req.seq, text, &reply);
    reply
}

/// Wait for the running move `seq` to end and return its cached reply.
fn await_reply(s: &Shared, seq: u64) -> Reply {
    loop {
        std::thread::sleep(Duration::from_millis(2));
        let st = s.state.lock().expect("sim state");
        if let Some((_, _, reply)) = st.cache.iter().find(|(q, _, _)| *q == seq) {
            return Reply {
                last_seq: st.last_seq,
                ..reply.clone()
            };
        }
        if st.running.is_none() || s.shutdown.load(Ordering::Relaxed) {
            drop(st);
            return refuse(s, seq, format!("move {seq} ended without a reply"));
        }
    }
}

/// Keep the last 64 replies for resends.
fn remember(st: &mut State, seq: u64, text: &str, reply: &Reply) {
    st.cache.push_back((seq, text.to_string(), reply.clone()));
    if st.cache.len() > 64 {
        st.cache.pop_front();
    }
}

/// Carry out one move; `(duration, stopped)`.
fn execute_move(s: &Shared, to: &PoseMm, speed: Speed) -> Result<(f64, bool), String> {
    let o = &s.opts;
    let cell = Cell {
        geom: &o.geom,
        arm: &o.arm,
        hand: &o.hand,
    };
    let from = s.state.lock().expect("sim state").pose;
    workspace::check_move(&o.arm, &o.geom, &from, to).map_err(|e| e.to_string())?;
    let (hand, pressed) = s.hand.lock().expect("hand").truth();
    let g = &o.arm.hand;
    let pushed = |p: &PoseMm, th: &[f64]| {
        knob_depths(&cell, p, th)
            .into_iter()
            .filter(|&(k, _, d)| k > 0 && d >= g.press_depth_mm - DEPTH_TOL_MM)
            .collect::<Vec<_>>()
    };
    let held_face = pressed.and_then(|j| pushed(&from, &hand.theta_deg).into_iter().find(|&(k, _, _)| k == j));
    let fixed_centre =
        (to.x_mm - from.x_mm).abs() < 1e-6 && (to.y_mm - from.y_mm).abs() < 1e-6 && (to.z_mm - from.z_mm).abs() < 1e-6;
    let rotate = held_face.is_some() && fixed_centre && (to.yaw_deg - from.yaw_deg).abs() > 1e-9;
    // the knob allowed on a face: the held one, or the deepest one squarely at a face at
    // the end (a contact), or else at the start when the move goes straight off that face,
    // yaw and height kept (a back-off)
    let at_face = |p: &PoseMm| {
        knob_depths(&cell, p, &hand.theta_deg)
            .into_iter()
            .filter(|&(k, _, d)| k > 0 && d > -o.arm.min_gap_mm)
            .max_by(|a, b| a.2.total_cmp(&b.2))
            .map(|(k, f, _)| (k, f))
    };
    let straight_off = |&(_, f): &(usize, usize)| backs_straight_off(&cell, f, &from, to);
    let touch = held_face
        .map(|(k, f, _)| (k, f))
        .or_else(|| at_face(to))
        .or_else(|| at_face(&from).filter(straight_off));
    collision::check_sweep(
        &o.arm,
        &o.geom,
        &Sweep {
            from: &from,
            to,
            hand: &hand,
            d_to: None,
            held: if rotate { pressed } else { None },
            touch,
            carried: None,
        },
    )
    .map_err(|e| format!("collision: {e}"))?;
    let mut end_theta = hand.theta_deg.clone();
    if rotate && let Some(j) = pressed {
        end_theta[j] -= to.yaw_deg - from.yaw_deg;
    }
    if let Some(&(k, f, d)) = knob_depths(&cell, to, &end_theta)
        .iter()
        .find(|&&(_, _, d)| d > g.press_depth_mm + DEPTH_TOL_MM)
    {
        return Err(format!(
            "digit {k}'s knob would be pushed {d:.3} mm into face {}, beyond its travel ({} mm)",
            o.geom.faces[f].name, g.press_depth_mm
        ));
    }
    // run the clock
    let duration = motion::duration_s(&o.arm, &from, to, speed);
    let wall = Duration::from_secs_f64(duration / o.time_scale);
    let t0 = std::time::Instant::now();
    let mut fraction = 1.0;
    let mut stopped = false;
    while t0.elapsed() < wall {
        if s.stop.load(Ordering::Relaxed) {
            fraction = (t0.elapsed().as_secs_f64() / wall.as_secs_f64()).clamp(0.0, 1.0);
            stopped = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(2).min(wall.saturating_sub(t0.elapsed())));
    }
    let mut end = PoseMm {
        x_mm: from.x_mm + fraction * (to.x_mm - from.x_mm),
        y_mm: from.y_mm + fraction * (to.y_mm - from.y_mm),
        z_mm: from.z_mm + fraction * (to.z_mm - from.z_mm),
        yaw_deg: from.yaw_deg + fraction * (to.yaw_deg - from.yaw_deg),
    };
    let mut hand_lock = s.hand.lock().expect("hand");
    let mut felt_stop = None;
    if rotate {
        let asked = end.yaw_deg - from.yaw_deg;
        let got = hand_lock.turn_body(asked)?;
        if (got - asked).abs() > 1e-6 {
            end.yaw_deg = from.yaw_deg + got;
            felt_stop = Some((asked, got));
        }
    }
    s.state.lock().expect("sim state").pose = end;
    let (hand_now, pressed_now) = hand_lock.truth();
    let now = pushed(&end, &hand_now.theta_deg);
    if let Some(j) = pressed_now
        && !now.iter().any(|&(k, _, _)| k == j)
    {
        hand_lock.release();
    }
    if let Some(&(k, _, _)) = now.first()
        && hand_lock.truth().1 != Some(k)
    {
        hand_lock.press(k)?;
    }
    hand_lock.arm_moved(&end);
    if let Some((asked, got)) = felt_stop {
        return Err(format!(
            "the held finger met a stop: the wrist turned {got:.3}° of {asked:.3}°"
        ));
    }
    Ok((duration * fraction, stopped))
}
