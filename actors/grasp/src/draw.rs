//! The drawing of Fig. 4 and Fig. 5 as SVG: the outline, the C-space outline, the
//! contacts with their friction cones, the L_min / L_max − c circles of every digit, the
//! angle discs of eq. (4)–(6), the valid region A, the chosen centre and the hand at its
//! pre-grasp target configuration. Table coordinates (mm, y up) are drawn y-down by
//! flipping the drawing group; text is placed outside the flip.

use crate::GraspObject;
use crate::centre::region::Region;
use crate::select::GraspOutcome;
use svg::Document;
use svg::node::element::path::Data;
use svg::node::element::{Circle, Group, Line, Path, Text};

fn polygon_data(points: &[[f64; 2]]) -> Data {
    let mut d = Data::new();
    for (i, p) in points.iter().enumerate() {
        d = if i == 0 {
            d.move_to((p[0], p[1]))
        } else {
            d.line_to((p[0], p[1]))
        };
    }
    d.close()
}

fn circle(c: [f64; 2], r: f64, stroke: &str, dash: Option<&str>) -> Circle {
    let mut e = Circle::new()
        .set("cx", c[0])
        .set("cy", c[1])
        .set("r", r)
        .set("fill", "none")
        .set("stroke", stroke)
        .set("stroke-width", 0.4);
    if let Some(d) = dash {
        e = e.set("stroke-dasharray", d);
    }
    e
}

fn line(a: [f64; 2], b: [f64; 2], stroke: &str, width: f64) -> Line {
    Line::new()
        .set("x1", a[0])
        .set("y1", a[1])
        .set("x2", b[0])
        .set("y2", b[1])
        .set("stroke", stroke)
        .set("stroke-width", width)
}

/// The SVG document for a chosen grasp.
pub fn draw(object: &GraspObject, outcome: &GraspOutcome, gamma_deg: f64, clearance_mm: f64) -> String {
    let c = &outcome.chosen;
    let n = c.contacts.len();
    let r = object.radius_mm();
    let p = c.centre;
    let mut g = Group::new().set("transform", "scale(1,-1)");
    g = g.add(
        Path::new()
            .set("d", polygon_data(object.outline().vertices()))
            .set("fill", "#d9d9d9")
            .set("stroke", "black")
            .set("stroke-width", 0.6),
    );
    g = g.add(
        Path::new()
            .set("d", polygon_data(object.cspace().vertices()))
            .set("fill", "none")
            .set("stroke", "#555")
            .set("stroke-width", 0.4)
            .set("stroke-dasharray", "2,1.5"),
    );
    // The valid region A.
    match &outcome.region {
        Some(Region::Polygons(shapes)) => {
            for shape in shapes {
                let mut d = Data::new();
                for contour in shape {
                    for (i, q) in contour.iter().enumerate() {
                        d = if i == 0 {
                            d.move_to((q[0], q[1]))
                        } else {
                            d.line_to((q[0], q[1]))
                        };
                    }
                    d = d.close();
                }
                g = g.add(
                    Path::new()
                        .set("d", d)
                        .set("fill", "#4caf50")
                        .set("fill-opacity", 0.45)
                        .set("fill-rule", "evenodd")
                        .set("stroke", "#2e7d32")
                        .set("stroke-width", 0.3),
                );
            }
        }
        Some(Region::Segments(segs)) => {
            for [a, b] in segs {
                g = g.add(line(*a, *b, "#2e7d32", 1.5));
            }
        }
        None => {}
    }
    // Limits and angle discs of every digit.
    let gamma = gamma_deg.to_radians();
    for j in 0..n {
        let f = c.contacts[j].pos();
        let lim = outcome.limits[(j + n - c.thumb) % n];
        g = g.add(circle(f, (lim.hi_mm - clearance_mm).max(0.0), "#1565c0", Some("3,2")));
        if lim.lo_mm > 0.0 {
            g = g.add(circle(f, lim.lo_mm, "#c62828", Some("1,1.5")));
        }
        if n >= 3 {
            let q = c.contacts[(j + 1) % n].pos();
            let (dx, dy) = (q[0] - f[0], q[1] - f[1]);
            let len = dx.hypot(dy);
            let rad = len / (2.0 * gamma.sin());
            let h = rad * gamma.cos();
            let centre = [(f[0] + q[0]) / 2.0 - dy / len * h, (f[1] + q[1]) / 2.0 + dx / len * h];
            g = g.add(circle(centre, rad, "#ef6c00", Some("0.8,0.8")));
        }
    }
    // Contacts: fingertip, touching point, friction cone (drawn outward along ±atan(mu) of n).
    let alpha = object.mu().atan();
    for k in &c.contacts {
        let t = k.touch(r);
        g = g.add(circle(k.pos(), r, "#6a1b9a", None));
        let a = k.ny.atan2(k.nx);
        for s in [-alpha, alpha] {
            let e = [t[0] + 2.5 * r * (a + s).cos(), t[1] + 2.5 * r * (a + s).sin()];
            g = g.add(line(t, e, "#6a1b9a", 0.4));
        }
        g = g.add(
            Circle::new()
                .set("cx", t[0])
                .set("cy", t[1])
                .set("r", 0.8)
                .set("fill", "#6a1b9a"),
        );
    }
    // The hand at its pre-grasp target.
    for i in 0..n {
        let a = (c.yaw_deg + c.target.theta_deg[i]).to_radians();
        let d = c.target.d_mm[i];
        let tip = [p[0] + d * a.cos(), p[1] + d * a.sin()];
        g = g.add(line(p, tip, if i == 0 { "#b71c1c" } else { "black" }, 1.0));
        g = g.add(circle(tip, r, if i == 0 { "#b71c1c" } else { "black" }, None));
    }
    g = g.add(
        Circle::new()
            .set("cx", p[0])
            .set("cy", p[1])
            .set("r", 1.5)
            .set("fill", "black"),
    );

    // View box: everything drawn.
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    let mut grow = |q: [f64; 2], pad: f64| {
        for k in 0..2 {
            lo[k] = lo[k].min(q[k] - pad);
            hi[k] = hi[k].max(q[k] + pad);
        }
    };
    for v in object.cspace().vertices() {
        grow(*v, 5.0);
    }
    for (j, k) in c.contacts.iter().enumerate() {
        grow(k.pos(), outcome.limits[(j + n - c.thumb) % n].hi_mm - clearance_mm);
    }
    let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
    let title = format!(
        "quality {:.4} | centre ({:.1}, {:.1}) | thumb at contact {} | set '{}' | {} presses, {:.1} s",
        c.quality, p[0], p[1], c.thumb, outcome.fingertip_set, c.plan.presses, c.plan.time_s
    );
    let text = Text::new(title)
        .set("x", lo[0] + 2.0)
        .set("y", -hi[1] + 6.0)
        .set("font-size", (w / 60.0).max(3.0))
        .set("font-family", "sans-serif");
    let mut labels = Group::new();
    for (j, k) in c.contacts.iter().enumerate() {
        labels = labels.add(
            Text::new(format!("c{j}"))
                .set("x", k.x + r)
                .set("y", -(k.y + r))
                .set("font-size", 4)
                .set("font-family", "sans-serif"),
        );
    }
    Document::new()
        .set("viewBox", (lo[0], -hi[1], w, h))
        .set("width", 800)
        .set("height", (800.0 * h / w).round())
        .add(g)
        .add(labels)
        .add(text)
        .to_string()
}
