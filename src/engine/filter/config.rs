//! Settings of one parameter's AR Kalman filter, with their validation.

use serde::{Deserialize, Serialize};

use super::FilterError;

/// Largest AR order accepted. At 30 fps 16 lags are half a second of a smooth track, whose
/// lagged values are so correlated that the normal equations lose most of their digits.
pub const MAX_ORDER: usize = 16;

/// Where the AR coefficients `a_1 .. a_h` come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Coefficients {
    /// The user's `a_1 .. a_h` (h = the length); never refitted.
    Fixed(Vec<f64>),
    /// Least-squares fits on the parameter's track so far.
    Fitted(FitConfig),
}

/// The AR order of a fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Order {
    /// Always fit this order h.
    Fixed(usize),
    /// At every refit choose h in `1..=max` by the smallest AIC on the track so far.
    Aic { max: usize },
}

impl Order {
    /// The largest order this setting can fit.
    pub fn max(self) -> usize {
        match self {
            Order::Fixed(h) | Order::Aic { max: h } => h,
        }
    }
}

/// The model run before the warm-up's first fit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WarmupModel {
    /// `y_j = y_{j-1} + v_j`: the prediction holds the last estimate.
    RandomWalk,
    /// `y_j = 2 y_{j-1} - y_{j-2} + v_j`: the prediction continues the last velocity.
    #[default]
    ConstantVelocity,
}

impl WarmupModel {
    pub fn coefficients(self) -> &'static [f64] {
        match self {
            WarmupModel::RandomWalk => &[1.0],
            WarmupModel::ConstantVelocity => &[2.0, -1.0],
        }
    }
}

/// What to do with a fit whose characteristic roots leave the allowed disc.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UnstablePolicy {
    /// Scale `a_i` by `rho^i`, which scales every root by `rho`, so the largest root lands
    /// on `max_root_modulus` (see [`super::shrink_roots`]), for roots up to
    /// `max_shrink_modulus`; a fit with a root beyond that is discarded as with
    /// `KeepPrevious`.
    #[default]
    Shrink,
    /// Discard the fit and keep the coefficients in use.
    KeepPrevious,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FitConfig {
    pub order: Order,
    /// Frames recorded before the first fit; the warm-up model runs until then.
    pub warmup_frames: usize,
    pub warmup_model: WarmupModel,
    /// Refit after every this many frames (1 = every frame).
    pub refit_every: usize,
    /// The fit uses the last this many frames of the track.
    pub window_frames: usize,
    /// Largest allowed modulus of the characteristic roots (eigenvalues of `F`).
    pub max_root_modulus: f64,
    pub unstable: UnstablePolicy,
    /// With [`UnstablePolicy::Shrink`], the largest root modulus that is still shrunk.
    pub max_shrink_modulus: f64,
    /// Prior std of each coefficient around the warm-up model's (0 past its order), or
    /// `None` for the plain fit; see the module docs of [`super::ar`].
    pub prior_std: Option<f64>,
}

impl Default for FitConfig {
    /// - order: AIC over 1..=3; 3 lags hold a sinusoid (AR(2)) plus a drift; more lags add
    ///   variance without predicting better through a gap (on the studio demo, allowing 4
    ///   raised the wrist error through the occlusion by a fifth);
    /// - warm-up: 30 frames (1 s at 30 fps), 9 regression rows per coefficient at h = 3;
    ///   a constant-velocity model meanwhile, since an arm in motion keeps moving;
    /// - refit every 5 frames: the fit itself costs a few microseconds (the lag products are
    ///   kept up to date frame by frame), but the character of an arm motion changes over
    ///   tenths of a second, not from one frame to the next;
    /// - window: 300 frames (10 s at 30 fps), several cycles of arm motion at 0.2-2 Hz yet
    ///   short enough to follow a change of motion;
    /// - roots up to modulus 1: a sinusoid or a constant velocity sits on the unit circle,
    ///   and any root outside it makes the prediction through a gap grow without bound;
    /// - shrink up to modulus 1.1: a smooth track's fit strays just outside the circle by
    ///   noise (the root of a slow motion sits near 1), while a fit with a root beyond 1.1
    ///   is wrong in shape, not only in scale, and shrinking would keep a wrong model;
    /// - prior std 0.05 around the constant-velocity model: a 0.5 Hz motion at 30 fps sits
    ///   0.011 from it (`2 - 2 cos w`), a 2 Hz one 0.17; the prior outweighs a 10 s window
    ///   only along the curvature of slow motion, which the data cannot settle (module docs
    ///   of [`super::ar`]), and a 2 Hz motion's data outweighs it four to one.
    fn default() -> Self {
        Self {
            order: Order::Aic { max: 3 },
            warmup_frames: 30,
            warmup_model: WarmupModel::ConstantVelocity,
            refit_every: 5,
            window_frames: 300,
            max_root_modulus: 1.0,
            unstable: UnstablePolicy::Shrink,
            max_shrink_modulus: 1.1,
            prior_std: Some(0.05),
        }
    }
}

/// The process noise sigma_v (degrees).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum SigmaV {
    /// The user's sigma_v in degrees.
    Fixed(f64),
    /// From the residuals of the (bias-compensated) fit on the track: the motion's
    /// innovation variance, the residual variance with the measurement noise's share
    /// removed (see [`super::ar`]), and at least `min_deg`.
    FromResiduals {
        /// sigma_v of the warm-up model.
        warmup_deg: f64,
        /// Floor, so a nearly perfect fit never makes the filter ignore the measurements.
        min_deg: f64,
    },
}

