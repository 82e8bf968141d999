//! Tracking a sequence (paper sections 3-4, Fig. 6): per frame silhouettes -> carve -> fit
//! from the prediction -> filter.
//!
//! Frame `initial.frame` takes the initial pose (hand-fitted, or the studio's). For each later
//! frame the search starts from the best (by [`fit::best_start`]) of the Kalman filter's
//! one-step prediction, the previous pose, the last good fit and the last raw fit with the
//! filter on (a prediction overshoots when a motion stops), from the previous pose with it
//! off. The fit places the torso, then the arms ([`fit`]).
//!
//! **A trunk left behind**: the fit's torso search is a local descent, which a person bending
//! over fast can outrun (the trunk lags and the arms follow it off). The chest's shape is
//! tried as a second start where its yaw disagrees by [`CHEST_YAW_MIN_DEG`]; a frame whose
//! trunk scores [`TORSO_DROP`] under the median of the last [`TORSO_HISTORY_S`] is fitted
//! again from the start leant [`LEAN_RESTART_STEPS`] coarse steps forward and back, and the
//! pose with the higher whole-body score stands.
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

use glam::DVec3;
use std::borrow::Cow;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::Serialize;

use super::carve::{ArmVolume, Hull};
use super::fault::Fault;
use super::filter::{FilterError, PoseFilterConfig};
use super::fit;
use super::model::ArmModel;
use super::pipeline::{FrameOutcome, FramePipeline, PipelineError};
use super::pose::{BodyPose, PARAM_COUNT, Side, TorsoPlacement, arm_in_world};
use super::project::{InitialPose, Project};
use super::silhouette::SilhouetteMode;

pub mod export;
pub mod frame;
pub mod metrics;
mod runner;

pub use runner::FrameInput;
pub use runner::{
    CHEST_YAW_MIN_DEG, LEAN_RESTART_STEPS, REACQUIRE_AFTER_FRAMES, REACQUIRE_BELOW,
    REACQUIRE_MARGIN, TORSO_DROP, TORSO_HISTORY_S,
};
use runner::{Found, Runner};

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

/// Which runs to track: the filter on, off, or both on the same carved volumes. The CLI's
/// `--kalman`, the workbench's Track panel and the bench all choose with it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KalmanRuns {
    On,
    Off,
    #[default]
    Both,
}

impl KalmanRuns {
    /// The filter setting of each run, in the order the runs come out (on first).
    pub fn modes(self) -> &'static [bool] {
        match self {
            KalmanRuns::On => &[true],
            KalmanRuns::Off => &[false],
            KalmanRuns::Both => &[true, false],
        }
    }

    /// The choice of the one run with the filter `on`.
    pub fn only(on: bool) -> Self {
        if on { KalmanRuns::On } else { KalmanRuns::Off }
    }

    /// Whether the run with the filter `on` is among these.
    pub fn includes(self, on: bool) -> bool {
        self.modes().contains(&on)
    }
}

