//! The AR(h) Kalman filter of the motion parameters (paper section 4, eqs. 7-13).
//!
//! Each of the 8 motion parameters (degrees, see [`super::pose`]) gets its own filter. The
//! parameter is an AR(h) process measured with white noise:
//!
//! ```text
//! y_j = a_1 y_{j-1} + ... + a_h y_{j-h} + v_j      v white, variance sigma_v^2   (eq. 7)
//! s_j = F s_{j-1} + G v_j                          s_j = (y_j, y_{j-1}, ..., y_{j-h+1})^T
//! m_j = H s_j + w_j                                w white, variance sigma_w^2
//! ```
//!
//! with `F` the companion matrix (first row `a_1 .. a_h`, ones on the sub-diagonal),
//! `G = (1, 0, .., 0)^T` and `H = (1, 0, .., 0)`.
//!
//! Conventions:
//! - One call sequence per frame: [`ArKalman::predict`] (optional: it is idempotent within a
//!   frame) then [`ArKalman::update`] with the frame's measurement, or [`ArKalman::skip`] for a
//!   low-match frame (the prediction stands). `update` and `skip` predict first when the
//!   frame was not predicted yet.
//! - Covariance update in Joseph form, `P = (I - K H) P (I - K H)^T + K sigma_w^2 K^T`, so `P`
//!   stays symmetric positive semi-definite over long runs.
//! - Prior before the first frame: every lag is `0` (the zero pose) with covariance
//!   `level^2 * 1 1^T + lag^2 * I` (`initial_level_std_deg`, `initial_lag_std_deg`): an
//!   unknown level shared by all lags plus a small independent spread. The first measurement
//!   therefore sets the whole state to about itself; no special first-frame code is needed.
//! - AR coefficients are fixed by the user or fitted by conditional least squares (not
//!   Yule-Walker), bias-compensated for the known sigma_w and with a prior towards the
//!   warm-up model, on the last `window_frames` of the parameter's track, see [`ar`]. The
//!   track is the measurement on measured frames and the prediction on skipped ones, so it
//!   stays evenly sampled. Refits run every `refit_every` frames; the order is fixed or the
//!   AIC choice over `1..=h_max`, after the stability guard (roots outside
//!   `max_root_modulus` are shrunk onto it, or the fit is discarded). Until the warm-up is
//!   over, and after a refit that found nothing usable, the filter keeps its model: at
//!   first a constant-velocity (`a = (2, -1)`) or random-walk (`a = (1)`) one; see
//!   [`FitConfig`].
//! - sigma_v is the user's or the fit's (the motion's innovation variance under the fitted
//!   coefficients, floored); sigma_w is the user's, measured beforehand against truth with
//!   [`estimate_sigma_w`] as the paper says.
//! - The state always holds `max(h_max, warm-up order)` lags; coefficients past the current
//!   order are zero, so the model is exactly AR(h) and a new order (AIC) or the end of the
//!   warm-up never changes the state's dimension or discards its covariance.
//! - [`smooth`] is the offline Rauch-Tung-Striebel smoother over a finished run, with fixed
//!   coefficients (the last fit).

pub mod ar;
mod config;
mod kalman;
mod kf;
mod pose_filter;
mod refit;
mod smooth;
mod window;

#[cfg(test)]
mod tests;

pub use ar::{
    ArFit, fit_ar, fit_ar_with_noise, max_root_modulus, select_order_aic,
    select_order_aic_with_noise, shrink_roots,
};
pub use config::{
    ArKalmanConfig, Coefficients, FitConfig, MAX_ORDER, Order, SigmaV, UnstablePolicy, WarmupModel,
};
pub use kalman::ArKalman;
pub use pose_filter::{
    DEFAULT_ARM_ACCEL_DEG_S2, FilterStep, ParamFilter, PoseFilter, PoseFilterConfig, TorsoFilter,
    estimate_sigma_w_pose,
};
pub use refit::FitOutcome;
pub use smooth::{ArModel, Smoothed, StatePrior, smooth};

