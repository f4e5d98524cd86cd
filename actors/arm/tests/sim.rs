//! The simulated arm over a real loopback socket, driven by the protocol driver.
//!
//! `cellctl world` (branch `hand`) hosts the world's hand; until it hosts this arm too,
//! these tests give the arm a plain hand model with the same contact rules as the
//! world's mechanics (a pressed finger disengages; the body turns about the held finger
//! until a neighbour is `gamma` away; the motor moves every engaged digit).

use arm::driver::{ArmDriver, TcpDriver};
use arm::execute::execute;
use arm::plan::Cell;
use arm::protocol::Reply;
use arm::sim::{HandContact, SimArm, SimArmOptions};
use shared::{ArmSection, CellGeometry, HandConfig, HandSpec, Instruction};
use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::sync::{Arc, Mutex};

struct PlainHand {
    spec: HandSpec,
    q: HandConfig,
    pressed: Option<usize>,
}

impl HandContact for PlainHand {
    fn truth(&self) -> (HandConfig, Option<usize>) {
        (self.q.clone(), self.pressed)
    }
    fn press(&mut self, j: usize) -> Result<(), String> {
        match self.pressed {
            Some(h) if h != j => Err(format!("finger {h} is already pressed")),
            _ => {
                self.pressed = Some(j);
                Ok(())
            }
        }
    }
    fn release(&mut self) -> Option<usize> {
        self.pressed.take()
    }
    fn turn_body(&mut self, body_deg: f64) -> Result<f64, String> {
        let j = self.pressed.ok_or("no finger is pressed")?;
        let n = self.spec.digits();
        let g = self.spec.gamma_deg();
        let lo = self.q.theta_deg[j - 1] + g;
        let hi = if j + 1 < n { self.q.theta_deg[j + 1] } else { 360.0 } - g;
        let from = self.q.theta_deg[j];
        let to = (from - body_deg).clamp(lo.min(from), hi.max(from));
        self.q.theta_deg[j] = to;
        Ok(from - to)
    }
}

impl PlainHand {
    fn turn_motor(&mut self, delta_mm: f64) {
        for k in 0..self.q.d_mm.len() {
            if self.pressed != Some(k) {
                self.q.d_mm[k] += delta_mm;
            }
        }
    }
}

struct World {
    sim: SimArm,
    hand: Arc<Mutex<PlainHand>>,
    geom: CellGeometry,
    arm: ArmSection,
    spec: HandSpec,
    _dir: tempfile::TempDir,
    seq_file: std::path::PathBuf,
}

