//! The cell's geometry (`[cell_geometry]`) and the arm's workspace, hand geometry and
//! motion limits (`[arm]`) of `config/cell.toml`.
//!
//! Frames. The *table frame* is the camera calibration's: x and y on the table, angles
//! counter-clockwise seen from above, z up from the floor the table stands on. Every
//! position in these tables is in the table frame except the arm's workspace, which is
//! in the *base frame*: the robot base's, placed in the table frame by
//! [`CellGeometry::base`]. A hand pose is the hand centre `(x, y, z)` (z is the height
//! of the knobs' plane) and the yaw of the thumb's direction.
//!
//! Faces. Walls, the robot's base and fixtures are vertical faces: a segment in the top
//! view with a height range. The free side of a face is on the left when walking from
//! `from_mm` to `to_mm`; a face with `press = true` can be pressed against (report §V:
//! "a nearby wall, or the robotic arm base").

use serde::{Deserialize, Serialize};

/// A pose in the table frame: the hand centre and the thumb's yaw.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PoseMm {
    /// x of the hand centre, mm.
    pub x_mm: f64,
    /// y of the hand centre, mm.
    pub y_mm: f64,
    /// Height of the knobs' plane, mm.
    pub z_mm: f64,
    /// Direction of the thumb, degrees counter-clockwise from the x axis.
    pub yaw_deg: f64,
}

/// A planar frame placed in another: origin and rotation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Frame2 {
    /// x of the origin, mm.
    pub x_mm: f64,
    /// y of the origin, mm.
    pub y_mm: f64,
    /// Rotation, degrees counter-clockwise.
    pub yaw_deg: f64,
}

/// What a face belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaceKind {
    /// A wall of the cell.
    Wall,
    /// A side of the robot's base.
    Base,
    /// Any other fixture (a post, a tray's rim, ...).
    Fixture,
}

/// A vertical face: a segment of the top view with a height range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Face {
    /// Unique name, used in `press_face` and in errors.
    pub name: String,
    /// Kind of face.
    pub kind: FaceKind,
    /// One end `[x, y]`, mm.
    pub from_mm: [f64; 2],
    /// Other end `[x, y]`, mm; the free side is on the left of `from -> to`.
    pub to_mm: [f64; 2],
    /// Height range `[lo, hi]`, mm.
    pub z_mm: [f64; 2],
    /// Whether a knob may be pressed against it.
    #[serde(default)]
    pub press: bool,
}

/// An axis-aligned rectangle of the table, mm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZoneMm {
    /// Lower corner `[x, y]`.
    pub min_mm: [f64; 2],
    /// Upper corner `[x, y]`.
    pub max_mm: [f64; 2],
}

/// `[cell_geometry]`: frames, table, faces, the pick-up zone and the drop-off pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CellGeometry {
    /// The robot base frame placed in the table frame.
    pub base: Frame2,
    /// Height of the table's top, mm.
    pub table_height_mm: f64,
    /// The pose from which the camera photographs the pick-up zone (the arm's rest pose).
    pub photo_pose: PoseMm,
    /// Where objects are picked up.
    pub pickup_zone: ZoneMm,
    /// The pose at which a grasped object is put down (knobs' plane height).
    pub drop_off: PoseMm,
    /// The face to press against; empty: the nearest usable one.
    pub press_face: String,
    /// Walls, base sides and fixtures.
    pub faces: Vec<Face>,
}

impl Default for CellGeometry {
    fn default() -> Self {
        let face = |name: &str, kind, from_mm, to_mm, z_mm, press| Face {
            name: name.into(),
            kind,
            from_mm,
            to_mm,
            z_mm,
            press,
        };
        Self {
            base: Frame2::default(),
            table_height_mm: 0.0,
            photo_pose: PoseMm {
                x_mm: 500.0,
                y_mm: 0.0,
                z_mm: 450.0,
                yaw_deg: 0.0,
            },
            pickup_zone: ZoneMm {
                min_mm: [350.0, -150.0],
                max_mm: [650.0, 150.0],
            },
            drop_off: PoseMm {
                x_mm: 0.0,
                y_mm: 550.0,
                z_mm: 200.0,
                yaw_deg: 90.0,
            },
            press_face: String::new(),
            faces: vec![
                face(
                    "south_wall",
                    FaceKind::Wall,
                    [-400.0, -520.0],
                    [800.0, -520.0],
                    [0.0, 600.0],
                    true,
                ),
                face(
                    "west_wall",
                    FaceKind::Wall,
                    [-520.0, 600.0],
                    [-520.0, -520.0],
                    [0.0, 600.0],
                    true,
                ),
                face(
                    "base_south",
                    FaceKind::Base,
                    [120.0, -120.0],
                    [-120.0, -120.0],
                    [0.0, 250.0],
                    true,
                ),
                face(
                    "base_east",
                    FaceKind::Base,
                    [120.0, 120.0],
                    [120.0, -120.0],
                    [0.0, 250.0],
                    true,
                ),
                face(
                    "base_north",
                    FaceKind::Base,
                    [-120.0, 120.0],
                    [120.0, 120.0],
                    [0.0, 250.0],
                    true,
                ),
                face(
                    "base_west",
                    FaceKind::Base,
                    [-120.0, -120.0],
                    [-120.0, 120.0],
                    [0.0, 250.0],
                    true,
                ),
            ],
        }
    }
}

