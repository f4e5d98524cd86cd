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
    /// Parse `args` (without the program name).
    pub fn parse(args: impl IntoIterator<Item = String>) -> Result<Self> {
        let mut out = Self {
            config: PathBuf::from("config/cell.toml"),
            frames: None,
        };
        let mut args = args.into_iter();
        while let Some(a) = args.next() {
            if a == "--frames" {
                out.frames = Some(args.next().context("--frames needs a number")?.parse()?);
            } else {
                out.config = PathBuf::from(a);
            }
        }
        Ok(out)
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
        let a = FrameArgs::parse(["c.toml".to_string(), "--frames".into(), "3".into()]).unwrap();
        assert_eq!((a.config, a.frames), (PathBuf::from("c.toml"), Some(3)));
        let a = FrameArgs::parse(Vec::new()).unwrap();
        let mut cam = CameraSection::default();
        assert_eq!(a.limit(&cam), u64::MAX);
        cam.source = CameraKind::Device;
        assert_eq!(a.limit(&cam), 10);
        assert!(FrameArgs::parse(["--frames".to_string()]).is_err());
    }
}
