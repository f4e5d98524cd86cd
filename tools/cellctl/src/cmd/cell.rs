//! `cellctl cell [--config CELL.toml] [--json]`: check the cell graph (`[cell]`) as the
//! supervisor does before spawning anything (with `--config`, also the hand files and the
//! camera calibration it names), and print every actor with the full names
//! of the services it subscribes to and publishes on, its arguments, and the hand's
//! serial port: with `--config`, after the deployment overrides of the environment
//! (`HANDCELL_HAND_PORT`, `HANDCELL_ARM_CONTROLLER`), i.e. what a cell started the same
//! way would use.

use anyhow::{Context, Result};
use shared::CellConfig;
use shared::cell_graph::{CellGraph, Port, SEQUENCER};
use std::path::{Path, PathBuf};

/// Check and show the cell graph.
#[derive(clap::Args)]
#[command(after_help = "Examples:\n  cellctl cell\n  cellctl cell --config /etc/handcell/cell.toml --json")]
pub struct Args {
    /// Cell configuration; the embedded config/cell.toml when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
    /// One JSON object: {"cell", "hand_port", "actors": [{"name", "kind", "program", "args", "inputs", "outputs"}]}.
    #[arg(long)]
    json: bool,
}

/// The files a cell started on `path` reads before anything moves: the hand files, loaded and
/// validated as the cell does (`[cell] hand` for the actors, `[hand] hand_file` for the hand
/// driver; relative to the config's folder), and against what the config repeats of them
/// ([`CellConfig::check_hand_file`]); the camera calibration ([`super::check_calibration`]); and
/// the arm's fixed poses ([`super::check_arm_poses`]).
/// A missing or invalid one is named with its key.
fn check_files(path: &Path, cfg: &CellConfig) -> Result<()> {
    for (key, file) in [
        ("[cell] hand", &cfg.cell.hand),
        ("[hand] hand_file", &cfg.hand.hand_file),
    ] {
        super::load_cell_hand(cfg, file, || format!("{}: {key} = {file:?}", path.display()))?;
    }
    super::check_calibration(cfg).with_context(|| path.display().to_string())?;
    super::check_arm_poses(cfg).with_context(|| path.display().to_string())
}

fn ports(ps: Vec<Port>) -> Vec<serde_json::Value> {
    ps.into_iter()
        .map(|p| serde_json::json!({"service": p.service, "type": p.ty.name()}))
        .collect()
}

/// Run the subcommand (loading the config checks the graph; an error names the problem).
pub fn run(args: Args) -> Result<()> {
    let cfg = super::load_cell_config(args.config.as_deref())?;
    if let Some(path) = &args.config {
        check_files(path, &cfg)?;
    }
    let g: &CellGraph = &cfg.cell;
    let mut actors: Vec<serde_json::Value> = g
        .actors
        .iter()
        .map(|a| {
            serde_json::json!({
                "name": a.name, "kind": a.kind, "program": a.program, "args": a.args,
                "inputs": ports(g.inputs_of(&a.name)), "outputs": ports(g.outputs_of(&a.name)),
            })
        })
        .collect();
    actors.push(serde_json::json!({
        "name": SEQUENCER, "kind": "sequencer", "program": null, "args": [],
        "inputs": ports(g.inputs_of(SEQUENCER)), "outputs": ports(g.outputs_of(SEQUENCER)),
    }));
    if args.json {
        println!(
            "{}",
            serde_json::json!({"cell": g.name, "hand_port": cfg.hand.port, "actors": actors})
        );
        return Ok(());
    }
    println!(
        "cell {:?}: graph checks ({} actors, {} services, {} connections)",
        g.name,
        g.actors.len(),
        g.services.len(),
        g.connections.len()
    );
    println!("hand serial port {}", cfg.hand.port);
    for a in &actors {
        let s = |k: &str| a[k].as_str().unwrap_or("(built in)").to_string();
        let extra: Vec<&str> = a["args"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|x| x.as_str())
            .collect();
        println!(
            "{} ({}), program {}{}",
            s("name"),
            s("kind"),
            s("program"),
            if extra.is_empty() {
                String::new()
            } else {
                format!(" {}", extra.join(" "))
            }
        );
        for (dir, key) in [("  <-", "inputs"), ("  ->", "outputs")] {
            for p in a[key].as_array().into_iter().flatten() {
                println!(
                    "{dir} {} [{}]",
                    p["service"].as_str().unwrap_or(""),
                    p["type"].as_str().unwrap_or("")
                );
            }
        }
    }
    Ok(())
}
