//! Seeded random planning problems, for benchmarks and comparisons (`cellctl plan-suite`).
//!
//! A problem of the suite is a hand like the report's: one thumb range and one range shared
//! by every finger (the finger modules are identical), each drawn around `config/hand.toml`'s
//! (thumb `[40, 120]`, fingers `[35, 125]` mm): lower limit in `[30, 50]` mm, width in
//! `[60, 100]` mm; gamma 45° (or `360/n` when n digits do not fit); start and target angles
//! with every gap at least gamma and the slack shared at random; extensions uniform inside
//! the limits. The same seed gives the same problems.

use crate::Problem;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use shared::{HandConfig, HandSpec};

/// `count` problems with `digits` digits from `seed`.
pub fn problems(seed: u64, digits: usize, count: usize) -> Vec<Problem> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (digits as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    (0..count).map(|_| problem(&mut rng, digits)).collect()
}

fn problem(rng: &mut ChaCha8Rng, n: usize) -> Problem {
    let gamma = 45.0f64.min(360.0 / n as f64);
    let range = |rng: &mut ChaCha8Rng| {
        let lo: f64 = rng.gen_range(30.0..50.0);
        [lo, lo + rng.gen_range(60.0..100.0)]
    };
    let (thumb, finger) = (range(rng), range(rng));
    let hand = HandSpec::uniform(n, thumb, finger, gamma).expect("suite limits are valid");
    let config = |rng: &mut ChaCha8Rng| {
        let theta = angles(rng, n, gamma);
        let d = hand
            .all_limits()
            .iter()
            .map(|l| rng.gen_range(l.lo_mm..=l.hi_mm))
            .collect();
        HandConfig::new(theta, d)
    };
    let start = config(rng);
    let target = config(rng);
    Problem { hand, start, target }
}

/// Angles from 0 with every gap (the last one to 360° included) at least `gamma`.
fn angles(rng: &mut ChaCha8Rng, n: usize, gamma: f64) -> Vec<f64> {
    let w: Vec<f64> = (0..n).map(|_| rng.r#gen::<f64>() + 1e-9).collect();
    let total: f64 = w.iter().sum();
    let slack = 360.0 - n as f64 * gamma;
    let mut theta = vec![0.0];
    for k in 1..n {
        theta.push(theta[k - 1] + gamma + slack * w[k - 1] / total);
    }
    theta
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn problems_are_valid_and_repeatable() {
        for n in 1..=8 {
            let a = problems(7, n, 20);
            assert_eq!(a, problems(7, n, 20));
            for p in &a {
                p.start.validate(&p.hand).unwrap();
                p.target.validate(&p.hand).unwrap();
            }
        }
    }
}
