//! [`PoseFilter`]: one [`ArKalman`] per motion parameter, in the order of
//! [`crate::engine::pose::PARAM_NAMES`]; [`TorsoFilter`]: the same for the torso's 6
//! parameters ([`crate::engine::pose::TORSO_PARAM_NAMES`], cm and degrees).

use serde::{Deserialize, Serialize};

use super::kalman::ArKalman;
use super::{ArKalmanConfig, FilterError, SigmaV, estimate_sigma_w};
use crate::engine::pose::{PARAM_COUNT, PARAM_NAMES, TORSO_PARAM_COUNT, TORSO_PARAM_NAMES};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PoseFilterConfig {
    /// The settings of every parameter's filter.
    pub filter: ArKalmanConfig,
    /// Per-parameter sigma_w (degrees, e.g. from [`estimate_sigma_w_pose`] on a studio run),
    /// overriding `filter.sigma_w_deg`: a cylinder's twist is far less certain than its
    /// flexion.
    pub sigma_w_deg: Option<[f64; PARAM_COUNT]>,
    /// The torso's sigma_w (x, y, z in cm; yaw, lean forward, lean side in degrees);
    /// `None`: half a voxel for the position and `filter.sigma_w_deg` for the angles
    /// ([`Self::torso_sigma_w`]).
    pub torso_sigma_w: Option<[f64; TORSO_PARAM_COUNT]>,
    /// Longest time (s) an arm's prediction may stand in for its measurement; after that the
    /// arm is searched again over a wide range.
    pub max_predict_s: f64,
    /// The sigma_v floor as an acceleration (deg/s^2 for the angles; the torso's positions
    /// take the same number in cm/s^2): with sigma_v from the residuals, its `min_deg`
    /// becomes this times the frame time squared, so the floor follows the frame rate.
    /// `None`: `filter.sigma_v` as it is.
    pub arm_accel_deg_s2: Option<f64>,
}

impl Default for PoseFilterConfig {
    /// [`ArKalmanConfig::default`] for every parameter, one sigma_w for all until measured.
    /// Predictions stand for at most 0.3 s: half the period of a brisk wave (about 1.7 Hz),
    /// after which a constant-velocity guess is already swinging the wrong way.
    ///
    /// The arms' sigma_v floor: 5400 deg/s^2, 6 deg a frame at 30 fps. A constant-velocity
    /// prediction misses by the acceleration times the frame time squared; in the real motion
    /// clips of `../shared/data/mocap/BAR_CLIPS` at 30 fps the 95th percentile of a joint
    /// angle's second difference is 1.7 to 11 deg a frame (punches to a wave; 6 to 7 for the
    /// walk and the hop), about 5400 deg/s^2 in the middle. The 3 deg of
    /// [`super::SigmaV::default`] (a calm gesture) made the filter lag every brisk move.
    /// The torso's filters take the same floor: for its positions (6 cm a frame) that is far
    /// above a body's acceleration, so they follow the fit (good to half a voxel) rather
    /// than smooth a turn or a hop away; measured on the clips, a floor for the arms alone
    /// lost 62 frames where both lost 52 (69 with the old 3).
    fn default() -> Self {
        Self {
            filter: ArKalmanConfig::default(),
            sigma_w_deg: None,
            torso_sigma_w: None,
            max_predict_s: 0.3,
            arm_accel_deg_s2: Some(DEFAULT_ARM_ACCEL_DEG_S2),
        }
    }
}

/// [`PoseFilterConfig::arm_accel_deg_s2`]'s default.
pub const DEFAULT_ARM_ACCEL_DEG_S2: f64 = 5400.0;

impl PoseFilterConfig {
    /// The torso's sigma_w for a grid of `voxel_cm` voxels: the fit's position is good to
    /// about half a voxel, its angles as well as the arms'.
    pub fn torso_sigma_w(&self, voxel_cm: f64) -> [f64; TORSO_PARAM_COUNT] {
        self.torso_sigma_w.unwrap_or_else(|| {
            let p = 0.5 * voxel_cm;
            let a = self.filter.sigma_w_deg;
            [p, p, p, a, a, a]
        })
    }

