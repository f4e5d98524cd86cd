//! `cellctl world`: the simulated physical cell, in the foreground until SIGINT/SIGTERM.
//!
//! ```text
//! cellctl world --config config/cell.toml [--time-scale K] [--faults SPEC] [--seed S]
//! cellctl world truth --config config/cell.toml --json
//! ```
//!
//! The world links its pseudo-terminal at `[hand] port` and listens for its control
//! channel at `[world] control_socket` (JSON lines, see `world::control`); `truth`
//! asks that socket for the ground truth.

use anyhow::{Context, bail};
use clap::Subcommand;
use serde_json::json;
use shared::{CellConfig, HandConfig, HandFile};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;
use world::control::{ControlServer, request};
use world::{FaultSpec, World, WorldOptions};

/// Arguments of `cellctl world`.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    query: Option<Query>,
    /// The cell configuration.
    #[arg(long, default_value = "config/cell.toml")]
    config: PathBuf,
    /// Simulated motion runs K times faster than real time.
    #[arg(long, default_value_t = 1.0)]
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
    Truth {
        /// The cell configuration.
        #[arg(long, default_value = "config/cell.toml")]
        config: PathBuf,
        /// Print JSON (the only format).
        #[arg(long)]
        json: bool,
    },
}

/// Run `cellctl world`.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.query {
        Some(Query::Truth { config, json }) => truth(&config, json),
        None => serve(&args),
    }
}

fn truth(config: &Path, _json: bool) -> anyhow::Result<()> {
    let cfg = CellConfig::load(config)?;
    let sock = PathBuf::from(&cfg.world.control_socket);
    let v = request(&sock, &json!({"op": "truth"}))
        .with_context(|| format!("asking the world at {} (is `cellctl world` running?)", sock.display()))?;
    println!("{v}");
    Ok(())
}

fn serve(args: &Args) -> anyhow::Result<()> {
    let cfg = CellConfig::load(&args.config)?;
    let hand_path = CellConfig::resolve(&args.config, &cfg.hand.hand_file);
    let spec = HandFile::load(&hand_path)?.to_spec()?;
    let start = HandConfig::new(cfg.world.start_theta_deg.clone(), cfg.world.start_d_mm.clone());
    start
        .validate(&spec)
        .with_context(|| format!("[world] start configuration in {}", args.config.display()))?;
    if !(args.time_scale.is_finite() && args.time_scale > 0.0) {
        bail!("--time-scale {} must be a positive number", args.time_scale);
    }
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
        spec,
        hand: cfg.hand.clone(),
        start,
        time_scale: args.time_scale,
        faults,
        seed,
        motor_mm_s: cfg.time_model.motor_mm_s,
    })?);
    let sock = PathBuf::from(&cfg.world.control_socket);
    let control =
        ControlServer::start(world.clone(), &sock).with_context(|| format!("control socket {}", sock.display()))?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone())?;
    }
    eprintln!(
        "world: hand on {} ({} baud), control on {}, time scale {}, faults [{}], seed {}; SIGINT/SIGTERM stops",
        world.port().display(),
        cfg.hand.baud,
        sock.display(),
        args.time_scale,
        faults_text,
        seed
    );
    while !stop.load(Ordering::SeqCst) {
        std::thread::sleep(Duration::from_millis(50));
    }
    drop(control);
    let stats = world.stats();
    drop(world);
    eprintln!("world: stopped; {}", serde_json::to_string(&stats)?);
    Ok(())
}
