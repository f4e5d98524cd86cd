//! `hand-actor --config config/cell.toml --actor hand`: the hand driver as a cell actor.
//! It opens the `[hand] port` (the simulated world's pseudo-terminal, or the real
//! Arduino), identifies the firmware, and only then prints `ready <actor>`. Each
//! `execute_request` on its input is answered on `execute_ack` (the measured
//! configuration after it) and the measurement also published on `measured_config`.
//! Exits 0 on SIGTERM or SIGINT. The logic is [`hand::actor::HandActor`].

use anyhow::{Context, Result, anyhow};
use cell_bus::Endpoint;
use cell_bus::actor::{ActorArgs, serve};
use cell_bus::messages::{ExecuteAck, ExecuteRequest, MeasuredConfig};
use hand::actor::{FileStepLog, HandActor, WorldSocketArm};
use hand::{Driver, DriverConfig, FileMemory};
use shared::{CellConfig, HandFile};
use std::path::PathBuf;
use std::time::Duration;

fn run() -> Result<()> {
    let Some(args) = ActorArgs::parse("hand-actor", "hand", std::env::args().skip(1)).map_err(|e| anyhow!(e))? else {
        return Ok(());
    };
    let cfg = CellConfig::load(&args.config)?;
    let spec = HandFile::load(&cfg.hand.hand_file)?.to_spec()?;
    let memory = FileMemory::new(&cfg.hand.memory_file);
    let drv = Driver::open(DriverConfig::from_section(&cfg.hand), spec, memory)
        .with_context(|| format!("opening the hand on {}", cfg.hand.port))?;
    let socket = cfg.world.control_socket.clone();
    let mut actor = HandActor {
        trusted: drv.boot_matched(),
        drv,
        log: FileStepLog(cell_bus::actor::record_path(
            &args.actor,
            "hand.steps.json",
            steps_beside(&cfg.hand.memory_file),
        )),
        arm: socket.exists().then_some(WorldSocketArm(socket)),
        estop: cell_bus::actor::EstopLatch::from_env().map_err(|e| anyhow!(e))?,
    };
    let bus = Endpoint::new(&cfg.cell, &args.actor)?;
    let input = bus.input::<ExecuteRequest>()?;
    let ack = bus.output::<ExecuteAck>()?;
    let measured = bus.output::<MeasuredConfig>()?;
    serve(
        &bus,
        &[input.listener()],
        Duration::from_millis(250),
        || -> Result<()> {
            input.drain_events()?;
            while let Some(req) = input.take()? {
                let Some(a) = actor.execute(&req) else { continue };
                measured.send(MeasuredConfig {
                    request_id: 0, // unsolicited: after every request
                    boot_id: actor.drv.identity().map_or(0, |i| u64::from(i.boot_id)),
                    t_unix_ns: std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .map_or(0, |d| d.as_nanos() as u64),
                    known: a.has_measured,
                    measured: a.measured,
                    pressed: a.pressed,
                    encoder_count: 0,
                })?;
                ack.send(a)?;
            }
            Ok(())
        },
    )?;
    Ok(())
}

/// The step log kept beside the driver's memory file: its name with `.steps.json` appended.
fn steps_beside(memory_file: &std::path::Path) -> PathBuf {
    let mut name = memory_file.as_os_str().to_owned();
    name.push(".steps.json");
    name.into()
}

fn main() -> std::process::ExitCode {
    cell_bus::actor::exit_code("hand-actor", run())
}
