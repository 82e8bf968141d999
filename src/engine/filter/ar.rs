//! AR(h) fits by conditional least squares, order choice by AIC, and the stability guard.
//!
//! The fit regresses `x_t` on `x_{t-1} .. x_{t-h}` with no intercept (the paper's eq. 7; a
//! constant offset of the angle is carried by `sum a_i` close to 1). It is least squares,
//! not Yule-Walker: Yule-Walker's autocovariance estimates taper the ends of a short window
//! and bias a near-unit-root track (a smooth arm motion) towards a stable, lagging model.
//!
//! Bias compensation: the track is measured with white noise of known variance
//! `sigma_w^2`, `x = y + w`. Plain least squares on `x` then fits the noisy series, not the
//! motion: its Gram matrix is `X_y'X_y + N sigma_w^2 I`, which drags the coefficients towards
//! a lagging average of past measurements. Since the noise is white, only the diagonal is
//! inflated, so the fit subtracts `sigma_w^2` times the number of measured samples from each
//! diagonal entry (bias-compensated least squares). `sigma_w = 0` is ordinary least squares.
//! The residual variance is the motion's, `RSS_y / (N - h)` with the same correction on
//! `x'x` and on the quadratic term: an estimate of sigma_v^2.
//!
//! All orders up to `h_max` are fitted on the same rows (`t = h_max .. n-1`), so their AIC
//! values compare like with like: `AIC(h) = N ln(RSS_y / N) + 2 h`, N the number of rows,
//! `RSS_y` the motion's residual (the measured one minus the noise's share). Not the
//! measured residual: its noise share `sigma_w^2 (1 + sum a_i^2)` grows with the
//! coefficients (6 sigma_w^2 for a constant velocity, 2 for a random walk) and can hide the
//! difference between the motions. The normal equations come from the lag-product sums
//! `m[i][k] = sum_t x_{t-i} x_{t-k}` (i, k in 0..=h_max), whose top-left blocks serve every
//! order.
//!
//! Prior (the filter's refits only; [`fit_ar`] and friends fit the data alone): a smooth
//! motion sampled at 30 fps makes the lags nearly collinear, and the direction that sets the
//! curvature (`a_1 - a_2` for h = 2) is measured only by the velocity, against noise that a
//! second difference amplifies six-fold. A 10 s window of a 0.5 Hz motion with 2 deg noise
//! leaves `a_2` uncertain by about 0.1, enough for roots well outside the unit circle. The
//! refit therefore adds a Gaussian prior on the coefficients centred on the warm-up model
//! (maximum a posteriori): it settles that direction for slow motion and yields where the
//! data is clear (a 2 Hz motion excites the curvature sixteen times more).

use nalgebra::{DMatrix, linalg::Schur};

use super::FilterError;
use super::config::{check_coefficients, check_order};

/// Ridge added to the normal equations, relative to their mean diagonal: a noise-free track
/// that is exactly AR(2) (a pure sinusoid) makes them singular for h > 2, and 1e-10 keeps
/// the solve defined while moving real fits far below their standard error.
const RIDGE: f64 = 1e-10;

/// Residual sums below this share of the series' energy are round-off; the floor keeps
/// `ln RSS` finite and makes AIC prefer the lowest order among exact fits.
const RSS_FLOOR: f64 = 1e-12;

/// Bias compensation: an order is fitted only when its compensated normal equations stay
/// positive definite by this many standard errors of the noise's share. Along a direction
/// the motion does not excite (h > 2 lags of a sinusoid), the compensated quadratic form is
/// `sum (w_t^2 - sigma_w^2)`, of std `sigma_w^2 sqrt(2 N)`; a fit there solves noise for
/// coefficients and predicts wildly through a gap.
const IDENTIFIABLE_SE: f64 = 3.0;

/// Iteration cap of the eigenvalue solver (it converges in a handful per root).
const SCHUR_MAX_ITER: usize = 1000;

