//! `cellctl`: the operator's command line. Each subcommand lives in `cmd/<name>.rs`;
//! this file only parses arguments, dispatches, and maps errors to exit codes.

use clap::{Parser, Subcommand};

mod cmd;

/// The self-adjusting hand cell: plan, grasp, see, run and inspect.
///
/// Units: millimetres and degrees everywhere. Digit 0 is the thumb; fingers 1..n-1
/// sit counter-clockwise from it.
#[derive(Parser)]
#[command(name = "cellctl", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Plan an adjustment procedure (report §IV) for a PROBLEM.json.
    Plan(cmd::plan::Args),
    /// Read the cell's journal: list, show, tail -f, verify, export.
    Journal(cmd::journal::Args),
    /// Check the cell graph (actors, services, connections) and show every actor's ports.
    Cell(cmd::cell::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {
        Command::Plan(args) => cmd::plan::run(args),
        Command::Journal(args) => cmd::journal::run(args),
        Command::Cell(args) => cmd::cell::run(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cellctl: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