fn world(start_hand: &HandConfig, time_scale: f64) -> World {
    let spec = HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap();
    let geom = CellGeometry::default();
    let arm = ArmSection::default();
    let hand = Arc::new(Mutex::new(PlainHand {
        spec: spec.clone(),
        q: start_hand.clone(),
        pressed: None,
    }));
    let sim = SimArm::start(
        SimArmOptions {
            geom: geom.clone(),
            arm,
            hand: spec.clone(),
            start: geom.photo_pose,
            time_scale,
            bind: "127.0.0.1:0".into(),
        },
        hand.clone(),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let seq_file = dir.path().join("arm.seq");
    World {
        sim,
        hand,
        geom,
        arm,
        spec,
        _dir: dir,
        seq_file,
    }
}

fn procedure(spec: &HandSpec, start: &HandConfig, target: &HandConfig) -> Vec<Instruction> {
    let problem = planner::Problem {
        hand: spec.clone(),
        start: start.clone(),
        target: target.clone(),
    };
    planner::plan(&problem, planner::Method::Paper, &planner::PlanOptions::default())
        .unwrap()
        .instructions
}

#[test]
fn a_whole_adjustment_through_the_simulated_arm_reaches_the_target() {
    let start = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let target = HandConfig::new(vec![0.0, 100.0, 200.0], vec![60.0, 90.0, 70.0]);
    let w = world(&start, 2000.0);
    let proc = procedure(&w.spec, &start, &target);
    let cell = Cell {
        geom: &w.geom,
        arm: &w.arm,
        hand: &w.spec,
    };
    let plan = cell.plan_procedure(&w.geom.photo_pose, &start, &proc, 10.0).unwrap();
    let mut driver = TcpDriver::connect(&w.sim.addr().to_string(), &w.geom, &w.seq_file).unwrap();
    let hand = w.hand.clone();
    let mut motor = |d: f64| {
        hand.lock().unwrap().turn_motor(d);
        Ok(())
    };
    let mut journal = Vec::new();
    let report = execute(&plan, &mut driver, &mut motor, &mut |i, _| journal.push(i)).unwrap();
    assert_eq!(journal.len(), plan.steps.len());
    let (q, pressed) = w.hand.lock().unwrap().truth();
    assert_eq!(pressed, None);
    let (dd, dt) = q.max_difference(&target);
    assert!(dd < 1e-6 && dt < 1e-6, "world's hand {q:?}, target {target:?}");
    let end = plan.end_pose();
    let p = w.sim.pose();
    assert!((p.x_mm - end.x_mm).abs() < 1e-6 && (p.yaw_deg - end.yaw_deg).abs() < 1e-6);
    // the simulated arm's clock is the motion model's
    assert!((report.arm_s - plan.arm_duration_s()).abs() < 1e-6, "{report:?}");
    assert!((w.sim.stats().motion_s - plan.arm_duration_s()).abs() < 1e-6);
    // then the grasp, from where the adjustment ended, through the same arm
    let req = arm::grasp::GraspRequest {
        centre_mm: [500.0, 0.0],
        yaw_deg: 10.0,
        object_mm: vec![[470.0, -30.0], [530.0, -30.0], [530.0, 30.0], [470.0, 30.0]],
        object_height_mm: 80.0,
        close_mm: Some(10.0),
    };
    let grasp = cell.plan_grasp(&plan.end_pose(), &target, &req, 10.0).unwrap();
    arm::validate::validate_plan(&cell, &grasp, &[]).unwrap();
    let mut steps = Vec::new();
    execute(&grasp, &mut driver, &mut motor, &mut |_, s| steps.extend(s.grasp)).unwrap();
    steps.dedup();
    use arm::plan::GraspStep::*;
    assert_eq!(steps, vec![Approach, Lower, Close, Lift, Place, Open, Retreat]);
    let p = w.sim.pose();
    assert!((p.y_mm - w.geom.drop_off.y_mm).abs() < 1e-6 && p.z_mm > w.geom.drop_off.z_mm);
    assert_eq!(w.hand.lock().unwrap().truth().0.d_mm, target.d_mm);
    // sequence numbers go on after a restart of the driver
    let last = driver.last_seq();
    drop(driver);
    let mut again = TcpDriver::connect(&w.sim.addr().to_string(), &w.geom, &w.seq_file).unwrap();
    again.pose().unwrap();
    assert_eq!(again.last_seq(), last + 2);
}

fn raw(addr: &str) -> (BufReader<TcpStream>, TcpStream) {
    let s = TcpStream::connect(addr).unwrap();
    (BufReader::new(s.try_clone().unwrap()), s)
}

fn send(c: &mut (BufReader<TcpStream>, TcpStream), line: &str) -> Reply {
    c.1.write_all(format!("{line}\n").as_bytes()).unwrap();
    let mut text = String::new();
    c.0.read_line(&mut text).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn resends_are_answered_once_stale_numbers_refused_and_collisions_refused() {
    let start = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let w = world(&start, 2000.0);
    let addr = w.sim.addr().to_string();
    let mut c = raw(&addr);
    let mv =
        r#"{"seq":5,"cmd":"move","pose":{"x_mm":500.0,"y_mm":100.0,"z_mm":450.0,"yaw_deg":10.0},"speed":"travel"}"#;
    let first = send(&mut c, mv);
    assert!(first.ok, "{first:?}");
    assert_eq!(w.sim.stats().moves, 1);
    let again = send(&mut c, mv);
    assert_eq!(again.pose, first.pose);
    assert_eq!(w.sim.stats().moves, 1, "a resend does not move twice");
    let stale = send(&mut c, &mv.replace("\"seq\":5", "\"seq\":4"));
    assert!(!stale.ok && stale.error.unwrap().contains("stale"));
    let reused = send(&mut c, &mv.replace("100.0", "120.0"));
    assert!(!reused.ok && reused.error.unwrap().contains("another request"));
    // through the base (a straight line far inside the reach's hole) and into a wall
    let inner = send(
        &mut c,
        r#"{"seq":6,"cmd":"move","pose":{"x_mm":-500.0,"y_mm":100.0,"z_mm":450.0,"yaw_deg":10.0},"speed":"travel"}"#,
    );
    assert!(!inner.ok && inner.error.unwrap().contains("base axis"));
    let wall = send(
        &mut c,
        r#"{"seq":7,"cmd":"move","pose":{"x_mm":500.0,"y_mm":-430.0,"z_mm":450.0,"yaw_deg":10.0},"speed":"travel"}"#,
    );
    assert!(
        !wall.ok && wall.error.clone().unwrap().contains("collision"),
        "{wall:?}"
    );
    assert!((w.sim.pose().y_mm - 100.0).abs() < 1e-9, "a refused move does not move");
    let garbage = send(&mut c, r#"{"seq":8,"cmd":"jump"}"#);
    assert!(!garbage.ok && garbage.seq == 8);
}

#[test]
fn a_stop_cuts_a_running_move_short() {
    let start = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let w = world(&start, 1.0); // real time: the 1.4 s move below is still running
    let addr = w.sim.addr().to_string();
    let mut c = raw(&addr);
    c.1.write_all(
        br#"{"seq":1,"cmd":"move","pose":{"x_mm":500.0,"y_mm":250.0,"z_mm":450.0,"yaw_deg":0.0},"speed":"travel"}
"#,
    )
    .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(300));
    let mut other = raw(&addr);
    let pose = send(&mut other, r#"{"seq":2,"cmd":"pose"}"#);
    assert!(pose.moving);
    let stop = send(&mut other, r#"{"seq":3,"cmd":"stop"}"#);
    assert!(stop.ok);
    let mut text = String::new();
    c.0.read_line(&mut text).unwrap();
    let r: Reply = serde_json::from_str(&text).unwrap();
    assert!(r.ok && r.stopped, "{r:?}");
    let y = w.sim.pose().y_mm;
    assert!(y > 0.0 && y < 250.0, "stopped part way: {y}");
}

#[test]
fn the_arm_binary_talks_to_the_simulated_arm() {
    let start = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let w = world(&start, 2000.0);
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/cell.toml");
    let run = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_arm"))
            .args(["--controller", &w.sim.addr().to_string(), "--config", config])
            .args(["--seq-file", w.seq_file.to_str().unwrap()])
            .args(args)
            .output()
            .unwrap();
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr),
        )
    };
    let (ok, text) = run(&["pose"]);
    assert!(ok && text.contains("x 500.000 mm"), "{text}");
    let (ok, text) = run(&["move", "500", "120", "450", "-15"]);
    assert!(
        ok && text.contains("y 120.000 mm") && text.contains("yaw -15.000"),
        "{text}"
    );
    let (ok, text) = run(&["move", "5000", "120", "450", "0"]);
    assert!(!ok && text.contains("arm.reach_mm"), "{text}");
    assert!((w.sim.pose().y_mm - 120.0).abs() < 1e-9);
}

/// `arm-actor --halt` once the controller has acknowledged the `stop` exits 0, even when
/// where the arm came to rest cannot be read: the supervisor must not report a stopped arm
/// as a failed halt. The controller here acknowledges `hello` and `stop` and refuses
/// every `pose`.
#[test]
fn a_halt_acknowledged_by_the_controller_succeeds_when_the_pose_cannot_be_read() {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    std::thread::spawn(move || {
        for conn in listener.incoming() {
            let Ok(s) = conn else { return };
            std::thread::spawn(move || {
                let mut w = s.try_clone().unwrap();
                let pose = r#"{"x_mm":500.0,"y_mm":0.0,"z_mm":450.0,"yaw_deg":0.0}"#;
                for line in BufReader::new(s).lines() {
                    let Ok(line) = line else { return };
                    let v: serde_json::Value = serde_json::from_str(&line).unwrap();
                    let seq = v["seq"].as_u64().unwrap();
                    let reply = match v["cmd"].as_str().unwrap() {
                        "pose" => {
                            format!(r#"{{"seq":{seq},"ok":false,"last_seq":{seq},"error":"encoder read failed"}}"#)
                        }
                        _ => format!(r#"{{"seq":{seq},"ok":true,"pose":{pose},"last_seq":{seq}}}"#),
                    };
                    if w.write_all(format!("{reply}\n").as_bytes()).is_err() {
                        return;
                    }
                }
            });
        }
    });
    let dir = tempfile::tempdir().unwrap();
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/cell.toml");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_arm-actor"))
        .args(["--config", config, "--actor", "arm", "--controller", &addr, "--halt"])
        .args(["--seq-file", dir.path().join("arm.seq").to_str().unwrap()])
        .env_remove(cell_bus::actor::ESTOP_ENV)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("stopped; where the arm came to rest is unknown") && text.contains("encoder read failed"),
        "{text}"
    );
}

