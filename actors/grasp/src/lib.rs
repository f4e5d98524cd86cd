//! Grasp search and hand-centre selection for the self-adjusting hand (report §III,
//! eq. 1–7, Fig. 4–5).
//!
//! Pipeline, one module per step:
//! 1. [`GraspObject`]: the outline, its C-space outline ([`shared::offset_outline`] by the
//!    fingertip radius), centroid and torque scale.
//! 2. [`sampling`]: contacts spaced along the C-space outline, with the object's normals.
//! 3. [`quality`]: the measures (`epsilon`, `epsilon-inf`, `ellipsoid-volume`,
//!    `ellipsoid-min-sv`) behind [`QualityMeasure`], and the cheap force-closure test.
//! 4. [`search`]: seeded, parallel Monte-Carlo placements sorted by quality.
//! 5. [`centre`]: the feasible hand-centre region A of eq. (7) per thumb assignment,
//!    the special centre and random centres in A, the exact constraint check.
//! 6. [`select`]: a target configuration per candidate, a procedure from the current
//!    configuration, the choice by modelled time (or by presses, as the report does).
//!
//! ```
//! use grasp::{GraspObject, quality::Measure, sampling::sample_boundary, search::{search, SearchOptions}};
//! let sq = shared::Outline::new(vec![[-30.0, -30.0], [30.0, -30.0], [30.0, 30.0], [-30.0, 30.0]]).unwrap();
//! let obj = GraspObject::new(sq, 8.0, 0.5).unwrap();
//! let samples = sample_boundary(&obj, 2.0).unwrap();
//! let opts = SearchOptions { grasps: 2000, seed: 1, measure: Measure::Epsilon, digits: 3, sample_step_mm: 2.0, robust: None };
//! let found = search(&samples, &obj.frame(obj.mu()), &opts);
//! assert!(found.viable[0].quality > 0.0);
//! ```
#![deny(missing_docs)]

pub mod actor;
pub mod centre;
pub mod draw;
mod error;
pub mod hull3;
mod object;
mod planning;
pub mod quality;
pub mod sampling;
pub mod search;
pub mod select;
mod wrench;

pub use error::{GraspError, Rejection, Rejections};
pub use object::{GraspObject, ObjectFile};
pub use planning::PlannerReconfigure;
pub use quality::{Measure, QualityMeasure};
pub use wrench::{Contact, EdgeWrenches, Wrench, WrenchFrame};
