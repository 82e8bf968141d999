//! [`ArKalman`]: the filter of one motion parameter.

use nalgebra::{DMatrix, DVector};

use super::ar::padded;
use super::config::{ArKalmanConfig, Coefficients, FitConfig, SigmaV};
use super::config::{check_coefficients, check_sigma};
use super::refit::{FitOutcome, refit};
use super::smooth::{ArModel, Smoothed, StatePrior, smooth};
use super::window::TrackWindow;
use super::{FilterError, kf};

#[derive(Clone, Debug)]
struct Fitting {
    config: FitConfig,
    window: TrackWindow,
    accepted: usize,
}

/// The AR(h) Kalman filter of one motion parameter; see the module docs for the model and
/// the per-frame call sequence.
#[derive(Clone, Debug)]
pub struct ArKalman {
    config: ArKalmanConfig,
    /// `a_1 .. a_d`, zero past the current order.
    coefficients: Vec<f64>,
    order: usize,
    sigma_v_deg: f64,
    state: DVector<f64>,
    covariance: DMatrix<f64>,
    /// The prediction of the open frame (after `predict`, before `update`/`skip`).
    pending: Option<f64>,
    frames: usize,
    fitting: Option<Fitting>,
    last_fit: Option<FitOutcome>,
}

impl ArKalman {
    pub fn new(config: ArKalmanConfig) -> Result<Self, FilterError> {
        config.validate()?;
        let dim = config.state_dim();
        let (initial, sigma_v_deg, fitting) = match (&config.coefficients, config.sigma_v) {
            (Coefficients::Fixed(a), SigmaV::Fixed(s)) => (a.clone(), s, None),
            (Coefficients::Fixed(_), SigmaV::FromResiduals { .. }) => {
                return Err(FilterError::SigmaVNeedsFit);
            }
            (Coefficients::Fitted(fit), sigma_v) => {
                let s = match sigma_v {
                    SigmaV::Fixed(s) => s,
                    SigmaV::FromResiduals { warmup_deg, .. } => warmup_deg,
                };
                let fitting = Fitting {
                    config: *fit,
                    window: TrackWindow::new(fit.window_frames, fit.order.max()),
                    accepted: 0,
                };
                (fit.warmup_model.coefficients().to_vec(), s, Some(fitting))
            }
        };
        let prior = StatePrior::diffuse(
            dim,
            config.initial_level_std_deg,
            config.initial_lag_std_deg,
        );
        Ok(Self {
            order: initial.len(),
            coefficients: padded(&initial, dim),
            sigma_v_deg,
            state: prior.mean,
            covariance: prior.covariance,
            pending: None,
            frames: 0,
            fitting,
            last_fit: None,
            config,
        })
    }

    /// The one-step prediction of y for the next frame; advances the state to the prior
    /// `s_{j|j-1}`, `P_{j|j-1}`. Calling it again before `update`/`skip` returns the same
    /// prediction without advancing twice.
    pub fn predict(&mut self) -> f64 {
        if let Some(y) = self.pending {
            return y;
        }
        let q = self.sigma_v_deg.powi(2);
        let y = kf::predict(&self.coefficients, q, &mut self.state, &mut self.covariance);
        self.pending = Some(y);
        y
    }

    /// Closes the frame with a measurement: Kalman update, then the measurement joins the
    /// track (and a refit may follow).
    pub fn update(&mut self, measurement: f64) -> Result<(), FilterError> {
        if !measurement.is_finite() {
            return Err(FilterError::NonFiniteMeasurement { value: measurement });
        }
        self.predict();
        let r = self.config.sigma_w_deg.powi(2);
        kf::update(measurement, r, &mut self.state, &mut self.covariance);
        self.close_frame(measurement, true);
        Ok(())
    }

    /// Closes a low-match frame: no measurement, the prediction stands (state and covariance
    /// stay the prior) and joins the track in place of a measurement.
    pub fn skip(&mut self) {
        let y = self.predict();
        self.close_frame(y, false);
    }

