//! One frame's pose, outside a run: how well a pose fits a frame (what the fit sees), the
//! automatic pose on a frame, and a pose from 3D joint positions. The CLI's `voxarm pose` and
//! the workbench's Pose panel both go through here.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use super::{joints_of, torso_observable};
use crate::engine::camera::Camera;
use crate::engine::carve::Hull;
use crate::engine::fit::auto::{AutoError, AutoOptions, AutoPose, auto_pose};
use crate::engine::fit::global::{ArmScores, arm_scores};
use crate::engine::fit::{self, FitConfig, FitResult};
use crate::engine::model::ArmModel;
use crate::engine::pipeline::{FramePipeline, PipelineError};
use crate::engine::pose::{
    ArmAngles, BodyPose, PARAM_COUNT, Side, TorsoPlacement, angles_from_directions,
};
use crate::engine::project::Project;
use crate::engine::score::{Criterion, FrameScorer, HullIndex, ViewWeight};

#[derive(Debug, thiserror::Error)]
pub enum FramePoseError {
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    #[error("frame {frame} has no hull: {reason}; pick another frame or fix those cameras' images")]
    NoHull { frame: usize, reason: String },
    #[error("frame {frame}: {source}")]
    Auto {
        frame: usize,
        #[source]
        source: AutoError,
    },
}

/// A frame's hull (the cameras that could be used), or why there is none; only its largest
/// connected part when the project fits the person alone ([`person_hull`]).
pub fn frame_hull(pipeline: &FramePipeline, frame: usize) -> Result<Hull, FramePoseError> {
    let outcome = pipeline.process_tolerant(frame)?;
    let reason = outcome
        .faults
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ");
    let hull = outcome
        .hull
        .ok_or(FramePoseError::NoHull { frame, reason })?;
    Ok(person_hull(&pipeline.project, hull, None))
}

/// The hull the fit sees: with `carve.person_only` and a hull of the whole person, only the
/// connected part nearest `seed_cm` (the tracked torso), or the largest without a seed
/// ([`Hull::person`]); the hull unchanged otherwise.
pub fn person_hull(project: &Project, hull: Hull, seed_cm: Option<DVec3>) -> Hull {
    if project.carve.person_only && torso_observable(project) {
        hull.person(seed_cm).0
    } else {
        hull
    }
}

/// The scorer of a hull with the project's weights.
pub fn scorer_for<'a>(project: &'a Project, hull: &'a Hull) -> FrameScorer<'a> {
    FrameScorer::new(&project.model, hull.grid, &hull.set, hull.arm_voxels())
        .with_weights(project.fit.weights)
        .with_views(&view_cameras(project))
}

/// The cameras whose views the scorer's view terms look through (none when both weights
/// are set to 0; a camera that cannot be built has no say).
fn view_cameras(project: &Project) -> Vec<Camera> {
    let w = &project.fit.weights;
    if w.silhouette <= 0.0 && matches!(w.visible, ViewWeight::Fixed(v) if v <= 0.0) {
        return Vec::new();
    }
    project
        .cameras
        .iter()
        .filter_map(|c| c.camera().ok())
        .collect()
}

/// [`scorer_for`] with the hull's index kept from before ([`HullIndex::new`] of `hull.set`):
/// what a pose edit costs in the workbench (the Pose panel keeps the index of the frame
/// shown) and in `voxarm bench --edits`.
pub fn scorer_indexed<'a>(
    project: &'a Project,
    hull: &'a Hull,
    index: &'a HullIndex,
) -> FrameScorer<'a> {
    FrameScorer::with_index(
        &project.model,
        hull.grid,
        &hull.set,
        hull.arm_voxels(),
        index,
    )
    .with_weights(project.fit.weights)
    .with_views(&view_cameras(project))
}

/// Per arm, the confidence of `pose` on a hull ([`arm_confidence`]) with its index kept:
/// the Pose panel's figure after every pose edit.
pub fn pose_confidence(
    project: &Project,
    hull: &Hull,
    index: &HullIndex,
    pose: &BodyPose,
) -> [f64; 2] {
    arm_confidence(&scorer_indexed(project, hull, index), &project.fit, pose)
}

