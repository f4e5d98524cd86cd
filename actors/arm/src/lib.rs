//! The arm actor (issue 6).
#![deny(missing_docs)]

pub mod calibrate;
pub mod collision;
pub mod convert;
pub mod driver;
pub mod execute;
pub mod grasp;
pub mod motion;
pub mod plan;
pub mod protocol;
pub mod sim;
pub mod validate;
pub mod workspace;