/// One AR fit.
#[derive(Clone, Debug, PartialEq)]
pub struct ArFit {
    /// `a_1 .. a_h`.
    pub coefficients: Vec<f64>,
    /// Innovation variance of the motion, `RSS_y / (N - h)` (sigma_v^2; with no measurement
    /// noise the plain unbiased residual variance).
    pub residual_variance: f64,
    /// Regression rows N.
    pub rows: usize,
    pub aic: f64,
}

impl ArFit {
    pub fn order(&self) -> usize {
        self.coefficients.len()
    }
}

/// A Gaussian prior on the coefficients: `a_i ~ N(mean_i, std^2)` (`mean` past its end
/// is 0). It weighs like `1 / std^2` rows of data per coefficient, relative to the data's
/// information `lag variance / residual variance` per row, so it settles the directions the
/// window cannot (the curvature of a slow, noisy motion) and yields where the data is clear.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct CoefficientPrior<'a> {
    pub mean: &'a [f64],
    pub std: f64,
    /// The current estimate of the motion's innovation variance (sigma_v^2), which with
    /// the noise sets the scale of the residuals the prior is weighed against.
    pub innovation_var: f64,
}

/// Lag-product sums of a series for orders up to `max_order`.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct LagMoments {
    m: DMatrix<f64>,
    /// `measured[i]`: rows whose lag i is a measurement (carries noise), for the bias
    /// compensation of `m[i][i]`.
    measured: Vec<f64>,
    rows: usize,
}

impl LagMoments {
    pub(super) fn new(max_order: usize) -> Self {
        Self {
            m: DMatrix::zeros(max_order + 1, max_order + 1),
            measured: vec![0.0; max_order + 1],
            rows: 0,
        }
    }

    pub(super) fn max_order(&self) -> usize {
        self.m.nrows() - 1
    }

    pub(super) fn rows(&self) -> usize {
        self.rows
    }

    /// Sums over every row of `series` that has all `max_order` lags; every sample counts
    /// as measured.
    pub(super) fn from_series(series: &[f64], max_order: usize) -> Self {
        let flags = vec![true; max_order + 1];
        let mut moments = Self::new(max_order);
        for end in max_order..series.len() {
            moments.add_row(&series[end - max_order..=end], &flags, 1.0);
        }
        moments
    }

    /// Adds (`sign = 1`) or removes (`sign = -1`) the row whose samples, oldest first, are
    /// `window` (length `max_order + 1`; the last one is the regressand `x_t`), with
    /// `measured` telling which samples are measurements.
    pub(super) fn add_row(&mut self, window: &[f64], measured: &[bool], sign: f64) {
        let d = self.m.nrows();
        debug_assert_eq!(window.len(), d);
        debug_assert_eq!(measured.len(), d);
        // Lag i of the row is window[d - 1 - i].
        for i in 0..d {
            let xi = window[d - 1 - i];
            for k in i..d {
                let v = sign * xi * window[d - 1 - k];
                self.m[(i, k)] += v;
                if k != i {
                    self.m[(k, i)] += v;
                }
            }
            if measured[d - 1 - i] {
                self.measured[i] += sign;
            }
        }
        if sign > 0.0 {
            self.rows += 1;
        } else {
            self.rows = self.rows.saturating_sub(1);
        }
    }