/// Tracks the pipeline's sequence with the filter on and/or off (`runs`).
pub fn track(
    pipeline: &FramePipeline,
    filter: &PoseFilterConfig,
    runs: KalmanRuns,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> Result<Vec<TrackRun>, TrackError> {
    track_with(pipeline, filter, runs, Volumes::Carve, progress, cancel).map(|t| t.runs)
}

/// One run's tracking, frame by frame, from the project's initial pose: what [`track_with`]
/// drives for each run, and what `voxarm bench` times.
pub struct Tracker {
    runner: Runner,
    kalman: bool,
    initial: InitialPose,
    /// [`PoseFilterConfig::max_predict_s`] in frames.
    max_low: usize,
}

impl Tracker {
    pub fn new(
        project: &Project,
        filter: &PoseFilterConfig,
        kalman: bool,
    ) -> Result<Self, TrackError> {
        let initial = project.initial_pose.ok_or(TrackError::NoInitialPose)?;
        let fps = project.fps.unwrap_or(DEFAULT_FPS);
        let runner = Runner::new(kalman, &initial, filter, project.grid.voxel_cm, fps)?;
        Ok(Self {
            runner,
            kalman,
            initial,
            max_low: filter.max_predict_frames(project.fps.unwrap_or(DEFAULT_FPS)),
        })
    }

    /// Where the person's waist was in the last frame (the initial pose's before the first):
    /// the seed of the next frame's person hull.
    pub fn position_cm(&self) -> [f64; 3] {
        self.runner
            .frames
            .last()
            .map_or(self.initial.placement.position_cm, |f| {
                f.placement.position_cm
            })
    }

    /// Tracks one frame (the initial frame takes the initial pose, whatever its match) and
    /// returns it.
    pub fn step(&mut self, project: &Project, input: &FrameInput<'_>) -> &TrackFrame {
        if input.index == self.initial.frame {
            let pose = BodyPose {
                placement: self.initial.placement,
                params_deg: self.initial.params_deg,
            };
            let first = input.scorer.as_ref().map(|s| Found {
                result: fit::evaluate(s, &pose, &project.fit),
                searched: [false; 2],
                taken: [false; 2],
                confidence: Some(frame::arm_confidence(s, &project.fit, &pose)),
            });
            self.runner
                .push(input, pose, pose, first.as_ref(), &project.model);
            if let Some(f) = self.runner.frames.last_mut() {
                f.used_prediction = false;
                if let Some(c) = first.as_ref().and_then(|found| found.confidence) {
                    f.confidence = c;
                }
            }
        } else {
            self.runner.track_frame(input, project, self.max_low);
        }
        self.runner
            .frames
            .last()
            .expect("every step records its frame")
    }

    /// The fit's times (ms, one per fitted frame) and the filter's (one per tracked frame
    /// after the initial one) so far.
    pub fn times_ms(&self) -> (&[f64], &[f64]) {
        (&self.runner.fit_ms, &self.runner.filter_ms)
    }

    /// The run, with `pipeline_ms` as its decode + silhouettes + carve time.
    pub fn finish(self, pipeline_ms: f64) -> TrackRun {
        let mut r = self.runner;
        TrackRun {
            kalman: self.kalman,
            fit_ms: median(&mut r.fit_ms),
            filter_ms: median(&mut r.filter_ms),
            frames: r.frames,
            pipeline_ms,
        }
    }
}

/// One frame's carved volume as the runs fit it: the person's hull (none when too few
/// cameras could be used), the cameras left out, and the time it took.
#[derive(Clone)]
struct CarvedFrame {
    hull: Option<Hull>,
    faults: Vec<Fault>,
    ms: f64,
}

/// The carved volumes of a tracking pass, kept so that a run asked for later (the
/// workbench's Kalman toggle) fits exactly the volumes the first runs fitted, without
/// decoding or carving again. Bounded by [`CarvedFrames::BUDGET_BYTES`]: a longer sequence
/// is not kept (and is carved again when asked).
#[derive(Clone)]
pub struct CarvedFrames {
    /// The first frame (the initial pose's).
    first: usize,
    frames: Vec<CarvedFrame>,
}

impl CarvedFrames {
    /// What a pass may keep: 150 frames of the paper's grid take about 90 MB.
    pub const BUDGET_BYTES: usize = 512 << 20;

    /// Frames kept, from the initial frame on.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    fn bytes(frame: &CarvedFrame) -> usize {
        frame.hull.as_ref().map_or(0, |h| {
            let set = h.set.len().div_ceil(8);
            set * (1 + usize::from(h.skin.is_some())) + 4 * h.occupied.len()
        })
    }
}

/// Where a tracking pass takes its carved volumes from.
#[derive(Clone, Copy)]
pub enum Volumes<'a> {
    /// Decode, cut and carve every frame.
    Carve,
    /// The same, keeping the volumes (within [`CarvedFrames::BUDGET_BYTES`]) in
    /// [`Tracked::carved`].
    CarveAndKeep,
    /// The volumes of an earlier pass over the same project (its frames from the same
    /// initial frame on); frames it does not hold are carved.
    Reuse(&'a CarvedFrames),
}

/// The runs of a pass, and its carved volumes when asked to keep them.
pub struct Tracked {
    pub runs: Vec<TrackRun>,
    pub carved: Option<CarvedFrames>,
}

