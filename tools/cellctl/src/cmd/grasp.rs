//! `cellctl grasp`: grasp search and hand-centre selection for one object (report §III).

use anyhow::{Context, Result, bail};
use clap::Args as ClapArgs;
use grasp::select::{FingertipSet, GraspSettings, Select, find_grasp};
use grasp::{GraspError, GraspObject, Measure, ObjectFile, PlannerReconfigure};
use planner::{Method, PlanOptions};
use serde_json::json;
use shared::{HandConfig, HandFile, Outline};
use std::path::PathBuf;

/// Find a grasp for OBJECT.json and the hand configuration that takes it fastest.
#[derive(ClapArgs)]
#[command(
    after_help = "Example:\n  cellctl grasp config/examples/object-box.json --hand config/hand.toml --current config/examples/current-3d.json --svg grasp.svg"
)]
pub struct Args {
    /// OBJECT.json: {"outline_mm": [[x, y], ...], "fingertip_radius_mm": r, "mu": m} (r and mu optional).
    object: PathBuf,
    /// The hand: config/hand.toml, or a JSON file holding the `hand` object of a PROBLEM.json.
    #[arg(long)]
    hand: PathBuf,
    /// The current configuration: {"theta_deg": [...], "d_mm": [...]}.
    #[arg(long)]
    current: PathBuf,
    /// Quality measure: epsilon, epsilon-inf, ellipsoid-volume, ellipsoid-min-sv (default: [grasp] measure).
    #[arg(long)]
    measure: Option<Measure>,
    /// Monte-Carlo placements (default: [grasp] grasps).
    #[arg(long)]
    grasps: Option<usize>,
    /// Contact sample spacing along the C-space outline, mm (default: [grasp] spacing_mm).
    #[arg(long, allow_hyphen_values = true)]
    spacing_mm: Option<f64>,
    /// Planner method for each candidate: paper, exact, time (default: paper with
    /// `--select report`, exact otherwise).
    #[arg(long)]
    method: Option<Method>,
    /// report: fewest presses (the report's rule); time: shortest modelled reconfiguration time.
    #[arg(long, default_value = "time", value_parser = ["report", "time"])]
    select: String,
    /// Seed of the Monte-Carlo search (default: [grasp] seed).
    #[arg(long)]
    seed: Option<u64>,
    /// Cell configuration ([grasp], [time_model], [planner]); embedded defaults when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Write the Fig. 4/5 drawing of the chosen grasp to this SVG file.
    #[arg(long)]
    svg: Option<PathBuf>,
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let cell = super::load_cell_config(args.config.as_deref())?;
    let g = &cell.grasp;
    let hand_file = HandFile::load(&args.hand)?;
    let hand = hand_file.to_spec()?;
    let text = std::fs::read_to_string(&args.object).with_context(|| format!("{}", args.object.display()))?;
    let obj: ObjectFile = serde_json::from_str(&text).with_context(|| format!("{}", args.object.display()))?;
    let radius = match obj.fingertip_radius_mm {
        Some(r) => r,
        None => hand_file.fingertip_radius().with_context(|| {
            format!(
                "{} has no fingertip_radius_mm and neither has {}",
                args.object.display(),
                args.hand.display()
            )
        })?,
    };
    let mu = obj.mu.unwrap_or(g.mu);
    let outline =
        Outline::new(obj.outline_mm.clone()).with_context(|| format!("{}: outline_mm", args.object.display()))?;
    let object = GraspObject::new(outline, radius, mu).with_context(|| format!("{}", args.object.display()))?;
    let text = std::fs::read_to_string(&args.current).with_context(|| format!("{}", args.current.display()))?;
    let current: HandConfig = serde_json::from_str(&text).with_context(|| format!("{}", args.current.display()))?;