/// `[arm.hand]`: the hand's top-view geometry (report §II, Fig. 3).
///
/// Every digit is a module of width `module_width_mm` reaching radially from the body
/// (a disc of `body_radius_mm`) to `module_length_mm`; a finger's knob (the thumb's
/// encoder housing, same size) is a disc of `knob_radius_mm` whose outer tip is
/// `knob_mm` from the centre, so it protrudes `knob_mm - module_length_mm` beyond the
/// module. Pushing the knob in by `press_depth_mm` disengages the finger. The
/// fingertip, a cylinder of `fingertip_radius_mm` hanging `fingertip_length_mm` below
/// the modules, sits at the digit's extension `d`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HandGeometry {
    /// Radius of the central body, mm.
    pub body_radius_mm: f64,
    /// Distance of a knob's tip from the hand centre, released, mm.
    pub knob_mm: f64,
    /// Radius of the knob, mm.
    pub knob_radius_mm: f64,
    /// Depth the knob is pushed in to disengage the finger, mm.
    pub press_depth_mm: f64,
    /// Outer end of a module from the hand centre, mm.
    pub module_length_mm: f64,
    /// Width of a module, mm.
    pub module_width_mm: f64,
    /// Height of the modules (centred on the knobs' plane), mm.
    pub module_height_mm: f64,
    /// Angular wedge of a digit on the body, degrees (45 in the report).
    pub wedge_deg: f64,
    /// Fingertip radius, mm.
    pub fingertip_radius_mm: f64,
    /// Length of the fingertip below the modules, mm.
    pub fingertip_length_mm: f64,
}

impl Default for HandGeometry {
    fn default() -> Self {
        Self {
            body_radius_mm: 40.0,
            knob_mm: 150.0,
            knob_radius_mm: 6.0,
            press_depth_mm: 4.0,
            module_length_mm: 140.0,
            module_width_mm: 30.0,
            module_height_mm: 40.0,
            wedge_deg: 45.0,
            fingertip_radius_mm: 8.0,
            fingertip_length_mm: 60.0,
        }
    }
}

/// `[arm]`: the arm's workspace, clearances and motion limits, and the hand's geometry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArmSection {
    /// Reach annulus `[min, max]`: horizontal distance of the hand centre from the base
    /// axis, mm (base frame).
    pub reach_mm: [f64; 2],
    /// Height range of the hand (knobs' plane), mm (table frame heights).
    pub z_mm: [f64; 2],
    /// Wrist yaw range in the base frame, degrees (may exceed one turn).
    pub yaw_deg: [f64; 2],
    /// Cruise speed of the hand centre, mm/s.
    pub linear_mm_s: f64,
    /// Acceleration of the hand centre, mm/s².
    pub linear_mm_s2: f64,
    /// Cruise speed of the wrist yaw, deg/s.
    pub yaw_deg_s: f64,
    /// Acceleration of the wrist yaw, deg/s².
    pub yaw_deg_s2: f64,
    /// Speed of the contact and press moves (knob to the face and in), mm/s.
    pub press_mm_s: f64,
    /// Wrist yaw speed while a knob is held against a face (a rotate), deg/s.
    pub rotate_deg_s: f64,
    /// Gap between a knob and its face at the approach pose, mm.
    pub approach_mm: f64,
    /// Gap every part keeps from faces and objects, except the pressed knob and the
    /// fingertips closing on an object, mm.
    pub min_gap_mm: f64,
    /// Height of the approach above an object and of the lift, mm.
    pub lift_mm: f64,
    /// How far the fingertips stand open beyond the grasp configuration before closing, mm.
    pub grasp_open_mm: f64,
    /// The hand's geometry.
    pub hand: HandGeometry,
}

impl Default for ArmSection {
    fn default() -> Self {
        Self {
            reach_mm: [250.0, 900.0],
            z_mm: [60.0, 700.0],
            yaw_deg: [-400.0, 400.0],
            linear_mm_s: 250.0,
            linear_mm_s2: 500.0,
            yaw_deg_s: 90.0,
            yaw_deg_s2: 180.0,
            press_mm_s: 20.0,
            rotate_deg_s: 30.0,
            approach_mm: 15.0,
            min_gap_mm: 2.0,
            lift_mm: 60.0,
            grasp_open_mm: 15.0,
            hand: HandGeometry::default(),
        }
    }
}

