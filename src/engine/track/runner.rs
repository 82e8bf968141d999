//! The tracking loop's state for one run (filter on or off): the filters, the search's
//! starting points, the per-arm counters of low and doubtful frames, and the re-acquisition
//! of a lost arm (see the [parent module](super)).

use std::collections::VecDeque;
use std::time::Instant;

use super::{TrackFrame, frame, joints_of, torso_observable};
use crate::engine::body::TorsoMode;
use crate::engine::fault::Fault;
use crate::engine::filter::{FilterError, PoseFilter, PoseFilterConfig, TorsoFilter};
use crate::engine::fit::{self, FitConfig, FitOptions, FitResult};
use crate::engine::model::ArmModel;
use crate::engine::pose::{BodyPose, PARAM_COUNT, Side};
use crate::engine::project::{InitialPose, Project};
use crate::engine::score::{Criterion, FrameScorer};

/// The filters of a run with the filter on.
pub(super) struct Filters {
    arms: PoseFilter,
    torso: TorsoFilter,
}

pub(super) struct Runner {
    filters: Option<Filters>,
    previous: BodyPose,
    /// Per arm, the last fit that matched (a third place to search from after a gap).
    last_good: BodyPose,
    last_fit: BodyPose,
    /// Per arm, consecutive frames without a usable measurement.
    low_run: [usize; 2],
    /// Per arm, consecutive frames with a confidence under [`REACQUIRE_BELOW`].
    doubt_run: [usize; 2],
    /// The fit's unit of arm motion a frame ([`FitOptions::arm_unit_deg`]).
    arm_unit_deg: f64,
    /// The trunk's score of the last `torso_history` fitted frames ([`TORSO_HISTORY_S`] at
    /// the frame rate), which judge the next.
    torso_scores: VecDeque<f64>,
    torso_history: usize,
    pub(super) frames: Vec<TrackFrame>,
    pub(super) fit_ms: Vec<f64>,
    pub(super) filter_ms: Vec<f64>,
}

/// What the tracker sees of one frame, shared by the runs: its person hull's scorer (none
/// when too few cameras could be used) and the cameras left out.
pub struct FrameInput<'a> {
    pub index: usize,
    pub scorer: Option<FrameScorer<'a>>,
    pub faults: Vec<Fault>,
}

