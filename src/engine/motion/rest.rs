//! Rest frames: some BVH conversions (cgspeed's CMU release among them) put the skeleton's
//! rest pose, a T-pose, in frame 0 before the motion. Such a frame is found by the jump from
//! it to frame 1, far larger than the steps between the frames that follow.
//!
//! The jump between two frames is the mean distance the joints move relative to the hips
//! (so walking does not count, turning does), in upper-arm lengths (so the file's unit does
//! not matter).

use glam::DVec3;

use super::joints::SkeletonJoints;
use crate::engine::bvh::Bvh;

/// Frame steps after the first that set the clip's typical step (their median): a quarter
/// of a second at 120 fps, long enough that a single fast frame does not set it.
const REST_COMPARE_STEPS: usize = 30;
/// Frame 0 is a rest frame when its jump to frame 1 is this many times the typical step.
/// Measured on the clips of `../shared/data/mocap`: the cgspeed rest frames jump 17 and 62
/// times their clip's typical step, real first frames at most about 3 times.
pub(super) const REST_JUMP_RATIO: f64 = 8.0;
/// ... and at least this many upper-arm lengths: a pose change no person makes within a
/// frame at any capture rate (a quarter of the arm span on average over every joint), so a
/// clip that starts almost still cannot lose its first frame to a small twitch.
pub(super) const REST_MIN_JUMP: f64 = 0.25;

/// Joint positions relative to the hips at `frame`, in upper-arm lengths of that frame
/// (`None` if the upper arm has no length).
fn relative_pose(bvh: &Bvh, joints: &SkeletonJoints, frame: usize) -> Option<Vec<DVec3>> {
    let p = bvh.global_positions(frame);
    let arm = joints.arms[0];
    let length = (p[arm.elbow] - p[arm.shoulder]).length();
    if !(length.is_finite() && length > 0.0) {
        return None;
    }
    let hips = p[joints.hips];
    Some(p.iter().map(|q| (*q - hips) / length).collect())
}

/// The jumps between consecutive frames from frame 0, at most `steps` of them.
pub(super) fn frame_jumps(bvh: &Bvh, joints: &SkeletonJoints, steps: usize) -> Vec<f64> {
    let last = bvh.frames.len().min(steps + 1);
    let poses: Vec<Option<Vec<DVec3>>> = (0..last).map(|f| relative_pose(bvh, joints, f)).collect();
    poses
        .windows(2)
        .map(|w| match (&w[0], &w[1]) {
            (Some(a), Some(b)) if !a.is_empty() => {
                a.iter()
                    .zip(b)
                    .map(|(p, q)| (*q - *p).length())
                    .sum::<f64>()
                    / a.len() as f64
            }
            _ => 0.0,
        })
        .collect()
}

/// The first frame of the motion: 1 when frame 0 is a rest frame, else 0.
pub(super) fn motion_start(bvh: &Bvh, joints: &SkeletonJoints) -> usize {
    let jumps = frame_jumps(bvh, joints, REST_COMPARE_STEPS + 1);
    let Some((&first, later)) = jumps.split_first() else {
        return 0;
    };
    if later.is_empty() {
        return 0;
    }
    let mut later = later.to_vec();
    later.sort_by(f64::total_cmp);
    let typical = later[later.len() / 2];
    usize::from(first >= REST_MIN_JUMP && first > REST_JUMP_RATIO * typical)
}