    /// Bias-compensated least-squares AR(order) on the stored rows, for measurement noise
    /// of variance `noise_var`, optionally pulled towards a prior (see [`CoefficientPrior`]);
    /// `None` when the rows are too few, the normal equations are not clearly positive
    /// definite (see [`IDENTIFIABLE_SE`]: the motion does not excite this many lags above
    /// the noise), or the solve is not finite.
    pub(super) fn fit(
        &self,
        order: usize,
        noise_var: f64,
        prior: Option<CoefficientPrior<'_>>,
    ) -> Option<ArFit> {
        if order == 0 || order > self.max_order() || self.rows <= order {
            return None;
        }
        let mut gram = self.m.view((1, 1), (order, order)).clone_owned();
        for i in 0..order {
            gram[(i, i)] -= noise_var * self.measured[i + 1];
        }
        let mut rhs = self.m.view((1, 0), (order, 1)).clone_owned();
        let mean_diag = gram.diagonal().sum() / order as f64;
        if !(mean_diag > 0.0) || !mean_diag.is_finite() {
            return None;
        }
        if let Some(prior) = prior {
            // MAP with a_i ~ N(mean_i, std^2): (G + l I) a = g + l mean, l = s_e^2 / std^2,
            // s_e^2 the one-step residual variance of the measured series under a right
            // model: the innovation plus the noise's share sigma_w^2 (1 + sum mean_i^2).
            let mean_sq: f64 = prior.mean.iter().map(|m| m * m).sum();
            let residual_var = prior.innovation_var + noise_var * (1.0 + mean_sq);
            let weight = residual_var / (prior.std * prior.std);
            for i in 0..order {
                let m = prior.mean.get(i).copied().unwrap_or(0.0);
                gram[(i, i)] += weight;
                rhs[i] += weight * m;
            }
        }
        if noise_var > 0.0 {
            let margin = IDENTIFIABLE_SE * noise_var * (2.0 * self.rows as f64).sqrt();
            let mut shifted = gram.clone();
            for i in 0..order {
                shifted[(i, i)] -= margin;
            }
            shifted.cholesky()?;
        }
        let mut regularised = gram;
        for i in 0..order {
            regularised[(i, i)] += RIDGE * mean_diag;
        }
        let a = regularised.cholesky()?.solve(&rhs);
        let coefficients: Vec<f64> = a.iter().copied().collect();
        if coefficients.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let signal_rss = self.rss(&coefficients, noise_var)?;
        Some(ArFit {
            residual_variance: signal_rss / (self.rows - order) as f64,
            rows: self.rows,
            aic: self.aic(&coefficients, noise_var)?,
            coefficients,
        })
    }

    /// The fit of smallest AIC over orders `1..=max_order`.
    pub(super) fn fit_aic(&self, max_order: usize, noise_var: f64) -> Option<ArFit> {
        (1..=max_order.min(self.max_order()))
            .filter_map(|h| self.fit(h, noise_var, None))
            .min_by(|x, y| x.aic.total_cmp(&y.aic))
    }

    /// AIC of the coefficients on the motion's residual (see the module docs), with the
    /// residual floored at its own standard error under the noise,
    /// `sigma_w^2 (1 + sum a_i^2) sqrt(2 N)`: below that, orders cannot be told apart and
    /// the penalty picks the smallest.
    pub(super) fn aic(&self, a: &[f64], noise_var: f64) -> Option<f64> {
        let rss = self.rss(a, noise_var)?;
        let sum_sq: f64 = a.iter().map(|v| v * v).sum();
        let floor = noise_var * (1.0 + sum_sq) * (2.0 * self.rows as f64).sqrt();
        Some(aic(rss.max(floor), self.rows, a.len()))
    }

    /// Residual sum of squares of the given coefficients on the stored rows,
    /// `x'x - 2 a' X'x + a' X'X a`, with the noise's share removed from the diagonal terms
    /// when `noise_var > 0`; floored at [`RSS_FLOOR`] of the (compensated) `x'x`. `None`
    /// when the compensated `x'x` is not positive (the series is all noise).
    pub(super) fn rss(&self, a: &[f64], noise_var: f64) -> Option<f64> {
        let h = a.len().min(self.max_order());
        let energy = self.m[(0, 0)] - noise_var * self.measured[0];
        if !(energy > 0.0) {
            return None;
        }
        let mut rss = energy;
        for i in 0..h {
            rss -= 2.0 * a[i] * self.m[(i + 1, 0)];
            for k in 0..h {
                rss += a[i] * a[k] * self.m[(i + 1, k + 1)];
            }
            rss -= noise_var * a[i] * a[i] * self.measured[i + 1];
        }
        Some(rss.max(RSS_FLOOR * energy))
    }
}

/// `AIC = N ln(RSS / N) + 2 h` for N rows.
pub(super) fn aic(rss: f64, rows: usize, order: usize) -> f64 {
    let n = rows as f64;
    n * (rss / n).ln() + 2.0 * order as f64
}

