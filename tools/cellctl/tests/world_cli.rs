//! `cellctl world` as a process: it links the port, serves the hand and the truth, and
//! stops cleanly on SIGTERM. The child is killed on drop whatever happens.

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct KillOnDrop(Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn config(dir: &Path) -> std::path::PathBuf {
    let hand = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/hand.toml")).unwrap();
    std::fs::write(dir.join("hand.toml"), hand).unwrap();
    let p = dir.join("cell.toml");
    std::fs::write(
        &p,
        format!(
            "[hand]\nport = \"{0}/ttyHAND\"\nmemory_file = \"{0}/mem.json\"\n[world]\ncontrol_socket = \"{0}/world.sock\"\narm_controller = \"127.0.0.1:0\"\nstart_d_mm = [60.0, 50.0, 100.0]\n",
            dir.display()
        ),
    )
    .unwrap();
    p
}

#[test]
fn world_serves_the_port_and_the_truth_until_sigterm() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path());
    let exe = env!("CARGO_BIN_EXE_cellctl");
    let mut child = KillOnDrop(
        Command::new(exe)
            .args([
                "world",
                "--config",
                cfg.to_str().unwrap(),
                "--time-scale",
                "20",
                "--seed",
                "3",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let deadline = Instant::now() + Duration::from_secs(10);
    while !dir.path().join("world.sock").exists() {
        assert!(Instant::now() < deadline, "the world did not start");
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = Command::new(exe)
        .args(["world", "truth", "--config", cfg.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["hand"]["d_mm"], serde_json::json!([60.0, 50.0, 100.0]));
    assert!(v["hand"]["pressed"].is_null());
    // the simulated arm at the photo pose, on an ephemeral loopback port
    let geom = shared::CellGeometry::default();
    let p = &v["arm"];
    assert_eq!(
        [&p["x_mm"], &p["y_mm"], &p["z_mm"], &p["yaw_deg"]].map(|x| x.as_f64().unwrap()),
        [
            geom.photo_pose.x_mm,
            geom.photo_pose.y_mm,
            geom.photo_pose.z_mm,
            geom.photo_pose.yaw_deg
        ]
    );
    let addr = p["controller"].as_str().unwrap().to_string();
    let mut arm = arm::driver::TcpDriver::connect(&addr, &geom, &dir.path().join("arm.seq")).unwrap();
    use arm::driver::ArmDriver;
    let up = shared::PoseMm {
        z_mm: 500.0,
        ..geom.photo_pose
    };
    arm.move_to(&up, arm::motion::Speed::Travel).unwrap();
    let world_truth = || {
        let out = Command::new(exe)
            .args(["world", "truth", "--config", cfg.to_str().unwrap()])
            .output()
            .unwrap();
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    assert_eq!(
        world_truth()["arm"]["z_mm"],
        serde_json::json!(500.0),
        "the arm's move reached the world"
    );
    // a job's object: the bundled apple's footprint, moved into the pick-up zone
    let objects = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/objects");
    let place = |image: &str| {
        Command::new(exe)
            .args([
                "world",
                "place",
                "--config",
                cfg.to_str().unwrap(),
                "--objects",
                objects,
                image,
                "--at",
                "400,0,0",
            ])
            .output()
            .unwrap()
    };
    let out = place("013_apple.png");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let o = &world_truth()["object"];
    assert_eq!(o["name"], "apple");
    assert_eq!(o["held"], false);
    assert!((o["x_mm"].as_f64().unwrap() - 521.302).abs() < 1e-6, "{o}");
    assert!((o["y_mm"].as_f64().unwrap() - 70.149).abs() < 1e-6, "{o}");
    let out = place("999_nothing.png");
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("999_nothing.png") && e.contains("objects.json"), "{e}");
    let out = Command::new(exe)
        .args(["world", "clear", "--config", cfg.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(world_truth()["object"].is_null());
    // a driver opens the linked port through serialport, as the hand actor does
    let section = shared::HandSection {
        port: dir.path().join("ttyHAND").display().to_string(),
        ..Default::default()
    };
    let spec = shared::HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap();
    let mem = dir.path().join("mem.json");
    let mut d = hand::Driver::open(
        hand::DriverConfig::from_section(&section),
        spec.clone(),
        hand::FileMemory::new(&mem),
    )
    .unwrap();
    assert!(!d.boot_matched(), "a fresh memory");
    assert_eq!(d.read_buttons().unwrap(), (0, 0));
    drop(d);
    // the world outlives the cell's process: a restarted host finds the same boot
    let d = hand::Driver::open(
        hand::DriverConfig::from_section(&section),
        spec,
        hand::FileMemory::new(&mem),
    )
    .unwrap();
    assert!(d.boot_matched(), "reopening the port did not reset the Arduino");
    drop(d);
    // SIGTERM: a clean stop that removes the link
    let pid = child.0.id().to_string();
    assert!(Command::new("kill").args(["-TERM", &pid]).status().unwrap().success());
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(st) = child.0.try_wait().unwrap() {
            assert!(st.success(), "{st:?}");
            break;
        }
        assert!(Instant::now() < deadline, "the world did not stop on SIGTERM");
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(!dir.path().join("ttyHAND").exists());
}

#[test]
fn a_bad_fault_spec_in_the_config_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path());
    let text = std::fs::read_to_string(&cfg).unwrap() + "faults = \"garble=0.1,smoke=1\"\n";
    std::fs::write(&cfg, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_cellctl"))
        .args(["world", "--config", cfg.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("[world] faults") && e.contains("smoke=1"), "{e}");
    assert!(!dir.path().join("ttyHAND").exists(), "nothing served");
}
