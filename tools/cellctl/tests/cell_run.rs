//! The cell end to end: `cellctl run` as a process (the sequencer), its six actor
//! processes, and the hardware they drive, hosted by this test process as hardware
//! outlives the host's software: the simulated hand (firmware on a pseudo-terminal),
//! its control socket, and the simulated arm whose contacts act on the same hand.
//!
//! * a fresh state directory: the hand is homed first, then the job runs through
//!   observe → polygon → grasp → plan from the measured configuration → every
//!   instruction (arm press/rotate/release, hand turn); the hand ends at the target;
//!   the grasp motion (approach, close, carry, open, retreat) delivers the object,
//!   placed in the world by the camera actor, at the drop-off pose.
//! * SIGKILL of the whole cell in the middle of the reconfiguration, at seeded instants:
//!   the restarted cell resumes the job (reconciling the interrupted instruction and
//!   replanning the rest), the hand ends at the target, the journal verifies, every
//!   instruction started is done or reconciled exactly once, and the firmware executed
//!   every turn's sequence number once.
//!
//! The actor programs are built first (`cargo build --bins` of their crates).

use arm::sim::{SimArm, SimArmOptions};
use journal_store::ReadView;
use shared::journal::{Event, Outcome};
use shared::{CellConfig, HandConfig, HandFile};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Once};
use std::time::{Duration, Instant};
use world::control::{Context, ControlServer};
use world::object::Physics;
use world::{FaultSpec, World, WorldOptions};

const TIME_SCALE: f64 = 25.0;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn build_actors() {
    static BUILD: Once = Once::new();
    BUILD.call_once(|| {
        let ok = Command::new(env!("CARGO"))
            .current_dir(repo())
            .args(["build", "-q", "--bins"])
            .args([
                "-p", "camera", "-p", "polygon", "-p", "grasp", "-p", "planner", "-p", "arm", "-p", "hand",
            ])
            .status()
            .unwrap()
            .success();
        assert!(ok, "building the actor programs failed");
    });
}

/// The hardware and the files of one cell.
struct Rig {
    dir: tempfile::TempDir,
    config: PathBuf,
    world: Arc<World>,
    _control: ControlServer,
    _arm: SimArm,
}

