//! Monte Carlo: per-sample ChaCha8 streams (independent of the number of threads), uniform or
//! normal errors, exact re-closure of every sample and the nearest-rank statistics.

use super::*;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Distribution of each parameter's error in the Monte Carlo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Distribution {
    /// Uniform over `[−tol, tol]`.
    Uniform,
    /// Normal, mean 0, `σ = tol/3`, untruncated.
    Normal,
}

impl Distribution {
    /// One draw of a parameter's error as a fraction of its tolerance: uniform on `[−1, 1]`,
    /// or normal with `σ = 1/3`.
    pub fn draw(self, rng: &mut impl Rng) -> f64 {
        match self {
            Distribution::Uniform => rng.gen_range(-1.0..=1.0),
            Distribution::Normal => rng.sample::<f64, _>(rand_distr::StandardNormal) / 3.0,
        }
    }

    /// `uniform` or `normal`.
    pub fn as_str(self) -> &'static str {
        match self {
            Distribution::Uniform => "uniform",
            Distribution::Normal => "normal",
        }
    }
}

/// Settings of a Monte Carlo run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonteCarloOptions {
    /// Number of samples.
    pub samples: usize,
    /// Distribution of each parameter.
    pub distribution: Distribution,
    /// Seed; sample `k` uses ChaCha8 stream `k` of it.
    pub seed: u64,
}

/// Default number of Monte Carlo samples per pose.
pub const DEFAULT_SAMPLES: usize = 10_000;
/// Most samples per pose (the exact errors are kept for the percentiles: 8 bytes each).
pub const MAX_SAMPLES: usize = 100_000_000;
/// Default seed.
pub const DEFAULT_SEED: u64 = 1;

impl Default for MonteCarloOptions {
    /// [`DEFAULT_SAMPLES`] samples, uniform, seed [`DEFAULT_SEED`]: `uru3 tolerance`'s defaults.
    fn default() -> Self {
        MonteCarloOptions {
            samples: DEFAULT_SAMPLES,
            distribution: Distribution::Uniform,
            seed: DEFAULT_SEED,
        }
    }
}

/// Summary of the exact error of O over the samples, normalised by `rp·Δθ̄`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MonteCarlo {
    /// Samples drawn.
    pub samples: usize,
    /// Samples whose loops could not be re-closed (left out of the statistics).
    pub failed: usize,
    /// Largest `|Δp|`.
    pub max: f64,
    /// 99th percentile (nearest rank).
    pub p99: f64,
    /// 95th percentile (nearest rank).
    pub p95: f64,
    /// Mean.
    pub mean: f64,
    /// Root mean square.
    pub rms: f64,
    /// Largest `|Δp_exact − Δp_linear|` over the samples: the second-order remainder.
    pub max_remainder: f64,
}

impl ToleranceModel {
    /// Exact and first-order `|Δp|/(rp·Δθ̄)` of sample `k`, `None` if its loops do not close.
    fn sample(&self, opts: &MonteCarloOptions, k: usize, values: &mut [f64]) -> Option<(f64, f64)> {
        let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
        rng.set_stream(k as u64);
        for (v, p) in values.iter_mut().zip(&self.parameters) {
            *v = p.tolerance * opts.distribution.draw(&mut rng);
        }
        let exact = self.exact(values).ok()?.center_displacement;
        let linear = self.linear_center(values);
        Some((
            exact.norm() / self.scale(),
            (exact - linear).norm() / self.scale(),
        ))
    }

    /// `ST δ` without allocation.
    fn linear_center(&self, values: &[f64]) -> Vector3<f64> {
        let mut x = Vector3::zeros();
        for (j, v) in values.iter().enumerate() {
            x += self.sensitivity.fixed_view::<3, 1>(3, j) * *v;
        }
        x
    }

