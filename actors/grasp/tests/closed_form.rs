//! Closed-form quality values: antipodal contacts on a square and a disc, three contacts
//! on an equilateral triangle, and grasps without force closure.

use grasp::quality::closure::force_closure;
use grasp::quality::epsilon::ball_radius_baseline;
use grasp::quality::epsilon_inf::ball_radius_inf_baseline;
use grasp::sampling::contact_at;
use grasp::{Contact, EdgeWrenches, GraspObject, Measure, Rejection};
use shared::Outline;
use std::f64::consts::PI;

const R: f64 = 5.0;

fn square(a: f64, mu: f64) -> GraspObject {
    let o = Outline::new(vec![[-a, -a], [a, -a], [a, a], [-a, a]]).unwrap();
    GraspObject::new(o, R, mu).unwrap()
}

fn disc(radius: f64, mu: f64) -> GraspObject {
    let v = (0..64)
        .map(|k| {
            let t = 2.0 * PI * k as f64 / 64.0;
            [radius * t.cos(), radius * t.sin()]
        })
        .collect();
    GraspObject::new(Outline::new(v).unwrap(), R, mu).unwrap()
}

/// The contact whose touching point is `t` with outward normal `n`.
fn at(obj: &GraspObject, t: [f64; 2], n: [f64; 2]) -> Contact {
    contact_at(obj, [t[0] + R * n[0], t[1] + R * n[1]])
}

/// epsilon of two antipodal contacts at distance a from the centroid (closed form: the
/// four wrenches are alternate corners of the box [±c]×[±s]×[±k], k = s a / rho, whose
/// tetrahedron has all faces at distance 1 / sqrt(1/c² + 1/s² + 1/k²)).
fn antipodal_epsilon(mu: f64, a: f64, rho: f64) -> f64 {
    let (s, c) = mu.atan().sin_cos();
    let k = s * a / rho;
    1.0 / (1.0 / (c * c) + 1.0 / (s * s) + 1.0 / (k * k)).sqrt()
}

#[test]
fn antipodal_square() {
    for mu in [0.2, 0.5, 1.0] {
        let a = 20.0;
        let obj = square(a, mu);
        assert!((obj.rho_mm() - a * 2f64.sqrt()).abs() < 1e-12);
        let c = [at(&obj, [-a, 0.0], [-1.0, 0.0]), at(&obj, [a, 0.0], [1.0, 0.0])];
        let f = obj.frame(mu);
        assert_eq!(force_closure(&f, &c), Ok(()));
        let expect = antipodal_epsilon(mu, a, obj.rho_mm());
        let eps = Measure::Epsilon.implementation().score(&f, &c);
        assert!((eps - expect).abs() < 1e-9, "mu {mu}: {eps} vs {expect}");
        let w = EdgeWrenches::new(&f, &c);
        assert!((ball_radius_baseline(w.as_slice()) - expect).abs() < 1e-9);
        let inf = Measure::EpsilonInf.implementation().score(&f, &c);
        assert!((inf - ball_radius_inf_baseline(w.as_slice())).abs() < 1e-9);
        assert!(inf >= eps - 1e-12, "the L-inf space contains the L1 space");
        // G Gᵀ = diag(2, 2, 2 (a/rho)²) = diag(2, 2, 1).
        let vol = Measure::EllipsoidVolume.implementation().score(&f, &c);
        assert!((vol - 2.0).abs() < 1e-9, "{vol}");
        let sv = Measure::EllipsoidMinSv.implementation().score(&f, &c);
        assert!((sv - 1.0).abs() < 1e-9, "{sv}");
    }
}

#[test]
fn antipodal_disc() {
    let (radius, mu) = (30.0, 0.4);
    let obj = disc(radius, mu);
    assert!((obj.rho_mm() - radius).abs() < 1e-9);
    let c = [
        at(&obj, [-radius, 0.0], [-1.0, 0.0]),
        at(&obj, [radius, 0.0], [1.0, 0.0]),
    ];
    let eps = Measure::Epsilon.implementation().score(&obj.frame(mu), &c);
    let expect = antipodal_epsilon(mu, radius, radius);
    assert!((eps - expect).abs() < 1e-9, "{eps} vs {expect}");
}