    /// The state: the prior after `predict`, the posterior after `update`/`skip`.
    pub fn state(&self) -> &DVector<f64> {
        &self.state
    }

    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.covariance
    }

    /// The current estimate of y, `H s` (the prediction while a frame is open).
    pub fn estimate(&self) -> f64 {
        self.state[0]
    }

    /// Variance of [`Self::estimate`], `P[0][0]`.
    pub fn variance(&self) -> f64 {
        self.covariance[(0, 0)]
    }

    /// The coefficients in use, `a_1 .. a_h` (h = [`Self::order`]).
    pub fn coefficients(&self) -> &[f64] {
        &self.coefficients[..self.order]
    }

    pub fn order(&self) -> usize {
        self.order
    }

    /// Lags held by the state (at least the order).
    pub fn state_dim(&self) -> usize {
        self.state.len()
    }

    pub fn sigma_v_deg(&self) -> f64 {
        self.sigma_v_deg
    }

    pub fn sigma_w_deg(&self) -> f64 {
        self.config.sigma_w_deg
    }

    pub fn config(&self) -> &ArKalmanConfig {
        &self.config
    }

    /// Closed frames so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// True while the coefficients are fitted but no fit has been accepted yet (the
    /// warm-up model runs).
    pub fn is_warming_up(&self) -> bool {
        self.fitting.as_ref().is_some_and(|f| f.accepted == 0)
    }

    pub fn last_fit(&self) -> Option<FitOutcome> {
        self.last_fit
    }

    /// The model in use: coefficients, sigma_v and sigma_w.
    pub fn model(&self) -> ArModel {
        ArModel {
            coefficients: self.coefficients().to_vec(),
            sigma_v_deg: self.sigma_v_deg,
            sigma_w_deg: self.config.sigma_w_deg,
        }
    }

    /// Replaces the state and its covariance (e.g. a known start); closes any open frame
    /// without recording it.
    pub fn set_state(
        &mut self,
        state: DVector<f64>,
        covariance: DMatrix<f64>,
    ) -> Result<(), FilterError> {
        let prior = StatePrior {
            mean: state,
            covariance,
        };
        prior.validate(self.state_dim())?;
        self.state = prior.mean;
        self.covariance = prior.covariance;
        self.pending = None;
        Ok(())
    }

    /// Fixes the coefficients to `a_1 .. a_h` (1 <= h <= [`Self::state_dim`]) and stops any
    /// refitting; sigma_v stays as it is.
    pub fn set_coefficients(&mut self, a: &[f64]) -> Result<(), FilterError> {
        check_coefficients(a)?;
        if a.len() > self.state_dim() {
            return Err(FilterError::CoefficientCount {
                got: a.len(),
                max: self.state_dim(),
            });
        }
        self.coefficients = padded(a, self.state_dim());
        self.order = a.len();
        self.fitting = None;
        Ok(())
    }

    /// Sets sigma_v (degrees); with fitted noise the next refit replaces it.
    pub fn set_sigma_v(&mut self, sigma_v_deg: f64) -> Result<(), FilterError> {
        check_sigma("sigma_v", sigma_v_deg)?;
        self.sigma_v_deg = sigma_v_deg;
        Ok(())
    }

    /// The RTS smoother over a finished run with the model in use (the last fit) and this
    /// filter's configured prior: one entry per frame, `None` for a low-match frame.
    pub fn smooth(&self, measurements: &[Option<f64>]) -> Result<Smoothed, FilterError> {
        let prior = StatePrior::diffuse(
            self.order,
            self.config.initial_level_std_deg,
            self.config.initial_lag_std_deg,
        );
        smooth(&self.model(), &prior, measurements)
    }

    fn close_frame(&mut self, value: f64, measured: bool) {
        self.pending = None;
        self.frames += 1;
        let Some(fitting) = &mut self.fitting else {
            return;
        };
        fitting.window.push(value, measured);
        let c = &fitting.config;
        if self.frames >= c.warmup_frames
            && (self.frames - c.warmup_frames).is_multiple_of(c.refit_every)
        {
            self.refit();
        }
    }

    fn refit(&mut self) {
        let Some(fitting) = &mut self.fitting else {
            return;
        };
        let noise_var = self.config.sigma_w_deg.powi(2);
        let innovation_var = self.sigma_v_deg.powi(2);
        let moments = fitting.window.moments();
        let guarded = match refit(moments, &fitting.config, noise_var, innovation_var) {
            Ok(g) => g,
            Err(outcome) => {
                self.last_fit = Some(outcome);
                return;
            }
        };
        if let SigmaV::FromResiduals { min_deg, .. } = self.config.sigma_v {
            self.sigma_v_deg = guarded.innovation_var.max(min_deg * min_deg).sqrt();
        }
        fitting.accepted += 1;
        self.order = guarded.coefficients.len();
        self.coefficients = padded(&guarded.coefficients, self.state.len());
        self.last_fit = Some(guarded.outcome);
    }
}
