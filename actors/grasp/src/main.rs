//! `grasp-actor --config config/cell.toml --actor grasp`: the grasp search as a cell
//! actor. Each request on its `polygon` input (the outline with the hand's measured
//! configuration, sent by the sequencer) is answered with a `grasp_choice`. The hand
//! model is the `[cell] hand` file. Prints `ready <actor>` once configured; exits 0 on
//! SIGTERM or SIGINT. The logic is [`grasp::actor::Chooser`].

use anyhow::{Result, anyhow};
use cell_bus::Endpoint;
use cell_bus::actor::{ActorArgs, serve};
use cell_bus::messages::{GraspChoice, PolygonMsg};
use grasp::actor::Chooser;
use shared::CellConfig;
use std::time::Duration;

fn run() -> Result<()> {
    let Some(args) = ActorArgs::parse("grasp-actor", "grasp", std::env::args().skip(1)).map_err(|e| anyhow!(e))? else {
        return Ok(());
    };
    let cell = CellConfig::load(&args.config)?;
    let chooser = Chooser::from_config(&cell, &cell.cell.hand)?;
    if let Some(w) = chooser.warning() {
        eprintln!("grasp-actor: warning: {w}");
    }
    let bus = Endpoint::new(&cell.cell, &args.actor)?;
    let input = bus.input::<PolygonMsg>()?;
    let output = bus.output::<GraspChoice>()?;
    serve(&bus, &[input.listener()], Duration::from_secs(1), || {
        cell_bus::actor::answer_each(&input, &output, |req| Some(chooser.answer(req)))
    })?;
    Ok(())
}

fn main() -> std::process::ExitCode {
    cell_bus::actor::exit_code("grasp-actor", run())
}
