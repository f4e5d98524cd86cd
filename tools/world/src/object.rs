//! The object on the table (issue 8): its true footprint, how the closing fingertips push
//! it and squeeze it, and whether the lift's friction holds it.
//!
//! Plain data in and out, no I/O except [`ObjectSpec::from_metadata`].
//!
//! # Frames
//!
//! The footprint is kept in the object's own frame (`local_mm`) and placed by its pose
//! `(x, y, yaw)` in the table frame: `p = (x, y) + R(yaw) · local`. The hand centre and
//! yaw come from the arm's pose; digit `k`'s fingertip is the disc of radius `r`
//! centred at `c + d_k · (cos(ψ + θ_k), sin(ψ + θ_k))`, spanning heights
//! `[z − h/2 − L, z − h/2]` (`h` the module height, `L` the fingertip length). A
//! fingertip acts on the object only where those heights overlap the object's
//! `[bottom, bottom + height]`.
//!
//! # Contact (`penetration`)
//!
//! With `sd` the signed distance from the fingertip's centre `p` to the footprint
//! (negative inside) and `q` the nearest boundary point, the outward normal at `q` is
//! `n = (p − q)/|p − q|` outside and `(q − p)/|q − p|` inside. The fingertip penetrates
//! by `δ = r − sd` when `δ > 0`; the object must then move by `−δ n`.
//!
//! # Closing (`Scene::close`)
//!
//! The gear train is rigid: every engaged digit moves with the motor. A fingertip
//! pushing the object alone translates it quasi-statically along `−n` (the object slides
//! on the table; rotation is not modelled). The train jams, and the object is squeezed,
//! when the push directions `m_i = −n_i` of the penetrating fingertips cannot all be
//! satisfied by a translation:
//!
//! * they are not inside one open half-plane (three digits around the object), or
//! * two of them are opposed within the friction cone: `∠(m_i, −m_j) ≤ 2 atan μ`
//!   (an antipodal pinch), or
//! * the iterative resolution (Gauss–Seidel over the penetrating fingertips, each
//!   pushing by its own `δ_i m_i`) has not brought every `δ_i` under 1e-6 mm after
//!   200 sweeps (pushers nearly opposed: the object is wedged).
//!
//! # Lift (`Scene::grip_holds`)
//!
//! Squeezed, every digit touching the object (`δ ≥ −0.05 mm`) presses with the
//! configured force `F` (the report's 5 N). The friction the move needs is
//! `m (g + a)`, `a` the arm's peak acceleration; the contacts offer `μ · F · n`. The
//! object is held when `n ≥ 2` and `m (g + a) ≤ μ F n`; otherwise it slips and stays on
//! the table (or falls where it was, if it slips from a carried grasp).

use serde::Serialize;
use shared::PoseMm;
use std::path::Path;

/// Gravity, m/s².
pub const G_M_S2: f64 = 9.81;
/// A fingertip this close to the surface (mm) touches it.
pub const TOUCH_MM: f64 = 0.05;
const RESOLVE_TOL_MM: f64 = 1e-6;
const RESOLVE_SWEEPS: usize = 200;

/// The physical constants of the grasp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Physics {
    /// Fingertip radius, mm (`[arm.hand] fingertip_radius_mm`).
    pub fingertip_radius_mm: f64,
    /// Fingertip length below the modules, mm (`[arm.hand] fingertip_length_mm`).
    pub fingertip_length_mm: f64,
    /// Module height, mm (`[arm.hand] module_height_mm`).
    pub module_height_mm: f64,
    /// Table top, mm (`[cell_geometry] table_height_mm`).
    pub table_mm: f64,
    /// True fingertip–object friction coefficient (`[world] mu`).
    pub mu: f64,
    /// Grip force of each digit in contact, N (`[world] grip_force_n`).
    pub grip_force_n: f64,
    /// The arm's peak acceleration, mm/s² (`[arm] linear_mm_s2`).
    pub accel_mm_s2: f64,
}

