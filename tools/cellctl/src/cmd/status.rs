//! `cellctl status --state DIR [--json]`: the cell's state, read from a snapshot of the
//! journal (the fold; it works while the cell runs) and the actors' states the running
//! cell writes beside it. `cellctl stop --state DIR`: ask the running cell to stop
//! (SIGTERM to the pid in `DIR/cell.pid`); it finishes the instruction under way and
//! journals the stop. `cellctl estop --state DIR`: halt every motion at once (SIGUSR1
//! to the cell, which journals `operator estop`; with no cell running, the journal
//! records it directly); `cellctl resume --state DIR`: the only way out (SIGUSR2).

use super::run::{ACTORS_FILE, PID_FILE};
use anyhow::{Context, Result, bail};
use clap::Args as ClapArgs;
use journal_store::ReadView;
use sequencer::job_summaries;
use std::path::{Path, PathBuf};

/// Print the cell's state.
#[derive(ClapArgs)]
#[command(after_help = "Examples:\n  cellctl status --state /tmp/cell\n  cellctl status --state /tmp/cell --json")]
pub struct Args {
    /// The state directory.
    #[arg(long)]
    state: PathBuf,
    /// One JSON object: state, job, stage, step, steps, hand, target, actors, journal_error
    /// (null, or why the journal does not verify: then the exit status is 1).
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

/// The status object of `cellctl status --json`: the journal's `view` (of the state directory
/// `state`) and the running cell's actors.
pub fn status_json(state: &Path, view: &ReadView) -> Result<serde_json::Value> {
    let mut v = serde_json::to_value(view.state.status())?;
    // A journal that does not verify: the state above is the fold of its good records only.
    v["journal_error"] = match &view.finding {
        Some(f) => serde_json::json!(format!(
            "{f}; {} stored entries from there on; the state shown is the fold of the records before it \
             (`cellctl journal DIR verify`; the cell refuses to start on it)",
            view.bad_entries
        )),
        None => serde_json::Value::Null,
    };
    v["actors"] = actors_json(state);
    Ok(v)
}

/// The status JSON of a journal that cannot be read at all (no `db`, an unreadable tip,
/// sled refusing its files): the keys of [`status_json`], each `null` but `actors`, and
/// `journal_error` the error `e`.
fn unreadable_json(state: &Path, e: &anyhow::Error) -> Result<serde_json::Value> {
    let mut v = serde_json::to_value(shared::journal::CellState::new().status())?;
    if let Some(fields) = v.as_object_mut() {
        fields.values_mut().for_each(|x| *x = serde_json::Value::Null);
    }
    v["journal_error"] = serde_json::json!(cell_bus::actor::error_text(e));
    v["actors"] = actors_json(state);
    Ok(v)
}

/// The actors' states the running cell last wrote; `{}` with no cell running.
fn actors_json(state: &Path) -> serde_json::Value {
    if running_pid(state).is_none() {
        return serde_json::json!({});
    }
    std::fs::read_to_string(state.join(ACTORS_FILE))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_else(|| serde_json::json!({}))
}

/// A hand configuration of the status JSON (`{"theta_deg", "d_mm", "pressed"?}`) as the
/// planner prints one ([`shared::HandConfig`]'s `Display`: to a thousandth), with
/// the finger pressed, if any; `if_null` for `null`.
fn configuration_text(c: &serde_json::Value, if_null: &str) -> String {
    if c.is_null() {
        return if_null.into();
    }
    let list = |k: &str| serde_json::from_value::<Vec<f64>>(c[k].clone()).unwrap_or_default();
    let pressed = match c["pressed"].as_u64() {
        Some(f) => format!(", finger {f} pressed"),
        None => String::new(),
    };
    format!("{}{pressed}", shared::HandConfig::new(list("theta_deg"), list("d_mm")))
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_configuration_reads_as_the_planner_prints_it() {
        let c = serde_json::json!({"d_mm": [105.46000000000001, 64.05999999999999], "pressed": null, "theta_deg": [0.0, 165.93779524764824]});
        assert_eq!(
            super::configuration_text(&c, "-"),
            "(0.000, 165.938) | (105.460, 64.060)"
        );
        let c = serde_json::json!({"d_mm": [1.0, 2.0], "pressed": 1, "theta_deg": [0.0, 90.0]});
        assert_eq!(
            super::configuration_text(&c, "-"),
            "(0.000, 90.000) | (1.000, 2.000), finger 1 pressed"
        );
        assert_eq!(
            super::configuration_text(&serde_json::Value::Null, "unknown"),
            "unknown"
        );
    }
}

/// Run `status`.
pub fn run(args: Args) -> Result<()> {
    // One verified copy of the journal for the whole report (each open copies and checks it).
    let view = match ReadView::open(&args.state).with_context(|| format!("journal {}", args.state.display())) {
        Ok(view) => view,
        Err(e) if args.json => {
            // A monitor reads one JSON object whatever the journal's state: here every field
            // unknown, and why in journal_error.
            println!("{}", unreadable_json(&args.state, &e)?);
            return Err(e);
        }
        Err(e) => return Err(e),
    };
    let v = status_json(&args.state, &view)?;
    let corrupt = v["journal_error"]
        .as_str()
        .map(|e| anyhow::anyhow!("journal {}: {e}", args.state.display()));
    if args.json {
        println!("{v}");
        return corrupt.map_or(Ok(()), Err);
    }
    if let Some(e) = v["journal_error"].as_str() {
        println!("JOURNAL DOES NOT VERIFY: {e}");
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
    println!("hand   {}", configuration_text(&v["hand"], "unknown"));
    println!("target {}", configuration_text(&v["target"], "none"));
    println!("actors {}", v["actors"]);
    for j in job_summaries(&view.records, &shared::TimeModel::default()) {
        println!(
            "  job {:>3} {:<22} plans {} started {} done {} reconciled {}: {}",
            j.job, j.object, j.plans, j.started, j.done, j.reconciled, j.outcome
        );
    }
    corrupt.map_or(Ok(()), Err)
}

/// E-stop or resume the cell.
#[derive(ClapArgs)]
pub struct EstopArgs {
    /// The state directory.
    #[arg(long)]
    state: PathBuf,
}

/// Send `signal` to the running cell, or, with no cell running, journal `command`
/// itself (the journal's fold refuses a resume with nothing to resume, naming it).
fn operator(state: &Path, sig: nix::sys::signal::Signal, command: shared::journal::OperatorCommand) -> Result<()> {
    use shared::journal::Event;
    if let Some(pid) = running_pid(state) {
        nix::sys::signal::kill(nix::unistd::Pid::from_raw(pid), sig)
            .with_context(|| format!("signalling the cell (pid {pid})"))?;
        println!("sent {command:?} to the cell (pid {pid}); it journals it");
        return Ok(());
    }
    // A mistyped state directory must not take the command: the e-stop would be journaled
    // in a new journal nobody reads while the cell goes on moving.
    if !journal_store::holds_journal(state) {
        bail!(
            "no cell runs on {} and it holds no journal: {command:?} not carried out (is it the state directory `cellctl run --state` was given?)",
            state.display()
        );
    }
    let (mut journal, _) = journal_store::JournalStore::open(state, journal_store::OpenOptions::default())
        .with_context(|| format!("no cell runs on {}; opening its journal", state.display()))?;
    let r = journal
        .append(Event::Operator { command })
        .with_context(|| format!("journaling {command:?}"))?;
    println!(
        "no cell runs on {}: {command:?} journaled (record {}); the next `cellctl run` sees it",
        state.display(),
        r.seq
    );
    Ok(())
}

/// Run `estop`: halt every motion at once; nothing moves until `resume`.
pub fn estop(args: EstopArgs) -> Result<()> {
    operator(
        &args.state,
        super::run::ESTOP_SIGNAL,
        shared::journal::OperatorCommand::Estop,
    )
}

/// Run `resume`: the only way out of an e-stop.
pub fn resume(args: EstopArgs) -> Result<()> {
    operator(
        &args.state,
        super::run::RESUME_SIGNAL,
        shared::journal::OperatorCommand::Resume,
    )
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
