//! Domain types shared by every actor of the self-adjusting hand cell.
//!
//! Units everywhere: millimetres and degrees. Digit 0 is the thumb (fixed at
//! `theta = 0`), fingers `1..n-1` sit counter-clockwise from it (top view).
//!
//! * [`HandSpec`]: the hand's digits, extension limits and minimum angular gap
//!   (report §II), loaded from `config/hand.toml` or from a planner problem.
//! * [`HandConfig`]: one configuration `(theta_deg, d_mm)` (report eq. 8).
//! * [`Instruction`]: one step of an adjustment procedure
//!   (`press`, `rotate`, `turn`, `release`), the vocabulary that the planner
//!   writes and the arm and hand actors execute.
//! * [`simulate`]: the independent validator that replays a procedure on the
//!   hand model and rejects anything physically impossible.
//! * [`TimeModel`]: modelled duration of a procedure.
//! * [`CellConfig`] and [`cell_graph`]: `config/cell.toml`, the cell graph checked before start.
//! * [`journal`]: the journal's pure core (events, records, fold, verification).
//! * [`Outline`] and [`offset_outline`]: validated object outlines (simple CCW polygons,
//!   mm) and their configuration-space offset by the fingertip radius (report §III).
//! * [`CellGeometry`], [`ArmSection`]: the cell's frames and faces, the arm's workspace
//!   and the hand's top-view geometry (`[cell_geometry]`, `[arm]` of `config/cell.toml`).
//!
//! ```
//! use shared::{HandSpec, HandConfig, Instruction, simulate};
//! let hand = HandSpec::uniform(2, [0.0, 200.0], [20.0, 180.0], 45.0).unwrap();
//! let start = HandConfig::new(vec![0.0, 180.0], vec![50.0, 150.0]);
//! let target = HandConfig::new(vec![0.0, 180.0], vec![80.0, 60.0]);
//! let steps = [
//!     Instruction::Press { finger: 1 },
//!     Instruction::Turn { delta_mm: 120.0 },
//!     Instruction::Release { finger: 1 },
//!     Instruction::Turn { delta_mm: -90.0 },
//! ];
//! let trace = simulate(&hand, &start, &steps, Some(&target)).unwrap();
//! assert_eq!(trace.len(), 4);
//! ```
#![deny(missing_docs)]

mod cell_config;
mod cell_geometry;
pub mod cell_graph;
mod config;
mod geometry;
mod hand;
mod instruction;
pub mod journal;
mod outline;
mod time_model;
mod validate;

pub use cell_config::{
    CameraKind, CameraSection, CellConfig, CellConfigError, ENV_ARM_CONTROLLER, ENV_HAND_PORT, FingertipSetSection,
    GraspSection, HandSection, PlannerSection, PolygonSection, RobustSection, WorldSection,
};
pub use cell_geometry::{
    ArmSection, CellGeometry, Face, FaceKind, Frame2, GeometryError, HandGeometry, PoseMm, ZoneMm,
};
pub use config::{ConfigError, HandConfig};
pub use geometry::{ANGLE_TOL_DEG, DIST_TOL_MM, sweep_is_clear};
pub use hand::{HandError, HandFile, HandSpec, Limits};
pub use instruction::Instruction;
pub use outline::{
    MAX_COORD_MM, MIN_EDGE_MM, MIN_OUTLINE_AREA_MM2, OFFSET_TOL_MM, Outline, OutlineError, offset_outline,
    point_segment_distance, signed_area,
};
pub use time_model::{TimeModel, TimeModelError};
pub use validate::{ProcedureError, ProcedureErrorKind, simulate};
