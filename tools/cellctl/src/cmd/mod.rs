//! One module per subcommand: each exposes an `Args` struct (clap) and `run(args)`.

use anyhow::{Context, Result};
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

/// Clap's parser of a timeout in seconds: a positive number, at most
/// [`shared::cell_graph::MAX_TIMEOUT_S`] (a day), the config's bound for its own timeouts
/// ([`shared::cell_graph::is_positive_timeout_s`]: not 0, negative, NaN or infinite), refused before anything starts with the value named (a
/// negative timeout once reached `Duration::from_secs_f64` and panicked, after the journal was
/// opened). With `allow_hyphen_values`, so that `-1` reaches it.
pub fn positive_seconds(s: &str) -> Result<f64, String> {
    let t: f64 = s
        .trim()
        .parse()
        .map_err(|e| format!("{s:?}: {e} (expected a number of seconds)"))?;
    if shared::cell_graph::is_positive_timeout_s(t) {
        Ok(t)
    } else {
        Err(format!("{s}: must be {}", shared::cell_graph::positive_timeout_rule()))
    }
}

/// The cell configuration as shipped, used when no `--config` is given.
pub const EMBEDDED_CELL_CONFIG: &str = include_str!("../../../../config/cell.toml");

/// The hand of the file `path` in the cell configured by `cfg`: parsed, validated, and checked
/// against what `cfg` repeats of it ([`CellConfig::check_hand_file`]); an error is put in
/// `context` (which names the file).
pub fn load_cell_hand(cfg: &CellConfig, path: &Path, context: impl Fn() -> String) -> Result<shared::HandSpec> {
    let file = shared::HandFile::load(path).with_context(&context)?;
    let spec = file.to_spec().with_context(&context)?;
    cfg.check_hand_file(&file)
        .map_err(anyhow::Error::msg)
        .with_context(&context)?;
    Ok(spec)
}

/// The camera calibration `[camera] calibration` names, loaded and checked as the polygon actor
/// loads it for a frame with no calibration of its own beside it (resolved against the config's
/// folder, as every path of the config is). A missing or invalid one is named with its key
/// before anything starts, not on the first photo.
pub fn check_calibration(cfg: &CellConfig) -> Result<()> {
    let file = &cfg.camera.calibration;
    ::polygon::CameraFile::load(file)
        .with_context(|| format!("[camera] calibration = {file:?} (resolved against the config's folder)"))?;
    Ok(())
}

/// The arm's fixed poses of the config (photo pose, drop-off) inside its workspace
/// ([`::arm::workspace::check_fixed_poses`]): a drop-off out of reach is named before anything
/// starts, not after a job has reconfigured the hand.
pub fn check_arm_poses(cfg: &CellConfig) -> Result<()> {
    ::arm::workspace::check_fixed_poses(&cfg.arm, &cfg.cell_geometry).map_err(anyhow::Error::msg)
}

/// Load `--config`, or the embedded defaults.
pub fn load_cell_config(path: Option<&Path>) -> Result<CellConfig> {
    Ok(match path {
        Some(p) => CellConfig::load(p)?,
        // the repository's config/cell.toml, its paths read as from the working directory's
        // config/ (the repository's root, as the README's commands run)
        None => CellConfig::from_toml_in(EMBEDDED_CELL_CONFIG, "embedded config/cell.toml", Path::new("config"))?,
    })
}

#[cfg(test)]
mod tests {
    use super::positive_seconds;

    #[test]
    fn a_timeout_is_a_positive_number_of_seconds_up_to_a_day() {
        assert_eq!(positive_seconds("60"), Ok(60.0));
        assert_eq!(positive_seconds(" 0.25 "), Ok(0.25));
        assert_eq!(positive_seconds("86400"), Ok(86400.0));
        for bad in ["0", "-1", "-0.5", "nan", "inf", "86400.5", "1e300"] {
            let e = positive_seconds(bad).unwrap_err();
            assert!(
                e.contains(bad) && e.contains("positive number of seconds, at most 86400"),
                "{bad}: {e}"
            );
        }
        assert!(positive_seconds("soon").unwrap_err().contains("\"soon\""));
    }
}