impl Rig {
    fn new(objects: &[&str]) -> Self {
        build_actors();
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let root = repo();
        // the shipped config with this rig's ports, files and faster settings
        let text = std::fs::read_to_string(root.join("config/cell.toml")).unwrap();
        let mut doc: toml_edit::DocumentMut = text.parse().unwrap();
        static RIGS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let k = RIGS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        doc["cell"]["name"] = toml_edit::value(format!("t{}x{k}", std::process::id()));
        doc["cell"]["hand"] = toml_edit::value(root.join("config/hand.toml").display().to_string());
        doc["hand"]["port"] = toml_edit::value(d.join("ttyHAND").display().to_string());
        doc["hand"]["memory_file"] = toml_edit::value(d.join("hand-memory.json").display().to_string());
        doc["hand"]["hand_file"] = toml_edit::value(root.join("config/hand.toml").display().to_string());
        doc["world"]["control_socket"] = toml_edit::value(d.join("world.sock").display().to_string());
        doc["camera"]["path"] = toml_edit::value(root.join("config/objects/011_banana.png").display().to_string());
        doc["camera"]["calibration"] =
            toml_edit::value(root.join("config/objects/011_banana.camera.toml").display().to_string());
        doc["grasp"]["grasps"] = toml_edit::value(2000);
        doc["grasp"]["max_candidates"] = toml_edit::value(8);
        let config = d.join("cell.toml");
        std::fs::write(&config, doc.to_string()).unwrap();
        let cfg = CellConfig::load(&config).unwrap();
        let spec = HandFile::load(&root.join("config/hand.toml"))
            .unwrap()
            .to_spec()
            .unwrap();
        let world = Arc::new(
            World::start(WorldOptions {
                spec: spec.clone(),
                hand: cfg.hand.clone(),
                start: HandConfig::new(cfg.world.start_theta_deg.clone(), cfg.world.start_d_mm.clone()),
                time_scale: TIME_SCALE,
                faults: FaultSpec::parse("").unwrap(),
                seed: 1,
                motor_mm_s: cfg.time_model.motor_mm_s,
                physics: Physics::from_config(&cfg),
            })
            .unwrap(),
        );
        let arm = world::arm_host::start_arm(
            world.clone(),
            SimArmOptions {
                geom: cfg.cell_geometry.clone(),
                arm: cfg.arm,
                hand: spec,
                start: cfg.cell_geometry.photo_pose,
                time_scale: TIME_SCALE,
                bind: "127.0.0.1:0".into(),
            },
        )
        .unwrap();
        let control = ControlServer::start(
            world.clone(),
            &d.join("world.sock"),
            Context {
                masses_g: cfg.world.masses_g.clone(),
                arm_controller: Some(arm.addr().to_string()),
            },
        )
        .unwrap();
        // the arm actor's controller address and sequence file
        let mut doc: toml_edit::DocumentMut = std::fs::read_to_string(&config).unwrap().parse().unwrap();
        let actors = doc["cell"]["actors"].as_array_of_tables_mut().unwrap();
        for a in actors.iter_mut() {
            if a["name"].as_str() == Some("arm") {
                let mut args = toml_edit::Array::new();
                for s in [
                    "--controller".to_string(),
                    arm.addr().to_string(),
                    "--seq-file".into(),
                    d.join("arm.seq").display().to_string(),
                ] {
                    args.push(s);
                }
                a["args"] = toml_edit::value(args);
            }
        }
        std::fs::write(&config, doc.to_string()).unwrap();
        let obj = d.join("objects");
        std::fs::create_dir(&obj).unwrap();
        for o in objects {
            for ext in ["png", "camera.toml"] {
                std::fs::copy(
                    root.join(format!("config/objects/{o}.{ext}")),
                    obj.join(format!("{o}.{ext}")),
                )
                .unwrap();
            }
        }
        // the objects' metadata: heights for the grasp motion, footprints for the world
        std::fs::copy(root.join("config/objects/objects.json"), obj.join("objects.json")).unwrap();
        Rig {
            dir,
            config,
            world,
            _control: control,
            _arm: arm,
        }
    }

    fn state(&self) -> PathBuf {
        self.dir.path().join("state")
    }

    fn cell(&self) -> Cell {
        let programs = PathBuf::from(env!("CARGO_BIN_EXE_cellctl"))
            .parent()
            .unwrap()
            .to_path_buf();
        let child = Command::new(env!("CARGO_BIN_EXE_cellctl"))
            .current_dir(repo())
            .args(["run", "--config"])
            .arg(&self.config)
            .arg("--state")
            .arg(self.state())
            .arg("--objects")
            .arg(self.dir.path().join("objects"))
            .arg("--programs")
            .arg(programs)
            .env("IOX2_LOG_LEVEL", "Error")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        Cell {
            child: Some(child),
            config: self.config.clone(),
        }
    }

    fn view(&self) -> ReadView {
        ReadView::open(&self.state()).unwrap()
    }

    /// The journal, once the cell has created it.
    fn try_view(&self) -> Option<ReadView> {
        ReadView::open(&self.state()).ok()
    }
}

/// A running `cellctl run`; killed (and its orphaned actors waited for) on drop.
struct Cell {
    child: Option<Child>,
    config: PathBuf,
}

impl Cell {
    fn wait(mut self, timeout: Duration) -> (bool, String) {
        use std::io::Read;
        let mut child = self.child.take().unwrap();
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(st) = child.try_wait().unwrap() {
                let mut out = String::new();
                child.stdout.take().unwrap().read_to_string(&mut out).unwrap();
                println!("{out}");
                return (st.success(), out);
            }
            assert!(Instant::now() < deadline, "the cell did not finish within {timeout:?}");
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    fn kill(mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
        wait_orphans(&self.config);
    }
}

impl Drop for Cell {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
            wait_orphans(&self.config);
        }
    }
}