/// Errors of the AR Kalman filter. Every message says what to change.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FilterError {
    #[error(
        "the AR order h is 0; the model needs at least one lag (h = 2 follows a smooth motion)"
    )]
    ZeroOrder,
    #[error("the AR order h = {order} is over the limit of {max}; use a smaller h (2 to 8)")]
    OrderTooLarge { order: usize, max: usize },
    #[error("AR coefficient a_{index} is {value}; give finite coefficients")]
    NonFiniteCoefficient { index: usize, value: f64 },
    #[error(
        "{got} AR coefficients given, but the filter holds {max} lags; give 1 to {max} coefficients or build a new filter with Coefficients::Fixed"
    )]
    CoefficientCount { got: usize, max: usize },
    #[error(
        "{name} = {value} is not a finite positive standard deviation; give it in degrees, > 0"
    )]
    BadSigma { name: &'static str, value: f64 },
    #[error(
        "sigma_v from residuals needs fitted coefficients; with Coefficients::Fixed give sigma_v as SigmaV::Fixed"
    )]
    SigmaVNeedsFit,
    #[error(
        "warm-up of {warmup} frames is too short for h_max = {order}: the fit needs at least {need} frames ({order} lags plus {order} + 1 rows); raise warmup_frames or lower the order"
    )]
    WarmupTooShort {
        warmup: usize,
        order: usize,
        need: usize,
    },
    #[error(
        "the fit window of {window} frames is shorter than the warm-up of {warmup}; make window_frames >= warmup_frames"
    )]
    WindowTooShort { window: usize, warmup: usize },
    #[error("refit_every = 0; refit every 1 or more frames")]
    ZeroRefitInterval,
    #[error(
        "max_root_modulus = {value}; give a value in (0, 1] (roots outside the unit circle make predictions through a gap diverge)"
    )]
    BadRootLimit { value: f64 },
    #[error(
        "max_shrink_modulus = {value} is below max_root_modulus = {max_root_modulus} or not finite; give a finite value >= max_root_modulus (1.1 shrinks fits that stray just outside)"
    )]
    BadShrinkLimit { value: f64, max_root_modulus: f64 },
    #[error("the measurement is {value}; call skip() for a frame without a usable measurement")]
    NonFiniteMeasurement { value: f64 },
    #[error("frame {frame}: the measurement is {value}; use None for a frame without one")]
    NonFiniteMeasurementAt { frame: usize, value: f64 },
    #[error("the state has {got} entries but the filter holds {expected} lags; give {expected}")]
    StateDimension { got: usize, expected: usize },
    #[error("the covariance is not usable: {reason}; give a symmetric matrix with finite entries")]
    BadCovariance { reason: String },
    #[error(
        "the series has {got} samples, an AR({order}) fit needs at least {need}; record more frames or lower the order"
    )]
    TooFewSamples {
        got: usize,
        order: usize,
        need: usize,
    },
    #[error(
        "the series has a NaN or infinite sample at index {index}; remove it or fill the gap first"
    )]
    NonFiniteSample { index: usize },
    #[error(
        "the normal equations of the AR({order}) fit are singular (a constant or too regular series); lower the order or record more varied motion"
    )]
    SingularFit { order: usize },
    #[error(
        "the predicted covariance at frame {frame} is singular, the smoother cannot invert it; give sigma_v > 0"
    )]
    SingularPrediction { frame: usize },
    #[error(
        "{measured} measured values but {truth} true values; give one true value per measured frame"
    )]
    LengthMismatch { measured: usize, truth: usize },
    #[error(
        "no frame has both a finite measured value and a finite true value; run the studio with tracking first"
    )]
    NoValidPairs,
    #[error("{param}: {source}")]
    InParameter {
        param: &'static str,
        source: Box<FilterError>,
    },
}

/// sigma_w "measured beforehand in a preliminary experiment": the RMS of `measured - truth`
/// over the frames where both are finite (a failed frame with a NaN measurement is one the
/// filter skips, so it does not count). Run the studio scene with known truth, track
/// without the filter, and give this value as `sigma_w_deg`.
///
/// The RMS includes any constant bias of the measurement: the filter cannot remove a bias
/// either, so the honest noise level for it is the whole error.
pub fn estimate_sigma_w(measured: &[f64], truth: &[f64]) -> Result<f64, FilterError> {
    if measured.len() != truth.len() {
        return Err(FilterError::LengthMismatch {
            measured: measured.len(),
            truth: truth.len(),
        });
    }
    let (sum_sq, count) = measured
        .iter()
        .zip(truth)
        .filter(|(m, t)| m.is_finite() && t.is_finite())
        .fold((0.0, 0usize), |(s, n), (m, t)| (s + (m - t).powi(2), n + 1));
    if count == 0 {
        return Err(FilterError::NoValidPairs);
    }
    Ok((sum_sq / count as f64).sqrt())
}