impl Default for SigmaV {
    /// Warm-up 3 deg: a constant-velocity model misses by the acceleration times the frame
    /// time squared; a brisk gesture reverses 300 deg/s within 0.2 s, 3000 deg/s^2 /
    /// (30 fps)^2 = 3 deg. Floor 3 deg as well: a fit on a calm stretch leaves tiny residuals,
    /// and a filter that trusted them would lag far behind when the arm starts to move.
    fn default() -> Self {
        SigmaV::FromResiduals {
            warmup_deg: 3.0,
            min_deg: 3.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArKalmanConfig {
    pub coefficients: Coefficients,
    pub sigma_v: SigmaV,
    /// Measurement noise sigma_w, degrees; measure it with [`super::estimate_sigma_w`].
    pub sigma_w_deg: f64,
    /// Prior std of the level shared by all lags before the first measurement, degrees.
    pub initial_level_std_deg: f64,
    /// Prior std of each lag around that level, degrees.
    pub initial_lag_std_deg: f64,
}

impl Default for ArKalmanConfig {
    /// - coefficients fitted on the track ([`FitConfig::default`]), sigma_v from the fit;
    /// - sigma_w 1 deg: the fit places a part to about a voxel at its far end; 1 cm at the
    ///   56 cm from shoulder to wrist is 1 deg (the quantisation of the default 1 deg search
    ///   step adds 1/sqrt(12) of that); replace it by the value measured on a studio run;
    /// - prior level std 180 deg: uninformative over every joint range of
    ///   [`crate::engine::pose::DEFAULT_LIMITS_DEG`]; lag std 10 deg: an arm at 300 deg/s
    ///   moves 10 deg per frame at 30 fps.
    fn default() -> Self {
        Self {
            coefficients: Coefficients::Fitted(FitConfig::default()),
            sigma_v: SigmaV::default(),
            sigma_w_deg: 1.0,
            initial_level_std_deg: 180.0,
            initial_lag_std_deg: 10.0,
        }
    }
}

impl ArKalmanConfig {
    /// Fixed coefficients and noise levels: the paper's setting with everything known.
    pub fn fixed(coefficients: Vec<f64>, sigma_v_deg: f64, sigma_w_deg: f64) -> Self {
        Self {
            coefficients: Coefficients::Fixed(coefficients),
            sigma_v: SigmaV::Fixed(sigma_v_deg),
            sigma_w_deg,
            ..Self::default()
        }
    }

    /// Number of lags in the state: the fixed order, or the largest fit order and the
    /// warm-up model's order, whichever is larger.
    pub fn state_dim(&self) -> usize {
        match &self.coefficients {
            Coefficients::Fixed(a) => a.len(),
            Coefficients::Fitted(fit) => fit.order.max().max(fit.warmup_model.coefficients().len()),
        }
    }

    pub fn validate(&self) -> Result<(), FilterError> {
        check_sigma("sigma_w_deg", self.sigma_w_deg)?;
        check_sigma("initial_level_std_deg", self.initial_level_std_deg)?;
        check_sigma("initial_lag_std_deg", self.initial_lag_std_deg)?;
        match self.sigma_v {
            SigmaV::Fixed(s) => check_sigma("sigma_v", s)?,
            SigmaV::FromResiduals {
                warmup_deg,
                min_deg,
            } => {
                check_sigma("sigma_v warmup_deg", warmup_deg)?;
                check_sigma("sigma_v min_deg", min_deg)?;
            }
        }
        match &self.coefficients {
            Coefficients::Fixed(a) => {
                if matches!(self.sigma_v, SigmaV::FromResiduals { .. }) {
                    return Err(FilterError::SigmaVNeedsFit);
                }
                check_coefficients(a)
            }
            Coefficients::Fitted(fit) => fit.validate(),
        }
    }
}

impl FitConfig {
    pub fn validate(&self) -> Result<(), FilterError> {
        let order = self.order.max();
        check_order(order)?;
        // h lags before the first row, then at least h + 1 rows so the residual has a
        // degree of freedom left.
        let need = 2 * order + 1;
        if self.warmup_frames < need {
            return Err(FilterError::WarmupTooShort {
                warmup: self.warmup_frames,
                order,
                need,
            });
        }
        if self.window_frames < self.warmup_frames {
            return Err(FilterError::WindowTooShort {
                window: self.window_frames,
                warmup: self.warmup_frames,
            });
        }
        if self.refit_every == 0 {
            return Err(FilterError::ZeroRefitInterval);
        }
        let m = self.max_root_modulus;
        if !(m > 0.0 && m <= 1.0) {
            return Err(FilterError::BadRootLimit { value: m });
        }
        if let Some(std) = self.prior_std {
            check_sigma("prior_std", std)?;
        }
        let s = self.max_shrink_modulus;
        if !(s >= m) || !s.is_finite() {
            return Err(FilterError::BadShrinkLimit {
                value: s,
                max_root_modulus: m,
            });
        }
        Ok(())
    }
}

pub(super) fn check_sigma(name: &'static str, value: f64) -> Result<(), FilterError> {
    // `!(x > 0)` also rejects NaN.
    if !(value > 0.0) || !value.is_finite() {
        return Err(FilterError::BadSigma { name, value });
    }
    Ok(())
}

pub(super) fn check_order(order: usize) -> Result<(), FilterError> {
    if order == 0 {
        return Err(FilterError::ZeroOrder);
    }
    if order > MAX_ORDER {
        return Err(FilterError::OrderTooLarge {
            order,
            max: MAX_ORDER,
        });
    }
    Ok(())
}

pub(super) fn check_coefficients(a: &[f64]) -> Result<(), FilterError> {
    check_order(a.len())?;
    if let Some((i, &value)) = a.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(FilterError::NonFiniteCoefficient {
            index: i + 1,
            value,
        });
    }
    Ok(())
}
