//! `cellctl soak --crashes N --seed S [--json] [--config CELL.toml] [--objects DIR]
//! [--kill cell|actors|mixed]`: fault injection. Hosts the simulated hardware in this
//! process (one world for the whole soak), runs `cellctl run` as a child on a fresh state
//! directory, SIGKILLs the whole cell or one actor at seeded instants of its
//! reconfigurations, restarts a killed cell, and checks the end state as the tests do
//! ([`cellctl::soak`]). Prints the tally (`--json`: `{"crashes", "resumed", "failures",
//! "seed", …}`); every failure names the seed and the crash point. Exit 1 on a failure.

use anyhow::{Context, Result, bail};
use cellctl::soak::{KillMode, RigOptions, SoakOptions, object_images, soak};
use clap::Args as ClapArgs;
use shared::CellConfig;
use std::path::PathBuf;

/// Inject crashes into a running cell and check it recovers.
#[derive(ClapArgs)]
#[command(
    after_help = "Examples:\n  cellctl soak --crashes 20 --seed 7                 # whole-cell and actor kills, drawn\n  \
                  cellctl soak --crashes 40 --seed 3 --kill cell --json\n  \
                  cellctl soak --crashes 10 --kill actors --actors hand --answer-timeout-s 3"
)]
pub struct Args {
    /// Crash points to inject.
    #[arg(long, default_value_t = 20)]
    crashes: usize,
    /// Seed of the crash points (what, after how many instructions, how long after).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print the tally as one JSON object.
    #[arg(long)]
    json: bool,
    /// The cell configuration the soak's cell is made from (its own ports, files, sockets).
    #[arg(long, default_value = "config/cell.toml")]
    config: PathBuf,
    /// The folder of the object images (default: the folder of `[camera] path`).
    #[arg(long)]
    objects: Option<PathBuf>,
    /// The images of the objects folder the jobs cycle through, by name (default: the
    /// `[camera] path` image; the bundled banana is the one whose grasp motion delivers it).
    #[arg(long, value_delimiter = ',')]
    images: Vec<String>,
    /// What is killed: the whole cell, one actor at a time in turn, or either (drawn).
    #[arg(long, default_value = "mixed")]
    kill: String,
    /// The actors `--kill actors|mixed` kills, in turn (default: every actor of the graph).
    #[arg(long, value_delimiter = ',')]
    actors: Vec<String>,
    /// Kill no actor during the last N instructions of a procedure (a known gap of
    /// `cellctl run`: the next job's first request to a restarting actor is not re-sent).
    #[arg(long, default_value_t = 0)]
    spare_tail: usize,
    /// Crashes per job at most.
    #[arg(long, default_value_t = 8)]
    per_job: usize,
    /// Jobs per state directory (the soak goes on with a fresh world and state directory
    /// until every crash point is injected).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// The seeded delay after the chosen instruction begins is at most this, ms.
    #[arg(long, default_value_t = 300)]
    max_delay_ms: u64,
    /// The world's and the simulated arm's time scale.
    #[arg(long, default_value_t = 100.0, allow_hyphen_values = true)]
    time_scale: f64,
    /// Grasp search placements (`[grasp] grasps`).
    #[arg(long, default_value_t = 2000)]
    grasps: u32,
    /// Grasp candidates planned at most (`[grasp] max_candidates`).
    #[arg(long, default_value_t = 8)]
    candidates: u32,
    /// `cellctl run --answer-timeout-s`.
    #[arg(long, value_parser = super::positive_seconds, allow_hyphen_values = true, default_value_t = 30.0)]
    answer_timeout_s: f64,
    /// Where the actor programs are (default: beside cellctl).
    #[arg(long)]
    programs: Option<PathBuf>,
    /// Echo the cell's output.
    #[arg(long)]
    verbose: bool,
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let kill: KillMode = args.kill.parse().map_err(anyhow::Error::msg)?;
    if args.crashes == 0 || args.per_job == 0 {
        bail!("--crashes and --per-job must be at least 1");
    }
    let cfg = CellConfig::load(&args.config)?;
    let dir = camera::actor::objects_dir(&cfg.camera, args.objects.clone());
    let mut images = object_images(&dir)?;
    let images_wanted: Vec<String> = if args.images.is_empty() {
        let p = &cfg.camera.path;
        p.file_stem()
            .and_then(|s| s.to_str())
            .map(String::from)
            .into_iter()
            .collect()
    } else {
        args.images.clone()
    };
    if !images_wanted.is_empty() {
        for name in &images_wanted {
            if !images.iter().any(|p| p.file_stem().is_some_and(|s| s == name.as_str())) {
                bail!("--images: no {name}.png in {}", dir.display());
            }
        }
        images.retain(|p| {
            images_wanted
                .iter()
                .any(|n| p.file_stem().is_some_and(|s| s == n.as_str()))
        });
    }
    let jobs = args.jobs.max(1);
    let tally_jobs: Vec<PathBuf> = (0..jobs).map(|k| images[k % images.len()].clone()).collect();
    if images.len() < 2 && jobs > 1 {
        eprintln!("soak: one object image only: every job after the first has the same target (nothing to adjust)");
    }
    let rig_opts = RigOptions {
        config: args.config.clone(),
        jobs: tally_jobs,
        time_scale: args.time_scale,
        grasps: Some((args.grasps, args.candidates)),
        fast_restarts: true,
        cellctl: std::env::current_exe().context("the cellctl program")?,
        programs: args.programs.clone(),
        answer_timeout_s: args.answer_timeout_s,
        verbose: args.verbose,
    };
    if !args.json {
        println!(
            "soak: {} crash(es), seed {}, kill {}, {} job(s) per state directory over {} image(s) of {}, time scale {}",
            args.crashes,
            args.seed,
            args.kill,
            jobs,
            images.len(),
            dir.display(),
            args.time_scale,
        );
    }
    let t = soak(
        &rig_opts,
        &SoakOptions {
            crashes: args.crashes,
            seed: args.seed,
            kill,
            per_job: args.per_job,
            max_delay_ms: args.max_delay_ms,
            silence_s: (args.answer_timeout_s * 3.0).max(30.0),
            actors: args.actors.clone(),
            spare_tail: args.spare_tail,
        },
    )?;
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "crashes": t.crashes, "resumed": t.resumed, "failures": t.failures, "seed": t.seed,
                "states": t.states, "jobs": t.jobs, "started": t.started, "reconciled": t.reconciled,
                "seconds": (t.seconds * 10.0).round() / 10.0,
                "failed": t.failed,
            })
        );
    } else {
        for p in &t.points {
            println!(
                "crash {:>3}: SIGKILL {:<8} job {:?}, {} instruction(s) after the last crash + {} ms, after \"{}\"",
                p.index, p.target, p.job, p.after_instructions, p.delay_ms, p.after_line
            );
        }
        println!(
            "soak: {} crash(es), {} resumed, {} failure(s), seed {}; {} state dir(s), {} job(s), {} instructions started, {} reconciled, {} half-created service(s) removed; {:.1} s ({:.2} s per crash)",
            t.crashes,
            t.resumed,
            t.failures,
            t.seed,
            t.states,
            t.jobs,
            t.started,
            t.reconciled,
            t.abandoned_services,
            t.seconds,
            t.seconds / t.crashes.max(1) as f64
        );
        for f in &t.failed {
            println!("FAILED: {f}");
        }
    }
    if t.failures > 0 {
        bail!("{} failure(s); seed {}", t.failures, t.seed);
    }
    if t.crashes < args.crashes {
        bail!("only {} of {} crash points were injected", t.crashes, args.crashes);
    }
    Ok(())
}
