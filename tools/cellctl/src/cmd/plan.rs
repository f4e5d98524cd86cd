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
    #[command(flatten)]
    problem: ProblemArgs,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// The problem and the planner's choices, as `cellctl plan` and `cellctl arm` take them.
#[derive(ClapArgs)]
pub struct ProblemArgs {
    /// PROBLEM.json: {"hand": {...}, "start": {"theta_deg": [...], "d_mm": [...]}, "target": {...}}.
    problem: PathBuf,
    /// paper (the report's Algorithm 1 and policy), exact (fewest moves), time (least modelled time).
    #[arg(long, default_value = "exact")]
    method: Method,
    /// Cell configuration ([time_model], which a `time_model` in PROBLEM.json overrides;
    /// [planner] exact_budget_ms; for `cellctl arm` also [cell_geometry] and [arm]);
    /// embedded defaults when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
}

/// A problem planned: the cell configuration, the options the plan was made with, the
/// problem and its plan.
pub struct Planned {
    /// The cell configuration (`--config`, or the embedded one).
    pub cell: shared::CellConfig,
    /// The planner's options (the problem file's time model over the config's).
    pub options: planner::PlanOptions,
    /// The problem file's problem.
    pub problem: planner::Problem,
    /// Its plan.
    pub plan: planner::Plan,
}

impl ProblemArgs {
    /// Load the configuration and the problem file, and plan.
    pub fn plan(&self) -> Result<Planned> {
        let cell = super::load_cell_config(self.config.as_deref())?;
        let file = ProblemFile::load(&self.problem)?;
        let options = file.options(&cell);
        let problem = file.problem();
        let plan =
            planner::plan(&problem, self.method, &options).with_context(|| format!("{}", self.problem.display()))?;
        Ok(Planned {
            cell,
            options,
            problem,
            plan,
        })
    }
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let Planned { problem, plan, .. } = args.problem.plan()?;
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
