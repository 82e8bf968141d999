//! Tracking accuracy against the studio's truth.
//!
//! Joint errors are 3D distances (cm) between tracked and true elbows and wrists. The angle
//! RMSE pools all 8 parameters, except that an upper arm's twist counts only in frames where
//! that elbow is truly bent by more than [`TWIST_MIN_ELBOW_DEG`]: with a straight arm the twist
//! turns the arm about its own axis and no image can see it. `angle_rmse_all_deg` is the plain
//! figure over every parameter and frame. The initial (hand-fitted) frame is not counted.

use glam::DVec3;
use serde::Serialize;

use super::{ReacquireTally, TrackFrame, TrackRun};
use crate::engine::studio::truth::Truth;

/// A frame is *lost* when a tracked wrist is further than this from the truth (cm): two
/// forearm radii beyond the model's own shape error, so the arm is no longer on its limb.
pub const LOST_WRIST_CM: f64 = 10.0;

/// Twist is observable only with the elbow bent more than this.
pub const TWIST_MIN_ELBOW_DEG: f64 = 20.0;

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct MeanMax {
    pub mean: f64,
    pub max: f64,
}

impl MeanMax {
    fn of(values: &[f64]) -> Self {
        if values.is_empty() {
            return Self::default();
        }
        Self {
            mean: values.iter().sum::<f64>() / values.len() as f64,
            max: values.iter().copied().fold(0.0, f64::max),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    pub kalman: bool,
    pub frames: usize,
    pub elbow_err_cm: MeanMax,
    pub wrist_err_cm: MeanMax,
    pub angle_rmse_deg: f64,
    pub angle_rmse_all_deg: f64,
    /// Frames this run flagged as low-match.
    pub low_match_frames: usize,
    /// Mean wrist error over the shared set of low-match frames (flagged by any run); 0
    /// when there are none (`low_match_shared_frames`).
    pub low_match_wrist_err_cm: f64,
    /// The frames of that shared set this run was evaluated on.
    pub low_match_shared_frames: usize,
    /// Frames with a wrist more than [`LOST_WRIST_CM`] from the truth.
    pub lost_frames: usize,
    /// Mean distance of the tracked waist from the true one (cm).
    pub torso_err_cm: MeanMax,
}

/// The mean over both sides of a frame's elbow (`joint` 1) or wrist (2) error against the
/// truth (cm); `None` without truth for that frame. The Track panel's error plot.
pub fn frame_error_cm(frame: &TrackFrame, truth: &Truth, joint_index: usize) -> Option<f64> {
    let name = if joint_index == 1 { "elbow" } else { "wrist" };
    let mut sum = 0.0;
    for (s, side) in ["left", "right"].iter().enumerate() {
        let t = joint(truth, frame.index, &format!("{side}_{name}"))?;
        sum += (DVec3::from(frame.joints_cm[s][joint_index]) - t).length();
    }
    Some(sum / 2.0)
}

fn joint(truth: &Truth, frame: usize, name: &str) -> Option<DVec3> {
    truth
        .frames
        .get(frame)
        .and_then(|f| f.joints_cm.get(name))
        .map(|&p| DVec3::from(p))
}

/// Metrics of a run; `low_match_set`: the frames (indices) flagged low-match by any run.
pub fn evaluate(run: &TrackRun, truth: &Truth, low_match_set: &[usize]) -> Metrics {
    let mut elbows = Vec::new();
    let mut wrists = Vec::new();
    let mut low_wrists = Vec::new();
    let mut torso = Vec::new();
    let mut lost = 0;
    let mut low_frames = 0;
    let (mut sq, mut n, mut sq_all, mut n_all) = (0.0, 0usize, 0.0, 0usize);
    for f in run.frames.iter().skip(1) {
        let Some(t) = truth.frames.get(f.index) else {
            continue;
        };
        let mut frame_wrist = Vec::new();
        for (s, side) in ["left", "right"].iter().enumerate() {
            if let Some(e) = joint(truth, f.index, &format!("{side}_elbow")) {
                elbows.push((DVec3::from(f.joints_cm[s][1]) - e).length());
            }
            if let Some(w) = joint(truth, f.index, &format!("{side}_wrist")) {
                let err = (DVec3::from(f.joints_cm[s][2]) - w).length();
                wrists.push(err);
                frame_wrist.push(err);
            }
        }
        if frame_wrist.iter().any(|&e| e > LOST_WRIST_CM) {
            lost += 1;
        }
        torso.push(
            (DVec3::from(f.placement.position_cm) - DVec3::from(t.placement.position_cm)).length(),
        );
        if low_match_set.contains(&f.index) {
            low_wrists.extend(frame_wrist);
            low_frames += 1;
        }
        for i in 0..8 {
            let d = f.params_deg[i] - t.params_deg[i];
            sq_all += d * d;
            n_all += 1;
            let is_twist = i % 4 == 2;
            let elbow_true = t.params_deg[i - i % 4 + 3];
            if !is_twist || elbow_true > TWIST_MIN_ELBOW_DEG {
                sq += d * d;
                n += 1;
            }
        }
    }
    let rmse = |s: f64, n: usize| if n == 0 { 0.0 } else { (s / n as f64).sqrt() };
    Metrics {
        kalman: run.kalman,
        frames: run.frames.len(),
        elbow_err_cm: MeanMax::of(&elbows),
        wrist_err_cm: MeanMax::of(&wrists),
        angle_rmse_deg: rmse(sq, n),
        angle_rmse_all_deg: rmse(sq_all, n_all),
        low_match_frames: run.frames.iter().skip(1).filter(|f| f.low_match).count(),
        low_match_wrist_err_cm: MeanMax::of(&low_wrists).mean,
        low_match_shared_frames: low_frames,
        lost_frames: lost,
        torso_err_cm: MeanMax::of(&torso),
    }
}

/// Frames flagged low-match by any of the runs (initial frame excluded).
pub fn shared_low_match(runs: &[TrackRun]) -> Vec<usize> {
    let mut set: Vec<usize> = runs
        .iter()
        .flat_map(|r| {
            r.frames
                .iter()
                .skip(1)
                .filter(|f| f.low_match)
                .map(|f| f.index)
        })
        .collect();
    set.sort_unstable();
    set.dedup();
    set
}

/// What every front end reports of a run (the CLI's text and `--json`, the Track panel's
/// summary, the workbench's status line): one computation, so they cannot disagree. The
/// initial frame (the given pose) is in `frames` but in none of the counts or errors.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSummary {
    pub kalman: bool,
    pub frames: usize,
    pub low_match_frames: usize,
    pub reacquired: ReacquireTally,
    pub ms_per_frame: f64,
    pub fit_ms: f64,
    pub filter_ms: f64,
    pub pipeline_ms: f64,
    /// Against the studio's truth, when the project has one.
    pub truth: Option<Metrics>,
}

impl RunSummary {
    /// The summaries of runs over the same volumes (the low-match wrist error is over the
    /// frames any of them flagged).
    pub fn of_runs(runs: &[TrackRun], truth: Option<&Truth>) -> Vec<Self> {
        let shared = shared_low_match(runs);
        runs.iter()
            .map(|run| Self {
                kalman: run.kalman,
                frames: run.frames.len(),
                low_match_frames: run.frames.iter().skip(1).filter(|f| f.low_match).count(),
                reacquired: run.reacquire_tally(),
                ms_per_frame: run.ms_per_frame(),
                fit_ms: run.fit_ms,
                filter_ms: run.filter_ms,
                pipeline_ms: run.pipeline_ms,
                truth: truth.map(|t| evaluate(run, t, &shared)),
            })
            .collect()
    }

