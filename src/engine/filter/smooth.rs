//! The offline Rauch-Tung-Striebel smoother over a finished run, with fixed coefficients.
//!
//! Forward: the Kalman filter from the prior. Backward, frame k = n-2 .. 0:
//! `C_k = P_k F^T P_{k+1|k}^-1`, `s_k^s = s_k + C_k (s_{k+1}^s - s_{k+1|k})`,
//! `P_k^s = P_k + C_k (P_{k+1}^s - P_{k+1|k}) C_k^T`.

use nalgebra::{DMatrix, DVector};

use super::ar::companion;
use super::config::{check_coefficients, check_sigma};
use super::{FilterError, kf};

/// A fixed AR model: coefficients and noise levels (degrees).
#[derive(Clone, Debug, PartialEq)]
pub struct ArModel {
    /// `a_1 .. a_h`.
    pub coefficients: Vec<f64>,
    pub sigma_v_deg: f64,
    pub sigma_w_deg: f64,
}

impl ArModel {
    pub fn validate(&self) -> Result<(), FilterError> {
        check_coefficients(&self.coefficients)?;
        check_sigma("sigma_v", self.sigma_v_deg)?;
        check_sigma("sigma_w_deg", self.sigma_w_deg)
    }
}

/// A Gaussian over the state before the first frame (the "posterior of frame -1").
#[derive(Clone, Debug, PartialEq)]
pub struct StatePrior {
    pub mean: DVector<f64>,
    pub covariance: DMatrix<f64>,
}

impl StatePrior {
    /// Mean 0 (the zero pose), covariance `level^2 1 1^T + lag^2 I`.
    pub fn diffuse(dim: usize, level_std: f64, lag_std: f64) -> Self {
        let level = level_std * level_std;
        let lag = lag_std * lag_std;
        Self {
            mean: DVector::zeros(dim),
            covariance: DMatrix::from_fn(dim, dim, |i, k| level + if i == k { lag } else { 0.0 }),
        }
    }

    /// Checks the dimensions, finiteness, symmetry and non-negative variances.
    pub fn validate(&self, dim: usize) -> Result<(), FilterError> {
        if self.mean.len() != dim {
            return Err(FilterError::StateDimension {
                got: self.mean.len(),
                expected: dim,
            });
        }
        let p = &self.covariance;
        if p.nrows() != dim || p.ncols() != dim {
            return Err(FilterError::BadCovariance {
                reason: format!(
                    "it is {}x{}, the state needs {dim}x{dim}",
                    p.nrows(),
                    p.ncols()
                ),
            });
        }
        if self.mean.iter().chain(p.iter()).any(|v| !v.is_finite()) {
            return Err(FilterError::BadCovariance {
                reason: "the state or the covariance has a NaN or infinite entry".into(),
            });
        }
        let scale = p.amax().max(f64::MIN_POSITIVE);
        // Relative tolerance: a covariance read back from text keeps ~12 digits.
        if (p - p.transpose()).amax() > 1e-9 * scale {
            return Err(FilterError::BadCovariance {
                reason: "it is not symmetric".into(),
            });
        }
        if p.diagonal().iter().any(|&v| v < 0.0) {
            return Err(FilterError::BadCovariance {
                reason: "a variance on the diagonal is negative".into(),
            });
        }
        Ok(())
    }
}

/// The smoother's output, one entry per frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Smoothed {
    /// The forward filter's estimates of y (posterior means), for comparison.
    pub filtered: Vec<f64>,
    /// The smoothed estimates of y.
    pub smoothed: Vec<f64>,
    /// Variances of the smoothed estimates.
    pub variances: Vec<f64>,
}

/// RTS smoothing of `measurements` (`None` = no measurement, the prediction stands) with a
/// fixed `model` starting from `prior` (dimension = the model's order).
pub fn smooth(
    model: &ArModel,
    prior: &StatePrior,
    measurements: &[Option<f64>],
) -> Result<Smoothed, FilterError> {
    model.validate()?;
    let a = &model.coefficients;
    prior.validate(a.len())?;
    if let Some((frame, value)) = measurements
        .iter()
        .enumerate()
        .find_map(|(i, m)| m.filter(|v| !v.is_finite()).map(|v| (i, v)))
    {
        return Err(FilterError::NonFiniteMeasurementAt { frame, value });
    }
    let q = model.sigma_v_deg.powi(2);
    let r = model.sigma_w_deg.powi(2);
    let n = measurements.len();

    // Forward pass, keeping priors and posteriors.
    let mut s = prior.mean.clone();
    let mut p = prior.covariance.clone();
    let mut priors = Vec::with_capacity(n);
    let mut posteriors = Vec::with_capacity(n);
    for m in measurements {
        kf::predict(a, q, &mut s, &mut p);
        priors.push((s.clone(), p.clone()));
        if let Some(m) = *m {
            kf::update(m, r, &mut s, &mut p);
        }
        posteriors.push((s.clone(), p.clone()));
    }
    let filtered: Vec<f64> = posteriors.iter().map(|(s, _)| s[0]).collect();

    // Backward pass.
    let f = companion(a);
    let mut smoothed = posteriors.clone();
    for k in (0..n.saturating_sub(1)).rev() {
        let (s_k, p_k) = &posteriors[k];
        let (s_pred, p_pred) = &priors[k + 1];
        let Some(chol) = p_pred.clone().cholesky() else {
            return Err(FilterError::SingularPrediction { frame: k + 1 });
        };
        // C_k^T = P_{k+1|k}^-1 F P_k (both covariances symmetric).
        let gain = chol.solve(&(&f * p_k)).transpose();
        let (s_next, p_next) = &smoothed[k + 1];
        let s_s = s_k + &gain * (s_next - s_pred);
        let mut p_s = p_k + &gain * (p_next - p_pred) * gain.transpose();
        kf::symmetrize(&mut p_s);
        smoothed[k] = (s_s, p_s);
    }
    Ok(Smoothed {
        filtered,
        smoothed: smoothed.iter().map(|(s, _)| s[0]).collect(),
        variances: smoothed.iter().map(|(_, p)| p[(0, 0)]).collect(),
    })
}
