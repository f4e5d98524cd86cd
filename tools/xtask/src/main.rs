//! `cargo xtask <task>`: the project's set-up and developer tasks.
//!
//! * `setup`: install the Debian packages the crates need (idempotent: only what is missing).
//! * `demo`:  setup, build, run the main job on the embedded defaults.
//! * `test`:  setup, then `cargo fmt --check`, `cargo clippy -D warnings` and the whole test suite.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Debian packages the workspace needs: OpenCV and clang for the `opencv` crate's
/// bindings, libudev for `serialport`, pkg-config for both.
const APT_PACKAGES: &[&str] = &["pkg-config", "libopencv-dev", "clang", "libclang-dev", "libudev-dev"];

fn main() -> Result<()> {
    let task = std::env::args().nth(1).unwrap_or_default();
    let root = workspace_root();
    std::env::set_current_dir(&root)?;
    if let ("demo" | "test", Some(note)) = (task.as_str(), low_disk()) {
        eprintln!("xtask: warning: {note}");
    }
    match task.as_str() {
        "setup" => setup(),
        "demo" => {
            setup()?;
            demo(&root)
        }
        "test" => {
            setup()?;
            test()
        }
        _ => {
            eprintln!("usage: cargo xtask <setup|demo|test>");
            bail!("unknown task {task:?}")
        }
    }
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .expect("tools/xtask lives two levels below the root")
        .to_path_buf()
}

fn missing_packages() -> Vec<&'static str> {
    APT_PACKAGES
        .iter()
        .copied()
        .filter(|p| {
            let out = Command::new("dpkg-query").args(["-W", "-f=${Status}", p]).output();
            !matches!(out, Ok(o) if String::from_utf8_lossy(&o.stdout).contains("install ok installed"))
        })
        .collect()
}

fn setup() -> Result<()> {
    let missing = missing_packages();
    if missing.is_empty() {
        return Ok(());
    }
    eprintln!("xtask: installing Debian packages: {}", missing.join(" "));
    let root = is_root();
    let apt = |args: &[&str]| -> Result<()> {
        let mut cmd = if root { Command::new("apt-get") } else { sudo("apt-get") };
        cmd.args(args).env("DEBIAN_FRONTEND", "noninteractive");
        let status = cmd.status().context("running apt-get")?;
        if !status.success() {
            bail!("apt-get {} failed ({status})", args.join(" "));
        }
        Ok(())
    };
    apt(&["update", "-q"])?;
    let mut args = vec!["install", "-y", "-q", "--no-install-recommends"];
    args.extend(&missing);
    apt(&args)
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false)
}

fn sudo(program: &str) -> Command {
    let mut c = Command::new("sudo");
    c.arg(program);
    c
}

fn cargo(args: &[&str]) -> Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    eprintln!("xtask: cargo {}", args.join(" "));
    let status = Command::new(cargo).args(args).status().context("running cargo")?;
    if !status.success() {
        let disk = low_disk().map(|n| format!("; {n}")).unwrap_or_default();
        bail!("cargo {} failed ({status}){disk}", args.join(" "));
    }
    Ok(())
}

/// A cold `cargo xtask test` writes about 5 GB under `target/` (measured 2026-12-24); below
/// this much free space a build may die in the linker with "No space left on device".
const MIN_FREE_GB: f64 = 6.0;

/// A note naming the free space of the filesystem holding the working directory (the
/// workspace root, where `target/` is) when it is below [`MIN_FREE_GB`], from `df`.
fn low_disk() -> Option<String> {
    let out = Command::new("df").args(["-Pk", "."]).output().ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let kib: f64 = text.lines().nth(1)?.split_whitespace().nth(3)?.parse().ok()?;
    let gb = kib * 1024.0 / 1e9;
    (gb < MIN_FREE_GB).then(|| {
        format!(
            "only {gb:.1} GB free on the filesystem of the workspace (a cold test build writes about 5 GB under \
             target/; below {MIN_FREE_GB} GB it may fail with \"No space left on device\")"
        )
    })
}

/// The main job on embedded defaults: the simulated world (fake hand on a pseudo-terminal,
/// simulated arm) in the background, the cell's six actor processes and the sequencer over
/// a fresh state directory (homing, then one job per bundled object image), then the
/// report's policy against ours over the same images and the planner on the report's
/// example.
fn demo(root: &Path) -> Result<()> {
    cargo(&[
        "build",
        "--release",
        "--quiet",
        "--bins",
        "-p",
        "cellctl",
        "-p",
        "camera",
        "-p",
        "polygon",
        "-p",
        "grasp",
        "-p",
        "planner",
        "-p",
        "arm",
        "-p",
        "hand",
    ])?;
    let cellctl = root.join("target/release/cellctl");
    let run = |args: &[&str]| -> Result<()> {
        println!("$ cellctl {}", args.join(" "));
        let status = Command::new(&cellctl)
            .args(args)
            .env("IOX2_LOG_LEVEL", "Error")
            .status()
            .context("running cellctl")?;
        if !status.success() {
            bail!("cellctl {} failed ({status})", args.join(" "));
        }
        Ok(())
    };
    // A fresh cell: a new state directory (the journal and the actors' records), and a new
    // simulated world whose files (the pty link, the control socket, the drivers' sequence
    // memories) live under /tmp/handcell.
    for dir in [root.join("target/demo-state"), PathBuf::from("/tmp/handcell")] {
        if dir.exists() {
            std::fs::remove_dir_all(&dir).with_context(|| format!("removing {}", dir.display()))?;
        }
    }
    let state = root.join("target/demo-state");
    {
        // The world stands for hardware: it runs beside the cell, not inside it.
        println!("$ cellctl world --config config/cell.toml --time-scale 10 &");
        let _world = Background(
            Command::new(&cellctl)
                .args(["world", "--config", "config/cell.toml", "--time-scale", "10"])
                .env("IOX2_LOG_LEVEL", "Error")
                .spawn()
                .context("starting cellctl world")?,
        );
        let socket = Path::new("/tmp/handcell/world.sock");
        for _ in 0..100 {
            if socket.exists() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
        std::thread::sleep(std::time::Duration::from_millis(500));
        let state = state.display().to_string();
        run(&["run", "--config", "config/cell.toml", "--state", &state])?;
        run(&["status", "--state", &state])?;
    }
    run(&["compare", "--objects", "config/objects", "--config", "config/cell.toml"])?;
    run(&[
        "plan",
        "config/examples/problem-3d.json",
        "--method",
        "time",
        "--config",
        "config/cell.toml",
    ])
}

/// A child process that is stopped (SIGTERM via `kill`, then reaped) when dropped.
struct Background(std::process::Child);

impl Drop for Background {
    fn drop(&mut self) {
        let _ = Command::new("kill").arg(self.0.id().to_string()).status();
        let _ = self.0.wait();
    }
}

fn test() -> Result<()> {
    cargo(&["fmt", "--all", "--", "--check"])?;
    cargo(&[
        "clippy",
        "--workspace",
        "--all-targets",
        "--quiet",
        "--",
        "-D",
        "warnings",
    ])?;
    cargo(&["test", "--workspace"])?;
    // The polygon crate's per-pixel loops again without their AVX2 clones (what a CPU without
    // AVX2 runs; an AVX2 machine runs only the clones above): its unit tests and the accuracy
    // and harder-condition tests on the fixtures.
    cargo(&[
        "test",
        "-p",
        "polygon",
        "--features",
        "baseline-only",
        "--lib",
        "--test",
        "accuracy",
        "--test",
        "conditions",
    ])
}
