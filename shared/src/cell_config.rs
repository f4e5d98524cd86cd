//! The cell configuration, `config/cell.toml`: one typed table per concern.
//!
//! Every table is optional in the file and falls back to its documented default, but
//! an unknown table or key is an error that names it, so a typo never passes silently.

use crate::cell_graph::CellGraph;
use crate::{ArmSection, CellGeometry, TimeModel};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The whole cell configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct CellConfig {
    /// The planner's time model (`[time_model]`).
    pub time_model: TimeModel,
    /// The planner's own settings (`[planner]`).
    pub planner: PlannerSection,
    /// The cell graph: actors, services, connections (`[cell]`), checked on load.
    pub cell: CellGraph,
    /// The hand's serial line and driver (`[hand]`).
    pub hand: HandSection,
    /// The simulated cell (`[world]`), used by `cellctl world` only.
    pub world: WorldSection,
    /// The grasp search (`[grasp]`, report §III).
    pub grasp: GraspSection,
    /// The camera source (`[camera]`).
    pub camera: CameraSection,
    /// The polygonization of the object image (`[polygon]`).
    pub polygon: PolygonSection,
    /// Frames, table, faces, pick-up zone, drop-off (`[cell_geometry]`).
    pub cell_geometry: CellGeometry,
    /// The arm's workspace, motion limits and the hand's geometry (`[arm]`).
    pub arm: ArmSection,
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
    /// Image file, directory or video file for the other kinds (relative to the config's folder).
    pub path: PathBuf,
    /// Requested frame width of a device, pixels.
    pub width: u32,
    /// Requested frame height of a device, pixels.
    pub height: u32,
    /// `directory` and `video`: start again from the first frame after the last.
    pub loop_frames: bool,
    /// The calibration file (pixels -> table mm homography), written by `cellctl calibrate`
    /// (relative to the config's folder).
    pub calibration: PathBuf,
}