/// [`track`] with the carved volumes kept for, or taken from, another pass ([`Volumes`]).
pub fn track_with(
    pipeline: &FramePipeline,
    filter: &PoseFilterConfig,
    runs: KalmanRuns,
    volumes: Volumes<'_>,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> Result<Tracked, TrackError> {
    let project = &pipeline.project;
    let initial: InitialPose = project.initial_pose.ok_or(TrackError::NoInitialPose)?;
    let count = pipeline.frame_count();
    if initial.frame + 1 >= count {
        return Err(TrackError::NoFrames {
            initial: initial.frame,
        });
    }
    let modes = runs.modes();
    let mut trackers = modes
        .iter()
        .map(|&kalman| Tracker::new(project, filter, kalman))
        .collect::<Result<Vec<_>, TrackError>>()?;
    let total = count - initial.frame;
    let reuse = match volumes {
        Volumes::Reuse(c) if c.first == initial.frame => Some(c),
        _ => None,
    };
    let mut kept = matches!(volumes, Volumes::CarveAndKeep).then(|| CarvedFrames {
        first: initial.frame,
        frames: Vec::with_capacity(total),
    });
    let mut kept_bytes = 0;
    let mut pipeline_ms = Vec::new();
    // Frames are decoded, cut and carved ahead on another thread while the current one is
    // fitted (at most PREFETCH_FRAMES waiting), unless the volumes are reused; only the
    // person's part of the hull waits for the fit before it (its seed).
    std::thread::scope(|scope| -> Result<(), TrackError> {
        let (send, decoded) = std::sync::mpsc::sync_channel(PREFETCH_FRAMES);
        if reuse.is_none() {
            scope.spawn(move || {
                for index in initial.frame..count {
                    let carved = pipeline
                        .process_tolerant(index)
                        .map(FrameOutcome::into_hull);
                    if send.send(carved).is_err() {
                        break;
                    }
                }
            });
        }
        for index in initial.frame..count {
            if cancel.load(Ordering::Relaxed) {
                return Err(TrackError::Cancelled);
            }
            // A kept frame is read in place; a carved one is owned (and kept if asked).
            let carved = match reuse.and_then(|c| c.frames.get(index - initial.frame)) {
                Some(frame) => Cow::Borrowed(frame),
                None => {
                    let t = Instant::now();
                    let (hull, faults) = match decoded.recv() {
                        Ok(carved) => carved?,
                        // No decoder (the reused volumes ran out): carve here.
                        Err(_) => pipeline.process_tolerant(index)?.into_hull(),
                    };
                    // The person is where the first run's torso was last (at the start: the
                    // initial pose).
                    let seed = trackers
                        .first()
                        .map_or(initial.placement.position_cm, Tracker::position_cm);
                    let hull =
                        hull.map(|h| frame::person_hull(project, h, Some(DVec3::from_array(seed))));
                    Cow::Owned(CarvedFrame {
                        hull,
                        faults,
                        ms: t.elapsed().as_secs_f64() * 1e3,
                    })
                }
            };
            pipeline_ms.push(carved.ms);
            let scorer = carved.hull.as_ref().map(|h| frame::scorer_for(project, h));
            let input = FrameInput {
                index,
                scorer,
                faults: carved.faults.clone(),
            };
            for tracker in &mut trackers {
                tracker.step(project, &input);
            }
            drop(input);
            if let Some(k) = &mut kept {
                kept_bytes += CarvedFrames::bytes(&carved);
                if kept_bytes > CarvedFrames::BUDGET_BYTES {
                    kept = None;
                } else {
                    k.frames.push(carved.into_owned());
                }
            }
            progress(index - initial.frame + 1, total);
        }
        Ok(())
    })?;
    let pipeline_ms = median(&mut pipeline_ms);
    let runs = trackers
        .into_iter()
        .map(|t| t.finish(pipeline_ms))
        .collect();
    Ok(Tracked { runs, carved: kept })
}

/// Whether the hull holds the whole person, so the torso can be fitted: an occlusion-aware
/// carve, or silhouettes of the whole person (background difference, backdrop key). A
/// skin-only carve (the paper's experiment) holds the arms and head alone; the torso then
/// keeps its initial placement.
pub fn torso_observable(project: &Project) -> bool {
    project.carve.volume == ArmVolume::OcclusionAware
        || matches!(
            project.silhouette.mode,
            SilhouetteMode::Difference | SilhouetteMode::Backdrop
        )
}

/// Frames the tracking loop decodes, cuts and carves ahead of the one it fits: enough to hide
/// a slow read, few enough to stay a few megabytes (a hull and its skin labels are under
/// 1 MB a frame at the paper's grid).
pub const PREFETCH_FRAMES: usize = 2;

/// Frame rate assumed when the project names none (the paper's era of video).
pub const DEFAULT_FPS: f64 = 30.0;
