//! `cellctl`: the operator's command line. Each subcommand lives in `cmd/<name>.rs`;
//! this file only parses arguments, dispatches, and maps errors to exit codes.

use clap::{Parser, Subcommand};

mod cmd;

const AFTER_HELP: &str = "\
Examples:
  cellctl world --config config/cell.toml --time-scale 10 &    # the simulated hardware (not part of a real cell)
  cellctl run --config config/cell.toml --state /tmp/cell      # the cell: one job per object image
  cellctl status --state /tmp/cell --json                      # where it is
  cellctl report --state /tmp/cell                             # one HTML page per job
  cellctl journal /tmp/cell export --mcap run.mcap             # the run for Foxglove
  cellctl compare                                              # the report's policy against ours
  cellctl plan config/examples/problem-3d.json                 # one adjustment procedure
  cellctl soak --crashes 20 --seed 7                           # SIGKILLs mid-reconfiguration, then the checks

Units: mm and degrees. Digit 0 is the thumb; fingers 1..n-1 counter-clockwise.
`cellctl COMMAND --help` says what each command does, with an example.";

/// The self-adjusting hand cell: plan, grasp, see, run and inspect.
///
/// Units: millimetres and degrees everywhere. Digit 0 is the thumb; fingers 1..n-1
/// sit counter-clockwise from it.
#[derive(Parser)]
#[command(name = "cellctl", version, about, long_about = None, after_help = AFTER_HELP)]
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
    /// Serve the simulated cell (the fake hand on a pseudo-terminal) until SIGINT/SIGTERM,
    /// or query it (`cellctl world truth`).
    World(cmd::world::Args),
    /// Find a grasp for an object outline and the fastest hand configuration for it (report §III).
    Grasp(cmd::grasp::Args),
    /// Extract the object outline (table mm) and its C-space outline from an IMAGE (report §V-A).
    Polygon(cmd::polygon::Args),
    /// Calibrate the camera to the table from chessboard images.
    Calibrate(cmd::calibrate::Args),
    /// Plan the arm's motions against the cell's faces for a PROBLEM.json (issue 6).
    Arm(cmd::arm::Args),
    /// Derive the planner's [time_model] from the arm's motion model and write it.
    CalibrateTime(cmd::calibrate_time::Args),
    /// Run the cell: spawn the actors, home the hand, work through one job per object image.
    Run(cmd::run::Args),
    /// The cell's state from its journal (`--json`: the documented object).
    Status(cmd::status::Args),
    /// Ask the running cell to stop after the instruction under way.
    Stop(cmd::status::StopArgs),
    /// E-stop: halt every motion at once (journaled); nothing moves until `resume`.
    #[command(after_help = "Example:\n  cellctl estop --state /tmp/cell")]
    Estop(cmd::status::EstopArgs),
    /// Resume after an e-stop (journaled); what was under way is reconciled first.
    #[command(after_help = "Example:\n  cellctl resume --state /tmp/cell")]
    Resume(cmd::status::EstopArgs),
    /// The report's grasp-and-planning policy against ours over a queue of objects: presses and modelled time.
    Compare(cmd::compare::Args),
    /// Check the cell graph (actors, services, connections) and show every actor's ports.
    Cell(cmd::cell::Args),
    /// Write one self-contained HTML report page per job of a journal.
    Report(cmd::report::Args),
    /// Kill the running cell (or one actor) at seeded instants and check it recovers.
    Soak(cmd::soak::Args),
}

/// `cellctl … | head` closes stdout early; Rust ignores SIGPIPE, so the next `println!`
/// panics with "Broken pipe". Exit as a Unix filter killed by SIGPIPE does (status 141),
/// without a panic message.
fn exit_quietly_on_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let msg = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info)
    }));
}

fn main() -> std::process::ExitCode {
    exit_quietly_on_broken_pipe();
    let cli = Cli::parse();
    let result: anyhow::Result<()> = match cli.command {
        Command::Plan(args) => cmd::plan::run(args),
        Command::Journal(args) => cmd::journal::run(args),
        Command::World(args) => cmd::world::run(args),
        Command::Grasp(args) => cmd::grasp::run(args),
        Command::Polygon(args) => cmd::polygon::run(args),
        Command::Calibrate(args) => cmd::calibrate::run(args),
        Command::Arm(args) => cmd::arm::run(args),
        Command::CalibrateTime(args) => cmd::calibrate_time::run(args),
        Command::Run(args) => cmd::run::run(args),
        Command::Status(args) => cmd::status::run(args),
        Command::Stop(args) => cmd::status::stop(args),
        Command::Estop(args) => cmd::status::estop(args),
        Command::Resume(args) => cmd::status::resume(args),
        Command::Compare(args) => cmd::compare::run(args),
        Command::Cell(args) => cmd::cell::run(args),
        Command::Report(args) => cmd::report::run(args),
        Command::Soak(args) => cmd::soak::run(args),
    };
    cell_bus::actor::exit_code("cellctl", result)
}
