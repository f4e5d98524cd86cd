//! Homing from 100 seeded random unknown configurations (2 to 5 digits, a finger left
//! pressed with its angle unknown in some): the believed configuration must end equal
//! to the world's within the encoder resolution.
mod common;
use common::*;
use hand::Belief;
use hand::homing::{HomingOptions, home};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shared::{HandConfig, HandSpec};

fn random_config(spec: &HandSpec, rng: &mut impl Rng) -> HandConfig {
    let n = spec.digits();
    let g = spec.gamma_deg();
    let mut theta = vec![0.0];
    for j in 1..n {
        let lo = theta[j - 1] + g;
        let hi = 360.0 - g * (n - j) as f64;
        theta.push(
            rng.gen_range(lo..=hi.max(lo))
                .min(lo + (hi - lo) * rng.gen_range(0.0..1.0)),
        );
    }
    let d = (0..n)
        .map(|k| {
            let l = spec.limits(k);
            rng.gen_range(l.lo_mm..=l.hi_mm)
        })
        .collect();
    HandConfig::new(theta, d)
}

#[test]
fn homing_from_100_random_configurations() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let res = 1.0 / 50.0 + 1e-9;
    let (mut total_turns, mut total_presses, mut max_turns) = (0, 0, 0);
    let mut cases = 0;
    for digits in [2usize, 3, 4, 5] {
        let gamma = if digits == 5 { 45.0 } else { 60.0 };
        let spec = HandSpec::uniform(digits, [40.0, 120.0], [35.0, 125.0], gamma).unwrap();
        let first = random_config(&spec, &mut rng);
        let r = rig(spec.clone(), first, "", 100 + digits as u64, 3000.0);
        let mut d = r.volatile();
        for case in 0..25 {
            let q = random_config(&spec, &mut rng);
            // an interrupted rotation: the arm still holds a finger whose angle is unknown
            let interrupted = rng.gen_bool(0.4).then(|| rng.gen_range(1..digits));
            r.world.place(&q, interrupted);
            let mut b = Belief::unknown(digits);
            for j in 1..digits {
                if Some(j) != interrupted {
                    b.theta_deg[j] = Some(q.theta_deg[j]);
                }
            }
            d.assume(b).unwrap();
            let rep = home(&mut d, &mut WorldArm(&r.world), &HomingOptions::default())
                .unwrap_or_else(|e| panic!("{digits} digits, case {case}, from {q:?}: {e}"));
            total_turns += rep.turns;
            total_presses += rep.presses;
            max_turns = max_turns.max(rep.turns);
            let t = r.world.truth();
            assert!(
                close(&t.d_mm, &d.belief().d_mm, res),
                "{digits} digits, case {case}: believed {:?}, truly {t:?}",
                d.belief()
            );
            assert!(
                close(&t.theta_deg, &d.belief().theta_deg, 1e-6),
                "{:?} vs {t:?}",
                d.belief()
            );
            assert_eq!(t.pressed, None);
            if let Some(j) = interrupted {
                assert_eq!(rep.angles, vec![j]);
                assert!(
                    (t.theta_deg[j] - q.theta_deg[j]).abs() < 1e-9,
                    "the finger is put back where it was"
                );
            }
            cases += 1;
        }
    }
    assert_eq!(cases, 100);
    eprintln!(
        "homing: 100 configurations, {total_turns} turns and {total_presses} presses in all, at most {max_turns} turns"
    );
}