/// The first field that is not valid, named `table.key`, with its value and the rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field} = {value}: {rule}")]
pub struct GeometryError {
    /// `table.key` (e.g. `arm.hand.knob_mm`, `cell_geometry.faces[2].z_mm`).
    pub field: String,
    /// The value given, as text.
    pub value: String,
    /// What it must satisfy.
    pub rule: String,
}

fn bad(field: impl Into<String>, value: impl std::fmt::Debug, rule: impl Into<String>) -> GeometryError {
    GeometryError {
        field: field.into(),
        value: format!("{value:?}"),
        rule: rule.into(),
    }
}

fn positive(field: &str, v: f64) -> Result<(), GeometryError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(bad(field, v, "must be a positive finite number"))
    }
}

fn finite(field: &str, v: &[f64]) -> Result<(), GeometryError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(bad(field, v, "must be finite"))
    }
}

fn range(field: &str, r: [f64; 2]) -> Result<(), GeometryError> {
    if r.iter().all(|x| x.is_finite()) && r[0] < r[1] {
        Ok(())
    } else {
        Err(bad(field, r, "must be finite with lo < hi"))
    }
}

impl CellGeometry {
    /// A point of the camera's table frame in the cell's table frame. The camera's
    /// calibration (`cellctl calibrate`, the bundled images' metadata) measures the
    /// table plane in the camera's own frame: origin under the camera at
    /// [`photo_pose`](Self::photo_pose), axes turned by its yaw. So
    /// `p_table = (x, y)_photo + R(yaw_photo) p_camera`, the rigid motion the polygon
    /// actor applies to every outline and the simulated world to every object it places
    /// for the camera ([`camera_frame`](Self::camera_frame)).
    pub fn camera_to_table(&self, p: [f64; 2]) -> [f64; 2] {
        let [x, y, yaw] = self.camera_frame();
        let (s, c) = yaw.to_radians().sin_cos();
        [x + c * p[0] - s * p[1], y + s * p[0] + c * p[1]]
    }

    /// The inverse of [`camera_to_table`](Self::camera_to_table): a point of the cell's
    /// table frame in the camera's (to draw a journaled outline over its image).
    pub fn table_to_camera(&self, p: [f64; 2]) -> [f64; 2] {
        let [x, y, yaw] = self.camera_frame();
        let (s, c) = yaw.to_radians().sin_cos();
        let (dx, dy) = (p[0] - x, p[1] - y);
        [c * dx + s * dy, -s * dx + c * dy]
    }

    /// The camera's table frame in the cell's: `[x_mm, y_mm, yaw_deg]` of its origin and
    /// axes (see [`camera_to_table`](Self::camera_to_table)).
    pub fn camera_frame(&self) -> [f64; 3] {
        [self.photo_pose.x_mm, self.photo_pose.y_mm, self.photo_pose.yaw_deg]
    }

    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), GeometryError> {
        let b = &self.base;
        finite("cell_geometry.base", &[b.x_mm, b.y_mm, b.yaw_deg])?;
        finite("cell_geometry.table_height_mm", &[self.table_height_mm])?;
        for (name, p) in [("photo_pose", &self.photo_pose), ("drop_off", &self.drop_off)] {
            finite(&format!("cell_geometry.{name}"), &[p.x_mm, p.y_mm, p.z_mm, p.yaw_deg])?;
        }
        let z = &self.pickup_zone;
        for k in 0..2 {
            range(&format!("cell_geometry.pickup_zone[{k}]"), [z.min_mm[k], z.max_mm[k]])?;
        }
        for (i, f) in self.faces.iter().enumerate() {
            let field = |key: &str| format!("cell_geometry.faces[{i}].{key}");
            if f.name.is_empty() || self.faces[..i].iter().any(|g| g.name == f.name) {
                return Err(bad(field("name"), &f.name, "must be non-empty and unique"));
            }
            finite(&field("from_mm"), &f.from_mm)?;
            finite(&field("to_mm"), &f.to_mm)?;
            let len = (f.to_mm[0] - f.from_mm[0]).hypot(f.to_mm[1] - f.from_mm[1]);
            if len < 1.0 {
                return Err(bad(field("to_mm"), f.to_mm, "a face is at least 1 mm long"));
            }
            range(&field("z_mm"), f.z_mm)?;
        }
        if !self.press_face.is_empty() {
            match self.faces.iter().find(|f| f.name == self.press_face) {
                None => {
                    return Err(bad(
                        "cell_geometry.press_face",
                        &self.press_face,
                        "names no face of cell_geometry.faces",
                    ));
                }
                Some(f) if !f.press => {
                    return Err(bad(
                        "cell_geometry.press_face",
                        &self.press_face,
                        "that face has press = false",
                    ));
                }
                Some(_) => {}
            }
        }
        Ok(())
    }
}

