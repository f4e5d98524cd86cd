//! `arm`: the arm actor's process, a thin shell over the library: talk to an arm
//! controller (a bridge to the real one, or the simulated arm of `cellctl world`) with
//! the line protocol of `PROTOCOL.md`.

use anyhow::Result;
use arm::driver::{ArmDriver, TcpDriver};
use arm::motion::Speed;
use clap::{Parser, Subcommand};
use shared::{CellConfig, PoseMm};
use std::path::PathBuf;

/// The arm actor. Poses are table-frame millimetres and degrees (the driver converts
/// to the controller's base frame with [cell_geometry].base).
#[derive(Parser)]
#[command(name = "arm", version, about)]
struct Cli {
    /// Controller address (host:port).
    #[arg(long, default_value = "127.0.0.1:7301")]
    controller: String,
    /// Cell configuration.
    #[arg(long, default_value = "config/cell.toml")]
    config: PathBuf,
    /// Where the driver persists its sequence number.
    #[arg(long, default_value = "/tmp/handcell/arm.seq")]
    seq_file: PathBuf,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the arm's pose.
    Pose,
    /// Stop the arm where it is.
    Stop,
    /// Move the hand centre to a pose in a straight line.
    Move {
        /// x, mm.
        #[arg(allow_hyphen_values = true)]
        x_mm: f64,
        /// y, mm.
        #[arg(allow_hyphen_values = true)]
        y_mm: f64,
        /// Height of the knobs' plane, mm.
        z_mm: f64,
        /// Thumb direction, degrees.
        #[arg(allow_hyphen_values = true)]
        yaw_deg: f64,
        /// travel, press or rotate.
        #[arg(long, default_value = "travel")]
        speed: String,
    },
}

fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("arm: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    let cfg = CellConfig::load(&cli.config)?;
    if let Some(dir) = cli.seq_file.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let mut d = TcpDriver::connect(&cli.controller, &cfg.cell_geometry, &cli.seq_file)?;
    let show = |p: PoseMm| {
        println!(
            "x {:.3} mm, y {:.3} mm, z {:.3} mm, yaw {:.3}°",
            p.x_mm, p.y_mm, p.z_mm, p.yaw_deg
        )
    };
    match cli.command {
        Command::Pose => show(d.pose()?),
        Command::Stop => show(d.stop()?),
        Command::Move {
            x_mm,
            y_mm,
            z_mm,
            yaw_deg,
            speed,
        } => {
            let speed: Speed = serde_json::from_value(serde_json::Value::String(speed.clone()))
                .map_err(|_| anyhow::anyhow!("--speed {speed:?}: one of travel, press, rotate"))?;
            let to = PoseMm {
                x_mm,
                y_mm,
                z_mm,
                yaw_deg,
            };
            arm::workspace::check_pose(&cfg.arm, &cfg.cell_geometry, &to)?;
            let r = d.move_to(&to, speed)?;
            show(r.pose);
            println!("{:.3} s{}", r.duration_s, if r.stopped { ", stopped" } else { "" });
        }
    }
    Ok(())
}
