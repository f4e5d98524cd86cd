//! Fault injection: a cell run against hardware hosted in this process, SIGKILLed at
//! seeded instants of its reconfigurations, and the checks every run must pass at the
//! end. `cellctl soak` and the crash tests (`tests/cell_run.rs`, `tests/soak.rs`) are
//! both this module.
//!
//! * [`Rig`]: the hardware (simulated hand behind its pseudo-terminal, the control
//!   socket, the simulated arm acting on the same hand: one [`World`], reused across
//!   every crash, as real hardware outlives the host's processes) and the files of one
//!   cell (its config, objects, state directory). [`Rig::cell`] starts `cellctl run` as a
//!   child process in a process group of its own.
//! * [`Cell`]: the running `cellctl run`; its output lines, the whole-cell kill
//!   ([`Cell::kill_all`]: SIGKILL of the process group, so no orphaned actor outlives it;
//!   the next supervisor cleans the dead iceoryx2 nodes) and the kill of one actor
//!   ([`Cell::kill_actor`]: found among the cell's children in `/proc`; the supervisor
//!   restarts it by its policy).
//! * [`soak`]: the crash loop; [`check_journal`], [`check_hand`], [`check_turns_once`]:
//!   the end checks.
//!
//! The crash instants are read off the cell's progress lines (`cellctl run` prints one
//! per action, `… adjust step k of K: …` before each instruction's write-ahead record):
//! after a seeded number of instructions (1 to 3) since the last crash, plus a seeded
//! delay, and only while the cell is still adjusting the same job (a reconfiguration).
//! Reading the lines costs nothing; polling the journal would copy sled's files
//! ([`ReadView`]) every time.

use anyhow::{Context as _, Result, bail};
use arm::sim::{SimArm, SimArmOptions};
use journal_store::ReadView;
use shared::journal::{Event, Outcome};
use shared::{CellConfig, HandConfig, HandFile};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};
use world::control::{Context, ControlServer};
use world::firmware::Executed;
use world::object::Physics;
use world::{FaultSpec, World, WorldOptions};

/// The environment variable that hands the actors their state directory
/// (`cell_bus::actor::STATE_ENV`).
pub use cell_bus::actor::STATE_ENV;

/// What a rig is built from.
#[derive(Debug, Clone)]
pub struct RigOptions {
    /// The cell config the rig's config is made from (ports, files and sockets are the rig's own).
    pub config: PathBuf,
    /// One job per image, in this order (`NAME.png`, its calibration `NAME.camera.toml` beside it).
    pub jobs: Vec<PathBuf>,
    /// The world's and the simulated arm's time scale.
    pub time_scale: f64,
    /// `[grasp] grasps` and `max_candidates` (a quicker search), if given.
    pub grasps: Option<(u32, u32)>,
    /// Restart every actor at once, without limit (`[cell.restart]`: on-failure, 100000
    /// restarts in the window, backoff 10 to 50 ms): actor kills in quick succession must
    /// not exhaust the shipped policy, which is tested on its own.
    pub fast_restarts: bool,
    /// `cellctl` (the program that runs the cell).
    pub cellctl: PathBuf,
    /// Where the actor programs are (default: beside `cellctl`).
    pub programs: Option<PathBuf>,
    /// `cellctl run --answer-timeout-s`.
    pub answer_timeout_s: f64,
    /// Echo the cell's output lines.
    pub verbose: bool,
}

/// The hardware and the files of one cell.
pub struct Rig {
    dir: tempfile::TempDir,
    config: PathBuf,
    opts: RigOptions,
    /// The simulated world (hand, arm, object).
    pub world: Arc<World>,
    /// The actors' names in the graph's order.
    pub actors: Vec<String>,
    _control: ControlServer,
    /// The simulated arm controller the arm actor drives.
    pub arm: SimArm,
}

fn path_value(p: &Path) -> toml_edit::Item {
    toml_edit::value(p.display().to_string())
}

fn canonical(p: &Path) -> Result<PathBuf> {
    std::fs::canonicalize(p).with_context(|| format!("{}", p.display()))
}