impl Runner {
    pub(super) fn new(
        kalman: bool,
        initial: &InitialPose,
        config: &PoseFilterConfig,
        voxel_cm: f64,
        fps: f64,
    ) -> Result<Self, FilterError> {
        let pose = BodyPose {
            placement: initial.placement,
            params_deg: initial.params_deg,
        };
        let filters = if kalman {
            let config = config.at_frame_rate(fps);
            let mut arms = PoseFilter::new(&config)?;
            let mut torso = TorsoFilter::torso(&config, voxel_cm)?;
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
            arm_unit_deg: config.arm_unit_deg(fps),
            torso_scores: VecDeque::new(),
            torso_history: ((TORSO_HISTORY_S * fps).round() as usize).max(3),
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
    pub(super) fn track_frame(
        &mut self,
        input: &FrameInput<'_>,
        project: &Project,
        max_low: usize,
    ) {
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
            arm_unit_deg: Some(self.arm_unit_deg),
        };
        let torso_tracked = !hold_torso && model.torso == TorsoMode::Tracked;
        // The chest's shape tells the yaw, which the trunk model barely feels: where it
        // disagrees with the start, the fit from there too (at the same time), and the better
        // pose wins.
        let turned = torso_tracked
            .then(|| {
                let depths = scorer.depths_up_to(fit::chest::core_depth(scorer));
                fit::chest::chest_axis(scorer, &depths, &start.placement)
            })
            .flatten()
            .filter(|axis| axis.turn_deg.abs() > CHEST_YAW_MIN_DEG)
            .map(|axis| {
                let mut turned = start;
                turned.placement = axis.placement;
                model.clamp_torso(&mut turned.placement);
                turned
            });
        let (mut result, other) = rayon::join(
            || fit::fit_with(scorer, &start, &project.fit, options),
            || turned.map(|t| fit::fit_with(scorer, &t, &project.fit, options)),
        );
        if let Some(other) = other
            && other.score > result.score
        {
            result = other;
        }
        if torso_tracked {
            // A trunk that scores well under its recent frames has been left behind (a person
            // bending over faster than the descent's basin follows): the whole frame again
            // from the start leant forward and back, the head counter-tilted so that it keeps
            // its place, and the better pose wins.
            let mut torso_score = scorer.torso_score(&result.placement, true);
            if self.torso_doubtful(torso_score) {
                let lean = LEAN_RESTART_STEPS * 2.0 * project.fit.torso_coarse_step_cm;
                let leant_fit = |dir: f64| {
                    let mut leant = start;
                    leant.placement.lean_forward_deg += dir * lean;
                    leant.placement.head_tilt_deg[0] -= dir * lean;
                    model.clamp_torso(&mut leant.placement);
                    fit::fit_with(scorer, &leant, &project.fit, options)
                };
                let (back, forward) = rayon::join(|| leant_fit(-1.0), || leant_fit(1.0));
                for other in [back, forward] {
                    if other.score > result.score {
                        result = other;
                        torso_score = scorer.torso_score(&result.placement, true);
                    }
                }
            }
            if self.torso_scores.len() == self.torso_history {
                self.torso_scores.pop_front();
            }
            self.torso_scores.push_back(torso_score);
        }
        let found = self.reacquire(scorer, &project.fit, result, max_low);
        self.fit_ms.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let pose = self.close_with_fit(&found.result, found.taken, project);
        self.filter_ms.push(t.elapsed().as_secs_f64() * 1e3);
        self.push(input, pose, start, Some(&found), model);
        if let Some(frame) = self.frames.last_mut() {
            let output = BodyPose {
                placement: frame.placement,
                params_deg: frame.params_deg,
            };
            // The fit's own confidence when the output is the fit (filter off, or no change).
            frame.confidence = match found.confidence {
                Some(c) if output == found.result.pose() => c,
                _ => frame::arm_confidence(scorer, &project.fit, &output),
            };
        }
    }

    /// Whether the trunk's score of this frame lies [`TORSO_DROP`] under the median of its
    /// last [`TORSO_HISTORY_S`] (no judgement before half of that is seen).
    fn torso_doubtful(&self, score: f64) -> bool {
        if self.torso_scores.len() < self.torso_history / 2 {
            return false;
        }
        let mut recent: Vec<f64> = self.torso_scores.iter().copied().collect();
        score < super::median(&mut recent) - TORSO_DROP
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
            confidence: Some(scores.map(|s| s.confidence())),
        };
        let low = low_arms(&found.result, config.threshold);
        let search = FitConfig {
            criterion: Criterion::TwoSided,
            ..*config
        };
        let mut pose = found.result.pose();
        let torso = scorer.torso_explained(&pose.placement);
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
            let explained =
                scorer.explained_for_arm(&torso, side, &pose.placement, &pose.params_deg);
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
            found.confidence = None;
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

    pub(super) fn push(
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
pub(super) struct Found {
    pub(super) result: FitResult,
    /// Per arm: searched globally; re-acquired (the search's pose taken).
    pub(super) searched: [bool; 2],
    pub(super) taken: [bool; 2],
    /// Per arm, the confidence of `result` when it is known.
    pub(super) confidence: Option<[f64; 2]>,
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

/// How far the doubtful trunk's restarts lean, in the torso search's coarsest angle steps
/// (twice [`FitConfig::torso_coarse_step_cm`] degrees; 12 deg by default): one and a half
/// steps put the start past the basin the first descent sat in, and within a step of a trunk
/// the first descent left 12 to 18 deg behind (measured on a dancer bending over, CMU 05_02).
pub const LEAN_RESTART_STEPS: f64 = 1.5;

/// How much under its recent median the trunk's score must fall (a share of the trunk's
/// samples) for the restarts: a trunk in place moves its score by less from frame to frame
/// (on the demo it falls at most 0.004 under; on real-motion clips 0.01 under in 3 to 6 % of
/// the frames, which then cost two more fits).
pub const TORSO_DROP: f64 = 0.01;

/// The stretch of recent frames whose median trunk score is the yardstick (s): long enough
/// that a lag of a few frames does not lower it, short enough to follow a person turning.
pub const TORSO_HISTORY_S: f64 = 0.5;
