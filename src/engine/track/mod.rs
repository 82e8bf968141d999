//! Tracking a sequence (paper sections 3-4, Fig. 6): per frame silhouettes -> carve -> fit
//! from the prediction -> filter.
//!
//! Frame `initial.frame` takes the initial pose (hand-fitted, or the studio's). For each later
//! frame the search starts from the best (by [`fit::best_start`]) of the Kalman filter's
//! one-step prediction, the previous pose, the last good fit and the last raw fit with the
//! filter on (a prediction overshoots when a motion stops), from the previous pose with it
//! off. The fit places the torso, then the arms ([`fit`]).
//!
//! With the filter on, every parameter has its AR(h) Kalman filter, the torso's 6 included.
//! An arm with a low-match part (eq. 6 under the threshold) gives no measurement and its
//! prediction stands; a frame without a hull (too few usable cameras) lets every prediction
//! stand. A prediction stands for at most `filter.max_predict_s`.
//!
//! **Lost and found**: per frame and arm a confidence ([`frame::arm_confidence`]: the
//! two-sided score of the arm's worse part on the voxels the torso and the other arm leave
//! unexplained). An arm whose
//! confidence stays under [`REACQUIRE_BELOW`] for [`REACQUIRE_AFTER_FRAMES`] frames, or
//! whose prediction has stood for `filter.max_predict_s`, is searched for by the global arm
//! search of the automatic pose ([`fit::global`]); when that finds a pose whose whole-arm
//! score is [`REACQUIRE_MARGIN`] higher, the arm is *re-acquired* there (its filters restart
//! there, `reacquired` in the exports). With the filter off the raw fit stands, and arms are
//! re-acquired the same way. With both runs
//! requested, both use the same carved volumes. A bad camera image or silhouette never stops
//! the run: the camera is left out of that frame and the fault recorded.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::Serialize;

use super::body::TorsoMode;
use super::carve::{ArmVolume, Hull};
use super::fault::Fault;
use super::filter::{FilterError, PoseFilter, PoseFilterConfig, TorsoFilter};
use super::fit::{self, FitConfig, FitOptions, FitResult};
use super::model::ArmModel;
use super::pipeline::{FramePipeline, PipelineError};
use super::pose::{BodyPose, PARAM_COUNT, Side, TorsoPlacement, arm_in_world};
use super::project::{InitialPose, Project};
use super::score::{Criterion, FrameScorer};
use super::silhouette::SilhouetteMode;

pub mod export;
pub mod frame;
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
    /// The torso the run outputs for this frame.
    pub placement: TorsoPlacement,
    /// The pose the run outputs for this frame.
    pub params_deg: [f64; PARAM_COUNT],
    /// The raw fit (the measurement).
    pub measured_deg: [f64; PARAM_COUNT],
    pub measured_placement: TorsoPlacement,
    /// Where the search started.
    pub start_deg: [f64; PARAM_COUNT],
    /// Per-part ratios of the raw fit (left upper, left fore, right upper, right fore).
    pub ratios: [f64; 4],
    pub combined: f64,
    /// The raw fit's two-sided score ([`crate::engine::score`]).
    pub score: f64,
    pub low_match: bool,
    /// The filter's prediction replaced the measurement of at least one arm.
    pub used_prediction: bool,
    /// Per arm (left, right): searched for by the global search this frame.
    pub global_search: [bool; 2],
    /// Per arm: the global search's pose replaced the tracked one (the arm was re-acquired).
    pub reacquired: [bool; 2],
    /// Per arm: its confidence in the output pose ([`frame::arm_confidence`]); NaN without a
    /// hull.
    pub confidence: [f64; 2],
    /// Shoulder, elbow, wrist per side (world cm) of the output pose.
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

/// How often a run searched for an arm globally and re-acquired one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct ReacquireTally {
    /// Frames with at least one arm re-acquired, and per arm (left, right).
    pub frames: usize,
    pub per_arm: [usize; 2],
    /// Frames with at least one global search.
    pub searched_frames: usize,
}

