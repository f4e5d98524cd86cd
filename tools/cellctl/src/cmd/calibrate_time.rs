//! `cellctl calibrate-time`: the planner's `[time_model]` from the arm's motion model.

use anyhow::{Context, Result, bail};
use arm::calibrate::{calibrate, sample_procedures};
use arm::plan::Cell;
use clap::Args as ClapArgs;
use shared::CellConfig;
use std::path::PathBuf;

/// Derive press_s, release_s, switch_s and rotate_deg_s of [time_model] from the arm's
/// motion model ([arm], [cell_geometry]) over seeded random procedures of the hand, and
/// write them into the config file (comments and other tables kept). motor_mm_s is the
/// hand's motor speed and is kept as it is.
#[derive(ClapArgs)]
#[command(
    after_help = "Example:\n  cellctl calibrate-time --config config/cell.toml --hand config/hand.toml --dry-run"
)]
pub struct Args {
    /// The cell configuration to read and rewrite.
    #[arg(long)]
    config: PathBuf,
    /// The hand (digits, limits, gamma); default: the config's `[cell] hand`.
    #[arg(long)]
    hand: Option<PathBuf>,
    /// Random procedures to derive the model from (at least 1).
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u32).range(1..))]
    samples: u32,
    /// Seed of the random procedures.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print the model without writing it.
    #[arg(long)]
    dry_run: bool,
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let cfg = CellConfig::load(&args.config)?;
    let hand = args.hand.clone().unwrap_or_else(|| cfg.cell.hand.clone());
    let spec = super::load_cell_hand(&cfg, &hand, || {
        format!("{} with {}", hand.display(), args.config.display())
    })?;
    let options = planner::PlanOptions::from_config(&cfg);
    let samples = sample_procedures(&spec, args.samples as usize, args.seed, &options);
    if samples.is_empty() {
        bail!(
            "the planner found no procedure for any of the {} random problems",
            args.samples
        );
    }
    let cell = Cell {
        geom: &cfg.cell_geometry,
        arm: &cfg.arm,
        hand: &spec,
    };
    let cal = calibrate(
        &cell,
        &cfg.cell_geometry.photo_pose,
        &samples,
        cfg.time_model.motor_mm_s,
    )?;
    let m = cal.model;
    println!(
        "press_s = {:.3}, release_s = {:.3}, switch_s = {:.3}, rotate_deg_s = {:.3} (motor_mm_s = {} kept)",
        m.press_s, m.release_s, m.switch_s, m.rotate_deg_s, m.motor_mm_s
    );
    println!(
        "fit over {} procedures: mean error {:.1} %, worst {:.1} %",
        cal.samples,
        100.0 * cal.mean_error,
        100.0 * cal.worst_error
    );
    if args.dry_run {
        return Ok(());
    }
    let text = std::fs::read_to_string(&args.config).with_context(|| args.config.display().to_string())?;
    let mut doc: toml_edit::DocumentMut = text.parse().with_context(|| args.config.display().to_string())?;
    let round = |x: f64| (x * 1000.0).round() / 1000.0;
    let table = doc
        .entry("time_model")
        .or_insert(toml_edit::table())
        .as_table_mut()
        .context("[time_model] is not a table")?;
    for (key, value) in [
        ("press_s", m.press_s),
        ("release_s", m.release_s),
        ("switch_s", m.switch_s),
        ("rotate_deg_s", m.rotate_deg_s),
        ("motor_mm_s", m.motor_mm_s),
    ] {
        match table.get_mut(key).and_then(|i| i.as_value_mut()) {
            Some(v) => {
                let decor = v.decor().clone();
                *v = toml_edit::Value::from(round(value));
                *v.decor_mut() = decor;
            }
            None => {
                table.insert(key, toml_edit::value(round(value)));
            }
        }
    }
    let out = doc.to_string();
    CellConfig::from_toml(&out, &args.config.display().to_string()).context("the rewritten config does not load")?;
    let tmp = args.config.with_extension("toml.tmp");
    std::fs::write(&tmp, &out)?;
    std::fs::rename(&tmp, &args.config)?;
    println!("wrote [time_model] of {}", args.config.display());
    Ok(())
}