impl Rig {
    /// Start the hardware and write the rig's config and objects.
    pub fn new(opts: RigOptions) -> Result<Self> {
        if opts.jobs.is_empty() {
            bail!("a rig needs at least one object image");
        }
        let dir = tempfile::tempdir()?;
        let d = dir.path();
        let base = CellConfig::load(&opts.config)?;
        let hand_file = canonical(&base.cell.hand)?;
        let hand_hand_file = canonical(&base.hand.hand_file)?;
        // the objects: one image (and calibration) per job, numbered in order
        let obj = d.join("objects");
        std::fs::create_dir(&obj)?;
        let mut first = None;
        for (k, png) in opts.jobs.iter().enumerate() {
            let stem = png
                .file_stem()
                .and_then(|s| s.to_str())
                .with_context(|| format!("object image {}", png.display()))?;
            let name = format!("{:03}_{stem}", k + 1);
            let cal = png.with_file_name(format!("{stem}.camera.toml"));
            std::fs::copy(png, obj.join(format!("{name}.png"))).with_context(|| format!("{}", png.display()))?;
            std::fs::copy(&cal, obj.join(format!("{name}.camera.toml")))
                .with_context(|| format!("the calibration {} beside the image", cal.display()))?;
            first.get_or_insert(name);
        }
        let first = first.expect("one job at least");
        // their metadata (heights for the grasp motion, footprints for the world), under
        // the new names
        let mut meta = Vec::new();
        for (k, png) in opts.jobs.iter().enumerate() {
            let file = png.file_name().and_then(|f| f.to_str()).unwrap_or_default();
            let src = png.with_file_name("objects.json");
            let Ok(text) = std::fs::read_to_string(&src) else {
                continue;
            };
            let v: serde_json::Value = serde_json::from_str(&text).with_context(|| format!("{}", src.display()))?;
            if let Some(mut e) = v["images"]
                .as_array()
                .and_then(|a| a.iter().find(|e| e["file"].as_str() == Some(file)).cloned())
            {
                e["file"] = format!("{:03}_{file}", k + 1).into();
                meta.push(e);
            }
        }
        std::fs::write(
            obj.join("objects.json"),
            serde_json::json!({"description": "the soak's jobs (renamed copies)", "images": meta}).to_string(),
        )?;
        // the given config with this rig's ports, files and settings
        let text = std::fs::read_to_string(&opts.config).with_context(|| format!("{}", opts.config.display()))?;
        let mut doc: toml_edit::DocumentMut = text.parse()?;
        static RIGS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let k = RIGS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        doc["cell"]["name"] = toml_edit::value(format!("soak{}x{k}", std::process::id()));
        doc["cell"]["hand"] = path_value(&hand_file);
        doc["hand"]["port"] = path_value(&d.join("ttyHAND"));
        doc["hand"]["memory_file"] = path_value(&d.join("hand-memory.json"));
        doc["hand"]["hand_file"] = path_value(&hand_hand_file);
        doc["world"]["control_socket"] = path_value(&d.join("world.sock"));
        doc["camera"]["source"] = toml_edit::value("image");
        doc["camera"]["path"] = path_value(&obj.join(format!("{first}.png")));
        doc["camera"]["calibration"] = path_value(&obj.join(format!("{first}.camera.toml")));
        if let Some((grasps, candidates)) = opts.grasps {
            doc["grasp"]["grasps"] = toml_edit::value(i64::from(grasps));
            doc["grasp"]["max_candidates"] = toml_edit::value(i64::from(candidates));
        }
        if opts.fast_restarts {
            doc["cell"]["restart"]["policy"] = toml_edit::value("on-failure");
            doc["cell"]["restart"]["max_restarts"] = toml_edit::value(100_000);
            doc["cell"]["restart"]["backoff_initial_ms"] = toml_edit::value(10);
            doc["cell"]["restart"]["backoff_max_ms"] = toml_edit::value(50);
        }
        let config = d.join("cell.toml");
        std::fs::write(&config, doc.to_string())?;
        let cfg = CellConfig::load(&config)?;
        let spec = HandFile::load(&hand_file)?.to_spec()?;
        let world = Arc::new(World::start(WorldOptions {
            spec: spec.clone(),
            hand: cfg.hand.clone(),
            start: HandConfig::new(cfg.world.start_theta_deg.clone(), cfg.world.start_d_mm.clone()),
            time_scale: opts.time_scale,
            faults: FaultSpec::parse("").map_err(anyhow::Error::msg)?,
            seed: 1,
            motor_mm_s: cfg.time_model.motor_mm_s,
            physics: Physics::from_config(&cfg),
        })?);
        let arm = world::arm_host::start_arm(
            world.clone(),
            SimArmOptions {
                geom: cfg.cell_geometry.clone(),
                arm: cfg.arm,
                hand: spec,
                start: cfg.cell_geometry.photo_pose,
                time_scale: opts.time_scale,
                bind: "127.0.0.1:0".into(),
            },
        )?;
        let control = ControlServer::start(
            world.clone(),
            &d.join("world.sock"),
            Context {
                masses_g: cfg.world.masses_g.clone(),
                arm_controller: Some(arm.addr().to_string()),
            },
        )?;
        // the arm actor's controller address and sequence file
        let actors_tbl = doc["cell"]["actors"]
            .as_array_of_tables_mut()
            .context("the config has no [[cell.actors]]")?;
        for a in actors_tbl.iter_mut() {
            if a["name"].as_str() == Some("arm") {
                let mut args = toml_edit::Array::new();
                args.push("--controller");
                args.push(arm.addr().to_string());
                args.push("--seq-file");
                args.push(d.join("arm.seq").display().to_string());
                a["args"] = toml_edit::value(args);
            }
        }
        std::fs::write(&config, doc.to_string())?;
        Ok(Rig {
            actors: cfg.cell.actors.iter().map(|a| a.name.clone()).collect(),
            dir,
            config,
            opts,
            world,
            _control: control,
            arm,
        })
    }

    /// The rig's folder (config, objects, hardware files, state directories).
    pub fn dir(&self) -> &Path {
        self.dir.path()
    }

    /// The rig's cell config.
    pub fn config(&self) -> &Path {
        &self.config
    }