/// Wait until no actor process of this config is left (an orphan ends itself after the
/// request under way).
fn wait_orphans(config: &Path) {
    let needle = config.display().to_string();
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let alive = std::fs::read_dir("/proc")
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().chars().all(|c| c.is_ascii_digit()))
            .filter(|e| {
                std::fs::read(e.path().join("cmdline")).is_ok_and(|c| String::from_utf8_lossy(&c).contains(&needle))
            })
            .count();
        if alive == 0 {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "{alive} orphaned actor(s) of {needle} still alive"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The checks every run must pass at the end.
fn check_finished(rig: &Rig) -> (usize, usize) {
    let view = rig.view();
    assert!(view.finding.is_none(), "journal does not verify: {:?}", view.finding);
    let s = &view.state;
    assert!(
        s.job.is_none() && s.queue.is_empty(),
        "work left: {:?}",
        s.next_action()
    );
    assert!(s.finished.values().all(|o| *o == Outcome::Done), "{:?}", s.finished);
    // every instruction started is done or reconciled exactly once
    let (mut started, mut reconciled) = (0, 0);
    let mut open: Option<(u64, usize)> = None;
    let mut target = None;
    for r in &view.records {
        match &r.event {
            Event::InstructionStarted { job, step, .. } => {
                assert!(open.is_none(), "step started while {open:?} is open");
                open = Some((*job, *step));
                started += 1;
            }
            Event::InstructionDone { job, step, .. } => {
                assert_eq!(open.take(), Some((*job, *step)), "record {}", r.seq);
            }
            Event::InstructionReconciled { job, step, .. } => {
                assert_eq!(open.take(), Some((*job, *step)), "record {}", r.seq);
                reconciled += 1;
            }
            Event::GraspChosen { target: t, .. } => target = Some(t.clone()),
            _ => {}
        }
    }
    assert!(open.is_none());
    // the hand is at the target configuration (encoder resolution), in the world
    let target = target.expect("a grasp was chosen");
    let truth = rig.world.truth().to_config();
    // After a reconciliation the replan starts from the encoder's reading (resolution
    // 0.02 mm), and every later turn rounds to whole motor steps (half a step, 0.005 mm, each):
    // the bound grows by that much per turn (counted here as every instruction started, an
    // upper bound). Seen: 0.0216 mm after four reconciliations.
    let tolerance = 0.021 + 0.005 * started as f64;
    for k in 0..target.d_mm.len() {
        assert!(
            (truth.d_mm[k] - target.d_mm[k]).abs() <= tolerance,
            "digit {k}: {truth:?} vs target {target:?}"
        );
        assert!(
            (truth.theta_deg[k] - target.theta_deg[k]).abs() <= 1e-6,
            "digit {k}: {truth:?} vs {target:?}"
        );
    }
    // and every turn's sequence number reached the motor once
    let log = rig.world.command_log();
    let mut seqs: Vec<_> = log.iter().map(|e| (e.boot_id, e.seq)).collect();
    let n = seqs.len();
    seqs.sort();
    seqs.dedup();
    assert_eq!(seqs.len(), n, "a turn's sequence number was executed twice");
    check_delivered(rig, &view.records);
    (started, reconciled)
}

/// The grasp motion delivered the (last) job's object: it was carried rigidly from
/// where the camera saw it to the drop-off pose, let go, and lies on the table there.
fn check_delivered(rig: &Rig, records: &[shared::journal::Record]) {
    let cfg = CellConfig::load(&rig.config).unwrap();
    let (mut object, mut grasp) = (None, None);
    for r in records {
        match &r.event {
            Event::JobAccepted { object: o, .. } => object = Some(o.clone()),
            Event::GraspChosen {
                centre_mm: Some(c),
                yaw_deg: Some(y),
                ..
            } => grasp = Some((*c, *y)),
            _ => {}
        }
    }
    let (object, (c, yaw)) = (object.unwrap(), grasp.expect("grasp_chosen with the centre and yaw"));
    let spec =
        world::object::ObjectSpec::from_metadata(&rig.dir.path().join("objects"), &format!("{object}.png"), 100.0)
            .unwrap()
            .moved(cfg.cell_geometry.camera_frame());
    let truth = rig.world.object().expect("an object in the world");
    assert!(!truth.held && !truth.slipped, "{truth:?}");
    assert!(truth.z_mm.abs() < 1e-6, "on the table: {truth:?}");
    let d = cfg.cell_geometry.drop_off;
    let (s, co) = (d.yaw_deg - yaw).to_radians().sin_cos();
    let (dx, dy) = (spec.pose[0] - c[0], spec.pose[1] - c[1]);
    let want = [d.x_mm + co * dx - s * dy, d.y_mm + s * dx + co * dy];
    let off = (truth.x_mm - want[0]).hypot(truth.y_mm - want[1]);
    // the closing fingertips push the object by a few mm before it is held
    assert!(
        off < 5.0,
        "object at ({}, {}), expected {want:?} ({off:.2} mm off)",
        truth.x_mm,
        truth.y_mm
    );
}

#[test]
fn a_fresh_cell_homes_then_runs_a_job_to_the_target() {
    let rig = Rig::new(&["011_banana"]);
    let (ok, out) = rig.cell().wait(Duration::from_secs(600));
    assert!(ok, "cellctl run failed:\n{out}");
    assert!(out.contains("homing the hand"), "{out}");
    let (started, reconciled) = check_finished(&rig);
    assert!(started > 0);
    assert_eq!(reconciled, 0);
    // `cellctl status --json`: the shape, read from the journal
    let out = Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .args(["status", "--json", "--state"])
        .arg(rig.state())
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (v["state"].as_str(), v["stage"].as_str()),
        (Some("done"), Some("done")),
        "{v}"
    );
    assert_eq!(v["hand"]["theta_deg"].as_array().map(Vec::len), Some(3), "{v}");
    assert!(
        v["actors"].as_object().is_some_and(|a| a.is_empty()),
        "no cell runs: {v}"
    );
    // `cellctl stop` with no cell running says so
    let out = Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .args(["stop", "--state"])
        .arg(rig.state())
        .output()
        .unwrap();
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("no cell runs"));
    // a second run on the finished state has nothing to do and exits 0
    let (ok, out) = rig.cell().wait(Duration::from_secs(120));
    assert!(ok && !out.contains("homing"), "{out}");
}

