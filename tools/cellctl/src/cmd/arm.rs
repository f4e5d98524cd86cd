//! `cellctl arm`: the arm's motions for an adjustment procedure, checked twice.

use anyhow::{Context, Result};
use arm::plan::{Cell, StepKind};
use clap::Args as ClapArgs;

/// Plan the adjustment procedure of a PROBLEM.json, then the arm's motions against the
/// cell's faces (press, rotate, release, transitions), collision-checked with parry2d
/// and re-checked by the independent validator.
#[derive(ClapArgs)]
#[command(
    after_help = "Examples:\n  cellctl arm config/examples/arm-3.json\n  cellctl arm config/examples/arm-3.json --json"
)]
pub struct Args {
    #[command(flatten)]
    problem: super::plan::ProblemArgs,
    /// Print the motion plan as JSON.
    #[arg(long)]
    json: bool,
}

/// Run the subcommand.
pub fn run(args: Args) -> Result<()> {
    let super::plan::Planned {
        cell: cfg,
        options,
        problem,
        plan,
    } = args.problem.plan()?;
    let cell = Cell {
        geom: &cfg.cell_geometry,
        arm: &cfg.arm,
        hand: &problem.hand,
    };
    let start = cfg.cell_geometry.photo_pose;
    let motions = cell.plan_procedure(
        &start,
        &problem.start,
        &plan.instructions,
        options.time_model.motor_mm_s,
    )?;
    arm::validate::validate_plan(&cell, &motions, &plan.instructions)
        .context("the independent validator rejects the motion plan")?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&motions)?);
        return Ok(());
    }
    println!(
        "{} instructions -> {} arm steps, {:.1} s modelled ({:.1} s of arm motion; the time model says {:.1} s); validated",
        plan.instructions.len(),
        motions.steps.len(),
        motions.duration_s,
        motions.arm_duration_s(),
        options
            .time_model
            .duration(&problem.start.theta_deg, &plan.instructions)
    );
    println!(
        "{:>4} {:>4}  {:<9} {:>9} {:>9} {:>7} {:>8} {:>6}",
        "step", "ins", "what", "x_mm", "y_mm", "z_mm", "yaw_deg", "t_s"
    );
    for (i, s) in motions.steps.iter().enumerate() {
        let what = match &s.kind {
            StepKind::Move { label, .. } => format!("{label:?}").to_lowercase(),
            StepKind::Motor { delta_mm } => format!("motor {delta_mm:+.1}"),
        };
        let ins = s.instruction.map_or("-".to_string(), |k| (k + 1).to_string());
        let p = s.pose;
        println!(
            "{:>4} {:>4}  {:<9} {:>9.1} {:>9.1} {:>7.1} {:>8.1} {:>6.2}",
            i + 1,
            ins,
            what,
            p.x_mm,
            p.y_mm,
            p.z_mm,
            p.yaw_deg,
            s.duration_s
        );
    }
    Ok(())
}