impl ArmSection {
    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), GeometryError> {
        range("arm.reach_mm", self.reach_mm)?;
        if self.reach_mm[0] < 0.0 {
            return Err(bad("arm.reach_mm", self.reach_mm, "the inner radius must be >= 0"));
        }
        range("arm.z_mm", self.z_mm)?;
        range("arm.yaw_deg", self.yaw_deg)?;
        for (k, v) in [
            ("linear_mm_s", self.linear_mm_s),
            ("linear_mm_s2", self.linear_mm_s2),
            ("yaw_deg_s", self.yaw_deg_s),
            ("yaw_deg_s2", self.yaw_deg_s2),
            ("press_mm_s", self.press_mm_s),
            ("rotate_deg_s", self.rotate_deg_s),
            ("approach_mm", self.approach_mm),
            ("min_gap_mm", self.min_gap_mm),
            ("lift_mm", self.lift_mm),
            ("grasp_open_mm", self.grasp_open_mm),
        ] {
            positive(&format!("arm.{k}"), v)?;
        }
        let h = &self.hand;
        for (k, v) in [
            ("body_radius_mm", h.body_radius_mm),
            ("knob_mm", h.knob_mm),
            ("knob_radius_mm", h.knob_radius_mm),
            ("press_depth_mm", h.press_depth_mm),
            ("module_length_mm", h.module_length_mm),
            ("module_width_mm", h.module_width_mm),
            ("module_height_mm", h.module_height_mm),
            ("wedge_deg", h.wedge_deg),
            ("fingertip_radius_mm", h.fingertip_radius_mm),
            ("fingertip_length_mm", h.fingertip_length_mm),
        ] {
            positive(&format!("arm.hand.{k}"), v)?;
        }
        if h.module_length_mm <= h.body_radius_mm {
            return Err(bad(
                "arm.hand.module_length_mm",
                h.module_length_mm,
                format!("must exceed arm.hand.body_radius_mm = {}", h.body_radius_mm),
            ));
        }
        if h.module_width_mm >= 2.0 * h.body_radius_mm {
            return Err(bad(
                "arm.hand.module_width_mm",
                h.module_width_mm,
                format!("must be narrower than the body (2 x {} mm)", h.body_radius_mm),
            ));
        }
        if h.wedge_deg > 180.0 {
            return Err(bad("arm.hand.wedge_deg", h.wedge_deg, "must be at most 180"));
        }
        // At the press pose the module's end must still keep min_gap from the face.
        let protrusion = h.knob_mm - h.module_length_mm;
        if protrusion < h.press_depth_mm + self.min_gap_mm {
            return Err(bad(
                "arm.hand.knob_mm",
                h.knob_mm,
                format!(
                    "the knob must protrude beyond the module (module_length_mm = {}) by at least press_depth_mm + min_gap_mm = {}",
                    h.module_length_mm,
                    h.press_depth_mm + self.min_gap_mm
                ),
            ));
        }
        if 2.0 * h.knob_radius_mm > h.module_width_mm {
            return Err(bad(
                "arm.hand.knob_radius_mm",
                h.knob_radius_mm,
                "the knob must fit the module's width",
            ));
        }
        Ok(())
    }

    /// Largest distance of any part of the hand from its centre (knob tips), mm.
    pub fn hand_extent_mm(&self) -> f64 {
        let h = &self.hand;
        let corner = h.module_length_mm.hypot(h.module_width_mm / 2.0);
        corner.max(h.knob_mm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        CellGeometry::default().validate().unwrap();
        ArmSection::default().validate().unwrap();
    }

    #[test]
    fn errors_name_the_field() {
        let mut a = ArmSection::default();
        a.hand.knob_mm = 142.0;
        let e = a.validate().unwrap_err();
        assert_eq!(e.field, "arm.hand.knob_mm", "{e}");
        let a = ArmSection {
            yaw_deg_s2: 0.0,
            ..ArmSection::default()
        };
        assert_eq!(a.validate().unwrap_err().field, "arm.yaw_deg_s2");
        let mut g = CellGeometry::default();
        g.faces[1].z_mm = [5.0, 5.0];
        assert_eq!(g.validate().unwrap_err().field, "cell_geometry.faces[1].z_mm");
        let mut g = CellGeometry::default();
        g.faces[2].name = "south_wall".into();
        assert_eq!(g.validate().unwrap_err().field, "cell_geometry.faces[2].name");
        let g = CellGeometry {
            press_face: "north_wall".into(),
            ..CellGeometry::default()
        };
        let e = g.validate().unwrap_err().to_string();
        assert!(
            e.contains("cell_geometry.press_face") && e.contains("north_wall"),
            "{e}"
        );
    }
}