impl Default for CameraSection {
    fn default() -> Self {
        Self {
            source: CameraKind::Image,
            device: "0".to_string(),
            path: "objects/011_banana.png".into(),
            width: 640,
            height: 480,
            loop_frames: false,
            calibration: "objects/011_banana.camera.toml".into(),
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

/// `[hand]`: the hand's serial line, its firmware constants and the driver's checks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HandSection {
    /// Serial device of the Arduino (the simulated world links its pseudo-terminal here).
    pub port: String,
    /// Baud rate of the line (8N1: 10 bits on the wire per byte).
    pub baud: u32,
    /// How long the driver waits for a reply before sending the line again, ms.
    pub reply_timeout_ms: u64,
    /// How many times a command is sent again (same sequence number) before the driver
    /// reconnects.
    pub retries: u32,
    /// How long the driver keeps trying to reopen the port after an unplug, ms.
    pub reconnect_timeout_ms: u64,
    /// Keep-alive period while a turn runs, ms (must be well under `watchdog_ms`).
    pub keepalive_ms: u64,
    /// The firmware's watchdog: a turn stops when the host is silent this long, ms.
    pub watchdog_ms: u64,
    /// Motor steps per millimetre of fingertip travel.
    pub steps_per_mm: f64,
    /// Thumb encoder counts per millimetre of thumb travel (its resolution is the inverse).
    pub encoder_counts_per_mm: f64,
    /// Largest difference between commanded and measured travel that is not a slip, mm.
    pub slip_tolerance_mm: f64,
    /// During the grasp's closing turn, a shortfall up to this much is contact, not slip, mm.
    pub grip_travel_mm: f64,
    /// The hand description (digits, limits, gamma), relative to the cell config's folder.
    pub hand_file: PathBuf,
    /// Where the driver persists its sequence number and boot id until the journal does
    /// (relative to the config's folder).
    pub memory_file: PathBuf,
}

impl Default for HandSection {
    fn default() -> Self {
        Self {
            port: "/tmp/handcell/ttyHAND".into(),
            baud: 115_200,
            reply_timeout_ms: 150,
            retries: 6,
            reconnect_timeout_ms: 10_000,
            keepalive_ms: 100,
            watchdog_ms: 600,
            steps_per_mm: 100.0,
            encoder_counts_per_mm: 50.0,
            slip_tolerance_mm: 0.3,
            grip_travel_mm: 20.0,
            hand_file: "hand.toml".into(),
            memory_file: "/tmp/handcell/hand-memory.json".into(),
        }
    }
}

/// `[world]`: the simulated cell served by `cellctl world`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldSection {
    /// Unix socket of the world's control channel (ground truth for tests, operations;
    /// relative to the config's folder).
    pub control_socket: PathBuf,
    /// Angle of every digit of the simulated hand at start, degrees (thumb first, 0).
    pub start_theta_deg: Vec<f64>,
    /// Extension of every digit of the simulated hand at start, mm.
    pub start_d_mm: Vec<f64>,
    /// Fault injection spec (`world::FaultSpec`, e.g. `garble=0.001,reset=0.005`);
    /// `--faults` overrides it. Empty: no faults.
    pub faults: String,
    /// Seed of the fault draws and boot ids; `--seed` overrides it.
    pub seed: u64,
    /// Loopback address the simulated arm serves the arm controller protocol on
    /// (what `arm --controller` connects to); `""`: no simulated arm.
    pub arm_controller: String,
    /// True fingertip-object friction coefficient of the simulated grasp.
    pub mu: f64,
    /// Grip force of each digit in contact, N (the report's 5 N).
    pub grip_force_n: f64,
    /// Mass of each object by its metadata `name`, g (the images' metadata has none).
    pub masses_g: std::collections::BTreeMap<String, f64>,
}

impl Default for WorldSection {
    fn default() -> Self {
        Self {
            control_socket: "/tmp/handcell/world.sock".into(),
            start_theta_deg: vec![0.0, 120.0, 240.0],
            start_d_mm: vec![80.0, 70.0, 90.0],
            faults: String::new(),
            seed: 1,
            arm_controller: "127.0.0.1:7301".into(),
            mu: 0.5,
            grip_force_n: 5.0,
            // the YCB object set's published masses (Calli et al. 2015)
            masses_g: [
                ("sugar_box", 514.0),
                ("mustard_bottle", 603.0),
                ("tuna_fish_can", 171.0),
                ("banana", 66.0),
                ("strawberry", 18.0),
                ("apple", 68.0),
                ("bleach_cleanser", 1131.0),
                ("windex_bottle", 1022.0),
                ("plate", 279.0),
                ("spatula", 51.5),
                ("power_drill", 895.0),
                ("large_clamp", 125.0),
                ("extra_large_clamp", 202.0),
                ("rubiks_cube", 252.0),
            ]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect(),
        }
    }
}

impl WorldSection {
    /// Check every value; the error names the key.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.mu.is_finite() && self.mu >= 0.0) {
            return Err(format!("world.mu = {}: must be a finite number >= 0", self.mu));
        }
        if !(self.grip_force_n.is_finite() && self.grip_force_n > 0.0) {
            return Err(format!(
                "world.grip_force_n = {}: must be a positive number",
                self.grip_force_n
            ));
        }
        if let Some((k, v)) = self.masses_g.iter().find(|(_, v)| !(v.is_finite() && **v > 0.0)) {
            return Err(format!("world.masses_g.{k} = {v}: must be a positive number"));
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

/// `[grasp]`: settings of the grasp search and hand-centre selection (report §III).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GraspSection {
    /// Coulomb friction coefficient between fingertip and object (OBJECT.json may override).
    pub mu: f64,
    /// Pre-grasp clearance c, mm: every fingertip this much farther out than at contact.
    pub pregrasp_clearance_mm: f64,
    /// Spacing of the contact samples along the C-space outline, mm.
    pub spacing_mm: f64,
    /// Monte-Carlo placements per search.
    pub grasps: usize,
    /// Quality measure: `epsilon`, `epsilon-inf`, `ellipsoid-volume` or `ellipsoid-min-sv`.
    pub measure: String,
    /// Relative quality band: grasps with `q >= (1 - tol) q_best` compete on time.
    pub quality_tolerance: f64,
    /// Best grasps examined for centres at most.
    pub scan_grasps: usize,
    /// Centres tried per (grasp, fingertip set, thumb assignment).
    pub centres_per_grasp: usize,
    /// Candidates planned at most.
    pub max_candidates: usize,
    /// Tolerance of the polygonal centre region A, mm.
    pub region_tol_mm: f64,
    /// Seed of the Monte-Carlo search.
    pub seed: u64,
    /// Robust quality (the mean over perturbed contacts and mu); off when absent.
    pub robust: Option<RobustSection>,
    /// Fingertip sets to try (empty: the hand's own limits).
    pub fingertip_sets: Vec<FingertipSetSection>,
}

impl Default for GraspSection {
    fn default() -> Self {
        Self {
            mu: 0.5,
            pregrasp_clearance_mm: 5.0,
            spacing_mm: 1.0,
            grasps: 10_000,
            measure: "epsilon".into(),
            quality_tolerance: 0.1,
            scan_grasps: 1000,
            centres_per_grasp: 2,
            max_candidates: 256,
            region_tol_mm: 0.05,
            seed: 1,
            robust: None,
            fingertip_sets: Vec::new(),
        }
    }
}

/// `[grasp.robust]`: noise of the robust quality.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobustSection {
    /// Perturbed copies per grasp.
    pub samples: usize,
    /// Standard deviation of each contact's slide along the outline, mm.
    pub position_sigma_mm: f64,
    /// Standard deviation of mu.
    pub mu_sigma: f64,
}