/// How well a pose fits one frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PoseCheck {
    pub frame: usize,
    pub placement: TorsoPlacement,
    pub params_deg: [f64; PARAM_COUNT],
    /// Eq. 6 per part (left upper, left fore, right upper, right fore).
    pub ratios: [f64; 4],
    /// The whole pose's two-sided score.
    pub score: f64,
    pub low_match: bool,
    /// Per arm (left, right), its confidence ([`arm_confidence`]).
    pub confidence: [f64; 2],
    /// Shoulder, elbow, wrist per side (world cm), as the track export lays them out.
    pub joints_cm: [[[f64; 3]; 3]; 2],
}

/// Per arm, its confidence: the fine two-sided score of its worse part on the voxels the
/// torso and the other arm leave unexplained (per sample, up to 1): near 1 for an arm lying in
/// its limb, near 0 for a part sunk in the trunk, below 0 for one in the air.
pub fn arm_confidence(scorer: &FrameScorer<'_>, config: &FitConfig, pose: &BodyPose) -> [f64; 2] {
    arm_scores_of(scorer, config, pose).map(|s| s.confidence())
}

/// Per arm, its [`ArmScores`] on the voxels the torso and the other arm leave unexplained.
pub fn arm_scores_of(
    scorer: &FrameScorer<'_>,
    config: &FitConfig,
    pose: &BodyPose,
) -> [ArmScores; 2] {
    let config = FitConfig {
        criterion: Criterion::TwoSided,
        ..*config
    };
    let torso = scorer.torso_explained(&pose.placement);
    Side::BOTH.map(|side| {
        let explained = scorer.explained_for_arm(&torso, side, &pose.placement, &pose.params_deg);
        arm_scores(scorer, &config, side, pose, Some(&explained))
    })
}

/// What the fit sees of `pose` on `frame`'s hull.
pub fn check(
    project: &Project,
    scorer: &FrameScorer<'_>,
    frame: usize,
    pose: &BodyPose,
) -> PoseCheck {
    let r: FitResult = fit::evaluate(scorer, pose, &project.fit);
    PoseCheck {
        frame,
        placement: pose.placement,
        params_deg: pose.params_deg,
        ratios: r.ratios,
        score: r.score,
        low_match: r.low_match,
        confidence: arm_confidence(scorer, &project.fit, pose),
        joints_cm: joints_of(&project.model, &pose.placement, &pose.params_deg),
    }
}

/// The automatic pose's assumptions for a project: facing `facing_deg` (default: the rest
/// pose's yaw); the torso held at the project's pose (or rest pose) when the carve cannot
/// show it.
pub fn auto_options(project: &Project, frame: usize, facing_deg: Option<f64>) -> AutoOptions {
    let rest = project.rest_pose(frame);
    let held = project.initial_pose.unwrap_or(rest);
    AutoOptions {
        facing_deg: facing_deg.unwrap_or(rest.placement.yaw_deg),
        torso_observable: torso_observable(project),
        placement: held.placement,
    }
}

/// The automatic pose on one frame's hull.
pub fn auto_on_hull(
    project: &Project,
    hull: &Hull,
    frame: usize,
    facing_deg: Option<f64>,
) -> Result<(AutoPose, PoseCheck), FramePoseError> {
    let scorer = scorer_for(project, hull);
    let options = auto_options(project, frame, facing_deg);
    let auto = auto_pose(&scorer, &project.fit, &options)
        .map_err(|source| FramePoseError::Auto { frame, source })?;
    let check = check(project, &scorer, frame, &auto.result.pose());
    Ok((auto, check))
}

/// 3D joints of both arms: `[side][shoulder, elbow, wrist]` in world cm (the track export's
/// `joints_cm`).
pub type ArmJoints = [[[f64; 3]; 3]; 2];

/// A pose file of joint positions: `{"joints_cm": [[S, E, W] left, [S, E, W] right]}`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointsFile {
    pub joints_cm: ArmJoints,
}

/// A pose set from joint positions, and how far its joints lie from them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JointsFit {
    pub pose: BodyPose,
    /// Per side, shoulder, elbow and wrist: distance from the given joint (cm).
    pub residual_cm: [[f64; 3]; 2],
}