    /// This config with the arms' sigma_v floor for `fps` frames a second
    /// ([`Self::arm_accel_deg_s2`]).
    pub fn at_frame_rate(&self, fps: f64) -> Self {
        let mut config = self.clone();
        if let (Some(_), SigmaV::FromResiduals { min_deg, .. }) =
            (self.arm_accel_deg_s2, &mut config.filter.sigma_v)
            && fps.is_finite()
            && fps > 0.0
        {
            *min_deg = self.arm_unit_deg(fps);
        }
        config
    }

    /// How far an arm angle may move in one frame beyond what its velocity carries it (deg):
    /// [`Self::arm_accel_deg_s2`] times the frame time squared (6 deg at 30 fps), or
    /// [`DEFAULT_ARM_ACCEL_DEG_S2`]'s without one; 30 fps where the rate is unknown.
    pub fn arm_unit_deg(&self, fps: f64) -> f64 {
        let fps = if fps.is_finite() && fps > 0.0 {
            fps
        } else {
            30.0
        };
        self.arm_accel_deg_s2.unwrap_or(DEFAULT_ARM_ACCEL_DEG_S2) / (fps * fps)
    }

    /// [`Self::max_predict_s`] in frames at `fps` (at least one).
    pub fn max_predict_frames(&self, fps: f64) -> usize {
        (self.max_predict_s * fps).ceil().max(1.0) as usize
    }
}

/// What [`ParamFilter::step`] did for one frame (degrees, or cm for a torso position).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterStep<const N: usize = PARAM_COUNT> {
    /// The one-step predictions, before this frame's measurement.
    pub predicted: [f64; N],
    /// The filtered values (the predictions where no measurement was used).
    pub estimate: [f64; N],
    /// The frame had no measurement (a low-match frame): the prediction stands.
    pub used_prediction: bool,
    /// Which parameters were updated with a measurement (a NaN component is skipped).
    pub measured: [bool; N],
}

/// One [`ArKalman`] per parameter of an `N`-vector.
#[derive(Clone, Debug)]
pub struct ParamFilter<const N: usize = PARAM_COUNT> {
    /// One per parameter, `N` long.
    filters: Vec<ArKalman>,
    names: &'static [&'static str; N],
}

/// The 8 arm parameters' filters.
pub type PoseFilter = ParamFilter<PARAM_COUNT>;
/// The torso's 6 parameters' filters.
pub type TorsoFilter = ParamFilter<TORSO_PARAM_COUNT>;

impl ParamFilter<PARAM_COUNT> {
    pub fn new(config: &PoseFilterConfig) -> Result<Self, FilterError> {
        Self::with_configs(&PARAM_NAMES, |i| {
            let mut c = config.filter.clone();
            if let Some(sigma_w) = config.sigma_w_deg {
                c.sigma_w_deg = sigma_w[i];
            }
            c
        })
    }
}

impl ParamFilter<TORSO_PARAM_COUNT> {
    /// The torso's filters for a grid of `voxel_cm` voxels (see
    /// [`PoseFilterConfig::torso_sigma_w`]).
    pub fn torso(config: &PoseFilterConfig, voxel_cm: f64) -> Result<Self, FilterError> {
        let sigma_w = config.torso_sigma_w(voxel_cm);
        Self::with_configs(&TORSO_PARAM_NAMES, |i| ArKalmanConfig {
            sigma_w_deg: sigma_w[i],
            ..config.filter.clone()
        })
    }
}

