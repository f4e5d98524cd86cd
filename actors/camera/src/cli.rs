//! The command line the camera and polygon debugging tools share: `[CELL.toml] [--frames N]`.

use anyhow::{Context, Result};
use shared::{CameraKind, CameraSection};
use std::path::PathBuf;

/// `[CELL.toml] [--frames N]`: the cell config (default `config/cell.toml`) and how many
/// frames to take.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameArgs {
    /// The cell configuration file.
    pub config: PathBuf,
    /// Frames requested with `--frames`.
    pub frames: Option<u64>,
}

impl FrameArgs {
    /// Parse `args` (without the program name) for the tool `program`, which does `about`
    /// (printed by `--help`: `Ok(None)`). A second file, an unknown option or a `--frames`
    /// that is not a positive count is an error naming it, with the usage.
    pub fn parse(program: &str, about: &str, args: impl IntoIterator<Item = String>) -> Result<Option<Self>> {
        let usage = format!("usage: {program} [CELL.toml] [--frames N]");
        let (mut config, mut frames) = (None::<PathBuf>, None);
        let mut args = args.into_iter();
        while let Some(a) = args.next() {
            match a.as_str() {
                "--frames" => {
                    let n = args
                        .next()
                        .with_context(|| format!("--frames needs a number ({usage})"))?;
                    let count: u64 = n
                        .parse()
                        .with_context(|| format!("--frames {n:?}: not a count of frames ({usage})"))?;
                    anyhow::ensure!(count > 0, "--frames 0: at least one frame ({usage})");
                    frames = Some(count);
                }
                "--help" | "-h" => {
                    println!(
                        "{program}: {about}\n{usage}\n  CELL.toml   the cell config whose [camera] source is read (default config/cell.toml)\n  --frames N  frames to take (default: every frame of a finite source, 10 of a device)"
                    );
                    return Ok(None);
                }
                o if o.starts_with('-') => anyhow::bail!("unknown option {o:?} ({usage})"),
                _ if config.is_some() => anyhow::bail!("a second config file {a:?} ({usage})"),
                _ => config = Some(PathBuf::from(a)),
            }
        }
        Ok(Some(Self {
            config: config.unwrap_or_else(|| PathBuf::from("config/cell.toml")),
            frames,
        }))
    }

    /// Frames to take from `camera`: `--frames`, else every frame of a finite source and
    /// 10 of a device (which never ends).
    pub fn limit(&self, camera: &CameraSection) -> u64 {
        self.frames.unwrap_or(if camera.source == CameraKind::Device {
            10
        } else {
            u64::MAX
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arguments_and_limits() {
        let parse = |args: &[&str]| FrameArgs::parse("camera", "prints each frame", args.iter().map(|a| a.to_string()));
        let a = parse(&["c.toml", "--frames", "3"]).unwrap().unwrap();
        assert_eq!((a.config, a.frames), (PathBuf::from("c.toml"), Some(3)));
        let a = parse(&[]).unwrap().unwrap();
        let mut cam = CameraSection::default();
        assert_eq!(a.limit(&cam), u64::MAX);
        cam.source = CameraKind::Device;
        assert_eq!(a.limit(&cam), 10);
        assert!(parse(&["--help"]).unwrap().is_none(), "help is printed, nothing run");
        for (args, says) in [
            (&["--frames"][..], "--frames needs a number"),
            (&["--frames", "many"], "--frames \"many\": not a count"),
            (&["--frames", "-1"], "--frames \"-1\": not a count"),
            (&["--frames", "0"], "--frames 0: at least one frame"),
            (&["--verbose"], "unknown option \"--verbose\""),
            (&["a.toml", "b.toml"], "a second config file \"b.toml\""),
        ] {
            let e = format!("{:#}", parse(args).unwrap_err());
            assert!(
                e.contains(says) && e.contains("usage: camera [CELL.toml]"),
                "{args:?}: {e}"
            );
        }
    }
}