    /// Monte Carlo of the exact error of O, in parallel on the current rayon pool; the same
    /// digits for any number of threads. `None` when no sample closes (or `samples` is 0).
    pub fn monte_carlo(&self, opts: &MonteCarloOptions) -> Option<MonteCarlo> {
        let n = self.parameters.len();
        let results: Vec<Option<(f64, f64)>> = (0..opts.samples)
            .into_par_iter()
            .map_init(|| vec![0.0; n], |buf, k| self.sample(opts, k, buf))
            .collect();
        summarise(&results)
    }
}

/// Statistics of the samples that closed, in sample order (so independent of threads).
fn summarise(results: &[Option<(f64, f64)>]) -> Option<MonteCarlo> {
    let mut values: Vec<f64> = results.iter().flatten().map(|r| r.0).collect();
    if values.is_empty() {
        return None;
    }
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n as f64;
    let rms = (values.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    let max_remainder = results.iter().flatten().map(|r| r.1).fold(0.0, f64::max);
    values.sort_by(f64::total_cmp);
    Some(MonteCarlo {
        samples: results.len(),
        failed: results.len() - n,
        max: values[n - 1],
        p99: nearest_rank(&values, 99.0),
        p95: nearest_rank(&values, 95.0),
        mean,
        rms,
        max_remainder,
    })
}

/// The p-th percentile of sorted values by the nearest-rank rule: the `⌈p·n/100⌉`-th smallest.
pub fn nearest_rank(sorted: &[f64], p: f64) -> f64 {
    let n = sorted.len();
    let rank = ((p / 100.0) * n as f64).ceil() as usize;
    sorted[rank.clamp(1, n) - 1]
}

#[cfg(test)]
mod tests {
    use super::super::{model, reference_cases};
    use super::*;

    /// Monte Carlo at Δθ̄ = 1e-4 (every class at its default): its maximum stays under the
    /// first-order worst case + 1 %, and exact over linear at the worst-case vertex is within 1 %
    /// of 1, at the three reference poses, for both distributions.
    #[test]
    fn monte_carlo_within_the_linear_worst_case_at_1e_4() {
        for (m, pose) in reference_cases() {
            let tm = model(&m, &pose, 1e-4);
            let lin = tm.linear_worst_case();
            let exact = tm.exact_worst_case_of(|_| true).unwrap();
            assert!(
                (exact / lin - 1.0).abs() < 0.01,
                "exact/linear {}",
                exact / lin
            );
            for distribution in [Distribution::Uniform, Distribution::Normal] {
                let mc = tm
                    .monte_carlo(&MonteCarloOptions {
                        samples: 2000,
                        distribution,
                        seed: 7,
                    })
                    .unwrap();
                assert_eq!(mc.failed, 0);
                assert!(mc.max <= 1.01 * lin, "{} > {}", mc.max, lin);
                assert!(mc.p95 <= mc.p99 && mc.p99 <= mc.max && mc.mean <= mc.rms);
                // The remainder is second order: tiny against the error itself.
                assert!(mc.max_remainder < 1e-2 * mc.max, "{mc:?}");
            }
        }
    }

    /// Same digits on one and on two threads (each sample has its own RNG stream).
    #[test]
    fn monte_carlo_is_identical_for_one_and_two_threads() {
        let (m, pose) = reference_cases()[0];
        let tm = model(&m, &pose, 1e-3);
        let opts = MonteCarloOptions {
            samples: 3000,
            distribution: Distribution::Normal,
            seed: 11,
        };
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| tm.monte_carlo(&opts).unwrap())
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one, two);
        // And a different seed gives different samples.
        let other = tm
            .monte_carlo(&MonteCarloOptions { seed: 12, ..opts })
            .unwrap();
        assert_ne!(one.max, other.max);
    }

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<f64> = (1..=200).map(f64::from).collect();
        assert_eq!(nearest_rank(&v, 99.0), 198.0);
        assert_eq!(nearest_rank(&v, 95.0), 190.0);
        assert_eq!(nearest_rank(&v, 100.0), 200.0);
        assert_eq!(nearest_rank(&[3.0], 95.0), 3.0);
    }
}