/// A proxy that drops its first client connection right after passing a `move` on,
/// before the reply: the driver must reconnect and resend, and the arm move once.
fn dropping_proxy(target: String) -> String {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = l.local_addr().unwrap().to_string();
    std::thread::spawn(move || {
        for (i, client) in l.incoming().enumerate() {
            let Ok(client) = client else { return };
            let upstream = TcpStream::connect(&target).unwrap();
            let (mut c_w, mut u_w) = (client.try_clone().unwrap(), upstream.try_clone().unwrap());
            let drop_after_move = i == 0;
            std::thread::spawn(move || {
                let mut r = BufReader::new(client);
                let mut line = String::new();
                while r.read_line(&mut line).is_ok_and(|n| n > 0) {
                    u_w.write_all(line.as_bytes()).unwrap();
                    if drop_after_move && line.contains("\"move\"") {
                        let _ = r.get_ref().shutdown(std::net::Shutdown::Both);
                        return;
                    }
                    line.clear();
                }
            });
            std::thread::spawn(move || {
                let mut r = BufReader::new(upstream);
                let mut line = String::new();
                while r.read_line(&mut line).is_ok_and(|n| n > 0) {
                    if c_w.write_all(line.as_bytes()).is_err() {
                        return;
                    }
                    line.clear();
                }
            });
        }
    });
    addr
}

