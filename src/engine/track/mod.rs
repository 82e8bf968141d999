//! Tracking a sequence (paper sections 3-4, Fig. 6): per frame silhouettes -> carve -> fit
//! from the prediction -> filter.
//!
//! Frame `initial.frame` takes the hand-fitted initial pose. For each later frame the search
//! starts from the prediction: the Kalman filter's one-step prediction with the filter on, the
//! previous frame's pose with it off (with the filter on, the previous pose is taken instead
//! when it matches the new volume better: a prediction overshoots when a motion stops). On a
//! low-match frame (a part's ratio under the threshold) the filter skips that arm's
//! measurement and its prediction stands for that arm; with the filter off the raw fit stands. With both runs requested, both use the same carved volumes.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::Serialize;

use super::fault::Fault;
use super::filter::{FilterError, PoseFilter, PoseFilterConfig};
use super::fit::{self, FitConfig, FitResult};
use super::model::{ArmModel, MatchScorer};
use super::pipeline::{FramePipeline, PipelineError};
use super::pose::{PARAM_COUNT, Side, TorsoPlacement, arm_in_world};
use super::project::InitialPose;

pub mod export;
pub mod metrics;

#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    #[error(transparent)]
    Filter(#[from] FilterError),
    #[error(
        "the project has no initial pose; fit the first frame by hand in the Pose panel or set it with `voxarm pose`"
    )]
    NoInitialPose,
    #[error(
        "the sequence has no frames after the initial frame {initial}; there is nothing to track"
    )]
    NoFrames { initial: usize },
    #[error("cancelled")]
    Cancelled,
}

/// One tracked frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrackFrame {
    pub index: usize,
    /// The pose the run outputs for this frame.
    pub params_deg: [f64; PARAM_COUNT],
    /// The raw fit (the measurement).
    pub measured_deg: [f64; PARAM_COUNT],
    /// Where the search started.
    pub start_deg: [f64; PARAM_COUNT],
    /// Per-part ratios of the raw fit (left upper, left fore, right upper, right fore).
    pub ratios: [f64; 4],
    pub combined: f64,
    pub low_match: bool,
    /// The filter's prediction replaced the measurement.
    pub used_prediction: bool,
    /// Shoulder, elbow, wrist per side (world cm) of `params_deg`.
    pub joints_cm: [[[f64; 3]; 3]; 2],
    /// Cameras left out of this frame, and why (empty on a clean frame).
    pub faults: Vec<Fault>,
}

/// One run over the sequence.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrackRun {
    pub kalman: bool,
    pub frames: Vec<TrackFrame>,
    /// Median wall time of fit + filter per frame (ms).
    pub fit_ms: f64,
    pub filter_ms: f64,
    /// Median time of decode + silhouettes + carve per frame (shared by the runs), ms.
    pub pipeline_ms: f64,
}

impl TrackRun {
    /// Median time per frame of the whole chain (decode, silhouettes, carve, fit, filter).
    pub fn ms_per_frame(&self) -> f64 {
        self.pipeline_ms + self.fit_ms + self.filter_ms
    }
}

/// Joints of a pose, `[side][shoulder, elbow, wrist]`.
pub fn joints_of(
    model: &ArmModel,
    placement: &TorsoPlacement,
    params: &[f64; PARAM_COUNT],
) -> [[[f64; 3]; 3]; 2] {
    Side::BOTH.map(|side| {
        let a = arm_in_world(&model.skeleton, placement, params, side);
        [
            a.shoulder_cm.to_array(),
            a.elbow_cm.to_array(),
            a.wrist_cm.to_array(),
        ]
    })
}

struct Runner {
    kalman: Option<PoseFilter>,
    previous: [f64; PARAM_COUNT],
    /// Per arm, the last fit that matched (a third place to search from after a gap).
    last_good: [f64; PARAM_COUNT],
    frames: Vec<TrackFrame>,
    fit_ms: Vec<f64>,
    filter_ms: Vec<f64>,
}

impl Runner {
    fn prediction(&mut self) -> [f64; PARAM_COUNT] {
        match &mut self.kalman {
            Some(f) => f.predict(),
            None => self.previous,
        }
    }

