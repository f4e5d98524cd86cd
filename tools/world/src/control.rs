//! The world's control channel: a Unix socket (path `[world] control_socket`) speaking
//! JSON lines, one request and one reply per line. For tests and tools only; the cell's
//! processes never use it.
//!
//! | request | reply |
//! |---|---|
//! | `{"op":"truth"}` | `{"hand":{"theta_deg":[…],"d_mm":[…],"pressed":j or null},"arm":{"x_mm","y_mm","z_mm","yaw_deg","controller"} or null,"object":{"name","x_mm","y_mm","z_mm","yaw_deg","held","slipped","contacts","footprint_mm"} or null}` |
//! | `{"op":"log"}` | `{"turns":[{"boot_id":…,"seq":…,"steps":…}, …]}` |
//! | `{"op":"stats"}` | the fault and traffic counters |
//! | `{"op":"press","finger":j}` | `{"ok":true}` or `{"error":"…"}` |
//! | `{"op":"release"}` | `{"released":j or null}` |
//! | `{"op":"nudge","finger":j}` | `{"engaged":bool}` |
//! | `{"op":"turn_body","deg":x}` | `{"achieved_deg":y}` |
//! | `{"op":"place_object","objects":DIR,"image":FILE_OR_NAME,"at":[x,y,yaw]?,"mass_g":m?}` | `{"object":{…as in truth}}` or `{"error":"…"}` |
//! | `{"op":"clear_object"}` | `{"ok":true}` |
//!
//! `place_object` reads the image's `footprint_vertical_m`, `object_pose` and
//! `object_height_m` from `DIR/objects.json` (paths relative to the world's working
//! directory): the object lies where the image shows it, in the table frame (the
//! camera calibration's), moved by the rigid motion `at` (rotate about the table origin
//! by `yaw` degrees, then translate by `x, y` mm; default none). Its mass is `mass_g` or
//! `[world] masses_g` under the image's `name`.

use crate::World;
use crate::object::ObjectSpec;
use serde::Deserialize;
use serde_json::{Value, json};
use std::collections::BTreeMap;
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
    /// Place the object of a job.
    PlaceObject {
        /// Folder of `objects.json` (or the file).
        objects: PathBuf,
        /// The image's `file` or `name`.
        image: String,
        /// Rigid motion applied to the image's pose: `[x_mm, y_mm, yaw_deg]`.
        #[serde(default)]
        at: Option<[f64; 3]>,
        /// Mass, g (default: `[world] masses_g`).
        #[serde(default)]
        mass_g: Option<f64>,
    },
    /// Take the object away.
    ClearObject,
}

/// What the control channel knows besides the world.
#[derive(Debug, Clone, Default)]
pub struct Context {
    /// Object masses by name, g (`[world] masses_g`).
    pub masses_g: BTreeMap<String, f64>,
    /// The simulated arm's controller address, if one is hosted.
    pub arm_controller: Option<String>,
}

/// Answer one request.
pub fn answer(world: &World, ctx: &Context, req: Request) -> Value {
    let r = |res: Result<Value, crate::OpError>| res.unwrap_or_else(|e| json!({"error": e.to_string()}));
    match req {
        Request::Truth => {
            let arm = world.arm_pose().map(|p| {
                json!({"x_mm": p.x_mm, "y_mm": p.y_mm, "z_mm": p.z_mm, "yaw_deg": p.yaw_deg,
                       "controller": ctx.arm_controller})
            });
            json!({ "hand": world.truth(), "arm": arm, "object": world.object() })
        }
        Request::PlaceObject {
            objects,
            image,
            at,
            mass_g,
        } => match place(world, ctx, &objects, &image, at, mass_g) {
            Ok(()) => json!({ "object": world.object() }),
            Err(e) => json!({ "error": e }),
        },
        Request::ClearObject => {
            world.clear_object();
            json!({"ok": true})
        }
        Request::Log => json!({ "turns": world.command_log() }),
        Request::Stats => json!(world.stats()),
        Request::Press { finger } => r(world.press(finger).map(|()| json!({"ok": true}))),
        Request::Release => json!({ "released": world.release() }),
        Request::Nudge { finger } => r(world.nudge(finger).map(|e| json!({ "engaged": e }))),
        Request::TurnBody { deg } => r(world.turn_body(deg).map(|a| json!({ "achieved_deg": a }))),
    }
}

fn place(
    world: &World,
    ctx: &Context,
    objects: &Path,
    image: &str,
    at: Option<[f64; 3]>,
    mass_g: Option<f64>,
) -> Result<(), String> {
    // the mass is looked up by the metadata's name, so read the entry first
    let probe = ObjectSpec::from_metadata(objects, image, 1.0).map_err(|e| e.to_string())?;
    let mass = match mass_g {
        Some(m) => m,
        None => *ctx.masses_g.get(&probe.name).ok_or_else(|| {
            format!(
                "no mass for object {:?}: add it to [world] masses_g or give mass_g",
                probe.name
            )
        })?,
    };
    let spec = ObjectSpec { mass_g: mass, ..probe };
    let spec = match at {
        Some(a) => spec.moved(a),
        None => spec,
    };
    world.place_object(&spec)
}

/// The control server; stops and removes its socket on drop.
pub struct ControlServer {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    path: PathBuf,
}

impl ControlServer {
    /// Listen at `path` (a stale socket file is replaced).
    pub fn start(world: Arc<World>, path: &Path, ctx: Context) -> std::io::Result<Self> {
        let ctx = Arc::new(ctx);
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
                            let (w, c) = (world.clone(), ctx.clone());
                            let _ = std::thread::Builder::new().spawn(move || serve_conn(&w, &c, conn));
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

fn serve_conn(world: &World, ctx: &Context, conn: UnixStream) {
    let _ = conn.set_nonblocking(false);
    let Ok(mut out) = conn.try_clone() else { return };
    for line in BufReader::new(conn).lines() {
        let Ok(line) = line else { return };
        let v = match serde_json::from_str::<Request>(&line) {
            Ok(req) => answer(world, ctx, req),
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
