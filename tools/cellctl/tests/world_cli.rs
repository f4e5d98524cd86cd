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
            "[hand]\nport = \"{0}/ttyHAND\"\nmemory_file = \"{0}/mem.json\"\n[world]\ncontrol_socket = \"{0}/world.sock\"\nstart_d_mm = [60.0, 50.0, 100.0]\n",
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