impl TrackRun {
    pub fn reacquire_tally(&self) -> ReacquireTally {
        let mut t = ReacquireTally::default();
        for f in &self.frames {
            t.frames += usize::from(f.reacquired.iter().any(|&r| r));
            t.searched_frames += usize::from(f.global_search.iter().any(|&r| r));
            for i in 0..2 {
                t.per_arm[i] += usize::from(f.reacquired[i]);
            }
        }
        t
    }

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

/// The filters of a run with the filter on.
struct Filters {
    arms: PoseFilter,
    torso: TorsoFilter,
}

struct Runner {
    filters: Option<Filters>,
    previous: BodyPose,
    /// Per arm, the last fit that matched (a third place to search from after a gap).
    last_good: BodyPose,
    last_fit: BodyPose,
    /// Per arm, consecutive frames without a usable measurement.
    low_run: [usize; 2],
    /// Per arm, consecutive frames with a confidence under [`REACQUIRE_BELOW`].
    doubt_run: [usize; 2],
    frames: Vec<TrackFrame>,
    fit_ms: Vec<f64>,
    filter_ms: Vec<f64>,
}

/// What the tracker saw in one frame, shared by the runs.
struct FrameInput<'a> {
    index: usize,
    scorer: Option<FrameScorer<'a>>,
    faults: Vec<Fault>,
}

impl Runner {
    fn new(
        kalman: bool,
        initial: &InitialPose,
        config: &PoseFilterConfig,
        voxel_cm: f64,
    ) -> Result<Self, FilterError> {
        let pose = BodyPose {
            placement: initial.placement,
            params_deg: initial.params_deg,
        };
        let filters = if kalman {
            let mut arms = PoseFilter::new(config)?;
            let mut torso = TorsoFilter::torso(config, voxel_cm)?;
            // The initial frame is the first measurement.
            arms.step(Some(initial.params_deg));
            torso.step(Some(initial.placement.params()));
            Some(Filters { arms, torso })
        } else {
            None
        };
        Ok(Self {
            filters,
            previous: pose,
            last_good: pose,
            last_fit: pose,
            low_run: [0; 2],
            doubt_run: [0; 2],
            frames: Vec::new(),
            fit_ms: Vec::new(),
            filter_ms: Vec::new(),
        })
    }

    fn prediction(&mut self) -> BodyPose {
        match &mut self.filters {
            Some(f) => BodyPose {
                placement: self.previous.placement.with_params(&f.torso.predict()),
                params_deg: f.arms.predict(),
            },
            None => self.previous,
        }
    }

    /// Fits one frame and records it.
    fn track_frame(&mut self, input: &FrameInput<'_>, project: &Project, max_low: usize) {
        let model = &project.model;
        let t = Instant::now();
        let predicted = self.prediction();
        let Some(scorer) = &input.scorer else {
            // No hull: every prediction (or, filter off, the previous pose) stands.
            let pose = self.close_without_measurement(predicted);
            self.filter_ms.push(t.elapsed().as_secs_f64() * 1e3);
            self.push(input, pose, predicted, None, model);
            return;
        };
        let candidates = if self.filters.is_some() {
            vec![predicted, self.previous, self.last_good, self.last_fit]
        } else {
            vec![self.previous]
        };
        let start = fit::best_start(scorer, &candidates, &project.fit).unwrap_or(predicted);
        let hold_torso = !torso_observable(project);
        let options = FitOptions {
            wide: [false; 2],
            hold_torso,
        };
        let mut result = fit::fit_with(scorer, &start, &project.fit, options);
        if !hold_torso && model.torso == TorsoMode::Tracked {
            // The chest's shape tells the yaw, which the trunk model barely feels: where it
            // disagrees with the start, the fit from there too, and the better pose wins.
            let depths = scorer.depths_up_to(fit::chest::core_depth(scorer));
            if let Some(axis) = fit::chest::chest_axis(scorer, &depths, &start.placement)
                && axis.turn_deg.abs() > CHEST_YAW_MIN_DEG
            {
                let mut turned = start;
                turned.placement = axis.placement;
                model.clamp_torso(&mut turned.placement);
                let other = fit::fit_with(scorer, &turned, &project.fit, options);
                if other.score > result.score {
                    result = other;
                }
            }
        }
        let found = self.reacquire(scorer, &project.fit, result, max_low);
        self.fit_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let pose = self.close_with_fit(&found.result, found.taken, project);
        self.filter_ms.push(t.elapsed().as_secs_f64() * 1e3);
        self.push(input, pose, start, Some(&found), model);
        if let Some(frame) = self.frames.last_mut() {
            frame.confidence = frame::arm_confidence(
                scorer,
                &project.fit,
                &BodyPose {
                    placement: frame.placement,
                    params_deg: frame.params_deg,
                },
            );
        }
    }

