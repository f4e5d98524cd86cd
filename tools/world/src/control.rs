//! The world's control channel: a Unix socket (path `[world] control_socket`) speaking
//! JSON lines, one request and one reply per line. For tests and tools only; the cell's
//! processes never use it.
//!
//! | request | reply |
//! |---|---|
//! | `{"op":"truth"}` | `{"hand":{"theta_deg":[…],"d_mm":[…],"pressed":j or null}}` |
//! | `{"op":"log"}` | `{"turns":[{"boot_id":…,"seq":…,"steps":…}, …]}` |
//! | `{"op":"stats"}` | the fault and traffic counters |
//! | `{"op":"press","finger":j}` | `{"ok":true}` or `{"error":"…"}` |
//! | `{"op":"release"}` | `{"released":j or null}` |
//! | `{"op":"nudge","finger":j}` | `{"engaged":bool}` |
//! | `{"op":"turn_body","deg":x}` | `{"achieved_deg":y}` |

use crate::World;
use serde::Deserialize;
use serde_json::{Value, json};
use std::io::{BufRead, BufReader, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// A request on the control channel.
#[derive(Debug, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case", deny_unknown_fields)]
pub enum Request {
    /// Ground truth.
    Truth,
    /// The firmware's command log.
    Log,
    /// Counters.
    Stats,
    /// Press a finger.
    Press {
        /// Finger.
        finger: usize,
    },
    /// Release the knob held.
    Release,
    /// Nudge a finger.
    Nudge {
        /// Finger.
        finger: usize,
    },
    /// Turn the body with the pressed finger held.
    TurnBody {
        /// Degrees, counter-clockwise.
        deg: f64,
    },
}

/// Answer one request.
pub fn answer(world: &World, req: Request) -> Value {
    let r = |res: Result<Value, crate::OpError>| res.unwrap_or_else(|e| json!({"error": e.to_string()}));
    match req {
        Request::Truth => json!({ "hand": world.truth() }),
        Request::Log => json!({ "turns": world.command_log() }),
        Request::Stats => json!(world.stats()),
        Request::Press { finger } => r(world.press(finger).map(|()| json!({"ok": true}))),
        Request::Release => json!({ "released": world.release() }),
        Request::Nudge { finger } => r(world.nudge(finger).map(|e| json!({ "engaged": e }))),
        Request::TurnBody { deg } => r(world.turn_body(deg).map(|a| json!({ "achieved_deg": a }))),
    }
}

/// The control server; stops and removes its socket on drop.
pub struct ControlServer {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    path: PathBuf,
}

impl ControlServer {
    /// Listen at `path` (a stale socket file is replaced).
    pub fn start(world: Arc<World>, path: &Path) -> std::io::Result<Self> {
        if let Some(d) = path.parent() {
            std::fs::create_dir_all(d)?;
        }
        let _ = std::fs::remove_file(path);
        let listener = UnixListener::bind(path)?;
        listener.set_nonblocking(true)?;
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let thread = std::thread::Builder::new()
            .name("world-control".into())
            .spawn(move || {
                while !s.load(Ordering::SeqCst) {
                    match listener.accept() {
                        Ok((conn, _)) => {
                            let w = world.clone();
                            let _ = std::thread::Builder::new().spawn(move || serve_conn(&w, conn));
                        }
                        Err(_) => std::thread::sleep(Duration::from_millis(10)),
                    }
                }
            })?;
        Ok(Self {
            stop,
            thread: Some(thread),
            path: path.to_path_buf(),
        })
    }
}

fn serve_conn(world: &World, conn: UnixStream) {
    let _ = conn.set_nonblocking(false);
    let Ok(mut out) = conn.try_clone() else { return };
    for line in BufReader::new(conn).lines() {
        let Ok(line) = line else { return };
        let v = match serde_json::from_str::<Request>(&line) {
            Ok(req) => answer(world, req),
            Err(e) => json!({ "error": e.to_string() }),
        };
        if writeln!(out, "{v}").is_err() {
            return;
        }
    }
}

impl Drop for ControlServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Send one request to a running world and return its reply (used by `cellctl world truth`).
pub fn request(path: &Path, req: &Value) -> std::io::Result<Value> {
    let mut s = UnixStream::connect(path)?;
    s.set_read_timeout(Some(Duration::from_secs(5)))?;
    writeln!(s, "{req}")?;
    let mut line = String::new();
    BufReader::new(s).read_line(&mut line)?;
    serde_json::from_str(&line).map_err(std::io::Error::other)
}
