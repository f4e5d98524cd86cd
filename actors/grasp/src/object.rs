//! The object to grasp: its outline, the C-space outline of the fingertip, and the
//! frame in which wrenches are expressed (area centroid and torque scale rho).

use crate::GraspError;
use serde::{Deserialize, Serialize};
use shared::{Outline, offset_outline};

/// The object file `OBJECT.json`: `{"outline_mm": [[x, y], ...], "fingertip_radius_mm": r, "mu": m}`
/// (the format `cellctl polygon --json` writes, plus r and mu; both optional, they then
/// come from the hand and the cell config). The other keys `cellctl polygon --json` writes
/// are read and not used (the C-space outline is recomputed from `outline_mm`, never
/// trusted); any other key is refused by name (a misspelt `fingertip_radius_mm` would
/// otherwise be silently ignored).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectFile {
    /// Outline vertices in table millimetres (counter-clockwise seen from above).
    pub outline_mm: Vec<[f64; 2]>,
    /// Fingertip radius override, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fingertip_radius_mm: Option<f64>,
    /// Friction coefficient override.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mu: Option<f64>,
    /// `cellctl polygon --json`'s C-space outline: not used (recomputed).
    #[serde(default, skip_serializing)]
    pub cspace_outline_mm: Option<Vec<[f64; 2]>>,
    /// `cellctl polygon --json`'s area, mm²: not used.
    #[serde(default, skip_serializing)]
    pub area_mm2: Option<f64>,
    /// `cellctl polygon --json`'s pixel count: not used.
    #[serde(default, skip_serializing)]
    pub pixels: Option<u64>,
}

/// A validated object: outline, C-space outline (outline offset by the fingertip
/// radius, [`offset_outline`]), friction coefficient, centroid and torque scale.
#[derive(Debug, Clone)]
pub struct GraspObject {
    outline: Outline,
    cspace: Outline,
    radius_mm: f64,
    mu: f64,
    centroid: [f64; 2],
    rho_mm: f64,
}

impl GraspObject {
    /// Build from an outline, a fingertip radius (mm, > 0) and a friction coefficient (≥ 0).
    pub fn new(outline: Outline, fingertip_radius_mm: f64, mu: f64) -> Result<Self, GraspError> {
        if !(mu.is_finite() && mu >= 0.0) {
            return Err(GraspError::Mu(mu));
        }
        let cspace = offset_outline(&outline, fingertip_radius_mm)?;
        let centroid = outline.centroid();
        let rho_mm = outline.max_distance_from(centroid);
        Ok(Self {
            outline,
            cspace,
            radius_mm: fingertip_radius_mm,
            mu,
            centroid,
            rho_mm,
        })
    }

    /// The object's outline.
    pub fn outline(&self) -> &Outline {
        &self.outline
    }

    /// The configuration-space outline (locus of fingertip centres touching the object).
    pub fn cspace(&self) -> &Outline {
        &self.cspace
    }

    /// Fingertip radius r, mm.
    pub fn radius_mm(&self) -> f64 {
        self.radius_mm
    }

    /// Friction coefficient mu.
    pub fn mu(&self) -> f64 {
        self.mu
    }

    /// Area centroid of the outline, mm: torques are taken about it.
    pub fn centroid(&self) -> [f64; 2] {
        self.centroid
    }

    /// Torque scale rho, mm: the largest distance from the centroid to the outline.
    /// Wrenches are `(fx, fy, tau / rho)`, so all three components are comparable.
    pub fn rho_mm(&self) -> f64 {
        self.rho_mm
    }

    /// The wrench frame of this object with friction `mu`.
    pub fn frame(&self, mu: f64) -> crate::WrenchFrame {
        crate::WrenchFrame {
            centroid: self.centroid,
            rho_mm: self.rho_mm,
            radius_mm: self.radius_mm,
            mu,
        }
    }
}