impl Default for Physics {
    fn default() -> Self {
        let arm = shared::ArmSection::default();
        let w = shared::WorldSection::default();
        Self {
            fingertip_radius_mm: arm.hand.fingertip_radius_mm,
            fingertip_length_mm: arm.hand.fingertip_length_mm,
            module_height_mm: arm.hand.module_height_mm,
            table_mm: shared::CellGeometry::default().table_height_mm,
            mu: w.mu,
            grip_force_n: w.grip_force_n,
            accel_mm_s2: arm.linear_mm_s2,
        }
    }
}

impl Physics {
    /// From the cell configuration.
    pub fn from_config(cfg: &shared::CellConfig) -> Self {
        Self {
            fingertip_radius_mm: cfg.arm.hand.fingertip_radius_mm,
            fingertip_length_mm: cfg.arm.hand.fingertip_length_mm,
            module_height_mm: cfg.arm.hand.module_height_mm,
            table_mm: cfg.cell_geometry.table_height_mm,
            mu: cfg.world.mu,
            grip_force_n: cfg.world.grip_force_n,
            accel_mm_s2: cfg.arm.linear_mm_s2,
        }
    }
}

/// An object to place: its footprint at its pose in the table frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectSpec {
    /// Name (the metadata's `name`).
    pub name: String,
    /// The straight-down footprint at its pose, table frame, mm.
    pub footprint_mm: Vec<[f64; 2]>,
    /// Pose of the object's frame in the table frame (`x_mm, y_mm, yaw_deg`).
    pub pose: [f64; 3],
    /// Height, mm.
    pub height_mm: f64,
    /// Mass, g.
    pub mass_g: f64,
}

/// Why an object could not be placed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ObjectError {
    /// The metadata file could not be read or parsed.
    #[error("{path}: {message}")]
    Metadata {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// Bad values.
    #[error("{0}")]
    Invalid(String),
}

impl ObjectSpec {
    /// Read image `image` (its `file` or `name`) of the `objects.json` in `dir` (or at
    /// `dir` itself if it is a file): `footprint_vertical_m`, `object_pose`
    /// (`position_m`, `yaw_deg`), `object_height_m`, in metres, turned into mm. The
    /// mass comes from the caller (the metadata has none).
    pub fn from_metadata(dir: &Path, image: &str, mass_g: f64) -> Result<Self, ObjectError> {
        let path = if dir.is_dir() {
            dir.join("objects.json")
        } else {
            dir.to_path_buf()
        };
        let err = |message: String| ObjectError::Metadata {
            path: path.display().to_string(),
            message,
        };
        let text = std::fs::read_to_string(&path).map_err(|e| err(e.to_string()))?;
        let doc: serde_json::Value = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
        let images = doc["images"]
            .as_array()
            .ok_or_else(|| err("no \"images\" array".into()))?;
        let e = images
            .iter()
            .find(|e| e["file"].as_str() == Some(image) || e["name"].as_str() == Some(image))
            .ok_or_else(|| err(format!("no image with file or name {image:?}")))?;
        let field = |k: &str| err(format!("image {image:?}: missing or malformed {k}"));
        let ring: Vec<[f64; 2]> =
            serde_json::from_value(e["footprint_vertical_m"].clone()).map_err(|_| field("footprint_vertical_m"))?;
        let pos: [f64; 2] = serde_json::from_value(e["object_pose"]["position_m"].clone())
            .map_err(|_| field("object_pose.position_m"))?;
        let yaw = e["object_pose"]["yaw_deg"]
            .as_f64()
            .ok_or_else(|| field("object_pose.yaw_deg"))?;
        let h = e["object_height_m"].as_f64().ok_or_else(|| field("object_height_m"))?;
        let spec = Self {
            name: e["name"].as_str().unwrap_or(image).to_string(),
            footprint_mm: ring.iter().map(|p| [p[0] * 1000.0, p[1] * 1000.0]).collect(),
            pose: [pos[0] * 1000.0, pos[1] * 1000.0, yaw],
            height_mm: h * 1000.0,
            mass_g,
        };
        spec.validate().map_err(err)?;
        Ok(spec)
    }