    fn record(
        &mut self,
        index: usize,
        start: [f64; PARAM_COUNT],
        fit: &FitResult,
        threshold: f64,
        model: &ArmModel,
        placement: &TorsoPlacement,
    ) {
        let t = Instant::now();
        let (params, used_prediction) = match &mut self.kalman {
            Some(f) => {
                // An arm with a low-match part gives no measurement (NaN: the filter lets its
                // prediction stand); the other arm's fit is still used.
                let mut measurement = fit.params_deg;
                let mut skipped = false;
                for side in Side::BOTH {
                    let o = side.offset();
                    let parts = &fit.ratios[o / 2..o / 2 + 2];
                    if parts.iter().any(|&r| r < threshold) {
                        measurement[o..o + 4].fill(f64::NAN);
                        skipped = true;
                    } else {
                        self.last_good[o..o + 4].copy_from_slice(&fit.params_deg[o..o + 4]);
                    }
                }
                (f.step(Some(measurement)).estimate, skipped)
            }
            None => (fit.params_deg, false),
        };
        self.filter_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let mut params = params;
        model.clamp(&mut params);
        self.previous = params;
        self.frames.push(TrackFrame {
            index,
            params_deg: params,
            measured_deg: fit.params_deg,
            start_deg: start,
            ratios: fit.ratios,
            combined: fit.combined,
            low_match: fit.low_match,
            used_prediction,
            joints_cm: joints_of(model, placement, &params),
            faults: Vec::new(),
        });
    }
}

/// Median of timings (NaN when empty), shared by `track` and `voxarm bench`.
pub fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        (values[n / 2 - 1] + values[n / 2]) / 2.0
    }
}

/// Tracks the pipeline's sequence with the filter on and/or off (`modes`).
pub fn track(
    pipeline: &FramePipeline,
    filter: &PoseFilterConfig,
    modes: &[bool],
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> Result<Vec<TrackRun>, TrackError> {
    let project = &pipeline.project;
    let initial: InitialPose = project.initial_pose.ok_or(TrackError::NoInitialPose)?;
    let count = pipeline.frame_count();
    if initial.frame + 1 >= count {
        return Err(TrackError::NoFrames {
            initial: initial.frame,
        });
    }
    let model = &project.model;
    let fit_config: FitConfig = project.fit;
    let mut runners = modes
        .iter()
        .map(|&kalman| {
            let filter = if kalman {
                let mut f = PoseFilter::new(filter)?;
                // The hand-fitted first frame is the first measurement.
                f.step(Some(initial.params_deg));
                Some(f)
            } else {
                None
            };
            Ok(Runner {
                kalman: filter,
                previous: initial.params_deg,
                last_good: initial.params_deg,
                frames: Vec::new(),
                fit_ms: Vec::new(),
                filter_ms: Vec::new(),
            })
        })
        .collect::<Result<Vec<_>, FilterError>>()?;
    let total = count - initial.frame;
    let mut pipeline_ms = Vec::new();
    for index in initial.frame..count {
        if cancel.load(Ordering::Relaxed) {
            return Err(TrackError::Cancelled);
        }
        let t = Instant::now();
        let (_, hull) = pipeline.process(index)?;
        pipeline_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let target = hull.skin.as_ref().unwrap_or(&hull.set);
        let scorer = MatchScorer::new(model, initial.placement, hull.grid, target);
        for runner in &mut runners {
            if index == initial.frame {
                let first = fit::evaluate(&scorer, &initial.params_deg, &fit_config);
                runner.frames.push(TrackFrame {
                    index,
                    params_deg: initial.params_deg,
                    measured_deg: initial.params_deg,
                    start_deg: initial.params_deg,
                    ratios: first.ratios,
                    combined: first.combined,
                    low_match: first.low_match,
                    used_prediction: false,
                    joints_cm: joints_of(model, &initial.placement, &initial.params_deg),
                    faults: Vec::new(),
                });
                continue;
            }
            let t = Instant::now();
            // Search near the prediction, or near the previous pose, the last good fit or the
            // last raw fit where those match better (a prediction overshoots when a motion
            // stops, and drifts through a long gap).
            let predicted = runner.prediction();
            let start = if runner.kalman.is_some() {
                let last_fit = runner
                    .frames
                    .last()
                    .map_or(runner.previous, |f| f.measured_deg);
                [predicted, runner.previous, runner.last_good, last_fit]
                    .into_iter()
                    .map(|p| (fit::evaluate(&scorer, &p, &fit_config).combined, p))
                    .fold((f64::NEG_INFINITY, predicted), |best, c| {
                        if c.0 > best.0 { c } else { best }
                    })
                    .1
            } else {
                predicted
            };
            let result = fit::fit(&scorer, &start, &fit_config);
            runner.fit_ms.push(t.elapsed().as_secs_f64() * 1e3);
            runner.record(
                index,
                start,
                &result,
                fit_config.threshold,
                model,
                &initial.placement,
            );
        }
        progress(index - initial.frame + 1, total);
    }
    let pipeline_ms = median(&mut pipeline_ms);
    Ok(runners
        .into_iter()
        .zip(modes)
        .map(|(mut r, &kalman)| TrackRun {
            kalman,
            fit_ms: median(&mut r.fit_ms),
            filter_ms: median(&mut r.filter_ms),
            frames: r.frames,
            pipeline_ms,
        })
        .collect())
}