    /// The state directory `name` in the rig's folder.
    pub fn state(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// Start `cellctl run` on the state directory `state`, in a process group of its own.
    pub fn cell(&self, state: &Path) -> Result<Cell> {
        let mut cmd = Command::new(&self.opts.cellctl);
        cmd.args(["run", "--config"])
            .arg(&self.config)
            .arg("--state")
            .arg(state)
            .arg("--objects")
            .arg(self.dir.path().join("objects"))
            .arg("--answer-timeout-s")
            .arg(self.opts.answer_timeout_s.to_string());
        if let Some(p) = &self.opts.programs {
            cmd.arg("--programs").arg(p);
        }
        if std::env::var_os("IOX2_LOG_LEVEL").is_none() {
            cmd.env("IOX2_LOG_LEVEL", "Error");
        }
        // The actors keep their records in the state directory. `cellctl run` is to pass
        // it itself (supervisor::Options::env); until it does, it inherits this.
        cmd.env(STATE_ENV, state)
            .process_group(0)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let mut child = cmd
            .spawn()
            .with_context(|| format!("starting {}", self.opts.cellctl.display()))?;
        let (tx, rx) = channel();
        let out = child.stdout.take().expect("piped");
        let err = child.stderr.take().expect("piped");
        for (stream, is_err) in [
            (Box::new(out) as Box<dyn std::io::Read + Send>, false),
            (Box::new(err), true),
        ] {
            let tx = tx.clone();
            let verbose = self.opts.verbose;
            std::thread::spawn(move || {
                for line in BufReader::new(stream).lines() {
                    let Ok(text) = line else { break };
                    if verbose {
                        eprintln!("  | {text}");
                    }
                    if tx.send(Line { stderr: is_err, text }).is_err() {
                        break;
                    }
                }
            });
        }
        Ok(Cell {
            child: Some(child),
            lines: rx,
            log: Vec::new(),
        })
    }
}

/// One line of the cell's output.
#[derive(Debug, Clone)]
pub struct Line {
    /// From standard error (the supervisor's notices, the actors' messages).
    pub stderr: bool,
    /// The text.
    pub text: String,
}

impl Line {
    /// A progress line of `cellctl run` (`[   1.2 s] job 1/4 NAME  adjust  [###…] 3/9  what`,
    /// or `[   0.0 s] what` outside a job): the job and what.
    pub fn progress(&self) -> Option<(Option<u64>, &str)> {
        if self.stderr {
            return None;
        }
        let rest = self.text.strip_prefix('[')?;
        let (_, rest) = rest.split_once(" s] ")?;
        let Some(r) = rest.strip_prefix("job ") else {
            return Some((None, rest.trim_start()));
        };
        let id = r.split_once('/')?.0.parse().ok()?;
        // job N/T, object, stage, then the bar and its count if any
        let mut what = skip_words(r, 3);
        if what.starts_with('[') {
            what = skip_words(what, 2);
        }
        Some((Some(id), what))
    }
}

/// `s` after its first `n` whitespace-separated words.
fn skip_words(s: &str, n: usize) -> &str {
    let mut s = s.trim_start();
    for _ in 0..n {
        s = s[s.find(char::is_whitespace).unwrap_or(s.len())..].trim_start();
    }
    s
}

/// What came of waiting for a line.
pub enum Next {
    /// A line.
    Line(Line),
    /// Nothing within the timeout.
    Silent,
    /// The cell exited (and every line was read).
    Exited(ExitStatus),
}

/// A running `cellctl run`; its process group is killed on drop.
pub struct Cell {
    child: Option<Child>,
    lines: Receiver<Line>,
    /// Every line read so far.
    pub log: Vec<Line>,
}

/// Whether process `pid` is alive (not gone, not a zombie), and its parent and group.
fn proc_stat(pid: u32) -> Option<(char, u32, u32)> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // pid (comm) state ppid pgrp …; comm may hold spaces: split after the last ')'
    let rest = &s[s.rfind(')')? + 2..];
    let mut f = rest.split(' ');
    let state = f.next()?.chars().next()?;
    let ppid = f.next()?.parse().ok()?;
    let pgrp = f.next()?.parse().ok()?;
    Some((state, ppid, pgrp))
}

fn pids() -> Vec<u32> {
    std::fs::read_dir("/proc")
        .map(|d| d.filter_map(|e| e.ok()?.file_name().to_str()?.parse().ok()).collect())
        .unwrap_or_default()
}

impl Cell {
    /// The cell's pid (the leader of its process group).
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    /// The last `n` lines the cell printed (its actors' standard error included), joined by " / ".
    pub fn tail(&self, n: usize) -> String {
        let from = self.log.len().saturating_sub(n);
        self.log[from..]
            .iter()
            .map(|l| l.text.as_str())
            .collect::<Vec<_>>()
            .join(" / ")
    }

    /// The next line, up to `timeout`.
    pub fn next(&mut self, timeout: Duration) -> Result<Next> {
        match self.lines.recv_timeout(timeout) {
            Ok(l) => {
                self.log.push(l.clone());
                Ok(Next::Line(l))
            }
            Err(RecvTimeoutError::Timeout) => Ok(Next::Silent),
            Err(RecvTimeoutError::Disconnected) => {
                let child = self.child.as_mut().context("the cell was killed")?;
                Ok(Next::Exited(child.wait()?))
            }
        }
    }

    /// The lines already there, without waiting.
    pub fn ready_lines(&mut self) -> Vec<Line> {
        let v: Vec<Line> = self.lines.try_iter().collect();
        self.log.extend(v.iter().cloned());
        v
    }