impl<const N: usize> ParamFilter<N> {
    fn with_configs(
        names: &'static [&'static str; N],
        config: impl Fn(usize) -> ArKalmanConfig,
    ) -> Result<Self, FilterError> {
        let filters = (0..N)
            .map(|i| ArKalman::new(config(i)).map_err(|e| in_param(names[i], e)))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { filters, names })
    }

    /// Restarts parameter `i` at `value` (a re-acquired arm: its old track says nothing
    /// about where it is now).
    pub fn restart(&mut self, i: usize, value: f64) {
        let Some(f) = self.filters.get_mut(i) else {
            return;
        };
        if let Ok(mut fresh) = ArKalman::new(f.config().clone())
            && fresh.update(value).is_ok()
        {
            *f = fresh;
        }
    }

    /// The one-step predictions of the next frame (the search starts there). Calling
    /// [`Self::step`] afterwards closes that same frame without predicting twice.
    pub fn predict(&mut self) -> [f64; N] {
        let mut out = [0.0; N];
        for (o, f) in out.iter_mut().zip(self.filters.iter_mut()) {
            *o = f.predict();
        }
        out
    }

    /// One frame: predict every parameter, then update with the measurement or, for `None`
    /// (a low-match frame), let the prediction stand. A non-finite component of a
    /// measurement is treated as missing for that parameter alone.
    pub fn step(&mut self, measurement: Option<[f64; N]>) -> FilterStep<N> {
        let mut out = FilterStep {
            predicted: [0.0; N],
            estimate: [0.0; N],
            used_prediction: measurement.is_none(),
            measured: [false; N],
        };
        for (i, filter) in self.filters.iter_mut().enumerate() {
            out.predicted[i] = filter.predict();
            match measurement.map(|m| m[i]).filter(|v| v.is_finite()) {
                Some(m) => {
                    // `m` is finite, so the update cannot fail; skip defensively if it did.
                    if filter.update(m).is_ok() {
                        out.measured[i] = true;
                    } else {
                        filter.skip();
                    }
                }
                None => filter.skip(),
            }
            out.estimate[i] = filter.estimate();
        }
        out
    }

    /// The filters, in parameter order.
    pub fn filters(&self) -> &[ArKalman] {
        &self.filters
    }

    pub fn filters_mut(&mut self) -> &mut [ArKalman] {
        &mut self.filters
    }

    /// RTS smoothing of a finished run (one entry per frame, `None` = low-match frame) with
    /// each parameter's last fit; non-finite components count as missing, as in `step`.
    pub fn smooth(&self, measurements: &[Option<[f64; N]>]) -> Result<Vec<[f64; N]>, FilterError> {
        let mut out = vec![[0.0; N]; measurements.len()];
        for (i, filter) in self.filters.iter().enumerate() {
            let track: Vec<Option<f64>> = measurements
                .iter()
                .map(|m| m.map(|m| m[i]).filter(|v| v.is_finite()))
                .collect();
            let smoothed = filter
                .smooth(&track)
                .map_err(|e| in_param(self.names[i], e))?;
            for (frame, y) in out.iter_mut().zip(smoothed.smoothed) {
                frame[i] = y;
            }
        }
        Ok(out)
    }
}

/// [`estimate_sigma_w`] per parameter over a run: `measured[frame]` against `truth[frame]`.
pub fn estimate_sigma_w_pose(
    measured: &[[f64; PARAM_COUNT]],
    truth: &[[f64; PARAM_COUNT]],
) -> Result<[f64; PARAM_COUNT], FilterError> {
    let mut out = [0.0; PARAM_COUNT];
    for (i, sigma) in out.iter_mut().enumerate() {
        let m: Vec<f64> = measured.iter().map(|p| p[i]).collect();
        let t: Vec<f64> = truth.iter().map(|p| p[i]).collect();
        *sigma = estimate_sigma_w(&m, &t).map_err(|e| in_param(PARAM_NAMES[i], e))?;
    }
    Ok(out)
}

fn in_param(param: &'static str, source: FilterError) -> FilterError {
    FilterError::InParameter {
        param,
        source: Box::new(source),
    }
}