    /// Check the values; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if self.footprint_mm.len() < 3 || !self.footprint_mm.iter().flatten().all(|v| v.is_finite()) {
            return Err("footprint: needs 3 or more finite points".into());
        }
        if !self.pose.iter().all(|v| v.is_finite()) {
            return Err(format!("pose {:?}: must be finite", self.pose));
        }
        for (k, v) in [("height_mm", self.height_mm), ("mass_g", self.mass_g)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{k} = {v}: must be a positive number"));
            }
        }
        Ok(())
    }

    /// The same object moved by the rigid motion `at` (`x_mm, y_mm, yaw_deg`: rotate by
    /// yaw about the table origin, then translate).
    pub fn moved(mut self, at: [f64; 3]) -> Self {
        let f = |p: [f64; 2]| {
            let q = rot(p, at[2]);
            [q[0] + at[0], q[1] + at[1]]
        };
        self.footprint_mm = self.footprint_mm.iter().map(|&p| f(p)).collect();
        let c = f([self.pose[0], self.pose[1]]);
        self.pose = [c[0], c[1], self.pose[2] + at[2]];
        self
    }
}

/// Ground truth of the object, as `cellctl world truth --json` prints it under `"object"`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectTruth {
    /// Name.
    pub name: String,
    /// Position of the object's frame, table frame, mm.
    pub x_mm: f64,
    /// Position of the object's frame, table frame, mm.
    pub y_mm: f64,
    /// Its bottom's height, mm (the table when it lies there).
    pub z_mm: f64,
    /// Its yaw, degrees.
    pub yaw_deg: f64,
    /// In the hand, off the table.
    pub held: bool,
    /// It slipped out of a grasp (since it was placed).
    pub slipped: bool,
    /// Its pose `(x, y, yaw)` (table frame, mm and degrees) when it was last lifted off the
    /// table in the hand (`None`: never since it was placed): where the closing fingertips had
    /// pushed it to.
    pub gripped_at: Option<[f64; 3]>,
    /// Digits touching it.
    pub contacts: Vec<usize>,
    /// The footprint now, table frame, mm.
    pub footprint_mm: Vec<[f64; 2]>,
}

/// The placed object's state.
#[derive(Debug, Clone)]
struct Object {
    name: String,
    local_mm: Vec<[f64; 2]>,
    height_mm: f64,
    mass_kg: f64,
    pose: [f64; 3],
    bottom_mm: f64,
    /// While held: its pose in the hand frame `(x, y, yaw)` and its bottom below the
    /// hand's `z`.
    held: Option<([f64; 3], f64)>,
    slipped: bool,
    gripped_at: Option<[f64; 3]>,
}

impl Object {
    fn outline(&self) -> Vec<[f64; 2]> {
        self.local_mm
            .iter()
            .map(|&p| {
                let q = rot(p, self.pose[2]);
                [q[0] + self.pose[0], q[1] + self.pose[1]]
            })
            .collect()
    }
}

/// The hand's fingertips as the object meets them.
#[derive(Debug, Clone, Copy)]
pub struct Fingertips<'a> {
    /// Digit angles, degrees.
    pub theta_deg: &'a [f64],
    /// Digit extensions, mm.
    pub d_mm: &'a [f64],
}

/// The object and the hand's pose: what the mechanics consult on every closing step.
#[derive(Debug, Clone)]
pub struct Scene {
    physics: Physics,
    object: Option<Object>,
    pose: Option<PoseMm>,
}

/// The closing train cannot move: the object is squeezed (or wedged).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Jam;

impl Scene {
    /// An empty table; the arm's pose unknown.
    pub fn new(physics: Physics) -> Self {
        Self {
            physics,
            object: None,
            pose: None,
        }
    }

