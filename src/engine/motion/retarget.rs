//! Retargeting a BVH clip onto the 8 arm parameters: a torso frame per BVH frame, and the
//! arm angles that best point each arm within the limits (see the [module docs](super) for
//! the conventions). Joints are found in `joints.rs`, the torso's placement, clavicles and
//! head in `upper_body.rs`.

use glam::{DMat3, DVec3};

use super::joints::{ArmJoints, SkeletonJoints, skeleton_joints};
use super::{
    BVH_GESTURE, MAX_RETARGET_FRAMES, MotionClip, MotionError, MotionFrame, RootMode, rest,
    upper_body,
};
use crate::engine::bvh::{Bvh, LengthUnit};
use crate::engine::pose::{self, ArmAngles, PARAM_COUNT, Side};

/// One BVH frame seen from its torso.
pub(super) struct TorsoView {
    /// Columns: front, left, up, in the BVH's world.
    pub(super) bvh_from_torso: DMat3,
    /// The hips joint in the BVH's world (file units).
    pub(super) hips: DVec3,
    /// Upper-arm and forearm directions in the torso frame (file units long), left arm then
    /// right.
    pub(super) arm_dirs: [(DVec3, DVec3); 2],
    /// The shoulder joints relative to the hips in the torso frame (file units), left then
    /// right.
    pub(super) shoulders: [DVec3; 2],
    /// Unit neck-to-head direction in the torso frame, if the rig has a head joint.
    pub(super) head_dir: Option<DVec3>,
}

pub(super) fn torso_view(
    bvh: &Bvh,
    joints: &SkeletonJoints,
    frame: usize,
) -> Result<TorsoView, MotionError> {
    let p = bvh.global_positions(frame);
    let [left_arm, right_arm] = joints.arms;
    let up = (p[joints.neck] - p[joints.hips]).try_normalize();
    let across = p[left_arm.shoulder] - p[right_arm.shoulder];
    let left = up.and_then(|up| (across - up * across.dot(up)).try_normalize());
    let (Some(up), Some(left)) = (up, left) else {
        return Err(MotionError::DegenerateTorso { frame });
    };
    let bvh_from_torso = DMat3::from_cols(left.cross(up), left, up);
    let torso_from_bvh = bvh_from_torso.transpose();
    let dirs = |a: ArmJoints| {
        (
            torso_from_bvh * (p[a.elbow] - p[a.shoulder]),
            torso_from_bvh * (p[a.wrist] - p[a.elbow]),
        )
    };
    let hips = p[joints.hips];
    let shoulder = |a: ArmJoints| torso_from_bvh * (p[a.shoulder] - hips);
    let head_dir = joints
        .head
        .and_then(|h| (torso_from_bvh * (p[h] - p[joints.neck])).try_normalize());
    Ok(TorsoView {
        bvh_from_torso,
        hips,
        arm_dirs: [dirs(left_arm), dirs(right_arm)],
        shoulders: [shoulder(left_arm), shoulder(right_arm)],
        head_dir,
    })
}

/// Direction error (radians) worth one degree less of parameter change between frames: a
/// jump of 360 weighs as much as 10 deg of direction error, so an exact solution is given up
/// only for a far smaller jump (near the singular abduction of 90, where two exact solutions
/// exist, or while the arm is out of reach of the limits).
const CONTINUITY_RAD_PER_DEG: f64 = 10.0 / 360.0 * (std::f64::consts::PI / 180.0);

/// Angles within the limits that best point the arm along `upper` and `fore` (torso frame).
///
/// [`pose::angles_from_directions`] gives one exact solution, with flexion and twist in
/// (-180, 180]; the same rotation is also reached with flexion and twist 360 apart and by
/// `(flexion + 180, 180 - abduction, twist + 180)`. Each of these is clamped to the limits
/// and the one with the least direction error (plus [`CONTINUITY_RAD_PER_DEG`] times the
/// change from `previous`) wins. So angles never jump by 360, and an arm out of reach (say
/// up and a little behind, flexion -150 = 210) is clamped to the nearest pose (flexion 180)
/// instead of the far limit a continuously unwrapped angle would hit (-90).
fn arm_angles(
    side: Side,
    upper: DVec3,
    fore: DVec3,
    previous: Option<ArmAngles>,
) -> Option<ArmAngles> {
    let previous_twist = previous.map_or(0.0, |p| p.twist_deg);
    let exact = pose::angles_from_directions(side, upper, fore, previous_twist)?;
    let (upper, fore) = (upper.try_normalize()?, fore.try_normalize()?);
    let other = ArmAngles {
        flexion_deg: exact.flexion_deg + 180.0,
        abduction_deg: 180.0 - exact.abduction_deg,
        twist_deg: exact.twist_deg + 180.0,
        elbow_deg: exact.elbow_deg,
    };
    let cost = |a: &ArmAngles| {
        let upper_err =
            (pose::shoulder_rotation(side, a) * pose::SEGMENT_REST_DIR).angle_between(upper);
        let fore_err =
            (pose::forearm_rotation(side, a) * pose::SEGMENT_REST_DIR).angle_between(fore);
        let change = previous.map_or(0.0, |p| {
            (a.flexion_deg - p.flexion_deg).abs()
                + (a.abduction_deg - p.abduction_deg).abs()
                + (a.twist_deg - p.twist_deg).abs()
                + (a.elbow_deg - p.elbow_deg).abs()
        });
        upper_err + fore_err + CONTINUITY_RAD_PER_DEG * change
    };
    // The exact solution first: `min_by` keeps the first of equal costs (e.g. the twist of a
    // straight arm, which changes nothing).
    let turns = [0.0, -360.0, 360.0];
    [exact, other]
        .into_iter()
        .flat_map(|a| turns.into_iter().map(move |df| (a, df)))
        .flat_map(|(a, df)| turns.into_iter().map(move |dt| (a, df, dt)))
        .map(|(a, df, dt)| {
            ArmAngles {
                flexion_deg: a.flexion_deg + df,
                twist_deg: a.twist_deg + dt,
                ..a
            }
            .clamped()
        })
        .min_by(|a, b| cost(a).total_cmp(&cost(b)))
}

