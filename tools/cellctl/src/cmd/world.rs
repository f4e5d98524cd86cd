//! `cellctl world`: the simulated physical cell, in the foreground until SIGINT/SIGTERM.
//!
//! ```text
//! cellctl world --config config/cell.toml [--time-scale K] [--faults SPEC] [--seed S]
//! cellctl world truth --config config/cell.toml --json
//! cellctl world place --config config/cell.toml --objects config/objects 011_banana.png [--at X,Y,YAW] [--mass-g M]
//! cellctl world clear --config config/cell.toml
//! ```
//!
//! The world links its pseudo-terminal at `[hand] port`, serves the simulated arm's
//! controller protocol at `[world] arm_controller` (unless empty) on the same hand, and
//! listens for its control channel at `[world] control_socket` (JSON lines, see
//! `world::control`); `truth` asks that socket for the ground truth (hand, arm, object),
//! `place` puts a job's object on the table, `clear` takes it away.

use anyhow::{Context, bail};
use arm::sim::SimArmOptions;
use clap::Subcommand;
use serde_json::json;
use shared::{CellConfig, HandConfig, HandFile};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use world::arm_host::start_arm;
use world::control::{self, ControlServer, request};
use world::object::Physics;
use world::{FaultSpec, World, WorldOptions};

/// Arguments of `cellctl world`.
#[derive(clap::Args)]
#[command(after_help = "Examples:\n  cellctl world --config config/cell.toml --time-scale 10\n  cellctl world truth")]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    query: Option<Query>,
    /// The cell configuration.
    #[arg(long, default_value = "config/cell.toml")]
    config: PathBuf,
    /// Simulated motion runs K times faster than real time.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    time_scale: f64,
    /// Fault injection, e.g. `garble=0.001,drop=0.001,disconnect=0.01:500,reset=0.005,noengage=0.1,stall=0.02,miss=0.001`
    /// (default: `[world] faults`).
    #[arg(long)]
    faults: Option<String>,
    /// Seed of the fault draws and boot ids (default: `[world] seed`).
    #[arg(long)]
    seed: Option<u64>,
}

#[derive(Subcommand)]
enum Query {
    /// Print the world's ground truth (for tests; the cell never uses it).
    #[command(after_help = "Example:\n  cellctl world truth --config config/cell.toml --json")]
    Truth {
        /// The cell configuration.
        #[arg(long, default_value = "config/cell.toml")]
        config: PathBuf,
        /// Print JSON (the only format).
        #[arg(long)]
        json: bool,
    },
    /// Place a job's object on the table: the true footprint of an image's metadata
    /// (`footprint_vertical_m` at its `object_pose`).
    #[command(after_help = "Example:\n  cellctl world place --objects config/objects 011_banana.png --at 500,0,0")]
    Place {
        /// The cell configuration.
        #[arg(long, default_value = "config/cell.toml")]
        config: PathBuf,
        /// Folder of `objects.json` (or the file).
        #[arg(long, default_value = "config/objects")]
        objects: PathBuf,
        /// The image's file or name in `objects.json`.
        image: String,
        /// Rigid motion applied to the image's pose: rotate by YAW degrees about the
        /// table origin, then translate by X, Y mm.
        #[arg(long, value_parser = parse_at, allow_hyphen_values = true)]
        at: Option<[f64; 3]>,
        /// Mass, g (default: `[world] masses_g` under the image's name).
        #[arg(long)]
        mass_g: Option<f64>,
    },
    /// Take the object off the table.
    #[command(after_help = "Example:\n  cellctl world clear")]
    Clear {
        /// The cell configuration.
        #[arg(long, default_value = "config/cell.toml")]
        config: PathBuf,
    },
}

fn parse_at(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("--at {s:?}: {e} (expected X,Y,YAW)"))?;
    <[f64; 3]>::try_from(v).map_err(|v| format!("--at {s:?}: {} numbers, expected X,Y,YAW", v.len()))
}

/// Run `cellctl world`.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.query {
        Some(Query::Truth { config, json: _ }) => ask(&config, &json!({"op": "truth"})),
        Some(Query::Place {
            config,
            objects,
            image,
            at,
            mass_g,
        }) => {
            let objects = std::path::absolute(&objects)?;
            ask(
                &config,
                &json!({"op": "place_object", "objects": objects, "image": image, "at": at, "mass_g": mass_g}),
            )
        }
        Some(Query::Clear { config }) => ask(&config, &json!({"op": "clear_object"})),
        None => serve(&args),
    }
}