    /// Place the object on the table (replacing any); it is not held.
    pub fn place(&mut self, spec: &ObjectSpec) -> Result<(), String> {
        spec.validate()?;
        let [x, y, yaw] = spec.pose;
        self.object = Some(Object {
            name: spec.name.clone(),
            local_mm: spec
                .footprint_mm
                .iter()
                .map(|p| rot([p[0] - x, p[1] - y], -yaw))
                .collect(),
            height_mm: spec.height_mm,
            mass_kg: spec.mass_g / 1000.0,
            pose: spec.pose,
            bottom_mm: self.physics.table_mm,
            held: None,
            slipped: false,
            gripped_at: None,
        });
        Ok(())
    }

    /// Take the object away.
    pub fn clear(&mut self) {
        self.object = None;
    }

    /// The arm's pose last reported.
    pub fn arm_pose(&self) -> Option<PoseMm> {
        self.pose
    }

    /// Whether the object is held.
    pub fn held(&self) -> bool {
        self.object.as_ref().is_some_and(|o| o.held.is_some())
    }

    /// Fingertip centres, table frame, and whether each reaches the object's heights.
    fn tips(&self, f: Fingertips<'_>) -> Option<Vec<[f64; 2]>> {
        let (pose, o) = (self.pose?, self.object.as_ref()?);
        let ph = &self.physics;
        let tip_hi = pose.z_mm - ph.module_height_mm / 2.0;
        let tip_lo = tip_hi - ph.fingertip_length_mm;
        if tip_lo >= o.bottom_mm + o.height_mm || tip_hi <= o.bottom_mm {
            return None;
        }
        Some(
            f.theta_deg
                .iter()
                .zip(f.d_mm)
                .map(|(&th, &d)| {
                    let a = (pose.yaw_deg + th).to_radians();
                    [pose.x_mm + d * a.cos(), pose.y_mm + d * a.sin()]
                })
                .collect(),
        )
    }

    /// Digits touching the object (within [`TOUCH_MM`]).
    pub fn contacts(&self, f: Fingertips<'_>) -> Vec<usize> {
        let (Some(tips), Some(o)) = (self.tips(f), self.object.as_ref()) else {
            return Vec::new();
        };
        let poly = o.outline();
        let r = self.physics.fingertip_radius_mm;
        tips.iter()
            .enumerate()
            .filter(|(_, p)| penetration(**p, r, &poly).0 >= -TOUCH_MM)
            .map(|(k, _)| k)
            .collect()
    }

    /// The fingertips moved to `f` by a closing step: push the object out of every
    /// fingertip, or [`Jam`] (nothing moved; the caller keeps the old extensions). A
    /// held object is rigid with the hand: closing on it always jams.
    pub fn close(&mut self, f: Fingertips<'_>) -> Result<(), Jam> {
        let Some(tips) = self.tips(f) else { return Ok(()) };
        let r = self.physics.fingertip_radius_mm;
        let mu = self.physics.mu;
        let Some(o) = self.object.as_mut() else { return Ok(()) };
        let base = o.outline();
        let pushing = |shift: [f64; 2]| -> Vec<(f64, [f64; 2])> {
            let poly: Vec<[f64; 2]> = base.iter().map(|p| [p[0] + shift[0], p[1] + shift[1]]).collect();
            tips.iter()
                .map(|&p| penetration(p, r, &poly))
                .filter(|&(d, _)| d > RESOLVE_TOL_MM)
                .map(|(d, n)| (d, [-n[0], -n[1]]))
                .collect()
        };
        let first = pushing([0.0, 0.0]);
        if first.is_empty() {
            return Ok(());
        }
        if o.held.is_some() {
            return Err(Jam);
        }
        let mut shift = [0.0, 0.0];
        for _ in 0..RESOLVE_SWEEPS {
            let now = pushing(shift);
            if now.is_empty() {
                o.pose[0] += shift[0];
                o.pose[1] += shift[1];
                return Ok(());
            }
            if squeezed(&now.iter().map(|x| x.1).collect::<Vec<_>>(), mu) {
                return Err(Jam);
            }
            // one Gauss–Seidel sweep: each pusher in turn, re-measured after the others
            for k in 0..tips.len() {
                let poly: Vec<[f64; 2]> = base.iter().map(|p| [p[0] + shift[0], p[1] + shift[1]]).collect();
                let (d, n) = penetration(tips[k], r, &poly);
                if d > RESOLVE_TOL_MM {
                    shift[0] -= d * n[0];
                    shift[1] -= d * n[1];
                }
            }
        }
        Err(Jam)
    }

