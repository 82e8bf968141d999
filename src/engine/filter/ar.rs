//! AR(h) fits by conditional least squares, order choice by AIC, and the stability guard.
//!
//! The fit regresses `x_t` on `x_{t-1} .. x_{t-h}` with no intercept (the paper's eq. 7; a
//! constant offset of the angle is carried by `sum a_i` close to 1). It is least squares,
//! not Yule-Walker: Yule-Walker's autocovariance estimates taper the ends of a short window
//! and bias a near-unit-root track (a smooth arm motion) towards a stable, lagging model.
//!
//! All orders up to `h_max` are fitted on the same rows (`t = h_max .. n-1`), so their AIC
//! values compare like with like: `AIC(h) = N ln(RSS_h / N) + 2 h`, N the number of rows.
//! The normal equations come from the lag-product sums `m[i][k] = sum_t x_{t-i} x_{t-k}`
//! (i, k in 0..=h_max), whose top-left blocks serve every order.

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

/// Iteration cap of the eigenvalue solver (it converges in a handful per root).
const SCHUR_MAX_ITER: usize = 1000;

/// One AR fit.
#[derive(Clone, Debug, PartialEq)]
pub struct ArFit {
    /// `a_1 .. a_h`.
    pub coefficients: Vec<f64>,
    /// `RSS / (N - h)`: the unbiased one-step residual variance.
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

/// Lag-product sums of a series for orders up to `max_order`.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct LagMoments {
    m: DMatrix<f64>,
    rows: usize,
}

impl LagMoments {
    pub(super) fn new(max_order: usize) -> Self {
        Self {
            m: DMatrix::zeros(max_order + 1, max_order + 1),
            rows: 0,
        }
    }

    pub(super) fn max_order(&self) -> usize {
        self.m.nrows() - 1
    }

    pub(super) fn rows(&self) -> usize {
        self.rows
    }

    /// Sums over every row of `series` that has all `max_order` lags.
    pub(super) fn from_series(series: &[f64], max_order: usize) -> Self {
        let mut moments = Self::new(max_order);
        for end in max_order..series.len() {
            moments.add_row(&series[end - max_order..=end], 1.0);
        }
        moments
    }

    /// Adds (`sign = 1`) or removes (`sign = -1`) the row whose samples, oldest first, are
    /// `window` (length `max_order + 1`; the last one is the regressand `x_t`).
    pub(super) fn add_row(&mut self, window: &[f64], sign: f64) {
        let d = self.m.nrows();
        debug_assert_eq!(window.len(), d);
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
        }
        if sign > 0.0 {
            self.rows += 1;
        } else {
            self.rows = self.rows.saturating_sub(1);
        }
    }

    /// Least-squares AR(order) on the stored rows; `None` when the rows are too few or the
    /// normal equations are singular.
    pub(super) fn fit(&self, order: usize) -> Option<ArFit> {
        if order == 0 || order > self.max_order() || self.rows <= order {
            return None;
        }
        let gram = self.m.view((1, 1), (order, order));
        let rhs = self.m.view((1, 0), (order, 1));
        let mean_diag = gram.diagonal().sum() / order as f64;
        if !(mean_diag > 0.0) || !mean_diag.is_finite() {
            return None;
        }
        let mut regularised = gram.clone_owned();
        for i in 0..order {
            regularised[(i, i)] += RIDGE * mean_diag;
        }
        let chol = regularised.cholesky()?;
        let a = chol.solve(&rhs.clone_owned());
        let coefficients: Vec<f64> = a.iter().copied().collect();
        if coefficients.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let rss = self.rss(&coefficients);
        let n = self.rows as f64;
        Some(ArFit {
            residual_variance: rss / (self.rows - order) as f64,
            rows: self.rows,
            aic: n * (rss / n).ln() + 2.0 * order as f64,
            coefficients,
        })
    }

    /// The fit of smallest AIC over orders `1..=max_order`.
    pub(super) fn fit_aic(&self, max_order: usize) -> Option<ArFit> {
        (1..=max_order.min(self.max_order()))
            .filter_map(|h| self.fit(h))
            .min_by(|x, y| x.aic.total_cmp(&y.aic))
    }

    /// Residual sum of squares of the given coefficients on the stored rows,
    /// `x'x - 2 a' X'x + a' X'X a`, floored at [`RSS_FLOOR`] of `x'x`.
    pub(super) fn rss(&self, a: &[f64]) -> f64 {
        let h = a.len().min(self.max_order());
        let mut rss = self.m[(0, 0)];
        for i in 0..h {
            rss -= 2.0 * a[i] * self.m[(i + 1, 0)];
            for k in 0..h {
                rss += a[i] * a[k] * self.m[(i + 1, k + 1)];
            }
        }
        rss.max(RSS_FLOOR * self.m[(0, 0)]).max(f64::MIN_POSITIVE)
    }
}

fn check_series(series: &[f64], order: usize) -> Result<(), FilterError> {
    check_order(order)?;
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
    check_series(series, order)?;
    LagMoments::from_series(series, order)
        .fit(order)
        .ok_or(FilterError::SingularFit { order })
}

/// The AR fit of smallest AIC over orders `1..=max_order`, all on the rows
/// `t = max_order .. n-1`.
pub fn select_order_aic(series: &[f64], max_order: usize) -> Result<ArFit, FilterError> {
    check_series(series, max_order)?;
    LagMoments::from_series(series, max_order)
        .fit_aic(max_order)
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