#[test]
fn a_connection_lost_during_a_move_is_resent_and_moves_once() {
    let start = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let w = world(&start, 20.0); // the 1.4 s move takes 70 ms: still running at the resend
    let proxy = dropping_proxy(w.sim.addr().to_string());
    let mut d = TcpDriver::connect(&proxy, &w.geom, &w.seq_file).unwrap();
    let to = shared::PoseMm {
        y_mm: 250.0,
        ..w.geom.photo_pose
    };
    let r = d.move_to(&to, arm::motion::Speed::Travel).unwrap();
    assert!((r.pose.y_mm - 250.0).abs() < 1e-6 && !r.stopped, "{r:?}");
    assert_eq!(w.sim.stats().moves, 1, "the resend did not move again");
    assert_eq!(w.sim.stats().refused, 0);
}

#[test]
fn a_stopper_halts_the_move_a_driver_is_waiting_for() {
    let start = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let w = world(&start, 1.0);
    let mut d = TcpDriver::connect(&w.sim.addr().to_string(), &w.geom, &w.seq_file).unwrap();
    let stopper = d.stopper();
    let t = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(300));
        stopper.stop().unwrap();
    });
    let to = shared::PoseMm {
        y_mm: 250.0,
        ..w.geom.photo_pose
    };
    let r = d.move_to(&to, arm::motion::Speed::Travel).unwrap();
    t.join().unwrap();
    assert!(r.stopped && r.pose.y_mm > 0.0 && r.pose.y_mm < 250.0, "{r:?}");
    // numbers stayed unique across the two connections
    d.pose().unwrap();
    assert_eq!(w.sim.stats().refused, 0);
}

#[test]
fn a_time_scale_out_of_range_is_refused_naming_it() {
    let spec = HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap();
    let start = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    for bad in [0.0, -1.0, 1e-300, f64::NAN, f64::INFINITY, 1e5] {
        let hand = Arc::new(Mutex::new(PlainHand {
            spec: spec.clone(),
            q: start.clone(),
            pressed: None,
        }));
        let geom = CellGeometry::default();
        let e = SimArm::start(
            SimArmOptions {
                geom: geom.clone(),
                arm: ArmSection::default(),
                hand: spec.clone(),
                start: geom.photo_pose,
                time_scale: bad,
                bind: "127.0.0.1:0".into(),
            },
            hand,
        )
        .err()
        .unwrap_or_else(|| panic!("time scale {bad} accepted"))
        .to_string();
        assert!(
            e.contains(&format!("time_scale = {bad}: must be from 0.001 to 10000")),
            "{e}"
        );
    }
}