/// Inverse kinematics from joint positions: the torso from the shoulders (their midpoint and
/// line give the position, yaw and sideways lean; the forward lean, which two points cannot
/// show, is kept from `previous`), then each arm's angles from its segments' directions,
/// clamped into the model's limits. The bone lengths are the model's: the residuals say how
/// far the given joints are from a pose the model can take.
pub fn pose_from_joints(model: &ArmModel, joints: &ArmJoints, previous: &BodyPose) -> JointsFit {
    let v = |p: [f64; 3]| DVec3::from(p);
    let [left, right] = [joints[0], joints[1]];
    let (ls, rs) = (v(left[0]), v(right[0]));
    let across = ls - rs;
    // The torso's +Y (left) along the shoulder line, +Z up, +X forward.
    let y_axis = across.try_normalize().unwrap_or(DVec3::Y);
    let forward_lean = previous.placement.lean_forward_deg.to_radians();
    let flat_forward = y_axis.cross(DVec3::Z).try_normalize().unwrap_or(DVec3::X);
    let up0 = flat_forward
        .cross(y_axis)
        .try_normalize()
        .unwrap_or(DVec3::Z);
    // Forward axis perpendicular to the shoulder line, tipped below the horizontal by the
    // forward lean (the Z-Y-X Euler pitch is exactly that angle).
    let b = (-forward_lean.sin() / up0.z.max(1e-6)).clamp(-1.0, 1.0);
    let x_axis = (flat_forward * (1.0 - b * b).sqrt() + up0 * b)
        .try_normalize()
        .unwrap_or(flat_forward);
    let z_axis = x_axis.cross(y_axis).try_normalize().unwrap_or(DVec3::Z);
    let rotation = DMat3::from_cols(x_axis, y_axis, z_axis);
    let mid_in_torso = 0.5
        * (model.skeleton.shoulder_in_torso(Side::Left)
            + model.skeleton.shoulder_in_torso(Side::Right));
    let waist = 0.5 * (ls + rs) - rotation * mid_in_torso;
    let mut placement =
        TorsoPlacement::from_rotation(waist.to_array(), rotation, previous.placement.yaw_deg);
    model.clamp_torso(&mut placement);
    let torso_from_world = placement.world_from_torso_rotation().transpose();
    let mut params = previous.params_deg;
    for (i, side) in Side::BOTH.into_iter().enumerate() {
        let [s, e, w] = joints[i].map(v);
        let prev = ArmAngles::from_params(&previous.params_deg, side);
        if let Some(a) = angles_from_directions(
            side,
            torso_from_world * (e - s),
            torso_from_world * (w - e),
            prev.twist_deg,
        ) {
            a.write_to(&mut params, side);
        }
    }
    model.clamp(&mut params);
    let pose = BodyPose {
        placement,
        params_deg: params,
    };
    let got = joints_of(model, &pose.placement, &pose.params_deg);
    let residual_cm = [0, 1].map(|i| [0, 1, 2].map(|j| v(got[i][j]).distance(v(joints[i][j]))));
    JointsFit { pose, residual_cm }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joints_of_a_pose_give_the_pose_back() {
        let model = ArmModel::default();
        let truth = BodyPose {
            placement: TorsoPlacement {
                position_cm: [10.0, -5.0, 3.0],
                yaw_deg: 35.0,
                lean_forward_deg: 12.0,
                lean_side_deg: -6.0,
                ..TorsoPlacement::default()
            },
            params_deg: [40.0, 20.0, 10.0, 80.0, 100.0, 5.0, -20.0, 30.0],
        };
        let joints = joints_of(&model, &truth.placement, &truth.params_deg);
        let previous = BodyPose {
            placement: TorsoPlacement {
                lean_forward_deg: 12.0,
                ..TorsoPlacement::default()
            },
            params_deg: [0.0; PARAM_COUNT],
        };
        let fit = pose_from_joints(&model, &joints, &previous);
        for side in fit.residual_cm {
            for r in side {
                assert!(r < 1e-6, "residual {r}");
            }
        }
        assert!((fit.pose.placement.yaw_deg - 35.0).abs() < 1e-6);
        assert!((fit.pose.placement.lean_side_deg + 6.0).abs() < 1e-6);
        for (a, b) in fit.pose.params_deg.iter().zip(truth.params_deg) {
            assert!((a - b).abs() < 1e-6, "{:?}", fit.pose.params_deg);
        }
    }

    #[test]
    fn joints_out_of_reach_leave_a_residual() {
        let model = ArmModel::default();
        let rest = BodyPose::default();
        let mut joints = joints_of(&model, &rest.placement, &rest.params_deg);
        // The left wrist 20 cm further down than a forearm reaches.
        joints[0][2][2] -= 20.0;
        let fit = pose_from_joints(&model, &joints, &rest);
        assert!(fit.residual_cm[0][2] > 19.0);
        assert!(fit.residual_cm[1].iter().all(|&r| r < 1e-6));
    }
}