/// Send one request to the running world and print its reply; a refusal is an error.
fn ask(config: &Path, req: &serde_json::Value) -> anyhow::Result<()> {
    let cfg = CellConfig::load(config)?;
    let sock = &cfg.world.control_socket;
    let v = request(sock, req)
        .with_context(|| format!("asking the world at {} (is `cellctl world` running?)", sock.display()))?;
    if let Some(e) = v.get("error").and_then(|e| e.as_str()) {
        bail!("the world refused: {e}");
    }
    println!("{v}");
    Ok(())
}

fn serve(args: &Args) -> anyhow::Result<()> {
    // SIGINT/SIGTERM, blocked before the world's threads start (`cell_bus::actor::on_signal`)
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        cell_bus::actor::on_signal(
            &[nix::sys::signal::Signal::SIGINT, nix::sys::signal::Signal::SIGTERM],
            move |_| stop.store(true, Ordering::SeqCst),
        )
        .map_err(anyhow::Error::msg)?;
    }
    let cfg = CellConfig::load(&args.config)?;
    let spec = HandFile::load(&cfg.hand.hand_file)?.to_spec()?;
    let start = HandConfig::new(cfg.world.start_theta_deg.clone(), cfg.world.start_d_mm.clone());
    start
        .validate(&spec)
        .with_context(|| format!("[world] start configuration in {}", args.config.display()))?;
    arm::sim::check_time_scale(args.time_scale).map_err(|e| anyhow::anyhow!("--time-scale: {e}"))?;
    let (faults_text, faults_from) = match &args.faults {
        Some(f) => (f.clone(), "--faults".to_string()),
        None => (
            cfg.world.faults.clone(),
            format!("[world] faults in {}", args.config.display()),
        ),
    };
    let faults = FaultSpec::parse(&faults_text).with_context(|| faults_from)?;
    let seed = args.seed.unwrap_or(cfg.world.seed);
    let world = Arc::new(World::start(WorldOptions {
        spec: spec.clone(),
        hand: cfg.hand.clone(),
        start,
        time_scale: args.time_scale,
        faults,
        seed,
        motor_mm_s: cfg.time_model.motor_mm_s,
        physics: Physics::from_config(&cfg),
    })?);
    let sim = if cfg.world.arm_controller.is_empty() {
        None
    } else {
        let opts = SimArmOptions {
            geom: cfg.cell_geometry.clone(),
            arm: cfg.arm,
            hand: spec.clone(),
            start: cfg.cell_geometry.photo_pose,
            time_scale: args.time_scale,
            bind: cfg.world.arm_controller.clone(),
        };
        Some(
            start_arm(world.clone(), opts)
                .with_context(|| format!("[world] arm_controller in {}", args.config.display()))?,
        )
    };
    let sock = &cfg.world.control_socket;
    let ctx = control::Context {
        masses_g: cfg.world.masses_g.clone(),
        arm_controller: sim.as_ref().map(|s| s.addr().to_string()),
    };
    let control =
        ControlServer::start(world.clone(), sock, ctx).with_context(|| format!("control socket {}", sock.display()))?;
    eprintln!(
        "world: hand on {} ({} baud), arm controller on {}, control on {}, time scale {}, faults [{}], seed {}; SIGINT/SIGTERM stops",
        world.port().display(),
        cfg.hand.baud,
        sim.as_ref().map_or("(none)".to_string(), |s| s.addr().to_string()),
        sock.display(),
        args.time_scale,
        faults_text,
        seed
    );
    while !stop.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(50));
    }
    drop(control);
    let arm_stats = sim.as_ref().map(|s| s.stats());
    drop(sim);
    if let Some(a) = arm_stats {
        eprintln!(
            "world: arm: {} moves, {:.1} s of modelled motion, {} refused",
            a.moves, a.motion_s, a.refused
        );
    }
    let stats = world.stats();
    drop(world);
    eprintln!("world: stopped; {}", serde_json::to_string(&stats)?);
    Ok(())
}
