//! Contacts and their primitive wrenches (report §III-A).
//!
//! A contact is a fingertip centre `p` on the C-space outline with the object's
//! outward unit normal `n` there; the finger touches the object at `t = p - r n` and
//! pushes along `-n`. With Coulomb friction `mu` the force lies in the cone of
//! half-angle `atan(mu)` about `-n`, linearised by its two edge unit forces
//! `f± = R(±atan mu) (-n)`. A planar wrench is `(fx, fy, tau / rho)` with
//! `tau = (t - c) × f` about the outline's area centroid `c` and `rho` the torque scale.

use serde::{Deserialize, Serialize};

/// One contact: fingertip centre and the object's outward unit normal there, mm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    /// Fingertip centre x, mm (on the C-space outline).
    pub x: f64,
    /// Fingertip centre y, mm.
    pub y: f64,
    /// Outward unit normal of the object at the touching point, x.
    pub nx: f64,
    /// Outward unit normal, y.
    pub ny: f64,
}

impl Contact {
    /// The fingertip centre `(x, y)`.
    pub fn pos(&self) -> [f64; 2] {
        [self.x, self.y]
    }

    /// The touching point `(x, y) - r (nx, ny)`.
    pub fn touch(&self, radius_mm: f64) -> [f64; 2] {
        [self.x - radius_mm * self.nx, self.y - radius_mm * self.ny]
    }
}

/// Where wrenches are expressed: torque origin, torque scale, fingertip radius, friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrenchFrame {
    /// Torque origin (the outline's area centroid), mm.
    pub centroid: [f64; 2],
    /// Torque scale rho, mm.
    pub rho_mm: f64,
    /// Fingertip radius r, mm.
    pub radius_mm: f64,
    /// Friction coefficient mu.
    pub mu: f64,
}

/// A planar wrench `(fx, fy, tau / rho)`.
pub type Wrench = [f64; 3];

impl WrenchFrame {
    /// The wrench of the unit force `f` applied at the contact's touching point.
    #[inline]
    pub fn wrench(&self, c: &Contact, f: [f64; 2]) -> Wrench {
        let t = c.touch(self.radius_mm);
        let (rx, ry) = (t[0] - self.centroid[0], t[1] - self.centroid[1]);
        [f[0], f[1], (rx * f[1] - ry * f[0]) / self.rho_mm]
    }

    /// `(sin, cos)` of the cone half-angle `atan(mu)`: `(mu, 1) / sqrt(1 + mu²)`.
    #[inline]
    pub fn cone_sin_cos(&self) -> (f64, f64) {
        let k = 1.0 / (1.0 + self.mu * self.mu).sqrt();
        (self.mu * k, k)
    }

    /// The two friction-cone edge wrenches of a contact (the primitive wrenches).
    #[inline]
    pub fn edge_wrenches(&self, c: &Contact) -> [Wrench; 2] {
        self.edge_wrenches_with(c, self.cone_sin_cos())
    }

    /// [`Self::edge_wrenches`] with the cone's `(sin, cos)` computed once by the caller.
    #[inline]
    fn edge_wrenches_with(&self, c: &Contact, (s, co): (f64, f64)) -> [Wrench; 2] {
        let (ux, uy) = (-c.nx, -c.ny);
        let plus = [co * ux - s * uy, s * ux + co * uy];
        let minus = [co * ux + s * uy, -s * ux + co * uy];
        [self.wrench(c, plus), self.wrench(c, minus)]
    }

    /// The normal and tangential unit-force wrenches of a contact (the contact's two
    /// columns of the grasp matrix G of a frictional point contact).
    #[inline]
    pub fn basis_wrenches(&self, c: &Contact) -> [Wrench; 2] {
        let (ux, uy) = (-c.nx, -c.ny);
        [self.wrench(c, [ux, uy]), self.wrench(c, [-uy, ux])]
    }
}

/// Up to 8 contacts' primitive wrenches on the stack (`2n` of them).
#[derive(Debug, Clone, Copy)]
pub struct EdgeWrenches {
    buf: [Wrench; 16],
    len: usize,
}

impl EdgeWrenches {
    /// The edge wrenches of `contacts` (at most 8).
    #[inline]
    pub fn new(frame: &WrenchFrame, contacts: &[Contact]) -> Self {
        assert!(contacts.len() <= 8, "at most 8 contacts");
        let mut buf = [[0.0; 3]; 16];
        let cone = frame.cone_sin_cos();
        for (i, c) in contacts.iter().enumerate() {
            let [a, b] = frame.edge_wrenches_with(c, cone);
            buf[2 * i] = a;
            buf[2 * i + 1] = b;
        }
        Self {
            buf,
            len: 2 * contacts.len(),
        }
    }

    /// The wrenches, two per contact (contact `i`'s are `2i` and `2i + 1`).
    #[inline]
    pub fn as_slice(&self) -> &[Wrench] {
        &self.buf[..self.len]
    }
}

#[inline]
pub(crate) fn sub(a: Wrench, b: Wrench) -> Wrench {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
pub(crate) fn cross(a: Wrench, b: Wrench) -> Wrench {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
pub(crate) fn dot(a: Wrench, b: Wrench) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edge_wrenches_of_a_contact_on_the_left_of_a_square() {
        // Touching point (-1, 0), normal (-1, 0): force pushes +x, edges at ±45° for mu = 1.
        let f = WrenchFrame {
            centroid: [0.0, 0.0],
            rho_mm: 2.0,
            radius_mm: 1.0,
            mu: 1.0,
        };
        let c = Contact {
            x: -2.0,
            y: 0.0,
            nx: -1.0,
            ny: 0.0,
        };
        let [a, b] = f.edge_wrenches(&c);
        let h = 0.5f64.sqrt();
        for (w, e) in [(a, [h, h, -h / 2.0]), (b, [h, -h, h / 2.0])] {
            for k in 0..3 {
                assert!((w[k] - e[k]).abs() < 1e-12, "{w:?} vs {e:?}");
            }
        }
    }
}