/// SIGKILL the whole cell at seeded instants of the reconfiguration (after a seeded
/// number of instructions started, plus a seeded delay), restart it, until the job is
/// done; then the end checks.
#[test]
fn the_cell_killed_mid_reconfiguration_resumes_and_nothing_is_done_twice() {
    let seeds: Vec<u64> = std::env::var("CELL_CRASH_SEEDS")
        .map(|s| s.split(',').map(|x| x.trim().parse().unwrap()).collect())
        .unwrap_or_else(|_| vec![1]);
    for seed in seeds {
        let rig = Rig::new(&["011_banana"]);
        let mut rng = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut next = |m: u64| {
            rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (rng >> 33) % m
        };
        let mut crashes = 0;
        for round in 0..4 {
            let cell = rig.cell();
            let started_before = rig.try_view().map_or(0, |v| {
                v.records
                    .iter()
                    .filter(|r| matches!(r.event, Event::InstructionStarted { .. }))
                    .count()
            });
            let after = started_before + 1 + next(3) as usize;
            let deadline = Instant::now() + Duration::from_secs(300);
            let mut killed = false;
            loop {
                let Some(v) = rig.try_view() else {
                    assert!(Instant::now() < deadline, "seed {seed}: no journal");
                    std::thread::sleep(Duration::from_millis(50));
                    continue;
                };
                if v.state.job.is_none() && v.state.queue.is_empty() && v.state.last_seq > 0 {
                    break;
                }
                let n = v
                    .records
                    .iter()
                    .filter(|r| matches!(r.event, Event::InstructionStarted { .. }))
                    .count();
                if n >= after {
                    std::thread::sleep(Duration::from_millis(next(400)));
                    println!("seed {seed} round {round}: SIGKILL after {n} instructions started");
                    cell.kill();
                    killed = true;
                    crashes += 1;
                    break;
                }
                assert!(Instant::now() < deadline, "seed {seed}: no progress");
                std::thread::sleep(Duration::from_millis(20));
            }
            if !killed {
                break;
            }
        }
        let (ok, out) = rig.cell().wait(Duration::from_secs(600));
        assert!(ok, "seed {seed}: the resumed cell failed:\n{out}");
        let (started, reconciled) = check_finished(&rig);
        println!("seed {seed}: {crashes} crash(es), {started} instructions started, {reconciled} reconciled");
        assert!(crashes > 0, "seed {seed}: the job ended before any crash point");
    }
}
