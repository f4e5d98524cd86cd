//! `arm-actor --config config/cell.toml --actor arm [--controller HOST:PORT]
//! [--seq-file FILE]`: the arm as a cell actor. It connects to the arm controller (a
//! bridge to the real one, or the simulated arm), identifies it (`hello`), and only then
//! prints `ready <actor>`. Each `execute_request` (press, rotate, release) is planned
//! from the arm's measured pose, executed, and acknowledged with the hand's
//! configuration afterwards. SIGUSR1 is the e-stop (the supervisor's, on `cellctl
//! estop`): the move running is stopped and no move of a request sent before it starts
//! (docs/arm.md, "Interrupted motions"). Exits 0 on SIGTERM or SIGINT. The logic is
//! [`arm::actor::ArmActor`].
//!
//! With `--halt` it only identifies the controller, sends it `stop`, prints where the arm
//! came to rest (waiting up to a second for it) and exits, 0 once the controller has
//! acknowledged the stop: the supervisor's e-stop of an arm actor that is not running,
//! whose last move the controller would otherwise finish.

use anyhow::{Context, Result, anyhow};
use arm::actor::{ArmActor, RecordFile};
use arm::driver::{ArmDriver, Stopper, TcpDriver};
use cell_bus::Endpoint;
use cell_bus::actor::EstopLatch;
use cell_bus::actor::{ActorArgs, serve};
use cell_bus::messages::{ExecuteAck, ExecuteRequest};
use shared::{CellConfig, HandFile};
use std::path::{Path, PathBuf};
use std::time::Duration;

fn run() -> Result<()> {
    // The e-stop signal, blocked before any thread starts. Its thread trips the latch at
    // once (no move of a request sent before now starts), then sends the controller's
    // `stop` on a connection of its own (the move running ends short), once the
    // controller has been identified; a signal before that is stopped right after.
    let estop = EstopLatch::from_env().map_err(|e| anyhow!(e))?;
    // read before the signal can come: a signal right after `on_signal` must count as new
    let tripped_before = estop.last_ns();
    let latch = estop.clone();
    let (give_stopper, stopper_given) = std::sync::mpsc::channel::<Stopper>();
    let mut stopper: Option<Stopper> = None;
    cell_bus::actor::on_signal(&[cell_bus::actor::ARM_ESTOP_SIGNAL], move |_| {
        latch.trip();
        if stopper.is_none() {
            stopper = stopper_given.try_recv().ok();
        }
        match &stopper {
            Some(s) => stop_and_say(s),
            None => eprintln!("arm-actor: e-stop while identifying the controller: latched, stopped once identified"),
        }
    })
    .map_err(|e| anyhow!(e))?;
    let Some(args) = ActorArgs::parse_with(
        "arm-actor",
        "arm",
        &["controller", "seq-file"],
        &[cell_bus::actor::HALT_FLAG],
        std::env::args().skip(1),
    )
    .map_err(|e| anyhow!(e))?
    else {
        return Ok(());
    };
    let cell = CellConfig::load(&args.config)?;
    let addr = args.options.get("controller").map_or("127.0.0.1:7301", String::as_str);
    let seq_file = PathBuf::from(
        args.options
            .get("seq-file")
            .map_or("/tmp/handcell/arm.seq", String::as_str),
    );
    if let Some(d) = seq_file.parent() {
        std::fs::create_dir_all(d).with_context(|| format!("{}", d.display()))?;
    }
    let mut driver = TcpDriver::connect(addr, &cell.cell_geometry, &seq_file)
        .with_context(|| format!("identifying the arm controller at {addr}"))?;
    if args.flags.contains(cell_bus::actor::HALT_FLAG) {
        driver
            .stop()
            .with_context(|| format!("stopping the arm controller at {addr}"))?;
        // the stop's reply comes at once; where the arm came to rest, once it has. The
        // stop is acknowledged: a failed pose read is said, and the halt still succeeded.
        match driver.settled_pose(Duration::from_secs(1)) {
            Ok((p, moving)) => eprintln!(
                "arm-actor: halted: the arm controller at {addr} stopped{} at x {:.1} y {:.1} z {:.1} mm, yaw {:.1} deg",
                if moving { ", still moving after 1 s," } else { "" },
                p.x_mm,
                p.y_mm,
                p.z_mm,
                p.yaw_deg
            ),
            Err(e) => eprintln!(
                "arm-actor: halted: the arm controller at {addr} stopped; where the arm came to rest is unknown ({e:#})"
            ),
        }
        return Ok(());
    }
    let hand_path = &cell.cell.hand;
    let hand = HandFile::load(hand_path)
        .and_then(|f| f.to_spec())
        .with_context(|| format!("the hand file {}", hand_path.display()))?;
    let stopper = driver.stopper();
    give_stopper
        .send(stopper.clone())
        .expect("the e-stop thread lives as long as the process");
    if estop.last_ns() > tripped_before {
        // an e-stop came while the controller was being identified
        stop_and_say(&stopper);
    }
    let mut actor = ArmActor {
        geom: cell.cell_geometry.clone(),
        arm: cell.arm,
        hand,
        motor_mm_s: cell.time_model.motor_mm_s,
        driver,
        record: RecordFile(cell_bus::actor::record_path(
            &args.actor,
            "arm.record.json",
            Path::new(&seq_file).with_extension("record.json"),
        )),
        estop,
    };
    let bus = Endpoint::new(&cell.cell, &args.actor)?;
    let input = bus.input::<ExecuteRequest>()?;
    let output = bus.output::<ExecuteAck>()?;
    serve(&bus, &[input.listener()], Duration::from_millis(250), || {
        cell_bus::actor::answer_each(&input, &output, |req| actor.execute(req))
    })?;
    Ok(())
}

/// The e-stop's `stop` to the controller, and what came of it on standard error.
fn stop_and_say(stopper: &Stopper) {
    match stopper.stop() {
        Ok(()) => eprintln!("arm-actor: e-stop: the arm controller stopped"),
        Err(e) => eprintln!("arm-actor: e-stop: {e}"),
    }
}

fn main() -> std::process::ExitCode {
    cell_bus::actor::exit_code("arm-actor", run())
}
