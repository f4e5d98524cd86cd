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
        bail!("cargo {} failed ({status})", args.join(" "));
    }
    Ok(())
}

fn demo(root: &Path) -> Result<()> {
    cargo(&["build", "--release", "--quiet", "-p", "cellctl"])?;
    let cellctl = root.join("target/release/cellctl");
    // The bundled object images through polygonization, grasp choice and planning, with
    // the report's policy and with ours, the hand carried from one object to the next.
    let run = |args: &[&str]| -> Result<()> {
        println!("$ cellctl {}", args.join(" "));
        let status = Command::new(&cellctl).args(args).status().context("running cellctl")?;
        if !status.success() {
            bail!("cellctl {} failed ({status})", args.join(" "));
        }
        Ok(())
    };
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
    cargo(&["test", "--workspace"])
}