    /// Wait for the cell to exit (reading its lines), up to `timeout`: its status and its output.
    pub fn wait(mut self, timeout: Duration) -> Result<(ExitStatus, String)> {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                bail!("the cell did not finish within {timeout:?}:\n{}", self.output());
            }
            if let Next::Exited(st) = self.next(left)? {
                return Ok((st, self.output()));
            }
        }
    }

    /// Everything the cell printed so far.
    pub fn output(&self) -> String {
        self.log.iter().map(|l| format!("{}\n", l.text)).collect()
    }

    /// The pid of the cell's child process running actor `name` (`--actor NAME`), not a
    /// one-shot halt of it (`--halt`, run by the supervisor at an e-stop).
    pub fn actor_pid(&self, name: &str) -> Option<u32> {
        let me = self.pid()?;
        let needle = format!("\0--actor\0{name}\0");
        let halt = format!("\0--{}\0", cell_bus::actor::HALT_FLAG);
        pids().into_iter().find(|&p| {
            proc_stat(p).is_some_and(|(st, ppid, _)| ppid == me && st != 'Z')
                && std::fs::read(format!("/proc/{p}/cmdline")).is_ok_and(|c| {
                    let c = String::from_utf8_lossy(&c);
                    c.contains(&needle) && !c.contains(&halt)
                })
        })
    }

    /// SIGKILL actor `name`; its pid, `None` when it is not running (being restarted).
    pub fn kill_actor(&self, name: &str) -> Option<u32> {
        let pid = self.actor_pid(name)?;
        nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(pid as i32),
            nix::sys::signal::Signal::SIGKILL,
        )
        .ok()?;
        Some(pid)
    }

    /// SIGKILL the whole cell (`cellctl run` and every actor: its process group) and wait
    /// until none of them is left.
    pub fn kill_all(&mut self) -> Result<()> {
        let Some(mut child) = self.child.take() else {
            return Ok(());
        };
        let pgid = child.id();
        let _ = nix::sys::signal::killpg(
            nix::unistd::Pid::from_raw(pgid as i32),
            nix::sys::signal::Signal::SIGKILL,
        );
        let _ = child.wait();
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            let left = pids()
                .into_iter()
                .filter(|&p| proc_stat(p).is_some_and(|(st, _, g)| g == pgid && st != 'Z'))
                .count();
            if left == 0 {
                return Ok(());
            }
            if Instant::now() > deadline {
                bail!("{left} process(es) of the killed cell (group {pgid}) still alive after 20 s");
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for Cell {
    fn drop(&mut self) {
        let _ = self.kill_all();
    }
}

/// One job's figures from the journal, for the end checks.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JobCheck {
    /// The job's object.
    pub object: String,
    /// Its target configuration (the last grasp chosen).
    pub target: Option<HandConfig>,
    /// Instructions started.
    pub started: usize,
    /// Instructions reconciled (after a crash or a fault).
    pub reconciled: usize,
    /// The grasp's hand centre (table frame, mm) and yaw, degrees.
    pub grasp: Option<([f64; 2], f64)>,
}

/// The world when a job reported itself done: the hand and the object.
#[derive(Debug, Clone)]
pub struct Seen {
    /// The hand's true configuration.
    pub hand: HandConfig,
    /// The object's.
    pub object: Option<world::object::ObjectTruth>,
}

impl Seen {
    /// The world now.
    pub fn now(world: &World) -> Self {
        Self {
            hand: world.truth().to_config(),
            object: world.object(),
        }
    }
}

/// Check a finished journal: it verifies, the queue is done, every job is done, and every
/// instruction started is done or reconciled exactly once (and nothing starts while one
/// is open). Each job's target and counts, by job id.
pub fn check_journal(view: &ReadView) -> Result<BTreeMap<u64, JobCheck>, String> {
    if let Some(f) = &view.finding {
        return Err(format!("the journal does not verify: {f:?}"));
    }
    let s = &view.state;
    if s.job.is_some() || !s.queue.is_empty() {
        return Err(format!("work left: next action {:?}", s.next_action()));
    }
    if let Some((job, o)) = s.finished.iter().find(|(_, o)| **o != Outcome::Done) {
        return Err(format!("job {job} did not complete: {o:?}"));
    }
    let mut jobs: BTreeMap<u64, JobCheck> = BTreeMap::new();
    let mut open: Option<(u64, usize)> = None;
    for r in &view.records {
        match &r.event {
            Event::JobAccepted { job, object, .. } => jobs.entry(*job).or_default().object = object.clone(),
            Event::InstructionStarted { job, step, .. } => {
                if let Some(o) = open {
                    return Err(format!(
                        "record {}: step {step} of job {job} started while {o:?} is open",
                        r.seq
                    ));
                }
                open = Some((*job, *step));
                jobs.entry(*job).or_default().started += 1;
            }
            Event::InstructionDone { job, step, .. } | Event::InstructionReconciled { job, step, .. } => {
                if open.take() != Some((*job, *step)) {
                    return Err(format!(
                        "record {}: step {step} of job {job} {} twice or never started",
                        r.seq,
                        r.event.kind()
                    ));
                }
                if matches!(r.event, Event::InstructionReconciled { .. }) {
                    jobs.entry(*job).or_default().reconciled += 1;
                }
            }
            Event::GraspChosen {
                job,
                target,
                centre_mm,
                yaw_deg,
                ..
            } => {
                let j = jobs.entry(*job).or_default();
                j.target = Some(target.clone());
                j.grasp = centre_mm.zip(*yaw_deg);
            }
            _ => {}
        }
    }
    if let Some(o) = open {
        return Err(format!("instruction {o:?} started and never done or reconciled"));
    }
    if s.finished.len() != jobs.len() {
        return Err(format!("{} job(s) accepted, {} finished", jobs.len(), s.finished.len()));
    }
    Ok(jobs)
}

/// Check the hand's true configuration against a job's target, within the encoder
/// resolution. After a reconciliation the replan starts from the encoder's reading
/// (resolution 0.02 mm), and every later turn rounds to whole motor steps (half a step,
/// 0.005 mm, each): the bound grows by that much per instruction started (an upper bound
/// on the turns). Angles are set by the arm: 1e-6°.
pub fn check_hand(truth: &HandConfig, target: &HandConfig, started: usize) -> Result<(), String> {
    let tolerance = 0.021 + 0.005 * started as f64;
    if truth.d_mm.len() != target.d_mm.len() {
        return Err(format!(
            "the hand has {} digits, the target {}",
            truth.d_mm.len(),
            target.d_mm.len()
        ));
    }
    for k in 0..target.d_mm.len() {
        let (dd, dt) = (
            (truth.d_mm[k] - target.d_mm[k]).abs(),
            (truth.theta_deg[k] - target.theta_deg[k]).abs(),
        );
        if dd > tolerance || dt > 1e-6 {
            return Err(format!(
                "digit {k} is {dd:.4} mm / {dt:.2e}° off the target (tolerance {tolerance:.3} mm, 1e-6°): \
                 hand {truth:?}, target {target:?}"
            ));
        }
    }
    Ok(())
}

/// Check that the firmware executed every turn's sequence number once (per boot).
pub fn check_turns_once(log: &[Executed]) -> Result<(), String> {
    let mut seen = std::collections::BTreeSet::new();
    for e in log {
        if !seen.insert((e.boot_id, e.seq)) {
            return Err(format!(
                "turn number {} (boot {:08x}) was executed twice",
                e.seq, e.boot_id
            ));
        }
    }
    Ok(())
}

/// Check that the grasp motion delivered a job's object (image `image` of the rig's
/// objects): gripped near where the camera saw it (its metadata's pose; the closing
/// fingertips push it until all touch, by no more than their closing travel
/// `[arm] grasp_open_mm`), carried rigidly from where it was gripped (the world's
/// `gripped_at`) to the drop-off pose (`grasp`: the hand centre and yaw it was gripped at),
/// within 0.5 mm, let go, lying on the table there, not slipped. The push, mm.
pub fn check_delivered(
    rig: &Rig,
    image: &str,
    grasp: ([f64; 2], f64),
    object: Option<&world::object::ObjectTruth>,
) -> Result<f64, String> {
    let cfg = CellConfig::load(&rig.config).map_err(|e| e.to_string())?;
    let (c, yaw) = grasp;
    let spec = world::object::ObjectSpec::from_metadata(&rig.dir.path().join("objects"), image, 100.0)
        .map_err(|e| format!("{image}: {e}"))?
        .moved(cfg.cell_geometry.camera_frame());
    let truth = object.ok_or("no object in the world")?;
    if truth.held || truth.slipped || truth.z_mm.abs() > 1e-6 {
        return Err(format!("the object is not lying on the table, let go: {truth:?}"));
    }
    let g = truth.gripped_at.ok_or("the object was never lifted in the hand")?;
    let push = (g[0] - spec.pose[0]).hypot(g[1] - spec.pose[1]);
    if push > cfg.arm.grasp_open_mm {
        return Err(format!(
            "the object was gripped at ({:.2}, {:.2}), {push:.2} mm from where the camera saw it \
             (more than the fingertips' closing travel, {} mm)",
            g[0], g[1], cfg.arm.grasp_open_mm
        ));
    }
    let d = cfg.cell_geometry.drop_off;
    let (s, co) = (d.yaw_deg - yaw).to_radians().sin_cos();
    let (dx, dy) = (g[0] - c[0], g[1] - c[1]);
    let want = [d.x_mm + co * dx - s * dy, d.y_mm + s * dx + co * dy];
    let off = (truth.x_mm - want[0]).hypot(truth.y_mm - want[1]);
    if off >= 0.5 {
        return Err(format!(
            "the object is at ({:.2}, {:.2}), carried rigidly from where it was gripped the drop-off \
             puts it at ({:.2}, {:.2}): {off:.2} mm off",
            truth.x_mm, truth.y_mm, want[0], want[1]
        ));
    }
    Ok(push)
}

/// Every end check of a finished cell on `state`: the journal's, then each job's hand
/// and delivered object (`seen`: the world when the job reported done, by job id; the
/// last job's may be missing: the world now), then the firmware's turn numbers. The
/// jobs' figures.
pub fn check_finished(rig: &Rig, state: &Path, seen: &BTreeMap<u64, Seen>) -> Result<BTreeMap<u64, JobCheck>, String> {
    let view = ReadView::open(state).map_err(|e| format!("the journal: {e}"))?;
    let jobs = check_journal(&view)?;
    let last = jobs.keys().next_back().copied();
    for (id, j) in &jobs {
        let target = j.target.as_ref().ok_or(format!("job {id}: no grasp chosen"))?;
        let w = match seen.get(id) {
            Some(w) => w.clone(),
            None if Some(*id) == last => Seen::now(&rig.world),
            None => return Err(format!("job {id}: the world was not seen when it was done")),
        };
        check_hand(&w.hand, target, j.started).map_err(|e| format!("job {id} ({}): {e}", j.object))?;
        let grasp = j
            .grasp
            .ok_or(format!("job {id}: grasp_chosen without the centre and yaw"))?;
        check_delivered(rig, &format!("{}.png", j.object), grasp, w.object.as_ref())
            .map_err(|e| format!("job {id} ({}): {e}", j.object))?;
    }
    check_turns_once(&rig.world.command_log())?;
    Ok(jobs)
}

/// What is killed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KillMode {
    /// The whole cell (`cellctl run` and its actors), then restarted.
    Cell,
    /// One actor at a time, in the graph's order, left to the supervisor.
    Actors,
    /// Either, drawn per crash.
    Mixed,
}