    /// The train opened: a held object is let go and falls onto the table where it is.
    pub fn open(&mut self) {
        if let Some(o) = self.object.as_mut()
            && o.held.take().is_some()
        {
            o.bottom_mm = self.physics.table_mm;
        }
    }

    /// Whether a grip by `contacts` digits holds the object through a move.
    pub fn grip_holds(&self, contacts: usize) -> bool {
        let Some(o) = self.object.as_ref() else { return false };
        let ph = &self.physics;
        let need = o.mass_kg * (G_M_S2 + ph.accel_mm_s2 / 1000.0);
        contacts >= 2 && need <= ph.mu * ph.grip_force_n * contacts as f64
    }

    /// The arm ended a move at `pose` with the hand at `f`: a held object follows (or
    /// slips and falls where it was); a lift with the object squeezed takes it off the
    /// table if the friction holds, else it slips; fingertips lowered into a free object
    /// push it aside.
    pub fn arm_moved(&mut self, pose: &PoseMm, f: Fingertips<'_>) {
        let before = self.pose.replace(*pose);
        if self.object.is_none() {
            return;
        }
        let n = before.map(|b| {
            self.pose = Some(b);
            let c = self.contacts(f).len();
            self.pose = Some(*pose);
            c
        });
        let holds = n.is_some_and(|n| self.grip_holds(n));
        let table = self.physics.table_mm;
        let Some(o) = self.object.as_mut() else { return };
        if let Some((rel, below)) = o.held {
            if holds {
                let c = rot([rel[0], rel[1]], pose.yaw_deg);
                o.pose = [pose.x_mm + c[0], pose.y_mm + c[1], pose.yaw_deg + rel[2]];
                o.bottom_mm = pose.z_mm - below;
            } else {
                o.held = None;
                o.slipped = true;
                o.bottom_mm = table;
            }
            return;
        }
        if let Some(b) = before
            && pose.z_mm > b.z_mm + 1e-9
            && n.is_some_and(|n| n > 0)
        {
            if holds {
                let d = rot([o.pose[0] - b.x_mm, o.pose[1] - b.y_mm], -b.yaw_deg);
                let rel = [d[0], d[1], o.pose[2] - b.yaw_deg];
                let below = b.z_mm - o.bottom_mm;
                o.gripped_at = Some(o.pose);
                let c = rot([rel[0], rel[1]], pose.yaw_deg);
                o.pose = [pose.x_mm + c[0], pose.y_mm + c[1], pose.yaw_deg + rel[2]];
                o.bottom_mm = pose.z_mm - below;
                o.held = Some((rel, below));
            } else {
                o.slipped = true;
            }
            return;
        }
        let _ = self.close(f);
    }

    /// Ground truth of the object (`None`: nothing placed).
    pub fn truth(&self, f: Fingertips<'_>) -> Option<ObjectTruth> {
        let o = self.object.as_ref()?;
        Some(ObjectTruth {
            name: o.name.clone(),
            x_mm: o.pose[0],
            y_mm: o.pose[1],
            z_mm: o.bottom_mm,
            yaw_deg: o.pose[2],
            held: o.held.is_some(),
            slipped: o.slipped,
            gripped_at: o.gripped_at,
            contacts: self.contacts(f),
            footprint_mm: o.outline(),
        })
    }
}

/// `p` rotated by `deg` counter-clockwise.
fn rot(p: [f64; 2], deg: f64) -> [f64; 2] {
    let (s, c) = deg.to_radians().sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

/// Nearest point of segment `ab` to `p`.
fn nearest_on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let l2 = ex * ex + ey * ey;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    [a[0] + t * ex, a[1] + t * ey]
}

