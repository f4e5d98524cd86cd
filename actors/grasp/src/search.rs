//! The Monte-Carlo grasp search (report §III-A): random placements of the n fingertips
//! on the boundary samples, the cheap force-closure test, the quality measure, and the
//! list of viable grasps sorted by quality.
//!
//! Determinism: the placements are drawn in chunks of [`CHUNK`]; chunk `k` draws from
//! ChaCha8 seeded with the run's seed on stream `k`, so the result does not depend on
//! how rayon schedules the chunks. Ties in quality are broken by the sample indices.

use crate::quality::{Measure, closure::force_closure};
use crate::{Contact, Rejection, Rejections, WrenchFrame};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Placements per deterministic chunk.
pub const CHUNK: usize = 512;

/// Robust quality: the mean quality over perturbed copies of the grasp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobustOptions {
    /// Perturbed copies per grasp.
    pub samples: usize,
    /// Standard deviation of each contact's shift along the boundary, mm.
    pub position_sigma_mm: f64,
    /// Standard deviation of the friction coefficient.
    pub mu_sigma: f64,
}

/// Settings of one search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchOptions {
    /// Number of random placements.
    pub grasps: usize,
    /// Seed of the run.
    pub seed: u64,
    /// Quality measure.
    pub measure: Measure,
    /// Fingertips per grasp (the hand's digits).
    pub digits: usize,
    /// Arc length between neighbouring samples, mm (for the robust perturbation).
    pub sample_step_mm: f64,
    /// Optional robust quality.
    pub robust: Option<RobustOptions>,
}

/// A grasp that passed the force-closure test: sample indices (ascending) and quality.
#[derive(Debug, Clone, PartialEq)]
pub struct ScoredGrasp {
    /// Indices into the boundary samples, ascending.
    pub samples: Vec<usize>,
    /// Quality under the run's measure (the robust mean if robust quality is on).
    pub quality: f64,
}

/// The viable grasps, best first, and the rejected placements counted by reason: every
/// placement is either viable or counted once, so `viable.len() + rejections.total()`
/// is the number of placements.
#[derive(Debug, Clone, Default)]
pub struct SearchResult {
    /// Force-closure grasps sorted by quality (descending), without duplicates.
    pub viable: Vec<ScoredGrasp>,
    /// Rejected placements by reason.
    pub rejections: Rejections,
}

/// Run the Monte-Carlo search over `samples` (at least `digits` of them).
pub fn search(samples: &[Contact], frame: &WrenchFrame, opts: &SearchOptions) -> SearchResult {
    let n = opts.digits;
    let chunks = opts.grasps.div_ceil(CHUNK);
    let measure = opts.measure.implementation();
    let min_sep2 = (2.0 * frame.radius_mm).powi(2);
    let parts: Vec<(Vec<ScoredGrasp>, Rejections)> = (0..chunks)
        .into_par_iter()
        .map(|k| {
            let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
            rng.set_stream(k as u64);
            let count = CHUNK.min(opts.grasps - k * CHUNK);
            let mut viable = Vec::new();
            let mut rejections = Rejections::default();
            let mut contacts = Vec::with_capacity(n);
            for _ in 0..count {
                let mut idx = rand::seq::index::sample(&mut rng, samples.len(), n).into_vec();
                idx.sort_unstable();
                contacts.clear();
                contacts.extend(idx.iter().map(|&i| samples[i]));
                if overlapping(&contacts, min_sep2) {
                    rejections.add(Rejection::FingertipsOverlap);
                    continue;
                }
                if let Err(r) = force_closure(frame, &contacts) {
                    rejections.add(r);
                    continue;
                }
                let quality = measure.score(frame, &contacts);
                if quality > 0.0 {
                    viable.push(ScoredGrasp { samples: idx, quality });
                } else {
                    rejections.add(Rejection::NoForceClosure);
                }
            }
            (viable, rejections)
        })
        .collect();
    let mut result = SearchResult::default();
    for (v, r) in parts {
        result.viable.extend(v);
        result.rejections.merge(&r);
    }
    // Duplicates have the same quality, so they are neighbours after sorting.
    sort_by_quality(&mut result.viable);
    let before = result.viable.len();
    result.viable.dedup_by(|a, b| a.samples == b.samples);
    result
        .rejections
        .add_n(Rejection::Duplicate, before - result.viable.len());
    if let Some(robust) = opts.robust {
        robust_requality(samples, frame, opts, robust, &mut result.viable);
        sort_by_quality(&mut result.viable);
    }
    result
}

fn sort_by_quality(v: &mut [ScoredGrasp]) {
    v.sort_by(|a, b| b.quality.total_cmp(&a.quality).then_with(|| a.samples.cmp(&b.samples)));
}

fn overlapping(c: &[Contact], min_sep2: f64) -> bool {
    for i in 0..c.len() {
        for j in i + 1..c.len() {
            if (c[i].x - c[j].x).powi(2) + (c[i].y - c[j].y).powi(2) < min_sep2 {
                return true;
            }
        }
    }
    false
}

/// Replace each grasp's quality by its mean over `robust.samples` perturbed copies:
/// every contact slides along the boundary by N(0, σ_pos) (whole samples) and mu
/// becomes max(0, mu + N(0, σ_mu)). Grasp `g` (in the sorted order) draws from stream
/// `g` of a generator seeded with the run's seed, so the result is deterministic.
fn robust_requality(
    samples: &[Contact],
    frame: &WrenchFrame,
    opts: &SearchOptions,
    robust: RobustOptions,
    viable: &mut [ScoredGrasp],
) {
    let measure = opts.measure.implementation();
    let len = samples.len() as i64;
    viable.par_iter_mut().enumerate().for_each(|(g, grasp)| {
        let mut rng = ChaCha8Rng::seed_from_u64(opts.seed ^ 0x05EE_D0F0_B057_u64);
        rng.set_stream(g as u64);
        let mut sum = 0.0;
        let mut contacts = Vec::with_capacity(grasp.samples.len());
        for _ in 0..robust.samples.max(1) {
            contacts.clear();
            for &i in &grasp.samples {
                let shift = (gaussian(&mut rng) * robust.position_sigma_mm / opts.sample_step_mm).round() as i64;
                contacts.push(samples[(i as i64 + shift).rem_euclid(len) as usize]);
            }
            let f = WrenchFrame {
                mu: (frame.mu + gaussian(&mut rng) * robust.mu_sigma).max(0.0),
                ..*frame
            };
            sum += measure.score(&f, &contacts);
        }
        grasp.quality = sum / robust.samples.max(1) as f64;
    });
}

/// A standard normal draw (Box–Muller).
fn gaussian(rng: &mut impl Rng) -> f64 {
    let u1: f64 = rng.r#gen::<f64>().max(f64::MIN_POSITIVE);
    let u2: f64 = rng.r#gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