    /// The global search for each arm that is due (module docs), on the frame's fit.
    fn reacquire(
        &mut self,
        scorer: &FrameScorer<'_>,
        config: &FitConfig,
        result: FitResult,
        max_low: usize,
    ) -> Found {
        let scores = frame::arm_scores_of(scorer, config, &result.pose());
        let mut found = Found {
            result,
            searched: [false; 2],
            taken: [false; 2],
        };
        let low = low_arms(&found.result, config.threshold);
        let search = FitConfig {
            criterion: Criterion::TwoSided,
            ..*config
        };
        let mut pose = found.result.pose();
        for (i, side) in Side::BOTH.into_iter().enumerate() {
            self.doubt_run[i] = if scores[i].confidence() < REACQUIRE_BELOW {
                self.doubt_run[i] + 1
            } else {
                0
            };
            let stood = self.low_run[i] + usize::from(low[i]) >= max_low;
            if self.doubt_run[i] < REACQUIRE_AFTER_FRAMES && !stood {
                continue;
            }
            found.searched[i] = true;
            let mut explained = scorer.torso_explained(&pose.placement);
            let poses = scorer.model.part_poses(&pose.placement, &pose.params_deg);
            scorer.add_arm_explained(&mut explained, side.other(), &poses);
            let best = fit::global::search_arm(scorer, &search, side, &pose, Some(&explained));
            if let Some(best) = best.first()
                && best.score > scores[i].pooled + REACQUIRE_MARGIN
            {
                let o = side.offset();
                pose.params_deg[o..o + 4].copy_from_slice(&best.arm_deg);
                found.taken[i] = true;
                self.doubt_run[i] = 0;
            }
        }
        if found.taken.iter().any(|&t| t) {
            found.result = fit::evaluate(scorer, &pose, config);
        }
        found
    }

    fn close_without_measurement(&mut self, predicted: BodyPose) -> BodyPose {
        self.low_run = self.low_run.map(|n| n + 1);
        match &mut self.filters {
            Some(f) => {
                let arms = f.arms.step(None).estimate;
                let torso = f.torso.step(None).estimate;
                BodyPose {
                    placement: predicted.placement.with_params(&torso),
                    params_deg: arms,
                }
            }
            None => self.previous,
        }
    }

    /// Feeds the fit to the filters (arms with a low-match part skipped; a re-acquired arm
    /// restarts its filters there) and returns the output pose.
    fn close_with_fit(&mut self, fit: &FitResult, wide: [bool; 2], project: &Project) -> BodyPose {
        let low = low_arms(fit, project.fit.threshold);
        self.last_fit = fit.pose();
        for (i, side) in Side::BOTH.into_iter().enumerate() {
            let o = side.offset();
            if low[i] {
                self.low_run[i] += 1;
            } else {
                self.low_run[i] = 0;
                self.last_good.params_deg[o..o + 4].copy_from_slice(&fit.params_deg[o..o + 4]);
                self.last_good.placement = fit.placement;
            }
        }
        let Some(f) = &mut self.filters else {
            return fit.pose();
        };
        let mut measurement = fit.params_deg;
        for (i, side) in Side::BOTH.into_iter().enumerate() {
            let o = side.offset();
            if low[i] {
                measurement[o..o + 4].fill(f64::NAN);
            } else if wide[i] {
                for (k, &value) in fit.params_deg[o..o + 4].iter().enumerate() {
                    f.arms.restart(o + k, value);
                }
                measurement[o..o + 4].fill(f64::NAN);
            }
        }
        let mut arms = f.arms.step(Some(measurement)).estimate;
        for (i, side) in Side::BOTH.into_iter().enumerate() {
            if wide[i] && !low[i] {
                let o = side.offset();
                arms[o..o + 4].copy_from_slice(&fit.params_deg[o..o + 4]);
            }
        }
        let torso_measured =
            (project.model.torso == TorsoMode::Tracked).then(|| fit.placement.params());
        let torso = f.torso.step(torso_measured).estimate;
        BodyPose {
            placement: fit.placement.with_params(&torso),
            params_deg: arms,
        }
    }

    fn push(
        &mut self,
        input: &FrameInput<'_>,
        pose: BodyPose,
        start: BodyPose,
        found: Option<&Found>,
        model: &ArmModel,
    ) {
        let fit = found.map(|f| &f.result);
        let mut pose = pose;
        model.clamp(&mut pose.params_deg);
        model.clamp_torso(&mut pose.placement);
        self.previous = pose;
        let skipped = self.low_run.iter().any(|&n| n > 0) && self.filters.is_some();
        self.frames.push(TrackFrame {
            index: input.index,
            placement: pose.placement,
            params_deg: pose.params_deg,
            measured_deg: fit.map_or([f64::NAN; PARAM_COUNT], |f| f.params_deg),
            measured_placement: fit.map_or(pose.placement, |f| f.placement),
            start_deg: start.params_deg,
            ratios: fit.map_or([0.0; 4], |f| f.ratios),
            combined: fit.map_or(0.0, |f| f.combined),
            score: fit.map_or(f64::NAN, |f| f.score),
            low_match: fit.is_none_or(|f| f.low_match),
            used_prediction: fit.is_none() || skipped,
            global_search: found.map_or([false; 2], |f| f.searched),
            reacquired: found.map_or([false; 2], |f| f.taken),
            confidence: [f64::NAN; 2],
            joints_cm: joints_of(model, &pose.placement, &pose.params_deg),
            faults: input.faults.clone(),
        });
    }
}

