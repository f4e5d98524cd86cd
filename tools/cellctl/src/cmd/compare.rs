//! `cellctl compare`: the report's policy against ours over a queue of objects (issue 8).

use anyhow::{Context, Result};
use clap::Args as ClapArgs;
use compare::{Policy, SeedSweep, Setup, compare, queue::load_objects, sweep_table, table};
use grasp::select::{FingertipSet, GraspSettings, Select};
use planner::PlanOptions;
use shared::{HandConfig, HandFile};
use std::path::PathBuf;

/// Run the same queue of objects (image -> polygon -> grasp -> adjustment procedure) with
/// the report's policy (Algorithm 1 and its integration, centre as in §III, fewest
/// presses) and with ours (least modelled time), from the same start configuration
/// ([world] start_theta_deg/start_d_mm), each object starting where the same policy's
/// previous one ended; print presses and modelled reconfiguration time per object and in
/// total.
#[derive(ClapArgs)]
#[command(
    after_help = "Examples:\n  cellctl compare\n  cellctl compare --objects ../shared/objects --config config/cell.toml --json\n  cellctl compare --objects ../shared/objects --seeds 1-32"
)]
pub struct Args {
    /// Directory of object images with an objects.json (file, homography_px_to_table_mm per image).
    #[arg(long, default_value = "config/objects")]
    objects: PathBuf,
    /// The hand (its limits are those of the start configuration; its fingertip radius is used).
    #[arg(long, default_value = "config/hand.toml")]
    hand: PathBuf,
    /// Cell configuration ([grasp], [time_model], [planner], [polygon], [world]); embedded defaults when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print one JSON object: {"objects": [...], "total": {...}, "skipped": [...]}; with `--seeds`,
    /// {"seeds": [{"seed", "total", "cut_percent"}, ...], "pooled": {...}, "pooled_cut_percent", ...}.
    #[arg(long)]
    json: bool,
    /// Run the queue once per `[grasp] seed` in FIRST-LAST (or one seed, N) and print each seed's
    /// totals and the pooled ones: a single seed's cut swings by about ±9 points.
    #[arg(long, value_name = "FIRST-LAST", value_parser = parse_seeds)]
    seeds: Option<(u64, u64)>,
}

/// `FIRST-LAST` (inclusive, FIRST ≤ LAST) or a single seed `N`.
fn parse_seeds(s: &str) -> Result<(u64, u64), String> {
    let num = |t: &str| t.trim().parse::<u64>().map_err(|e| format!("seed {t:?}: {e}"));
    let (a, b) = match s.split_once('-') {
        Some((a, b)) => (num(a)?, num(b)?),
        None => (num(s)?, num(s)?),
    };
    if a > b {
        return Err(format!("seeds {a}-{b}: the first is after the last"));
    }
    Ok((a, b))
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let cell = super::load_cell_config(args.config.as_deref())?;
    let hand = HandFile::load(&args.hand)?;
    let spec = hand.to_spec()?;
    let base = GraspSettings::from_config(&cell, Select::Time)?;
    let jobs = load_objects(&args.objects, &cell.polygon)?;
    let setup_for = |base: &GraspSettings| -> Result<Setup> {
        Ok(Setup {
            sets: FingertipSet::from_sections(&spec, &cell.grasp.fingertip_sets)?,
            hand: hand.clone(),
            mu: cell.grasp.mu,
            options: PlanOptions::from_config(&cell),
            report: Policy::report(base),
            ours: Policy::ours(base),
            start: HandConfig::new(cell.world.start_theta_deg.clone(), cell.world.start_d_mm.clone()),
        })
    };
    let start_context = "[world] start_theta_deg/start_d_mm and the hand";
    if let Some((first, last)) = args.seeds {
        let mut totals = Vec::new();
        for seed in first..=last {
            let setup = setup_for(&GraspSettings { seed, ..base.clone() })?;
            totals.push((seed, compare(&jobs, &setup).context(start_context)?.total));
        }
        let sweep = SeedSweep::new(&totals);
        if args.json {
            println!("{}", serde_json::to_string_pretty(&sweep)?);
        } else {
            print!("{}", sweep_table(&sweep));
        }
        return Ok(());
    }
    let out = compare(&jobs, &setup_for(&base)?).context(start_context)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print!("{}", table(&out));
        println!(
            "modelled reconfiguration time: report {:.2} s, ours {:.2} s ({:.1}% less); presses: report {}, ours {}",
            out.total.report.time_s,
            out.total.ours.time_s,
            out.cut_percent(),
            out.total.report.presses,
            out.total.ours.presses
        );
    }
    Ok(())
}
