//! `cellctl status --state DIR [--json]`: the cell's state, read from a snapshot of the
//! journal (the fold; it works while the cell runs) and the actors' states the running
//! cell writes beside it. `cellctl stop --state DIR`: ask the running cell to stop
//! (SIGTERM to the pid in `DIR/cell.pid`); it finishes the instruction under way and
//! journals the stop.

use super::run::{ACTORS_FILE, PID_FILE, job_summaries};
use anyhow::{Context, Result, bail};
use clap::Args as ClapArgs;
use journal_store::ReadView;
use std::path::{Path, PathBuf};

/// Print the cell's state.
#[derive(ClapArgs)]
#[command(after_help = "Examples:\n  cellctl status --state /tmp/cell\n  cellctl status --state /tmp/cell --json")]
pub struct Args {
    /// The state directory.
    #[arg(long)]
    state: PathBuf,
    /// One JSON object: state, job, stage, step, steps, hand, target, actors.
    #[arg(long)]
    json: bool,
}

/// Ask the running cell to stop.
#[derive(ClapArgs)]
#[command(after_help = "Example:\n  cellctl stop --state /tmp/cell")]
pub struct StopArgs {
    /// The state directory.
    #[arg(long)]
    state: PathBuf,
}

fn running_pid(state: &Path) -> Option<i32> {
    let pid: i32 = std::fs::read_to_string(state.join(PID_FILE))
        .ok()?
        .trim()
        .parse()
        .ok()?;
    // alive (signal 0) and a cellctl
    let cmd = std::fs::read_to_string(format!("/proc/{pid}/cmdline")).ok()?;
    cmd.contains("cellctl").then_some(pid)
}

/// The status object of `cellctl status --json`.
pub fn status_json(state: &Path) -> Result<serde_json::Value> {
    let view = ReadView::open(state).with_context(|| format!("journal {}", state.display()))?;
    let mut v = serde_json::to_value(view.state.status())?;
    let running = running_pid(state).is_some();
    let actors: serde_json::Value = if running {
        std::fs::read_to_string(state.join(ACTORS_FILE))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_else(|| serde_json::json!({}))
    } else {
        serde_json::json!({})
    };
    v["actors"] = actors;
    Ok(v)
}

/// Run `status`.
pub fn run(args: Args) -> Result<()> {
    let v = status_json(&args.state)?;
    if args.json {
        println!("{v}");
        return Ok(());
    }
    println!("state  {}", v["state"].as_str().unwrap_or("?"));
    if let Some(j) = v["job"].as_object() {
        println!(
            "job    {} ({}), stage {}, step {} of {}",
            j["id"],
            j["object"].as_str().unwrap_or(""),
            v["stage"].as_str().unwrap_or("-"),
            v["step"],
            v["steps"]
        );
    }
    println!("hand   {}", v["hand"]);
    println!("target {}", v["target"]);
    println!("actors {}", v["actors"]);
    let view = ReadView::open(&args.state)?;
    for j in job_summaries(&view.records) {
        println!(
            "  job {:>3} {:<22} plans {} started {} done {} reconciled {}: {}",
            j.job, j.object, j.plans, j.started, j.done, j.reconciled, j.outcome
        );
    }
    Ok(())
}

/// Run `stop`.
pub fn stop(args: StopArgs) -> Result<()> {
    let Some(pid) = running_pid(&args.state) else {
        bail!("no cell runs on {} (no live pid in {PID_FILE})", args.state.display());
    };
    nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid), nix::sys::signal::Signal::SIGTERM)
        .with_context(|| format!("signalling the cell (pid {pid})"))?;
    println!("asked the cell (pid {pid}) to stop; it finishes the instruction under way");
    Ok(())
}