/// One `[[grasp.fingertip_sets]]` entry: a fingertip type and the limits it gives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FingertipSetSection {
    /// Name printed with the chosen grasp.
    pub name: String,
    /// Thumb extension limits `[lo, hi]` with these fingertips, mm.
    pub thumb_mm: [f64; 2],
    /// Finger extension limits `[lo, hi]`, mm.
    pub finger_mm: [f64; 2],
}

impl GraspSection {
    /// Check every value; the error names `grasp.<key>` and the value.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("grasp.{name} = {v}: must be a positive number"))
            }
        };
        if !(self.mu.is_finite() && self.mu >= 0.0) {
            return Err(format!("grasp.mu = {}: must be a finite number >= 0", self.mu));
        }
        if !(self.pregrasp_clearance_mm.is_finite() && self.pregrasp_clearance_mm >= 0.0) {
            return Err(format!(
                "grasp.pregrasp_clearance_mm = {}: must be a finite number >= 0",
                self.pregrasp_clearance_mm
            ));
        }
        pos("spacing_mm", self.spacing_mm)?;
        pos("region_tol_mm", self.region_tol_mm)?;
        if !(0.0..1.0).contains(&self.quality_tolerance) {
            return Err(format!(
                "grasp.quality_tolerance = {}: must be in [0, 1)",
                self.quality_tolerance
            ));
        }
        for (name, v) in [
            ("grasps", self.grasps),
            ("scan_grasps", self.scan_grasps),
            ("centres_per_grasp", self.centres_per_grasp),
            ("max_candidates", self.max_candidates),
        ] {
            if v == 0 {
                return Err(format!("grasp.{name} = 0: must be at least 1"));
            }
        }
        const MEASURES: [&str; 4] = ["epsilon", "epsilon-inf", "ellipsoid-volume", "ellipsoid-min-sv"];
        if !MEASURES.contains(&self.measure.as_str()) {
            return Err(format!(
                "grasp.measure = {:?}: expected one of {MEASURES:?}",
                self.measure
            ));
        }
        if let Some(r) = &self.robust {
            if r.samples == 0 {
                return Err("grasp.robust.samples = 0: must be at least 1".into());
            }
            if !(r.position_sigma_mm.is_finite()
                && r.position_sigma_mm >= 0.0
                && r.mu_sigma.is_finite()
                && r.mu_sigma >= 0.0)
            {
                return Err("grasp.robust: sigmas must be finite numbers >= 0".into());
            }
        }
        for (i, set) in self.fingertip_sets.iter().enumerate() {
            for (key, [lo, hi]) in [("thumb_mm", set.thumb_mm), ("finger_mm", set.finger_mm)] {
                if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && lo < hi) {
                    return Err(format!(
                        "grasp.fingertip_sets[{i}] ({}).{key} = [{lo}, {hi}]: limits must be finite with 0 <= lo < hi",
                        set.name
                    ));
                }
            }
        }
        Ok(())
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
    /// Its paths stay as written: a config read from a file is [`CellConfig::load`]ed, and
    /// text that stands for a file somewhere is [`CellConfig::from_toml_in`] its folder.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, CellConfigError> {
        let err = |message: String| CellConfigError {
            path: origin.to_string(),
            message,
        };
        let cfg: CellConfig = toml::from_str(text).map_err(|e| err(e.to_string()))?;
        cfg.time_model.validate().map_err(|e| err(e.to_string()))?;
        cfg.cell_geometry.validate().map_err(|e| err(e.to_string()))?;
        cfg.arm.validate().map_err(|e| err(e.to_string()))?;
        cfg.cell.check().map_err(|e| err(format!("[cell]: {e}")))?;
        cfg.validate_hand().map_err(err)?;
        cfg.grasp.validate().map_err(err)?;
        cfg.polygon.validate().map_err(err)?;
        cfg.world.validate().map_err(err)?;
        if cfg.camera.width == 0 || cfg.camera.height == 0 {
            return Err(err(format!(
                "camera.width x camera.height = {}x{}: must be positive",
                cfg.camera.width, cfg.camera.height
            )));
        }
        Ok(cfg)
    }

    fn validate_hand(&self) -> Result<(), String> {
        let h = &self.hand;
        for (key, v) in [
            ("steps_per_mm", h.steps_per_mm),
            ("encoder_counts_per_mm", h.encoder_counts_per_mm),
            ("slip_tolerance_mm", h.slip_tolerance_mm),
            ("grip_travel_mm", h.grip_travel_mm),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("[hand] {key} = {v}: must be a positive number"));
            }
        }
        if h.baud == 0 {
            return Err("[hand] baud = 0: must be positive".into());
        }
        if h.keepalive_ms == 0 || h.keepalive_ms * 2 >= h.watchdog_ms {
            return Err(format!(
                "[hand] keepalive_ms = {} must be positive and under half of watchdog_ms = {}",
                h.keepalive_ms, h.watchdog_ms
            ));
        }
        if h.port.is_empty() {
            return Err("[hand] port is empty".into());
        }
        let w = &self.world;
        if w.start_theta_deg.len() != w.start_d_mm.len() {
            return Err(format!(
                "[world] start_theta_deg has {} entries but start_d_mm has {}",
                w.start_theta_deg.len(),
                w.start_d_mm.len()
            ));
        }
        Ok(())
    }

    /// Check a hand file against what this configuration repeats of it: the arm's geometry
    /// (`[arm.hand] fingertip_radius_mm`, its collision and contact checks) must carry the
    /// hand file's fingertip radius (the grasp search's C-space offset), or the two would
    /// disagree about where the fingertips are.
    pub fn check_hand_file(&self, hand: &crate::HandFile) -> Result<(), String> {
        let arm = self.arm.hand.fingertip_radius_mm;
        match hand.fingertip_radius_mm {
            Some(r) if (r - arm).abs() > 1e-9 => Err(format!(
                "[arm.hand] fingertip_radius_mm = {arm} differs from the hand file's fingertip_radius_mm = {r}: the \
                 arm's collision checks and the grasp search would disagree about the fingertips; set both to the \
                 same radius"
            )),
            _ => Ok(()),
        }
    }

    /// [`CellConfig::from_toml`], with the config's file paths resolved against `folder`,
    /// as if the text were a file there (the embedded copy of `config/cell.toml`).
    pub fn from_toml_in(text: &str, origin: &str, folder: &Path) -> Result<Self, CellConfigError> {
        let mut cfg = Self::from_toml(text, origin)?;
        cfg.resolve_paths(folder).map_err(|message| CellConfigError {
            path: origin.to_string(),
            message,
        })?;
        Ok(cfg)
    }

    /// Resolve the config's relative file paths against `folder`, the folder of the file it
    /// was read from, once ([`CellConfig::load`], [`CellConfig::from_toml_in`]), so every
    /// reader of a loaded config holds usable paths and none resolves again: `[cell] hand`,
    /// `[hand] hand_file` and `memory_file`, `[camera] path` and `calibration`, and
    /// `[world] control_socket`. Absolute and empty paths are left as written, and so are the
    /// devices (`[hand] port`, `[camera] device`). The actors' `program` and `args` are not
    /// these keys: a `program` is looked up by the supervisor, `args` are passed as written.
    /// A loaded config is not to be written back to a file: its paths are resolved.
    fn resolve_paths(&mut self, folder: &Path) -> Result<(), String> {
        for p in [
            &mut self.cell.hand,
            &mut self.hand.hand_file,
            &mut self.hand.memory_file,
            &mut self.camera.path,
            &mut self.camera.calibration,
            &mut self.world.control_socket,
        ] {
            if !p.as_os_str().is_empty() && p.is_relative() {
                *p = folder.join(&*p);
            }
        }
        let socket = self.world.control_socket.as_os_str();
        if socket.len() > MAX_SOCKET_PATH {
            return Err(format!(
                "[world] control_socket = {socket:?} is {} bytes (resolved against the config's folder): a Unix \
                 socket's path holds at most {MAX_SOCKET_PATH}; give a shorter one",
                socket.len()
            ));
        }
        Ok(())
    }

    /// Read and validate `path`, resolve its file paths against its folder
    /// ([`CellConfig::from_toml_in`]), then apply the deployment overrides of the process
    /// environment ([`CellConfig::apply_overrides`]: `HANDCELL_HAND_PORT`,
    /// `HANDCELL_ARM_CONTROLLER`). The embedded defaults ([`CellConfig::from_toml`]) take
    /// none: only a cell's own config file is overridden.
    pub fn load(path: &Path) -> Result<Self, CellConfigError> {
        let err = |message: String| CellConfigError {
            path: path.display().to_string(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let mut cfg = Self::from_toml_in(
            &text,
            &path.display().to_string(),
            path.parent().unwrap_or(Path::new("")),
        )?;
        cfg.apply_overrides(|k| std::env::var(k).ok()).map_err(err)?;
        Ok(cfg)
    }

    /// Apply the deployment overrides that `var` (the environment, in [`CellConfig::load`])
    /// gives, so that one config file serves every cell and a unit's `EnvironmentFile`
    /// holds what differs per cell:
    ///
    /// * [`ENV_HAND_PORT`] replaces `[hand] port` (the Arduino's serial device);
    /// * [`ENV_ARM_CONTROLLER`] (`HOST:PORT`) replaces the `--controller` argument of every
    ///   `[[cell.actors]]` of kind `arm` (appended when its `args` have none): the arm
    ///   bridge the arm actor connects to. `[world] arm_controller` is the *simulated* arm's
    ///   address, never read by a real cell.
    ///
    /// Returns what was overridden (`"[hand] port = /dev/handcell (HANDCELL_HAND_PORT)"`);
    /// an empty or malformed value, or an arm override in a cell without an arm actor, is an
    /// error naming the variable, and nothing is changed.
    pub fn apply_overrides(&mut self, var: impl Fn(&str) -> Option<String>) -> Result<Vec<String>, String> {
        let mut next = self.clone();
        let mut applied = Vec::new();
        if let Some(port) = var(ENV_HAND_PORT) {
            if port.trim().is_empty() {
                return Err(format!(
                    "{ENV_HAND_PORT} is set but empty (the hand's serial device, e.g. /dev/handcell)"
                ));
            }
            next.hand.port = port.clone();
            applied.push(format!("[hand] port = {port} ({ENV_HAND_PORT})"));
        }
        if let Some(addr) = var(ENV_ARM_CONTROLLER) {
            let port_ok = addr
                .rsplit_once(':')
                .is_some_and(|(host, port)| !host.is_empty() && port.parse::<u16>().is_ok_and(|p| p > 0));
            if !port_ok {
                return Err(format!(
                    "{ENV_ARM_CONTROLLER} = {addr:?}: expected HOST:PORT (the arm bridge, e.g. 192.168.1.20:7301)"
                ));
            }
            let mut arms = 0;
            for a in next
                .cell
                .actors
                .iter_mut()
                .filter(|a| a.kind == crate::cell_graph::ActorKind::Arm)
            {
                arms += 1;
                match a.args.iter().position(|x| x == "--controller") {
                    Some(i) if i + 1 < a.args.len() => a.args[i + 1] = addr.clone(),
                    Some(_) => a.args.push(addr.clone()),
                    None => a.args.extend(["--controller".to_string(), addr.clone()]),
                }
                applied.push(format!(
                    "[[cell.actors]] {} --controller {addr} ({ENV_ARM_CONTROLLER})",
                    a.name
                ));
            }
            if arms == 0 {
                return Err(format!(
                    "{ENV_ARM_CONTROLLER} is set but [cell] declares no actor of kind arm"
                ));
            }
        }
        *self = next;
        Ok(applied)
    }
}

/// The longest path a Unix socket can be bound to on Linux, bytes (`sun_path` holds 108, the
/// terminating NUL included): [`CellConfig::load`] refuses a longer `[world] control_socket`.
const MAX_SOCKET_PATH: usize = 107;

/// Environment variable overriding `[hand] port` at [`CellConfig::load`].
pub const ENV_HAND_PORT: &str = "HANDCELL_HAND_PORT";

/// Environment variable overriding the arm actors' `--controller` at [`CellConfig::load`].
pub const ENV_ARM_CONTROLLER: &str = "HANDCELL_ARM_CONTROLLER";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_config_parses() {
        let text = include_str!("../../config/cell.toml");
        let cfg = CellConfig::from_toml(text, "config/cell.toml").unwrap();
        assert!(cfg.planner.exact_budget_ms > 0);
        assert_eq!(cfg.cell_geometry, CellGeometry::default());
        assert_eq!(cfg.arm, ArmSection::default());
        assert_eq!(cfg.time_model, TimeModel::default());
        assert!(cfg.cell.actors.len() >= 6, "the shipped cell declares the six actors");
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
    fn a_bad_cell_graph_is_refused_on_load_naming_it() {
        let text =
            "[cell]\nname = \"c\"\n[[cell.connections]]\nfrom = \"sequencer\"\nto = \"camera\"\nservice = \"x\"\n";
        let e = CellConfig::from_toml(text, "x.toml").unwrap_err().to_string();
        assert!(
            e.starts_with("x.toml: [cell]: connection 0") && e.contains("\"camera\" is not declared"),
            "{e}"
        );
    }

    #[test]
    fn the_grasp_table_is_validated_naming_the_key() {
        let cfg = CellConfig::from_toml(include_str!("../../config/cell.toml"), "config/cell.toml").unwrap();
        assert!(!cfg.grasp.fingertip_sets.is_empty());
        let e = CellConfig::from_toml("[grasp]\nmu = -1\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("grasp.mu = -1"), "{e}");
        let e = CellConfig::from_toml("[grasp]\nmeasure = \"volume\"\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("grasp.measure"), "{e}");
        let e = CellConfig::from_toml(
            "[[grasp.fingertip_sets]]\nname = \"x\"\nthumb_mm = [5, 1]\nfinger_mm = [0, 1]\n",
            "x.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("fingertip_sets[0] (x).thumb_mm"), "{e}");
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
        let e = CellConfig::from_toml("[arm.hand]\npress_depth_mm = 0.0\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("arm.hand.press_depth_mm"), "{e}");
        let e = CellConfig::from_toml("[hand]\nsteps_per_mm = 0\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("steps_per_mm = 0"), "{e}");
        let e = CellConfig::from_toml("[world]\nstart_d_mm = [1.0]\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("start_d_mm"), "{e}");
    }

    #[test]
    fn relative_paths_resolve_against_the_config_folder() {
        let text = "[camera]\npath = \"objects/a.png\"\ncalibration = \"/abs/a.camera.toml\"\n\
                    [hand]\nmemory_file = \"state/mem.json\"\nport = \"ttyHAND\"\n\
                    [world]\ncontrol_socket = \"\"\n";
        let c = CellConfig::from_toml_in(text, "x.toml", Path::new("/etc/handcell")).unwrap();
        assert_eq!(c.camera.path, Path::new("/etc/handcell/objects/a.png"));
        assert_eq!(
            c.camera.calibration,
            Path::new("/abs/a.camera.toml"),
            "absolute: as written"
        );
        assert_eq!(
            c.cell.hand,
            Path::new("/etc/handcell/hand.toml"),
            "a default is resolved too"
        );
        assert_eq!(c.hand.hand_file, Path::new("/etc/handcell/hand.toml"));
        assert_eq!(c.hand.memory_file, Path::new("/etc/handcell/state/mem.json"));
        assert_eq!(c.world.control_socket, Path::new(""), "empty: as written");
        assert_eq!(c.hand.port, "ttyHAND", "a device: as written");
        // a config in the working directory: its relative paths are the working directory's
        let here = CellConfig::from_toml_in(text, "x.toml", Path::new("")).unwrap();
        assert_eq!(here, CellConfig::from_toml(text, "x.toml").unwrap());
        assert_eq!(here.camera.path, Path::new("objects/a.png"));
        // a folder given relative to the working directory stays relative, joined once
        let rel = CellConfig::from_toml_in(text, "x.toml", Path::new("config")).unwrap();
        assert_eq!(rel.camera.path, Path::new("config/objects/a.png"));
    }

    #[test]
    fn a_control_socket_too_long_for_a_unix_socket_is_refused_naming_it() {
        let deep = format!("/{}", "d".repeat(100));
        let text = "[world]\ncontrol_socket = \"world.sock\"\n";
        let e = CellConfig::from_toml_in(text, "x.toml", Path::new(&deep))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("[world] control_socket") && e.contains("112 bytes") && e.contains("107"),
            "{e}"
        );
        let fits = format!("/{}", "d".repeat(95));
        let c = CellConfig::from_toml_in(text, "x.toml", Path::new(&fits)).unwrap();
        assert_eq!(c.world.control_socket.as_os_str().len(), 107);
    }

    #[test]
    fn load_resolves_against_the_file_folder() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cell.toml");
        std::fs::write(&path, "[camera]\ncalibration = \"cam/camera.toml\"\n").unwrap();
        let c = CellConfig::load(&path).unwrap();
        assert_eq!(c.camera.calibration, dir.path().join("cam/camera.toml"));
        assert_eq!(c.hand.hand_file, dir.path().join("hand.toml"));
    }
}

#[cfg(test)]
mod override_tests {
    use super::*;
    use std::collections::HashMap;

    const SHIPPED: &str = include_str!("../../config/cell.toml");

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let m: HashMap<String, String> = pairs.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        move |k| m.get(k).cloned()
    }

    fn arm_args(c: &CellConfig) -> Vec<String> {
        c.cell
            .actors
            .iter()
            .find(|a| a.kind == crate::cell_graph::ActorKind::Arm)
            .unwrap()
            .args
            .clone()
    }

    #[test]
    fn no_variables_change_nothing() {
        let mut c = CellConfig::from_toml(SHIPPED, "cell.toml").unwrap();
        let before = c.clone();
        assert!(c.apply_overrides(env(&[])).unwrap().is_empty());
        assert_eq!(c, before);
    }

    #[test]
    fn hand_port_and_arm_controller_are_overridden() {
        let mut c = CellConfig::from_toml(SHIPPED, "cell.toml").unwrap();
        let applied = c
            .apply_overrides(env(&[
                (ENV_HAND_PORT, "/dev/handcell"),
                (ENV_ARM_CONTROLLER, "192.168.1.20:7301"),
            ]))
            .unwrap();
        assert_eq!(c.hand.port, "/dev/handcell");
        assert_eq!(arm_args(&c), ["--controller", "192.168.1.20:7301"]);
        assert_eq!(applied.len(), 2, "{applied:?}");
        assert!(applied[0].contains("HANDCELL_HAND_PORT"));
        // An existing --controller is replaced, not duplicated.
        c.apply_overrides(env(&[(ENV_ARM_CONTROLLER, "arm-bridge.local:9000")]))
            .unwrap();
        assert_eq!(arm_args(&c), ["--controller", "arm-bridge.local:9000"]);
    }

    #[test]
    fn bad_values_are_refused_by_name_and_change_nothing() {
        let mut c = CellConfig::from_toml(SHIPPED, "cell.toml").unwrap();
        let before = c.clone();
        for (k, v) in [
            (ENV_HAND_PORT, " "),
            (ENV_ARM_CONTROLLER, "192.168.1.20"),
            (ENV_ARM_CONTROLLER, ":7301"),
            (ENV_ARM_CONTROLLER, "host:0"),
            (ENV_ARM_CONTROLLER, "host:http"),
        ] {
            let e = c
                .apply_overrides(env(&[(ENV_HAND_PORT, "/dev/ok"), (k, v)]))
                .unwrap_err();
            assert!(e.contains(k), "{e}");
            assert_eq!(c, before, "{k}={v:?} changed the config");
        }
        c.cell.actors.retain(|a| a.kind != crate::cell_graph::ActorKind::Arm);
        let e = c.apply_overrides(env(&[(ENV_ARM_CONTROLLER, "h:1")])).unwrap_err();
        assert!(e.contains("no actor of kind arm"), "{e}");
    }
}