/// Penetration `δ = r − sd` of a disc of radius `r` at `p` into the polygon, and the
/// outward normal at the nearest boundary point (see the module comment). Negative
/// `δ`: the gap.
pub fn penetration(p: [f64; 2], r: f64, poly: &[[f64; 2]]) -> (f64, [f64; 2]) {
    let n = poly.len();
    let mut inside = false;
    let (mut best, mut q) = (f64::INFINITY, p);
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]) {
            inside = !inside;
        }
        let c = nearest_on_segment(p, a, b);
        let d = (c[0] - p[0]).hypot(c[1] - p[1]);
        if d < best {
            (best, q) = (d, c);
        }
    }
    let v = if inside {
        [q[0] - p[0], q[1] - p[1]]
    } else {
        [p[0] - q[0], p[1] - q[1]]
    };
    let l = v[0].hypot(v[1]);
    let normal = if l > 0.0 { [v[0] / l, v[1] / l] } else { [1.0, 0.0] };
    let sd = if inside { -best } else { best };
    (r - sd, normal)
}

/// Whether pushers in directions `m` (unit) squeeze the object: not in one open
/// half-plane, or two opposed within the friction cone `2 atan μ`.
fn squeezed(m: &[[f64; 2]], mu: f64) -> bool {
    if m.len() < 2 {
        return false;
    }
    let cone = (2.0 * mu.atan()).cos();
    for i in 0..m.len() {
        for j in i + 1..m.len() {
            // cos ∠(m_i, −m_j) ≥ cos(2 atan μ)
            if -(m[i][0] * m[j][0] + m[i][1] * m[j][1]) >= cone - 1e-12 {
                return true;
            }
        }
    }
    let mut a: Vec<f64> = m.iter().map(|v| v[1].atan2(v[0])).collect();
    a.sort_by(f64::total_cmp);
    let gap = a
        .windows(2)
        .map(|w| w[1] - w[0])
        .chain([a[0] + std::f64::consts::TAU - a[a.len() - 1]])
        .fold(0.0, f64::max);
    gap < std::f64::consts::PI
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(c: [f64; 2], half: f64) -> ObjectSpec {
        ObjectSpec {
            name: "box".into(),
            footprint_mm: vec![
                [c[0] - half, c[1] - half],
                [c[0] + half, c[1] - half],
                [c[0] + half, c[1] + half],
                [c[0] - half, c[1] + half],
            ],
            pose: [c[0], c[1], 0.0],
            height_mm: 50.0,
            mass_g: 200.0,
        }
    }

    #[test]
    fn penetration_is_the_signed_gap_with_the_outward_normal() {
        let sq = square([0.0, 0.0], 10.0).footprint_mm;
        let (d, n) = penetration([15.0, 0.0], 8.0, &sq);
        assert!((d - 3.0).abs() < 1e-12 && (n[0] - 1.0).abs() < 1e-12, "{d} {n:?}");
        let (d, n) = penetration([8.0, 0.0], 8.0, &sq);
        assert!((d - 10.0).abs() < 1e-12 && (n[0] - 1.0).abs() < 1e-12, "{d} {n:?}");
        let (d, _) = penetration([30.0, 0.0], 8.0, &sq);
        assert!((d + 12.0).abs() < 1e-12);
    }

    #[test]
    fn squeezes_need_opposed_or_surrounding_pushers() {
        let u = |deg: f64| [deg.to_radians().cos(), deg.to_radians().sin()];
        assert!(!squeezed(&[u(0.0)], 0.5));
        assert!(squeezed(&[u(0.0), u(180.0)], 0.5));
        // 2 atan 0.5 = 53.1°: pushers 130° apart are within the cone, 120° apart are not
        assert!(squeezed(&[u(0.0), u(130.0)], 0.5));
        assert!(!squeezed(&[u(0.0), u(120.0)], 0.5));
        assert!(squeezed(&[u(0.0), u(120.0), u(240.0)], 0.0));
        assert!(!squeezed(&[u(0.0), u(60.0), u(100.0)], 0.0));
    }

    fn scene(mu: f64) -> Scene {
        let mut s = Scene::new(Physics {
            mu,
            ..Physics::default()
        });
        s.place(&square([500.0, 0.0], 20.0)).unwrap();
        s
    }

    fn pose(z: f64) -> PoseMm {
        PoseMm {
            x_mm: 500.0,
            y_mm: 0.0,
            z_mm: z,
            yaw_deg: 0.0,
        }
    }

    /// Close the train from `d0` until it jams; the extensions reached.
    fn close(s: &mut Scene, th: &[f64], d0: f64) -> f64 {
        let mut d = d0;
        while d > 10.0 {
            let next = vec![d - 0.01; th.len()];
            if s.close(Fingertips {
                theta_deg: th,
                d_mm: &next,
            })
            .is_err()
            {
                return d;
            }
            d -= 0.01;
        }
        d
    }

    #[test]
    fn two_opposed_fingertips_off_centre_push_the_box_then_squeeze_it_and_lift_it() {
        let th = [0.0, 180.0];
        let mut s = scene(0.5);
        // the hand 5 mm to the left of the box's centre: the right fingertip meets it first
        let p = PoseMm {
            x_mm: 495.0,
            ..pose(100.0)
        };
        s.arm_moved(
            &p,
            Fingertips {
                theta_deg: &th,
                d_mm: &[45.0, 45.0],
            },
        );
        let d = close(&mut s, &th, 45.0);
        // squeezed when both touch: 20 + 8 from the box's centre, which is now the hand's
        assert!((d - 28.0).abs() < 0.02, "{d}");
        let f = Fingertips {
            theta_deg: &th,
            d_mm: &[d, d],
        };
        let t = s.truth(f).unwrap();
        assert!((t.x_mm - 495.0).abs() < 0.02, "{t:?}");
        assert_eq!(t.contacts, vec![0, 1]);
        s.arm_moved(&PoseMm { z_mm: 160.0, ..p }, f);
        let t = s.truth(f).unwrap();
        assert!(t.held && !t.slipped && (t.z_mm - 60.0).abs() < 1e-9, "{t:?}");
        // carried: it follows the hand, turned with it
        s.arm_moved(
            &PoseMm {
                x_mm: 0.0,
                y_mm: 550.0,
                z_mm: 200.0,
                yaw_deg: 90.0,
            },
            f,
        );
        let t = s.truth(f).unwrap();
        assert!(
            (t.x_mm).abs() < 1e-9 && (t.y_mm - 550.0).abs() < 1e-9 && (t.yaw_deg - 90.0).abs() < 1e-9,
            "{t:?}"
        );
        s.open();
        let t = s.truth(f).unwrap();
        assert!(!t.held && t.z_mm == 0.0);
    }

    #[test]
    fn low_friction_lets_the_lift_slip() {
        // 200 g: m (g + a) = 0.2 × 10.31 = 2.06 N; two digits at 5 N need mu ≥ 0.21
        let th = [0.0, 180.0];
        let mut s = scene(0.15);
        s.arm_moved(
            &pose(100.0),
            Fingertips {
                theta_deg: &th,
                d_mm: &[45.0, 45.0],
            },
        );
        let d = close(&mut s, &th, 45.0);
        let f = Fingertips {
            theta_deg: &th,
            d_mm: &[d, d],
        };
        assert!(!s.grip_holds(2) && s.contacts(f).len() == 2);
        s.arm_moved(&pose(160.0), f);
        let t = s.truth(f).unwrap();
        assert!(!t.held && t.slipped && t.z_mm == 0.0, "{t:?}");
        assert!(
            Scene {
                physics: Physics { mu: 0.25, ..s.physics },
                ..s.clone()
            }
            .grip_holds(2)
        );
    }

    #[test]
    fn the_reports_three_objects_at_5_n_per_digit_the_drill_slips() {
        // report §V: the tuna can and the mustard bottle were manipulated, the power drill
        // (895 g) slipped at 5 N per finger. Three digits, mu 0.5: 7.5 N of friction
        let w = shared::WorldSection::default();
        let holds = |name: &str| {
            let mut s = Scene::new(Physics::default());
            s.place(&ObjectSpec {
                mass_g: w.masses_g[name],
                ..square([0.0, 0.0], 10.0)
            })
            .unwrap();
            s.grip_holds(3)
        };
        assert!(holds("tuna_fish_can"), "171 g: 1.76 N");
        assert!(holds("mustard_bottle"), "603 g: 6.22 N");
        assert!(!holds("power_drill"), "895 g: 9.23 N > 7.5 N");
    }

    #[test]
    fn three_fingertips_jam_on_the_box_and_a_single_one_only_pushes() {
        let th = [0.0, 120.0, 240.0];
        let mut s = scene(0.0);
        s.arm_moved(
            &pose(100.0),
            Fingertips {
                theta_deg: &th,
                d_mm: &[60.0; 3],
            },
        );
        let d = close(&mut s, &th, 60.0);
        // digits 1 and 2 meet the top and bottom faces together (d sin 120° = 20 + 8)
        // and pinch the box between them, exactly opposed
        assert!((d - 28.0 / 120f64.to_radians().sin()).abs() < 0.02, "{d}");
        assert_eq!(
            s.contacts(Fingertips {
                theta_deg: &th,
                d_mm: &[d; 3]
            }),
            vec![1, 2]
        );
        // turned by 30°, the three meet three faces' normals 120° apart... a triangle
        let mut s = Scene::new(Physics {
            mu: 0.0,
            ..Physics::default()
        });
        let tri: Vec<[f64; 2]> = [90.0f64, 210.0, 330.0]
            .iter()
            .map(|a| [500.0 + 30.0 * a.to_radians().cos(), 30.0 * a.to_radians().sin()])
            .collect();
        s.place(&ObjectSpec {
            footprint_mm: tri,
            ..square([500.0, 0.0], 1.0)
        })
        .unwrap();
        // fingertips toward the triangle's edges' midpoints (at 30°, 150°, 270°)
        let th = [0.0, 120.0, 240.0];
        s.arm_moved(
            &PoseMm {
                yaw_deg: 30.0,
                ..pose(100.0)
            },
            Fingertips {
                theta_deg: &th,
                d_mm: &[60.0; 3],
            },
        );
        let d = close(&mut s, &th, 60.0);
        assert!((d - 23.0).abs() < 0.02, "15 mm (the edges' distance) + 8: {d}");
        assert_eq!(
            s.contacts(Fingertips {
                theta_deg: &th,
                d_mm: &[d; 3]
            })
            .len(),
            3
        );
        // one fingertip: it pushes the box toward the hand's centre, nothing jams
        let mut s = scene(0.5);
        let one = [0.0];
        s.arm_moved(
            &PoseMm {
                x_mm: 470.0,
                ..pose(100.0)
            },
            Fingertips {
                theta_deg: &one,
                d_mm: &[60.0],
            },
        );
        assert!(close(&mut s, &one, 60.0) < 10.01);
        let t = s
            .truth(Fingertips {
                theta_deg: &one,
                d_mm: &[9.99],
            })
            .unwrap();
        // the fingertip's disc ends at 470 + 9.99 - 8: the box's right face (20 from its centre)
        assert!((t.x_mm - (470.0 + 9.99 - 8.0 - 20.0)).abs() < 1e-6 && !t.held, "{t:?}");
        // above the box the fingertips pass
        let mut s = scene(0.5);
        s.arm_moved(
            &pose(300.0),
            Fingertips {
                theta_deg: &th,
                d_mm: &[60.0; 3],
            },
        );
        assert!(close(&mut s, &th, 60.0) < 10.01);
    }
}
