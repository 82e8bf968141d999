//! Tests of the AR Kalman filter. Expected values come from the equations (worked by hand
//! in the comments), from filterpy, or from the statistics of the estimator.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::*;

mod behaviour;
mod errors;
mod fit;
mod hand;
mod reference;
mod smooth_motion;

/// A zero-mean AR(h) series of `n` samples with innovation std `sigma`, after a burn-in
/// long enough for the start to be forgotten.
fn ar_series(a: &[f64], sigma: f64, n: usize, seed: u64) -> Vec<f64> {
    const BURN_IN: usize = 1000;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = vec![0.0; n + BURN_IN];
    for t in 0..x.len() {
        let ar: f64 = (0..a.len())
            .filter(|&i| t > i)
            .map(|i| a[i] * x[t - 1 - i])
            .sum();
        let v: f64 = rng.sample(StandardNormal);
        x[t] = ar + sigma * v;
    }
    x.split_off(BURN_IN)
}

fn white_noise(sigma: f64, n: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| sigma * rng.sample::<f64, _>(StandardNormal))
        .collect()
}

fn rms(errors: impl IntoIterator<Item = f64>) -> f64 {
    let (sum, n) = errors
        .into_iter()
        .fold((0.0, 0usize), |(s, n), e| (s + e * e, n + 1));
    (sum / n as f64).sqrt()
}
