//! [`PoseFilter`]: one [`ArKalman`] per motion parameter, in the order of
//! [`crate::engine::pose::PARAM_NAMES`].

use serde::{Deserialize, Serialize};

use super::kalman::ArKalman;
use super::{ArKalmanConfig, FilterError, estimate_sigma_w};
use crate::engine::pose::{PARAM_COUNT, PARAM_NAMES};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PoseFilterConfig {
    /// The settings of every parameter's filter.
    pub filter: ArKalmanConfig,
    /// Per-parameter sigma_w (degrees, e.g. from [`estimate_sigma_w_pose`] on a studio run),
    /// overriding `filter.sigma_w_deg`: a cylinder's twist is far less certain than its
    /// flexion.
    pub sigma_w_deg: Option<[f64; PARAM_COUNT]>,
}

impl Default for PoseFilterConfig {
    /// [`ArKalmanConfig::default`] for every parameter, one sigma_w for all until measured.
    fn default() -> Self {
        Self {
            filter: ArKalmanConfig::default(),
            sigma_w_deg: None,
        }
    }
}

/// What [`PoseFilter::step`] did for one frame (degrees).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterStep {
    /// The one-step predictions, before this frame's measurement.
    pub predicted: [f64; PARAM_COUNT],
    /// The filtered values (the predictions where no measurement was used).
    pub estimate: [f64; PARAM_COUNT],
    /// The frame had no measurement (a low-match frame): the prediction stands.
    pub used_prediction: bool,
    /// Which parameters were updated with a measurement (a NaN component is skipped).
    pub measured: [bool; PARAM_COUNT],
}

#[derive(Clone, Debug)]
pub struct PoseFilter {
    /// One per parameter, `PARAM_COUNT` long.
    filters: Vec<ArKalman>,
}

impl PoseFilter {
    pub fn new(config: &PoseFilterConfig) -> Result<Self, FilterError> {
        let filters = (0..PARAM_COUNT)
            .map(|i| {
                let mut c = config.filter.clone();
                if let Some(sigma_w) = config.sigma_w_deg {
                    c.sigma_w_deg = sigma_w[i];
                }
                ArKalman::new(c).map_err(|e| in_param(i, e))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { filters })
    }

    /// The one-step predictions of the next frame (the search starts there). Calling
    /// [`Self::step`] afterwards closes that same frame without predicting twice.
    pub fn predict(&mut self) -> [f64; PARAM_COUNT] {
        let mut out = [0.0; PARAM_COUNT];
        for (o, f) in out.iter_mut().zip(self.filters.iter_mut()) {
            *o = f.predict();
        }
        out
    }

    /// One frame: predict every parameter, then update with the measurement or, for `None`
    /// (a low-match frame), let the prediction stand. A non-finite component of a
    /// measurement is treated as missing for that parameter alone.
    pub fn step(&mut self, measurement: Option<[f64; PARAM_COUNT]>) -> FilterStep {
        let mut out = FilterStep {
            predicted: [0.0; PARAM_COUNT],
            estimate: [0.0; PARAM_COUNT],
            used_prediction: measurement.is_none(),
            measured: [false; PARAM_COUNT],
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

    /// The filters, in the order of [`PARAM_NAMES`].
    pub fn filters(&self) -> &[ArKalman] {
        &self.filters
    }

    pub fn filters_mut(&mut self) -> &mut [ArKalman] {
        &mut self.filters
    }

    /// RTS smoothing of a finished run (one entry per frame, `None` = low-match frame) with
    /// each parameter's last fit; non-finite components count as missing, as in `step`.
    pub fn smooth(
        &self,
        measurements: &[Option<[f64; PARAM_COUNT]>],
    ) -> Result<Vec<[f64; PARAM_COUNT]>, FilterError> {
        let mut out = vec![[0.0; PARAM_COUNT]; measurements.len()];
        for (i, filter) in self.filters.iter().enumerate() {
            let track: Vec<Option<f64>> = measurements
                .iter()
                .map(|m| m.map(|m| m[i]).filter(|v| v.is_finite()))
                .collect();
            let smoothed = filter.smooth(&track).map_err(|e| in_param(i, e))?;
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
        *sigma = estimate_sigma_w(&m, &t).map_err(|e| in_param(i, e))?;
    }
    Ok(out)
}

fn in_param(i: usize, source: FilterError) -> FilterError {
    FilterError::InParameter {
        param: PARAM_NAMES[i],
        source: Box::new(source),
    }
}