/// A frame's fit after the global searches.
struct Found {
    result: FitResult,
    /// Per arm: searched globally; re-acquired (the search's pose taken).
    searched: [bool; 2],
    taken: [bool; 2],
}

/// Per arm, whether a part is under the low-match threshold (eq. 6).
fn low_arms(fit: &FitResult, threshold: f64) -> [bool; 2] {
    Side::BOTH.map(|side| {
        let o = side.offset() / 2;
        fit.ratios[o..o + 2].iter().any(|&r| r < threshold)
    })
}

/// The chest's yaw is tried as a second start when it is this far from the first (deg): the
/// first start's search already covers a few degrees about it.
pub const CHEST_YAW_MIN_DEG: f64 = 4.0;

/// An arm with a confidence under this is doubtful: less than half of a part's samples
/// explain its limb's voxels (a part lying in its limb explains nearly all; one a radius off,
/// about half).
pub const REACQUIRE_BELOW: f64 = 0.5;
/// Doubtful frames in a row before the global search: one frame may be an arm passing
/// through the trunk's margin; two at 30 fps is a fifteenth of a second.
pub const REACQUIRE_AFTER_FRAMES: usize = 2;
/// How much higher the global search's whole-arm score must be to replace the tracked arm: a
/// tenth of the arm's samples, well above the noise of a silhouette's rim.
pub const REACQUIRE_MARGIN: f64 = 0.1;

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
    let voxel_cm = project.grid.voxel_cm;
    let max_low = filter.max_predict_frames(project.fps.unwrap_or(DEFAULT_FPS));
    let mut runners = modes
        .iter()
        .map(|&kalman| Runner::new(kalman, &initial, filter, voxel_cm))
        .collect::<Result<Vec<_>, FilterError>>()?;
    let total = count - initial.frame;
    let mut pipeline_ms = Vec::new();
    for index in initial.frame..count {
        if cancel.load(Ordering::Relaxed) {
            return Err(TrackError::Cancelled);
        }
        let t = Instant::now();
        let (hull, faults) = frame_hull(pipeline, index)?;
        pipeline_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let scorer = hull.as_ref().map(|h| {
            FrameScorer::new(model, h.grid, &h.set, h.skin.as_ref().unwrap_or(&h.set))
                .with_weights(project.fit.weights)
        });
        let input = FrameInput {
            index,
            scorer,
            faults,
        };
        for runner in &mut runners {
            if index == initial.frame {
                let pose = BodyPose {
                    placement: initial.placement,
                    params_deg: initial.params_deg,
                };
                let first = input.scorer.as_ref().map(|s| Found {
                    result: fit::evaluate(s, &pose, &project.fit),
                    searched: [false; 2],
                    taken: [false; 2],
                });
                runner.push(&input, pose, pose, first.as_ref(), model);
                // The initial pose is the output, whatever its match.
                if let Some(f) = runner.frames.last_mut() {
                    f.used_prediction = false;
                    if let Some(s) = &input.scorer {
                        f.confidence = frame::arm_confidence(s, &project.fit, &pose);
                    }
                }
                continue;
            }
            runner.track_frame(&input, project, max_low);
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

/// Whether the hull holds the whole person, so the torso can be fitted: an occlusion-aware
/// carve, or silhouettes of the whole person. A skin-only carve (the paper's experiment)
/// holds the arms and head alone; the torso then keeps its initial placement.
pub fn torso_observable(project: &Project) -> bool {
    project.carve.volume == ArmVolume::OcclusionAware
        || project.silhouette.mode == SilhouetteMode::Difference
}

/// Frame rate assumed when the project names none (the paper's era of video).
pub const DEFAULT_FPS: f64 = 30.0;

/// The frame's hull, or none when too few cameras could be used, with the faults.
fn frame_hull(
    pipeline: &FramePipeline,
    index: usize,
) -> Result<(Option<Hull>, Vec<Fault>), TrackError> {
    Ok(pipeline.process_tolerant(index)?.into_hull())
}