impl std::fmt::Display for KillMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Cell => "cell",
            Self::Actors => "actors",
            Self::Mixed => "mixed",
        })
    }
}

impl std::str::FromStr for KillMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "cell" => Ok(Self::Cell),
            "actors" => Ok(Self::Actors),
            "mixed" => Ok(Self::Mixed),
            o => Err(format!("--kill {o:?}: cell, actors or mixed")),
        }
    }
}

/// A crash: what is killed, when.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CrashPoint {
    /// 1-based index in the soak.
    pub index: usize,
    /// `cell` or the actor's name.
    pub target: String,
    /// Instructions begun (`adjust step` lines) since the last crash before it.
    pub after_instructions: usize,
    /// Then this long, ms.
    pub delay_ms: u64,
    /// The state directory it hit (1-based: a soak goes on with a fresh state directory
    /// next to the last one when the jobs of one are done) and its job (filled when
    /// injected).
    pub state: usize,
    /// The job it hit.
    pub job: Option<u64>,
    /// The progress line it followed.
    pub after_line: String,
}

/// The seeded draws (a 64-bit LCG, the high bits).
#[derive(Debug, Clone)]
pub struct Draws(u64);

impl Draws {
    /// Seeded.
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407))
    }
    /// In `0..m`.
    pub fn below(&mut self, m: u64) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 33) % m.max(1)
    }
}

