//! The cell configuration, `config/cell.toml`: one typed table per concern.
//!
//! Every table is optional in the file and falls back to its documented default, but
//! an unknown table or key is an error that names it, so a typo never passes silently.

use crate::TimeModel;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The whole cell configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct CellConfig {
    /// The planner's time model (`[time_model]`).
    pub time_model: TimeModel,
    /// The planner's own settings (`[planner]`).
    pub planner: PlannerSection,
    /// The camera source (`[camera]`).
    pub camera: CameraSection,
    /// The polygonization of the object image (`[polygon]`).
    pub polygon: PolygonSection,
}

/// Which kind of frame source `[camera]` opens.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CameraKind {
    /// A V4L2 device (`device` = index such as `"0"` or a path such as `"/dev/video0"`).
    Device,
    /// One image file (`path`), delivered once.
    #[default]
    Image,
    /// A directory of images (`path`), delivered in file-name order, optionally looping.
    Directory,
    /// A video file (`path`), optionally looping.
    Video,
}

/// `[camera]`: where frames come from, and the camera-to-table calibration file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSection {
    /// The kind of source: `device`, `image`, `directory` or `video`.
    pub source: CameraKind,
    /// V4L2 device for `source = "device"`: an index (`"0"`) or a path (`"/dev/video0"`).
    pub device: String,
    /// Image file, directory or video file for the other kinds (relative to the working directory).
    pub path: String,
    /// Requested frame width of a device, pixels.
    pub width: u32,
    /// Requested frame height of a device, pixels.
    pub height: u32,
    /// `directory` and `video`: start again from the first frame after the last.
    pub loop_frames: bool,
    /// The calibration file (pixels -> table mm homography), written by `cellctl calibrate`.
    pub calibration: String,
}

impl Default for CameraSection {
    fn default() -> Self {
        Self {
            source: CameraKind::Image,
            device: "0".to_string(),
            path: "config/objects/011_banana.png".to_string(),
            width: 640,
            height: 480,
            loop_frames: false,
            calibration: "config/objects/011_banana.camera.toml".to_string(),
        }
    }
}

/// `[polygon]`: how the object image becomes an outline on the table (report §V-A).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PolygonSection {
    /// Douglas–Peucker tolerance, millimetres on the table.
    pub tolerance_mm: f64,
    /// Blobs smaller than this (table mm²) are specks and never the object.
    pub min_blob_mm2: f64,
    /// Centre `[x, y]` of the pick-up zone, table mm.
    pub pickup_centre_mm: [f64; 2],
    /// Radius of the pick-up zone, mm. Of several candidate blobs, the largest whose
    /// centroid lies in the zone is the object (the nearest one if none lies in it).
    pub pickup_radius_mm: f64,
    /// Darkest brightness ratio to the table that is still taken for a shadow
    /// (a neutral pixel darker than `shadow_floor` x table is object).
    pub shadow_floor: f64,
}

impl Default for PolygonSection {
    fn default() -> Self {
        Self {
            tolerance_mm: 0.5,
            min_blob_mm2: 150.0,
            pickup_centre_mm: [0.0, 0.0],
            pickup_radius_mm: 250.0,
            shadow_floor: 0.45,
        }
    }
}

impl PolygonSection {
    /// Check every value; the error names the key.
    pub fn validate(&self) -> Result<(), String> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("polygon.{name} = {v}: must be a positive number"))
            }
        };
        positive("tolerance_mm", self.tolerance_mm)?;
        positive("min_blob_mm2", self.min_blob_mm2)?;
        positive("pickup_radius_mm", self.pickup_radius_mm)?;
        if !(self.shadow_floor.is_finite() && self.shadow_floor > 0.0 && self.shadow_floor < 1.0) {
            return Err(format!(
                "polygon.shadow_floor = {}: must lie in (0, 1)",
                self.shadow_floor
            ));
        }
        if !self.pickup_centre_mm.iter().all(|v| v.is_finite()) {
            return Err(format!(
                "polygon.pickup_centre_mm = {:?}: must be finite",
                self.pickup_centre_mm
            ));
        }
        Ok(())
    }
}

/// `[planner]`: settings of the adjustment planner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerSection {
    /// Time budget of the `exact` and `time` methods, milliseconds. When it runs out
    /// they return the best valid plan found, marked `proven_minimal: false`.
    pub exact_budget_ms: u64,
}

impl Default for PlannerSection {
    fn default() -> Self {
        Self { exact_budget_ms: 200 }
    }
}

/// A cell configuration that cannot be read or is not valid.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct CellConfigError {
    /// The file.
    pub path: String,
    /// What is wrong (names the table and key).
    pub message: String,
}

impl CellConfig {
    /// Parse and validate a cell configuration from TOML text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, CellConfigError> {
        let err = |message: String| CellConfigError {
            path: origin.to_string(),
            message,
        };
        let cfg: CellConfig = toml::from_str(text).map_err(|e| err(e.to_string()))?;
        cfg.time_model.validate().map_err(|e| err(e.to_string()))?;
        cfg.polygon.validate().map_err(err)?;
        if cfg.camera.width == 0 || cfg.camera.height == 0 {
            return Err(err(format!(
                "camera.width x camera.height = {}x{}: must be positive",
                cfg.camera.width, cfg.camera.height
            )));
        }
        Ok(cfg)
    }

    /// Read and validate `path`.
    pub fn load(path: &Path) -> Result<Self, CellConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| CellConfigError {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_toml(&text, &path.display().to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_config_parses() {
        let text = include_str!("../../config/cell.toml");
        let cfg = CellConfig::from_toml(text, "config/cell.toml").unwrap();
        assert!(cfg.planner.exact_budget_ms > 0);
        assert_eq!(cfg.camera.source, CameraKind::Image);
        assert!(cfg.polygon.tolerance_mm > 0.0);
    }

    #[test]
    fn camera_and_polygon_tables_name_bad_keys() {
        let e = CellConfig::from_toml("[camera]\nsource = \"webcam\"\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("webcam"), "{e}");
        let e = CellConfig::from_toml("[polygon]\ntolerance_mm = -1.0\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("polygon.tolerance_mm"), "{e}");
        let cfg = CellConfig::from_toml("[camera]\nsource = \"device\"\ndevice = \"/dev/video2\"\n", "x.toml").unwrap();
        assert_eq!(cfg.camera.source, CameraKind::Device);
        assert_eq!(cfg.camera.device, "/dev/video2");
    }

    #[test]
    fn typos_and_bad_values_are_named() {
        let e = CellConfig::from_toml("[time_model]\npres_s = 1.0\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("pres_s"), "{e}");
        let e = CellConfig::from_toml("[time_modl]\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("time_modl"), "{e}");
        let e = CellConfig::from_toml(
            "[time_model]\npress_s = 1.0\nrelease_s = 1.0\nswitch_s = 1.0\nmotor_mm_s = -2.0\nrotate_deg_s = 1.0\n",
            "x.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("motor_mm_s = -2"), "{e}");
    }
}
