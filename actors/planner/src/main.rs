//! `planner-actor --config config/cell.toml --actor planner`: the planner as a cell
//! actor. It subscribes to its `plan_request` service and answers every request with a
//! `procedure` on its output service (names from the checked cell graph, under the
//! cell's name). The hand model is the `[cell] hand` file beside the config. It prints
//! `ready <actor>` on stdout once configured (the supervisor waits for that line) and
//! exits 0 on SIGTERM or SIGINT.
//!
//! The planning is the library's [`planner::plan`]; the adapter between the wire
//! messages and it is [`planner::actor::answer`]; this file is the WaitSet loop.

use anyhow::{Context, Result, bail};
use cell_bus::Endpoint;
use cell_bus::messages::{PlanRequest, Procedure};
use planner::PlanOptions;
use planner::actor::answer;
use shared::{CellConfig, HandFile};
use std::path::PathBuf;
use std::time::Duration;

struct Args {
    config: PathBuf,
    actor: String,
}

fn args() -> Result<Args> {
    let mut config = None;
    let mut actor = None;
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--config" => config = it.next().map(PathBuf::from),
            "--actor" => actor = it.next(),
            "--help" | "-h" => {
                println!("usage: planner-actor --config CELL.toml --actor NAME");
                std::process::exit(0);
            }
            other => bail!("unknown argument {other:?} (usage: planner-actor --config CELL.toml --actor NAME)"),
        }
    }
    Ok(Args {
        config: config.context("--config CELL.toml is required")?,
        actor: actor.unwrap_or_else(|| "planner".into()),
    })
}

fn run() -> Result<()> {
    let args = args()?;
    let cell = CellConfig::load(&args.config)?;
    let hand_path = &cell.cell.hand;
    let hand = HandFile::load(hand_path)
        .and_then(|f| f.to_spec())
        .with_context(|| format!("the hand file {}", hand_path.display()))?;
    let options = PlanOptions::from_config(&cell);
    let bus = Endpoint::new(&cell.cell, &args.actor)?;
    let input = bus.input::<PlanRequest>()?;
    let output = bus.output::<Procedure>()?;
    // the shared actor shell: `ready`, the WaitSet loop, SIGTERM/SIGINT, an orphan ends itself
    cell_bus::actor::serve(&bus, &[input.listener()], Duration::from_secs(1), || {
        cell_bus::actor::answer_each(&input, &output, |req| Some(answer(&hand, &options, req)))
    })?;
    Ok(())
}

fn main() -> std::process::ExitCode {
    cell_bus::actor::exit_code("planner-actor", run())
}
