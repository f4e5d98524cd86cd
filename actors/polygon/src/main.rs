//! `polygon-actor --config config/cell.toml --actor polygon`: the polygonization as a
//! cell actor. It reads each frame of its `frame` input in place (zero-copy) and
//! publishes the object's outline on its `polygon` output. Prints `ready <actor>` once
//! its ports are open; exits 0 on SIGTERM or SIGINT. The logic is
//! [`polygon::actor::Outliner`].

use anyhow::{Result, anyhow};
use camera::actor::{OBJECTS_ENV, objects_dir};
use cell_bus::Endpoint;
use cell_bus::actor::{ActorArgs, serve};
use cell_bus::messages::PolygonMsg;
use polygon::actor::Outliner;
use shared::CellConfig;
use std::time::Duration;

fn run() -> Result<()> {
    let Some(args) = ActorArgs::parse("polygon-actor", "polygon", std::env::args().skip(1)).map_err(|e| anyhow!(e))?
    else {
        return Ok(());
    };
    let cell = CellConfig::load(&args.config)?;
    let outliner = Outliner {
        cfg: cell.polygon,
        calibration: cell.camera.calibration.clone(),
        objects: objects_dir(&cell.camera, std::env::var_os(OBJECTS_ENV).map(Into::into)),
        geometry: cell.cell_geometry.clone(),
    };
    let bus = Endpoint::new(&cell.cell, &args.actor)?;
    let input = bus.frame_input()?;
    let output = bus.output::<PolygonMsg>()?;
    serve(&bus, &[input.listener()], Duration::from_secs(1), || -> Result<()> {
        input.drain_events()?;
        while let Some(msg) = input.with_next(|h, px| outliner.answer(h, px))? {
            output.send(msg)?;
        }
        Ok(())
    })?;
    Ok(())
}

fn main() -> std::process::ExitCode {
    cell_bus::actor::exit_code("polygon-actor", run())
}