/// The arm actor on the world's simulated arm, its record beside the sequence file.
fn arm_actor(w: &World, driver: TcpDriver, estop: cell_bus::actor::EstopLatch) -> arm::actor::ArmActor<TcpDriver> {
    arm::actor::ArmActor {
        geom: w.geom.clone(),
        arm: w.arm,
        hand: w.spec.clone(),
        motor_mm_s: 10.0,
        driver,
        record: arm::actor::RecordFile(w.seq_file.with_extension("record.json")),
        estop,
    }
}

/// An e-stop (the controller's `stop`, as `arm-actor` sends it on SIGUSR1) at several
/// moments of a press, a rotate and a release carried out by the arm actor through the
/// simulated arm: the measurement afterwards moves nothing and gives the world's hand as
/// it is (a rotate's partial angle, the knob pushed in or not), and the episode replanned
/// from there as the journal would ends at its target.
#[test]
fn an_estop_inside_a_move_is_measured_as_the_world_has_it_and_the_episode_completes() {
    use cell_bus::messages::{ConfigMsg, ExecuteRequest, exec_command, exec_status};
    let start = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let rot = Instruction::Rotate {
        finger: 2,
        to_deg: 200.0,
    };
    let episode = [
        Instruction::Press { finger: 2 },
        rot,
        Instruction::Release { finger: 2 },
    ];
    let target = HandConfig::new(vec![0.0, 120.0, 200.0], start.d_mm.clone());
    let (mut cut, mut inside) = (0, 0);
    for which in 0..episode.len() {
        for delay_ms in [20, 80, 250] {
            let w = world(&start, 16.0);
            let driver = TcpDriver::connect(&w.sim.addr().to_string(), &w.geom, &w.seq_file).unwrap();
            let stopper = driver.stopper();
            let estop = cell_bus::actor::EstopLatch::default();
            let mut actor = arm_actor(&w, driver, estop.clone());
            let req = |seq: u64, command: u32, ins: Instruction, q: &HandConfig, pressed: u32| {
                ExecuteRequest {
                    seq,
                    job: 1,
                    step: seq as u32,
                    instruction: ins.into(),
                    command,
                    believed: ConfigMsg::try_from(q).unwrap(),
                    pressed,
                    ..ExecuteRequest::default()
                }
                .stamped()
            };
            let (mut q, mut pressed, mut seq) = (start.clone(), 0u32, 0u64);
            for &ins in &episode[..which] {
                seq += 1;
                let a = actor
                    .execute(&req(seq, exec_command::INSTRUCTION, ins, &q, pressed))
                    .unwrap();
                assert_eq!(a.status, exec_status::DONE, "{}", a.detail);
                (q, pressed) = (a.measured.to_config(), a.pressed);
            }
            seq += 1;
            let ins = episode[which];
            let a = std::thread::scope(|s| {
                s.spawn(|| {
                    std::thread::sleep(std::time::Duration::from_millis(delay_ms));
                    // as `arm-actor` on SIGUSR1: the latch, then the controller's stop
                    estop.trip();
                    stopper.stop().unwrap();
                });
                actor
                    .execute(&req(seq, exec_command::INSTRUCTION, ins, &q, pressed))
                    .unwrap()
            });
            if a.status != exec_status::DONE {
                cut += 1;
                let moves = w.sim.stats().moves;
                let pose = w.sim.pose();
                let m = actor
                    .execute(&req(seq, exec_command::MEASURE, ins, &q, pressed))
                    .unwrap();
                assert_eq!(
                    m.status,
                    exec_status::DONE,
                    "{ins:?} stopped at {delay_ms} ms: {}",
                    m.detail
                );
                assert_eq!(
                    (w.sim.stats().moves, w.sim.pose()),
                    (moves, pose),
                    "measuring moved the arm"
                );
                let (truth, held) = w.hand.lock().unwrap().truth();
                let (dd, dt) = m.measured.to_config().max_difference(&truth);
                assert!(
                    dd < 1e-9 && dt < 1e-6,
                    "{ins:?} at {delay_ms} ms: measured {:?}, the world {truth:?}",
                    m.measured.to_config()
                );
                assert_eq!(
                    m.pressed as usize,
                    held.unwrap_or(0),
                    "{ins:?} at {delay_ms} ms: {}",
                    m.detail
                );
                inside += usize::from(m.detail.to_string().contains("% into move"));
                (q, pressed) = (m.measured.to_config(), m.pressed);
            } else {
                (q, pressed) = (a.measured.to_config(), a.pressed);
            }
            // the rest, as the journal has it replanned from the measured state
            let replan = planner::actor::answer(
                &w.spec,
                &planner::PlanOptions::default(),
                &cell_bus::messages::PlanRequest {
                    method: cell_bus::messages::method::PAPER,
                    pressed,
                    start: ConfigMsg::try_from(&q).unwrap(),
                    target: ConfigMsg::try_from(&target).unwrap(),
                    ..Default::default()
                },
            );
            assert_eq!(replan.status, cell_bus::messages::plan_status::OK, "{}", replan.error);
            // the extensions are the target's: the replan turns no motor
            let rest = replan.to_instructions().unwrap();
            assert!(!rest.iter().any(|i| matches!(i, Instruction::Turn { .. })), "{rest:?}");
            for ins in rest {
                seq += 1;
                let a = actor
                    .execute(&req(seq, exec_command::INSTRUCTION, ins, &q, pressed))
                    .unwrap();
                assert_eq!(
                    a.status,
                    exec_status::DONE,
                    "{ins:?} after a stop at {delay_ms} ms: {}",
                    a.detail
                );
                (q, pressed) = (a.measured.to_config(), a.pressed);
            }
            let (truth, held) = w.hand.lock().unwrap().truth();
            assert_eq!((held, pressed), (None, 0));
            let (dd, dt) = truth.max_difference(&target);
            assert!(dd < 1e-9 && dt < 1e-6, "the world {truth:?}, the target {target:?}");
            let (dd, dt) = q.max_difference(&truth);
            assert!(dd < 1e-9 && dt < 1e-6, "believed {q:?}, the world {truth:?}");
        }
    }
    assert!(cut >= 3, "only {cut} of 9 runs were cut short");
    assert!(inside >= 1, "no run was halted inside a move ({cut} cut)");
}

