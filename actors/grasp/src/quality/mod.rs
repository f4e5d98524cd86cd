//! Grasp quality measures behind one trait, selectable by name (report §III-A).
//!
//! | name               | value                                                                 |
//! |--------------------|-----------------------------------------------------------------------|
//! | `epsilon`          | Ferrari–Canny: radius of the largest origin-centred ball inside the convex hull of the primitive wrenches |
//! | `epsilon-inf`      | the same radius for the L∞ wrench space, the Minkowski sum over contacts of `hull(0, w_i+, w_i-)` |
//! | `ellipsoid-volume` | `sqrt(det(G Gᵀ))`, G the 3×2n grasp matrix (normal and tangential unit wrenches) |
//! | `ellipsoid-min-sv` | the smallest singular value of G                                      |
//!
//! Every measure is 0 for a grasp without force closure (the cheap test of
//! [`closure::force_closure`] runs first in the search).

pub mod closure;
pub mod ellipsoid;
pub mod epsilon;
pub mod epsilon_inf;

use crate::{Contact, WrenchFrame};
use serde::{Deserialize, Serialize};

/// A grasp quality measure: higher is better, 0 without force closure.
pub trait QualityMeasure: Send + Sync {
    /// The measure's name as selected on the command line.
    fn name(&self) -> &'static str;
    /// The quality of a grasp with these contacts in this wrench frame.
    fn score(&self, frame: &WrenchFrame, contacts: &[Contact]) -> f64;
}

/// The measures by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Measure {
    /// Ferrari–Canny L1 epsilon.
    Epsilon,
    /// L∞ epsilon.
    EpsilonInf,
    /// Force-ellipsoid volume.
    EllipsoidVolume,
    /// Smallest singular value of the grasp matrix.
    EllipsoidMinSv,
}

impl Measure {
    /// All measures.
    pub const ALL: [Measure; 4] = [
        Measure::Epsilon,
        Measure::EpsilonInf,
        Measure::EllipsoidVolume,
        Measure::EllipsoidMinSv,
    ];

    /// The measure named `name` (`epsilon`, `epsilon-inf`, `ellipsoid-volume`, `ellipsoid-min-sv`).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.implementation().name() == name)
    }

    /// The name.
    pub fn name(self) -> &'static str {
        self.implementation().name()
    }

    /// The implementation.
    pub fn implementation(self) -> &'static dyn QualityMeasure {
        match self {
            Measure::Epsilon => &epsilon::Epsilon,
            Measure::EpsilonInf => &epsilon_inf::EpsilonInf,
            Measure::EllipsoidVolume => &ellipsoid::EllipsoidVolume,
            Measure::EllipsoidMinSv => &ellipsoid::EllipsoidMinSv,
        }
    }
}

impl std::str::FromStr for Measure {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::from_name(s).ok_or_else(|| {
            format!("unknown measure {s:?}: expected epsilon, epsilon-inf, ellipsoid-volume or ellipsoid-min-sv")
        })
    }
}

impl std::fmt::Display for Measure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