    let select = if args.select == "report" {
        Select::Report
    } else {
        Select::Time
    };
    let method = args.method.unwrap_or(match select {
        Select::Report => Method::Paper,
        Select::Time => Method::Exact,
    });
    let mut settings = GraspSettings::from_config(&cell, select)?;
    if let Some(m) = args.measure {
        settings.measure = m;
    }
    settings.grasps = args.grasps.unwrap_or(g.grasps);
    settings.spacing_mm = args.spacing_mm.unwrap_or(g.spacing_mm);
    settings.seed = args.seed.unwrap_or(g.seed);
    let sets = FingertipSet::from_sections(&hand, &g.fingertip_sets)?;
    let planner = PlannerReconfigure {
        method,
        options: PlanOptions::from_config(&cell),
    };
    let outcome = match find_grasp(&object, &hand, &current, &sets, &settings, &planner) {
        Ok(o) => o,
        Err(GraspError::NoGrasp { considered, rejections }) => {
            if args.json {
                let out = json!({
                    "error": "no_grasp",
                    "considered": considered,
                    "rejections": rejection_counts(&rejections),
                });
                println!("{}", serde_json::to_string_pretty(&out)?);
            }
            bail!(
                "{}: no valid grasp ({considered} placements, all rejected: {rejections})",
                args.object.display()
            );
        }
        Err(e) => {
            return Err(e).with_context(|| format!("{} with the hand {}", args.object.display(), args.hand.display()));
        }
    };
    let c = &outcome.chosen;
    if let Some(path) = &args.svg {
        std::fs::write(
            path,
            grasp::draw::draw(&object, &outcome, hand.gamma_deg(), settings.clearance_mm),
        )
        .with_context(|| format!("{}", path.display()))?;
    }
    if args.json {
        let out = json!({
            "contacts": c.contacts,
            "quality": c.quality,
            "measure": settings.measure.name(),
            "mu": mu,
            "torque_scale_mm": object.rho_mm(),
            "pregrasp_clearance_mm": settings.clearance_mm,
            "centre": {"x": c.centre[0], "y": c.centre[1]},
            "hand_yaw_deg": c.yaw_deg,
            "thumb_contact": c.thumb,
            "target": c.target,
            "procedure": c.plan.procedure,
            "candidates_considered": outcome.candidates_considered,
            "candidates_skipped": outcome.candidates_skipped,
            "fingertip_set": outcome.fingertip_set,
            "limits_mm": outcome.limits.iter().map(|l| [l.lo_mm, l.hi_mm]).collect::<Vec<_>>(),
            "start": outcome.start,
            "centre_kind": c.kind.name(),
            "viable_grasps": outcome.viable_grasps,
            "best_quality": outcome.best_quality,
            "viable": outcome.top,
            "planned_grasps": outcome.planned_grasps,
            "rejections": rejection_counts(&outcome.rejections),
            "chosen_because": outcome.reason,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "grasp: {} {:.4} (mu {mu}, rho {:.2} mm), fingertip set '{}'",
        settings.measure.name(),
        c.quality,
        object.rho_mm(),
        outcome.fingertip_set
    );
    if !grasp::select::same_limits(&outcome.limits, hand.all_limits()) {
        println!(
            "  (other fingertips than the hand's: the procedure starts from --current refitted to them, {}, each digit \
             keeping its height above its lower limit; the target is in that set's limits)",
            outcome.start
        );
    }
    for (j, k) in c.contacts.iter().enumerate() {
        println!(
            "  contact {j}: fingertip ({:.2}, {:.2}) mm, normal ({:.3}, {:.3}){}",
            k.x,
            k.y,
            k.nx,
            k.ny,
            if j == c.thumb { "  <- thumb" } else { "" }
        );
    }
    println!(
        "centre ({:.2}, {:.2}) mm, hand yaw {:.2}°, pre-grasp target {}",
        c.centre[0], c.centre[1], c.yaw_deg, &c.target
    );
    println!(
        "procedure ({method}): {} moves, {} presses, {:.1} s modelled",
        c.plan.moves, c.plan.presses, c.plan.time_s
    );
    println!(
        "chosen among {} planned candidates ({} more skipped by their lower bound): {}",
        outcome.candidates_considered, outcome.candidates_skipped, outcome.reason
    );
    println!(
        "{} placements: {} viable, {} planned; not planned: {}",
        settings.grasps, outcome.viable_grasps, outcome.planned_grasps, outcome.rejections
    );
    println!("best viable grasps:");
    for (k, g) in outcome.top.iter().enumerate() {
        let at: Vec<String> = g.contacts.iter().map(|c| format!("({:.1}, {:.1})", c.x, c.y)).collect();
        println!("  {:>2}. {:.4} at {}", k + 1, g.quality, at.join(" "));
    }
    Ok(())
}

/// `{"reason": count}` for JSON, in pipeline order.
fn rejection_counts(r: &grasp::Rejections) -> serde_json::Map<String, serde_json::Value> {
    r.0.iter().map(|(r, k)| (r.name().to_string(), json!(k))).collect()
}
