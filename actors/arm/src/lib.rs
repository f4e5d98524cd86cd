//! The arm actor: the arm's half of an adjustment procedure and of the grasp (report §V).
//!
//! The hand adjusts itself against the environment: the arm pushes finger `j`'s knob
//! against a wall (or the robot's base), the finger disengages, the wrist turns while the
//! face holds the finger, the arm lets go. This crate turns each `press`, `rotate` and
//! `release` of a [`shared::Instruction`] procedure into arm motions, and the final grasp
//! into `approach | lower | close | lift | place | open | retreat`.
//!
//! * [`plan`]: motion planning (face choice, poses, transitions between fingers);
//!   [`grasp`]: the grasp steps.
//! * [`collision`]: parry2d sweeps of the hand's top-view footprint against the faces;
//!   [`workspace`]: the reach annulus, heights and wrist yaw, and the table -> base frame.
//! * [`validate`]: the independent validator (sampled, no parry) used by the tests.
//! * [`motion`]: the motion model (every modelled duration); [`calibrate`]: the planner's
//!   `[time_model]` derived from it.
//! * [`protocol`], [`driver`], [`execute`]: the controller's JSON-lines protocol
//!   (`PROTOCOL.md`), its TCP driver with persisted sequence numbers, and plan execution;
//!   [`locate`]: where a pose lies on a plan (an interrupted instruction reconciled).
//! * [`sim`]: the simulated arm, a server of the same protocol for `cellctl world`.
//! * [`convert`]: the one place where plain `f64`, nalgebra and parry's glam types meet.
//!
//! ```
//! use arm::plan::Cell;
//! use shared::{ArmSection, CellGeometry, HandConfig, HandSpec, Instruction};
//! let (geom, arm) = (CellGeometry::default(), ArmSection::default());
//! let hand = HandSpec::uniform(3, [40.0, 120.0], [35.0, 125.0], 45.0).unwrap();
//! let cell = Cell { geom: &geom, arm: &arm, hand: &hand };
//! let q = HandConfig::new(vec![0.0, 120.0, 240.0], vec![80.0, 70.0, 90.0]);
//! let procedure = [
//!     Instruction::Press { finger: 2 },
//!     Instruction::Rotate { finger: 2, to_deg: 200.0 },
//!     Instruction::Release { finger: 2 },
//! ];
//! let plan = cell.plan_procedure(&geom.photo_pose, &q, &procedure, 10.0).unwrap();
//! arm::validate::validate_plan(&cell, &plan, &procedure).unwrap();
//! assert_eq!(plan.end_hand().theta_deg, vec![0.0, 120.0, 200.0]);
//! ```
#![deny(missing_docs)]

pub mod actor;
pub mod calibrate;
pub mod collision;
pub mod convert;
pub mod driver;
pub mod execute;
pub mod grasp;
pub mod locate;
pub mod motion;
pub mod plan;
pub mod protocol;
pub mod sim;
pub mod validate;
pub mod workspace;