/// A knob left touching its face (a press halted at its contact pose): the arm actor's
/// next press backs it straight off the face first, and the simulated arm, which allows a
/// knob squarely at a face at a move's start, carries it out.
#[test]
fn a_press_from_a_knob_touching_its_face_backs_off_first() {
    use arm::plan::{Label, StepKind};
    use cell_bus::messages::{ConfigMsg, ExecuteRequest, exec_command, exec_status};
    let start = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
    let w = world(&start, 2000.0);
    let cell = Cell {
        geom: &w.geom,
        arm: &w.arm,
        hand: &w.spec,
    };
    let press = Instruction::Press { finger: 2 };
    let plan = cell.plan_procedure(&w.geom.photo_pose, &start, &[press], 10.0).unwrap();
    let mut driver = TcpDriver::connect(&w.sim.addr().to_string(), &w.geom, &w.seq_file).unwrap();
    for s in &plan.steps {
        let StepKind::Move { label, speed, .. } = s.kind else {
            continue;
        };
        driver.move_to(&s.pose, speed).unwrap();
        if label == Label::Contact {
            break;
        }
    }
    assert_eq!(w.hand.lock().unwrap().truth().1, None, "touching, not pressed");
    let mut actor = arm_actor(&w, driver, cell_bus::actor::EstopLatch::default());
    let a = actor
        .execute(&ExecuteRequest {
            seq: 1,
            job: 1,
            step: 1,
            instruction: press.into(),
            command: exec_command::INSTRUCTION,
            believed: ConfigMsg::try_from(&start).unwrap(),
            ..ExecuteRequest::default()
        })
        .unwrap();
    assert_eq!((a.status, a.pressed), (exec_status::DONE, 2), "{}", a.detail);
    assert_eq!(w.hand.lock().unwrap().truth().1, Some(2));
    let first = std::fs::read_to_string(w.seq_file.with_extension("record.json")).unwrap();
    assert!(first.contains("\"back_off\""), "{first}");
}