/// Index of the BVH frame nearest in time to output frame `k` at `fps`, the motion starting
/// at BVH frame `start`.
pub(super) fn source_frame(bvh: &Bvh, start: usize, k: usize, fps: f64) -> usize {
    let index = (k as f64 / fps / bvh.frame_time_secs).round();
    (start + index as usize).min(bvh.frames.len().saturating_sub(1))
}

/// Retargets a BVH clip onto the 8 parameters, resampled to `fps` (nearest BVH frame in
/// time; `round(duration * fps)` frames, at most `max_frames`), skipping a rest frame 0
/// ([`rest`](super::rest)). Angles out of the joint limits are clamped. The torso, clavicles
/// and head follow the BVH as [`RootMode`] says (see [`upper_body`](super::upper_body));
/// [`RootMode::Full`] converts the hips' motion to centimetres with the unit the upper arm's
/// length gives ([`LengthUnit::from_upper_arm`]).
pub fn retarget_bvh(
    bvh: &Bvh,
    fps: f64,
    max_frames: Option<usize>,
    root: RootMode,
) -> Result<MotionClip, MotionError> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(MotionError::BadFps { fps });
    }
    if bvh.frames.is_empty() {
        return Err(MotionError::NoFrames);
    }
    let joints = skeleton_joints(bvh)?;
    let start = rest::motion_start(bvh, &joints);
    let duration_secs = (bvh.frames.len() - start) as f64 * bvh.frame_time_secs;
    let whole = (duration_secs * fps).round().max(1.0) as usize;
    let count = max_frames.map_or(whole, |m| m.min(whole));
    if count == 0 {
        return Err(MotionError::NoFrames);
    }
    if count > MAX_RETARGET_FRAMES {
        return Err(MotionError::TooLong { count });
    }
    let sources: Vec<usize> = (0..count)
        .map(|k| source_frame(bvh, start, k, fps))
        .collect();
    let views = sources
        .iter()
        .map(|&f| torso_view(bvh, &joints, f))
        .collect::<Result<Vec<_>, _>>()?;
    let upper_arm_length = upper_arm_length(&views[0]);
    if !(upper_arm_length.is_finite() && upper_arm_length > 0.0) {
        return Err(MotionError::DegenerateArm {
            frame: sources[0],
            side: Side::Left.name(),
        });
    }
    let cm_per_unit = match root {
        RootMode::Full => {
            let length = views[0].arm_dirs[0].0.length();
            let unit =
                LengthUnit::from_upper_arm(length).ok_or(MotionError::UnknownUnit { length })?;
            unit.metres() * 100.0
        }
        RootMode::Fixed | RootMode::Yaw => 0.0,
    };
    // The rig's rest pose (every channel 0), if its torso is defined, sets the upright head.
    let rest = torso_view(bvh, &joints, usize::MAX).ok();
    let body =
        upper_body::UpperBody::new(&views, rest.as_ref(), root, cm_per_unit, upper_arm_length)
            .ok_or(MotionError::DegenerateTorso { frame: sources[0] })?;
    let mut previous: [Option<ArmAngles>; 2] = [None; 2];
    let mut frames = Vec::with_capacity(count);
    for (k, (view, &source)) in views.iter().zip(&sources).enumerate() {
        let mut params_deg = [0.0; PARAM_COUNT];
        for (i, side) in Side::BOTH.into_iter().enumerate() {
            let (upper, fore) = view.arm_dirs[i];
            let angles =
                arm_angles(side, upper, fore, previous[i]).ok_or(MotionError::DegenerateArm {
                    frame: source,
                    side: side.name(),
                })?;
            angles.write_to(&mut params_deg, side);
            previous[i] = Some(angles);
        }
        let mut placement = body.placements[k];
        // The tracker's head tilt for the rendered head (the studio turns it by the
        // shortest arc; the tilt's two angles reach the same direction).
        placement.head_tilt_deg = pose::head_tilt_towards(DVec3::from(body.head_dirs[k]));
        frames.push(MotionFrame {
            params_deg,
            placement,
            head_dir_in_torso: body.head_dirs[k],
            gesture: BVH_GESTURE.to_owned(),
        });
    }
    Ok(MotionClip { fps, frames })
}

/// Mean length of the two upper arms (file units).
fn upper_arm_length(view: &TorsoView) -> f64 {
    (view.arm_dirs[0].0.length() + view.arm_dirs[1].0.length()) / 2.0
}
