//! One module per subcommand: each exposes an `Args` struct (clap) and `run(args)`.

use anyhow::Result;
use shared::CellConfig;
use std::path::Path;

pub mod arm;
pub mod calibrate;
pub mod calibrate_time;
pub mod cell;
pub mod compare;
pub mod grasp;
pub mod journal;
pub mod plan;
pub mod polygon;
pub mod report;
pub mod run;
pub mod soak;
pub mod status;
pub mod world;

/// The cell configuration as shipped, used when no `--config` is given.
pub const EMBEDDED_CELL_CONFIG: &str = include_str!("../../../../config/cell.toml");

/// Load `--config`, or the embedded defaults.
pub fn load_cell_config(path: Option<&Path>) -> Result<CellConfig> {
    Ok(match path {
        Some(p) => CellConfig::load(p)?,
        None => CellConfig::from_toml(EMBEDDED_CELL_CONFIG, "embedded config/cell.toml")?,
    })
}