    /// "Kalman on" or "Kalman off".
    pub fn label(&self) -> &'static str {
        if self.kalman {
            "Kalman on"
        } else {
            "Kalman off"
        }
    }

    /// One line: frames, low-match and re-acquired frames, time per frame.
    pub fn line(&self) -> String {
        let t = &self.reacquired;
        format!(
            "{}: {} frames, {} low-match, {} re-acquired (left arm {}, right arm {}; searched {}), {:.2} ms per frame (fit {:.2}, filter {:.3})",
            self.label(),
            self.frames,
            self.low_match_frames,
            t.frames,
            t.per_arm[0],
            t.per_arm[1],
            t.searched_frames,
            self.ms_per_frame,
            self.fit_ms,
            self.filter_ms
        )
    }

    /// The errors against the truth in one line, when there is truth.
    pub fn truth_line(&self) -> Option<String> {
        let m = self.truth.as_ref()?;
        let low = if m.low_match_shared_frames == 0 {
            String::new()
        } else {
            format!(
                ", wrist on the {} low-match frames {:.2} cm",
                m.low_match_shared_frames, m.low_match_wrist_err_cm
            )
        };
        Some(format!(
            "vs truth: elbow {:.2} cm mean / {:.2} max, wrist {:.2} cm mean / {:.2} max, angle RMSE {:.2} deg ({:.2} all){low}, frames lost (a wrist > {} cm off): {}, waist {:.2} cm",
            m.elbow_err_cm.mean,
            m.elbow_err_cm.max,
            m.wrist_err_cm.mean,
            m.wrist_err_cm.max,
            m.angle_rmse_deg,
            m.angle_rmse_all_deg,
            LOST_WRIST_CM,
            m.lost_frames,
            m.torso_err_cm.mean
        ))
    }

    /// The short form for a status line: frames, low-match, re-acquired, and with truth the
    /// mean elbow and wrist errors and the lost frames.
    pub fn short(&self) -> String {
        let mut text = format!(
            "{}: {} frames, {} low-match, {} re-acquired",
            self.label(),
            self.frames,
            self.low_match_frames,
            self.reacquired.frames
        );
        if let Some(m) = &self.truth {
            text += &format!(
                ", elbow {:.2} / wrist {:.2} cm, {} lost",
                m.elbow_err_cm.mean, m.wrist_err_cm.mean, m.lost_frames
            );
        }
        text
    }
}
