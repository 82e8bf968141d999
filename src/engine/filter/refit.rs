//! One refit of a filter's coefficients: fit every candidate order on the track window,
//! pass each through the stability guard, and keep the guarded fit of smallest AIC.
//!
//! The guard runs before the order choice, so an order whose fit had to be shrunk (and
//! predicts worse for it) competes with its shrunk coefficients' real residual, not the
//! residual of a fit the filter will never run.

use super::ar::{CoefficientPrior, LagMoments, max_root_modulus, shrink_roots};
use super::config::{FitConfig, Order, UnstablePolicy, WarmupModel};

/// What the last refit did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FitOutcome {
    /// The fit is in use as it came out.
    Accepted { order: usize },
    /// The fit had a root of this modulus over the limit and was shrunk onto the limit.
    Shrunk { order: usize, modulus: f64 },
    /// The fit had a root of this modulus over the limit and was discarded.
    Rejected { order: usize, modulus: f64 },
    /// No fit (singular normal equations, e.g. a constant track); the model in use stays.
    Failed,
}

/// A fit the filter can run.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Guarded {
    pub coefficients: Vec<f64>,
    pub outcome: FitOutcome,
    /// The motion's innovation variance under these coefficients (a sigma_v^2 estimate).
    pub innovation_var: f64,
}

/// The best guarded fit, or the outcome to report when there is none (`Rejected` when the
/// guard discarded a fit, `Failed` when no order could be fitted).
pub(super) fn refit(
    moments: &LagMoments,
    config: &FitConfig,
    noise_var: f64,
    innovation_var: f64,
) -> Result<Guarded, FitOutcome> {
    let orders = match config.order {
        Order::Fixed(h) => h..=h,
        Order::Aic { max } => 1..=max,
    };
    let mut best: Option<(f64, Guarded)> = None;
    let mut rejected = None;
    for order in orders {
        let mean = prior_mean(config.warmup_model, order);
        let prior = config.prior_std.map(|std| CoefficientPrior {
            mean,
            std,
            innovation_var,
        });
        let Some(fit) = moments.fit(order, noise_var, prior) else {
            continue;
        };
        let Some(modulus) = max_root_modulus(&fit.coefficients) else {
            continue;
        };
        let (coefficients, outcome) = if modulus <= config.max_root_modulus {
            (fit.coefficients, FitOutcome::Accepted { order })
        } else if config.unstable == UnstablePolicy::KeepPrevious
            || modulus > config.max_shrink_modulus
        {
            rejected = Some(FitOutcome::Rejected { order, modulus });
            continue;
        } else {
            let Some(a) = shrink_roots(&fit.coefficients, config.max_root_modulus) else {
                continue;
            };
            (a, FitOutcome::Shrunk { order, modulus })
        };
        let (Some(score), Some(signal_rss)) = (
            moments.aic(&coefficients, noise_var),
            moments.rss(&coefficients, noise_var),
        ) else {
            continue;
        };
        if best.as_ref().is_none_or(|(s, _)| score < *s) {
            let innovation_var = signal_rss / (moments.rows() - order) as f64;
            best = Some((
                score,
                Guarded {
                    coefficients,
                    outcome,
                    innovation_var,
                },
            ));
        }
    }
    best.map(|(_, g)| g)
        .ok_or(rejected.unwrap_or(FitOutcome::Failed))
}

/// The prior mean of an AR(`order`) fit: the warm-up model, or for a constant-velocity
/// warm-up and h = 1 the random walk (`a_1 = 2` alone would be explosive).
fn prior_mean(warmup: WarmupModel, order: usize) -> &'static [f64] {
    if order < warmup.coefficients().len() {
        WarmupModel::RandomWalk.coefficients()
    } else {
        warmup.coefficients()
    }
}
