//! The arm actor (issue 6).
#![deny(missing_docs)]

pub mod collision;
pub mod convert;
pub mod motion;
pub mod plan;
pub mod workspace;
pub mod validate;