fn check_series(series: &[f64], order: usize, sigma_w: f64) -> Result<(), FilterError> {
    check_order(order)?;
    if !(sigma_w >= 0.0) || !sigma_w.is_finite() {
        return Err(FilterError::BadSigma {
            name: "sigma_w",
            value: sigma_w,
        });
    }
    if let Some(index) = series.iter().position(|v| !v.is_finite()) {
        return Err(FilterError::NonFiniteSample { index });
    }
    let need = 2 * order + 1;
    if series.len() < need {
        return Err(FilterError::TooFewSamples {
            got: series.len(),
            order,
            need,
        });
    }
    Ok(())
}

/// Least-squares AR(`order`) fit of a whole series (rows `t = order .. n-1`).
pub fn fit_ar(series: &[f64], order: usize) -> Result<ArFit, FilterError> {
    fit_ar_with_noise(series, order, 0.0)
}

/// Bias-compensated least-squares AR(`order`) fit of a series measured with white noise of
/// std `sigma_w` (same unit as the series).
pub fn fit_ar_with_noise(series: &[f64], order: usize, sigma_w: f64) -> Result<ArFit, FilterError> {
    check_series(series, order, sigma_w)?;
    LagMoments::from_series(series, order)
        .fit(order, sigma_w * sigma_w, None)
        .ok_or(FilterError::SingularFit { order })
}

/// The AR fit of smallest AIC over orders `1..=max_order`, all on the rows
/// `t = max_order .. n-1`.
pub fn select_order_aic(series: &[f64], max_order: usize) -> Result<ArFit, FilterError> {
    select_order_aic_with_noise(series, max_order, 0.0)
}

/// [`select_order_aic`] with bias-compensated fits for white measurement noise of std
/// `sigma_w`.
pub fn select_order_aic_with_noise(
    series: &[f64],
    max_order: usize,
    sigma_w: f64,
) -> Result<ArFit, FilterError> {
    check_series(series, max_order, sigma_w)?;
    LagMoments::from_series(series, max_order)
        .fit_aic(max_order, sigma_w * sigma_w)
        .ok_or(FilterError::SingularFit { order: max_order })
}

/// The companion matrix `F` of `a_1 .. a_h`.
pub(super) fn companion(a: &[f64]) -> DMatrix<f64> {
    let h = a.len();
    let mut f = DMatrix::zeros(h, h);
    for (i, &ai) in a.iter().enumerate() {
        f[(0, i)] = ai;
    }
    for i in 1..h {
        f[(i, i - 1)] = 1.0;
    }
    f
}

/// Largest modulus of the characteristic roots of `z^h - a_1 z^{h-1} - .. - a_h` (the
/// eigenvalues of the companion matrix); below 1 the AR process is stationary. `None` for
/// an empty or non-finite vector, or when the eigenvalue solver does not converge.
pub fn max_root_modulus(a: &[f64]) -> Option<f64> {
    check_coefficients(a).ok()?;
    if a.len() == 1 {
        return Some(a[0].abs());
    }
    let schur = Schur::try_new(companion(a), f64::EPSILON, SCHUR_MAX_ITER)?;
    let roots = schur.complex_eigenvalues();
    roots.iter().map(|z| z.norm()).reduce(f64::max)
}

/// Scales every characteristic root by `rho = limit / max_root_modulus(a)` when that is
/// below 1, by `a_i -> rho^i a_i` (substituting `z = w / rho` in the polynomial). Returns
/// the coefficients unchanged when the roots are already within `limit`.
pub fn shrink_roots(a: &[f64], limit: f64) -> Option<Vec<f64>> {
    let modulus = max_root_modulus(a)?;
    if modulus <= limit {
        return Some(a.to_vec());
    }
    let rho = limit / modulus;
    let mut scale = 1.0;
    Some(
        a.iter()
            .map(|&ai| {
                scale *= rho;
                ai * scale
            })
            .collect(),
    )
}

/// `a` padded with zeros to `dim` lags (the extra lags have no weight).
pub(super) fn padded(a: &[f64], dim: usize) -> Vec<f64> {
    (0..dim).map(|i| a.get(i).copied().unwrap_or(0.0)).collect()
}