/// The crash points of a soak, drawn from its seed before it starts.
pub fn crash_plan(crashes: usize, seed: u64, mode: KillMode, actors: &[String], max_delay_ms: u64) -> Vec<CrashPoint> {
    let mut r = Draws::new(seed);
    let mut turn = 0;
    (0..crashes)
        .map(|k| {
            let cell = match mode {
                KillMode::Cell => true,
                KillMode::Actors => false,
                KillMode::Mixed => r.below(2) == 0,
            };
            let target = if cell || actors.is_empty() {
                "cell".to_string()
            } else {
                turn += 1;
                actors[(turn - 1) % actors.len()].clone()
            };
            CrashPoint {
                index: k + 1,
                target,
                after_instructions: 1 + r.below(3) as usize,
                delay_ms: r.below(max_delay_ms + 1),
                state: 0,
                job: None,
                after_line: String::new(),
            }
        })
        .collect()
}

/// A soak's settings.
#[derive(Debug, Clone)]
pub struct SoakOptions {
    /// Crash points to inject.
    pub crashes: usize,
    /// Seed of the crash plan.
    pub seed: u64,
    /// What is killed.
    pub kill: KillMode,
    /// Crashes per job at most (the rest go to the next job).
    pub per_job: usize,
    /// The seeded delay after the chosen instruction's line is at most this, ms.
    pub max_delay_ms: u64,
    /// A cell silent this long has failed, s.
    pub silence_s: f64,
    /// The actors that may be killed, in turn (empty: every actor of the graph).
    pub actors: Vec<String>,
    /// Kill no actor during the last `spare_tail` instructions of a procedure. A death
    /// noticed only after the last acknowledgement is not reconciled (nothing was
    /// waiting for the dead actor), so the next job's first requests (observe, grasp) may
    /// go to an actor that is still restarting, which `cellctl run` does not re-send yet
    /// (docs/cell.md, "Fault injection"). Whole-cell kills are not affected.
    pub spare_tail: usize,
}

/// `adjust step k of K: …` → (k, K).
fn step_of(what: &str) -> Option<(usize, usize)> {
    let rest = what.strip_prefix("adjust step ")?;
    let (k, rest) = rest.split_once(" of ")?;
    let n = rest.split(':').next()?;
    Some((k.parse().ok()?, n.parse().ok()?))
}

/// The outcome of a soak.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Tally {
    /// Crash points injected.
    pub crashes: usize,
    /// Crashes after which the cell went on (a whole cell restarted and acted; a killed
    /// actor restarted by the supervisor and the cell acted again).
    pub resumed: usize,
    /// Failed checks.
    pub failures: usize,
    /// The seed.
    pub seed: u64,
    /// State directories (journals) used, one after the other.
    pub states: usize,
    /// Jobs run.
    pub jobs: usize,
    /// Instructions started, all jobs.
    pub started: usize,
    /// Instructions reconciled, all jobs.
    pub reconciled: usize,
    /// Deaths after which the supervisor removed a service the killed actor had left half
    /// created ([`supervisor::stale`]): each a restart that would otherwise have failed for good.
    pub abandoned_services: usize,
    /// Wall time, s.
    pub seconds: f64,
    /// Each failure, with the crash point that reproduces it (`--seed` and its index).
    pub failed: Vec<String>,
    /// The crash points injected.
    pub points: Vec<CrashPoint>,
}

