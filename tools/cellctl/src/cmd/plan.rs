//! `cellctl plan`: an adjustment procedure for one problem file.

use anyhow::{Context, Result};
use clap::Args as ClapArgs;
use planner::{Method, ProblemFile};
use std::path::PathBuf;

/// Plan the adjustment procedure from `start` to `target` of a PROBLEM.json.
#[derive(ClapArgs)]
#[command(
    after_help = "Examples:\n  cellctl plan config/examples/problem-3d.json\n  cellctl plan config/examples/problem-3d.json --method paper --json"
)]
pub struct Args {
    /// PROBLEM.json: {"hand": {...}, "start": {"theta_deg": [...], "d_mm": [...]}, "target": {...}}.
    problem: PathBuf,
    /// paper (the report's Algorithm 1 and policy), exact (fewest moves), time (least modelled time).
    #[arg(long, default_value = "exact")]
    method: Method,
    /// Cell configuration (time model, exact_budget_ms); embedded defaults when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let cell = super::load_cell_config(args.config.as_deref())?;
    let file = ProblemFile::load(&args.problem)?;
    let options = file.options(&cell);
    let problem = file.problem();
    let plan = planner::plan(&problem, args.method, &options).with_context(|| format!("{}", args.problem.display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&plan)?);
        return Ok(());
    }
    let ordered = planner::orientation::order_target(&problem.target);
    if ordered != problem.target {
        println!(
            "note: the target's fingers are taken counter-clockwise (by angle): {} as given is {ordered}",
            problem.target
        );
    }
    println!(
        "method {}: {} moves, {} presses, {:.1} s modelled{}",
        plan.method,
        plan.moves,
        plan.presses,
        plan.time_s,
        if plan.proven_minimal { ", proven minimal" } else { "" }
    );
    println!(
        "{:>4}  {:<28} configuration after it (theta_deg | d_mm)",
        "step", "instruction"
    );
    println!("{:>4}  {:<28} {}", 0, "(start)", problem.start);
    for (k, (ins, q)) in plan.instructions.iter().zip(&plan.configs).enumerate() {
        let text = match ins {
            shared::Instruction::Press { finger } => format!("press finger {finger}"),
            shared::Instruction::Release { finger } => format!("release finger {finger}"),
            shared::Instruction::Turn { delta_mm } => format!("turn motor {delta_mm:+.3} mm"),
            shared::Instruction::Rotate { finger, to_deg } => format!("rotate finger {finger} to {to_deg:.3}°"),
        };
        println!("{:>4}  {:<28} {}", k + 1, text, q);
    }
    Ok(())
}