#[test]
fn three_contacts_on_an_equilateral_triangle() {
    // Inradius a, circumradius 2a = rho; contacts at the edge midpoints.
    let (a, mu) = (15.0, 0.5);
    let verts: Vec<[f64; 2]> = (0..3)
        .map(|k| {
            let t = PI / 2.0 + 2.0 * PI * k as f64 / 3.0;
            [2.0 * a * t.cos(), 2.0 * a * t.sin()]
        })
        .collect();
    let obj = GraspObject::new(Outline::new(verts.clone()).unwrap(), R, mu).unwrap();
    assert!((obj.rho_mm() - 2.0 * a).abs() < 1e-9);
    let c: Vec<Contact> = (0..3)
        .map(|k| {
            let (p, q) = (verts[k], verts[(k + 1) % 3]);
            let m = [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0];
            at(&obj, m, [m[0] / a, m[1] / a])
        })
        .collect();
    // The six wrenches are two triangles at heights ±h = ±s a / rho, twisted by 2α: a
    // twisted prism whose top/bottom faces lie at distance h and whose side faces lie at
    // d / sqrt(1 + nz²), d = (1/2 + cos β) / 2, nz = (cos β - 1/2) / (2h), β = 2α - 60°.
    let alpha = mu.atan();
    let h = alpha.sin() * a / (2.0 * a);
    let beta = 2.0 * alpha - PI / 3.0;
    let nz = (beta.cos() - 0.5) / (2.0 * h);
    let side = (0.5 + beta.cos()) / 2.0 / (1.0 + nz * nz).sqrt();
    let expect = h.min(side);
    let f = obj.frame(mu);
    let eps = Measure::Epsilon.implementation().score(&f, &c);
    assert!((eps - expect).abs() < 1e-9, "{eps} vs {expect}");
    // mu = 1 (cones 90° wide, still narrower than the 120° between contacts).
    let alpha = 1.0f64.atan();
    let h = alpha.sin() / 2.0;
    let beta = 2.0 * alpha - PI / 3.0;
    let nz = (beta.cos() - 0.5) / (2.0 * h);
    let side = (0.5 + beta.cos()) / 2.0 / (1.0 + nz * nz).sqrt();
    let eps2 = Measure::Epsilon.implementation().score(&obj.frame(1.0), &c);
    assert!((eps2 - h.min(side)).abs() < 1e-9, "{eps2} vs {}", h.min(side));
    assert!(eps2 > eps, "more friction, better grasp");
}

#[test]
fn grasps_without_force_closure_score_zero() {
    let obj = square(20.0, 0.5);
    let f = obj.frame(0.5);
    // Both fingers on the same side.
    let same = [at(&obj, [20.0, -5.0], [1.0, 0.0]), at(&obj, [20.0, 5.0], [1.0, 0.0])];
    assert_eq!(force_closure(&f, &same), Err(Rejection::ForcesDoNotSpan));
    // Frictionless antipodal: cannot resist tangential forces.
    let anti = [at(&obj, [-20.0, 0.0], [-1.0, 0.0]), at(&obj, [20.0, 0.0], [1.0, 0.0])];
    assert_eq!(force_closure(&obj.frame(0.0), &anti), Err(Rejection::ForcesDoNotSpan));
    // Forces span the plane but the torques do not balance: offset "antipodal" contacts
    // on opposite sides with tiny friction.
    let skew = [
        at(&obj, [-20.0, 15.0], [-1.0, 0.0]),
        at(&obj, [20.0, -15.0], [1.0, 0.0]),
    ];
    let fs = obj.frame(0.1);
    assert_eq!(force_closure(&fs, &skew), Err(Rejection::NoForceClosure));
    for m in Measure::ALL {
        assert_eq!(m.implementation().score(&f, &same), 0.0, "{m}");
        assert_eq!(m.implementation().score(&fs, &skew), 0.0, "{m}");
    }
}

#[test]
fn measures_are_selectable_by_name() {
    for m in Measure::ALL {
        assert_eq!(Measure::from_name(m.name()), Some(m));
        assert_eq!(m.name().parse::<Measure>(), Ok(m));
    }
    assert!("volume".parse::<Measure>().unwrap_err().contains("epsilon-inf"));
}