/// Run a soak: a rig (`rig`: one world, the cell's files) and a fresh state directory,
/// the cell started on it, the crash points injected, a killed cell restarted, the last
/// run left to finish its queue, the end checks; then the same with a fresh rig until
/// every crash point is injected. (One world per journal: a fresh journal homes the
/// hand, and homing a hand another journal left at its target measures the thumb at
/// 120.01 mm, past its 120 mm limit by the encoder's resolution, which the planner
/// refuses as a start: docs/cell.md, "Fault injection".)
pub fn soak(rig_opts: &RigOptions, opts: &SoakOptions) -> Result<Tally> {
    let t0 = Instant::now();
    let graph: Vec<String> = CellConfig::load(&rig_opts.config)?
        .cell
        .actors
        .iter()
        .map(|a| a.name.clone())
        .collect();
    if let Some(a) = opts.actors.iter().find(|a| !graph.contains(a)) {
        bail!("no actor {a:?} in the cell graph ({})", graph.join(", "));
    }
    let actors = if opts.actors.is_empty() { &graph } else { &opts.actors };
    let mut plan = crash_plan(opts.crashes, opts.seed, opts.kill, actors, opts.max_delay_ms);
    let mut tally = Tally {
        seed: opts.seed,
        ..Tally::default()
    };
    let silence = Duration::from_secs_f64(opts.silence_s);
    let mut next = 0; // the next crash point
    let mut round = 0;
    while next < plan.len() && tally.failures == 0 {
        round += 1;
        let rig = &Rig::new(rig_opts.clone())?;
        if rig_opts.verbose {
            eprintln!("soak: state directory {round}: rig {}", rig.dir().display());
        }
        let state = &rig.state("state");
        let mut truth: BTreeMap<u64, Seen> = BTreeMap::new();
        let mut cell = rig.cell(state)?;
        let mut since = 0; // instructions begun since the last crash (or the job's start)
        let mut in_job = 0; // crashes in the current job
        let mut job: Option<u64> = None;
        // a crash waiting to be seen resumed: (index, actor restart still to be seen)
        let mut awaiting: Option<(usize, Option<String>)> = None;
        let fail = |tally: &mut Tally, what: String| {
            // the crash points that reproduce it: those of the job it names (and the one
            // before that job), else the last one
            let job: Option<u64> = what
                .split("job ")
                .nth(1)
                .and_then(|r| r.split(|c: char| !c.is_ascii_digit()).next()?.parse().ok());
            let before = |j: u64| {
                tally
                    .points
                    .iter()
                    .rposition(|p| p.state < round || p.job.is_some_and(|pj| pj < j))
            };
            let points: Vec<String> = match job {
                Some(j) => before(j)
                    .into_iter()
                    .map(|i| &tally.points[i])
                    .chain(tally.points.iter().filter(|p| p.state == round && p.job == Some(j)))
                    .map(|p| format!("{p:?}"))
                    .collect(),
                None => tally.points.last().map(|p| format!("{p:?}")).into_iter().collect(),
            };
            tally.failed.push(format!(
            "seed {}: state {round}: {what}; crash point(s) {} (reproduce: cellctl soak --crashes {} --seed {} --kill {})",
            opts.seed,
            if points.is_empty() {
                "none".into()
            } else {
                points.join(", ")
            },
            opts.crashes,
            opts.seed,
            opts.kill
        ));
            tally.failures += 1;
        };
        // the last line that shows the cell getting on (a retry loop prints lines too)
        let mut progressed = Instant::now();
        loop {
            let line = match cell.next(silence)? {
                Next::Line(l) => l,
                Next::Silent => {
                    fail(
                        &mut tally,
                        format!("the cell was silent for {silence:?}: …{}", cell.tail(12)),
                    );
                    cell.kill_all()?;
                    break;
                }
                Next::Exited(st) => {
                    if st.success() {
                        if awaiting.take().is_some() {
                            tally.resumed += 1;
                        }
                    } else {
                        fail(&mut tally, format!("cellctl run exited {st}: …{}", cell.tail(12)));
                    }
                    break;
                }
            };
            if line.stderr && line.text.contains(supervisor::ABANDONED_MARK) {
                tally.abandoned_services += 1;
            }
            if let Some((_, Some(actor))) = &awaiting
                && line.stderr
                && line.text.starts_with(&format!("cell: actor {actor} restarted"))
            {
                awaiting = awaiting.map(|(i, _)| (i, None));
            }
            if progressed.elapsed() > silence {
                fail(
                    &mut tally,
                    format!("no progress for {silence:?}; last lines: …{}", cell.tail(24)),
                );
                cell.kill_all()?;
                break;
            }
            let Some((id, what)) = line.progress() else { continue };
            if [
                "adjust step ",
                "homed:",
                "polygon:",
                "grasp:",
                "procedure:",
                "started",
                "FAILED",
            ]
            .iter()
            .any(|p| what.starts_with(p))
                || what.ends_with("job done")
            {
                progressed = Instant::now();
            }
            if awaiting.as_ref().is_some_and(|(_, a)| a.is_none()) && what != "every actor is ready" {
                awaiting = None;
                tally.resumed += 1;
            }
            if id != job {
                (job, since, in_job) = (id, 0, 0);
            }
            if what.ends_with("job done")
                && let Some(j) = id
            {
                truth.insert(j, Seen::now(&rig.world));
            }
            // the last progress line is an instruction of `job`
            let mut adjusting = what.starts_with("adjust step ");
            if !adjusting || next >= plan.len() || in_job >= opts.per_job || awaiting.is_some() {
                continue;
            }
            since += 1;
            let mut p = plan[next].clone();
            if since < p.after_instructions {
                continue;
            }
            if p.target != "cell" && step_of(what).is_some_and(|(k, n)| k + opts.spare_tail > n) {
                continue;
            }
            std::thread::sleep(Duration::from_millis(p.delay_ms));
            // still the same job's reconfiguration? (lines that came meanwhile)
            let spare = |w: &str| p.target != "cell" && step_of(w).is_some_and(|(k, n)| k + opts.spare_tail > n);
            for l in cell.ready_lines() {
                if let Some((i, w)) = l.progress() {
                    adjusting = i == job && (w.starts_with("adjust step ") || w.starts_with("reconcile ")) && !spare(w);
                    if w.ends_with("job done")
                        && let Some(j) = i
                    {
                        truth.insert(j, Seen::now(&rig.world));
                    }
                }
            }
            if !adjusting {
                // the reconfiguration ended during the delay: the same point, half as late, at
                // the next instruction
                since = 0;
                plan[next].delay_ms /= 2;
                continue;
            }
            p.state = round;
            p.job = job;
            p.after_line = what.to_string();
            if p.target == "cell" {
                cell.kill_all()?;
                cell = rig.cell(state)?;
                awaiting = Some((p.index, None));
            } else {
                if cell.kill_actor(&p.target).is_none() {
                    // being restarted already: not a crash point; try at the next instruction
                    continue;
                }
                awaiting = Some((p.index, Some(p.target.clone())));
            }
            tally.points.push(p);
            tally.crashes += 1;
            (next, since, in_job) = (next + 1, 0, in_job + 1);
        }
        if tally.failures == 0 {
            match check_finished(rig, state, &truth) {
                Ok(jobs) => {
                    tally.jobs += jobs.len();
                    tally.started += jobs.values().map(|j| j.started).sum::<usize>();
                    tally.reconciled += jobs.values().map(|j| j.reconciled).sum::<usize>();
                }
                Err(e) => fail(&mut tally, format!("{e}; last lines: …{}", cell.tail(40))),
            }
        }
        if let Some((i, _)) = awaiting
            && tally.failures == 0
        {
            fail(&mut tally, format!("crash point {i}: the cell did not go on after it"));
        }
        if round > 10 * opts.crashes {
            bail!(
                "{} state directories and only {next} crash points: the jobs end before any",
                round
            );
        }
    }
    tally.states = round;
    tally.seconds = t0.elapsed().as_secs_f64();
    Ok(tally)
}

