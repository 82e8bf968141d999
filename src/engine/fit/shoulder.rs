//! The shoulders' offsets: each shoulder moved in the torso frame as its clavicle moves it
//! ([`TorsoPlacement::shoulder_offset_cm`]), found by the arm's own score with the arm's
//! angles kept (the whole arm slides with its shoulder), then the angles polished there.
//!
//! A rigid shoulder is 2 cm off on average in the mocap clips (up to 6 cm when an arm
//! reaches up or across), and the elbow inherits the error; the upper arm's voxels, long
//! and free of the trunk, show where the shoulder really is.

use super::{FitConfig, arm_search, best_of};
use crate::engine::motion::SHOULDER_OFFSET_LIMIT_CM;
use crate::engine::pose::{BodyPose, Side};
use crate::engine::score::FrameScorer;
use crate::engine::voxel::VoxelSet;

/// Steps of the offset search (cm): 2 cm with +-2 steps, then 1 cm (the voxel) with +-1.
const STEPS_CM: [f64; 2] = [2.0, 1.0];

/// Cost per squared cm of offset from the rest position, per sample of the arm's score: a
/// 2 cm offset costs 0.4 % of the arm's samples, about a 1 cm slice of its upper arm, so only
/// an arm that really sits elsewhere moves its shoulder, and the offsets do not wander where
/// the hull is blind. The offsets are not filtered: with the Kalman filter on, a wandering
/// offset under smoothed angles misplaces the joints (at 1e-4 the demo's angle error rose
/// from 4.0 to 5.2 deg RMS with the filter, none without).
const REST_PENALTY: f64 = 1e-3;

/// The pose with both shoulders' offsets (and their arms' angles) fitted; `torso` is the
/// torso's explained voxels at the pose's placement.
pub(super) fn fit_shoulders(
    scorer: &FrameScorer<'_>,
    config: &FitConfig,
    pose: BodyPose,
    torso: &VoxelSet,
) -> BodyPose {
    let mut pose = pose;
    for side in Side::BOTH {
        let explained = scorer.explained_for_arm(torso, side, &pose.placement, &pose.params_deg);
        let i = usize::from(side == Side::Right);
        let score = |offset: [f64; 3], coarse: bool| {
            let mut base = pose;
            base.placement.shoulder_offset_cm[i] = offset;
            let s = arm_search(scorer, config, side, base, Some(&explained));
            let rest: f64 = offset.iter().map(|v| v * v).sum();
            s.score(&s.start, true, true, coarse) - REST_PENALTY * rest
        };
        let mut best = pose.placement.shoulder_offset_cm[i];
        for (level, &step) in STEPS_CM.iter().enumerate() {
            let coarse = level + 1 < STEPS_CM.len();
            let reach: i32 = if level == 0 { 2 } else { 1 };
            let centre = best;
            let mut candidates: Vec<[f64; 3]> = Vec::new();
            for dx in -reach..=reach {
                for dy in -reach..=reach {
                    for dz in -reach..=reach {
                        let offset = [dx, dy, dz].map(f64::from);
                        candidates.push(std::array::from_fn(|d| {
                            (centre[d] + offset[d] * step)
                                .clamp(-SHOULDER_OFFSET_LIMIT_CM, SHOULDER_OFFSET_LIMIT_CM)
                        }));
                    }
                }
            }
            best = best_of(centre, candidates, |&c| score(c, coarse));
        }
        pose.placement.shoulder_offset_cm[i] = best;
        let s = arm_search(scorer, config, side, pose, Some(&explained));
        let mut arm = s.start;
        s.polish(&mut arm);
        pose.params_deg[side.offset()..side.offset() + 4].copy_from_slice(&arm);
    }
    pose
}