/// The object images of `dir` (`*.png`, a `NAME.camera.toml` beside each), by name: the
/// queue `cellctl run` fills and the images a soak may draw.
pub fn object_images(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("objects folder {}", dir.display()))?
        .filter_map(|e| Some(e.ok()?.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "png"))
        .collect();
    v.sort();
    if v.is_empty() {
        bail!("objects folder {}: no .png image", dir.display());
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_lines_parse() {
        let l = Line {
            stderr: false,
            text: "[   12.3 s] job 1/4 011_banana           adjust       [#######.............]  7/20  adjust step 7 of 20: Press { finger: 1 }".into(),
        };
        assert_eq!(
            l.progress(),
            Some((Some(1), "adjust step 7 of 20: Press { finger: 1 }"))
        );
        let l = Line {
            stderr: false,
            text: format!(
                "[    0.4 s] job 12/13 012_051_large_clamp  grasp        {:28}  grasp search",
                ""
            ),
        };
        assert_eq!(l.progress(), Some((Some(12), "grasp search")));
        let l = Line {
            stderr: false,
            text: "[    0.0 s] homing the hand (fresh)".into(),
        };
        assert_eq!(l.progress(), Some((None, "homing the hand (fresh)")));
        let table = Line {
            stderr: false,
            text: "   1  011_banana  1 10 10 0  done".into(),
        };
        assert_eq!(table.progress(), None);
    }

    #[test]
    fn step_lines_parse() {
        assert_eq!(step_of("adjust step 3 of 9: Press { finger: 1 }"), Some((3, 9)));
        assert_eq!(step_of("grasp search"), None);
    }

    #[test]
    fn the_crash_plan_is_the_seeds() {
        let actors: Vec<String> = ["camera", "polygon", "hand"].map(String::from).into();
        let a = crash_plan(7, 3, KillMode::Actors, &actors, 300);
        assert_eq!(a, crash_plan(7, 3, KillMode::Actors, &actors, 300));
        assert_ne!(a, crash_plan(7, 4, KillMode::Actors, &actors, 300));
        // every actor in turn
        let names: Vec<_> = a.iter().map(|p| p.target.as_str()).collect();
        assert_eq!(
            names,
            ["camera", "polygon", "hand", "camera", "polygon", "hand", "camera"]
        );
        assert!(
            a.iter()
                .all(|p| (1..=3).contains(&p.after_instructions) && p.delay_ms <= 300)
        );
        let c = crash_plan(5, 3, KillMode::Cell, &actors, 0);
        assert!(c.iter().all(|p| p.target == "cell" && p.delay_ms == 0));
        let m = crash_plan(40, 3, KillMode::Mixed, &actors, 10);
        assert!(m.iter().any(|p| p.target == "cell") && m.iter().any(|p| p.target != "cell"));
    }

    #[test]
    fn the_hand_check_uses_the_encoder_resolution() {
        let t = HandConfig::new(vec![0.0, 120.0], vec![50.0, 60.0]);
        assert!(check_hand(&HandConfig::new(vec![0.0, 120.0], vec![50.02, 60.0]), &t, 0).is_ok());
        let e = check_hand(&HandConfig::new(vec![0.0, 120.0], vec![50.0, 60.05]), &t, 0).unwrap_err();
        assert!(e.contains("digit 1"), "{e}");
        assert!(check_hand(&HandConfig::new(vec![0.0, 120.001], vec![50.0, 60.0]), &t, 0).is_err());
    }

    #[test]
    fn a_turn_number_executed_twice_is_caught() {
        let e = |seq| Executed {
            boot_id: 7,
            seq,
            steps: 10,
        };
        assert!(check_turns_once(&[e(1), e(2)]).is_ok());
        assert!(check_turns_once(&[e(1), e(2), e(1)]).unwrap_err().contains("number 1"));
    }
}
