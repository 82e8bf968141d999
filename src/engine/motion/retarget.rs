//! Retargeting a BVH clip onto the 8 arm parameters: finding the joints by name, a torso
//! frame per BVH frame, and the arm angles that best point each arm within the limits (see
//! the [module docs](super) for the conventions).

use glam::{DMat3, DVec3};

use super::{BVH_GESTURE, MAX_RETARGET_FRAMES, MotionClip, MotionError, MotionFrame, RootMode};
use crate::engine::bvh::{Bvh, LengthUnit};
use crate::engine::pose::{self, ArmAngles, PARAM_COUNT, Side, TorsoPlacement};

/// Joints that carry the arm motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct ArmJoints {
    shoulder: usize,
    elbow: usize,
    wrist: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct SkeletonJoints {
    hips: usize,
    neck: usize,
    /// Left, then right.
    arms: [ArmJoints; 2],
}

/// Joint names looked for, in priority order, compared lower-case and alphanumeric only,
/// after any `namespace:` prefix (`mixamorig:LeftArm` is `leftarm`). Arm joints are the side
/// word (`left` or `l`, `right` or `r`) before or after a bone word: `LeftForeArm`,
/// `lforearm`, `forearm_l`.
const HIPS_NAMES: &[&str] = &["hips", "hip", "pelvis", "root"];
const NECK_NAMES: &[&str] = &[
    "neck",
    "lowerneck",
    "neck1",
    "neck01",
    "upperneck",
    "spine3",
    "spine2",
    "chest2",
    "upperchest",
    "chest",
    "spine1",
    "head",
];
/// `LeftArm` before `LeftShoulder`: in most rigs `LeftShoulder` is the clavicle, but the CMU
/// clips name the shoulder joint so (their clavicle is `LeftCollar`) and have no `LeftArm`.
const SHOULDER_BONES: &[&str] = &["arm", "uparm", "upperarm", "humerus", "shoulder"];
const ELBOW_BONES: &[&str] = &["forearm", "lowerarm", "elbow", "radius"];
const WRIST_BONES: &[&str] = &["hand", "wrist"];

fn normalized(name: &str) -> String {
    let name = name.rsplit(':').next().unwrap_or(name);
    name.chars()
        .filter(char::is_ascii_alphanumeric)
        .map(|c| c.to_ascii_lowercase())
        .collect()
}

/// Candidate names of a bone on one side: `leftarm`, `larm`, `armleft`, `arml`, ...
fn side_names(side: Side, bones: &[&str]) -> Vec<String> {
    let words: &[&str] = match side {
        Side::Left => &["left", "l"],
        Side::Right => &["right", "r"],
    };
    let mut names = Vec::new();
    for bone in bones {
        for word in words {
            names.push(format!("{word}{bone}"));
            names.push(format!("{bone}{word}"));
        }
    }
    names
}

/// The first joint whose normalized name is a candidate (earlier candidates first).
fn find_joint<S: AsRef<str>>(bvh: &Bvh, candidates: &[S]) -> Option<usize> {
    let names: Vec<String> = bvh.joints.iter().map(|j| normalized(&j.name)).collect();
    candidates
        .iter()
        .find_map(|c| names.iter().position(|n| n == c.as_ref()))
}

fn is_ancestor(bvh: &Bvh, ancestor: usize, mut joint: usize) -> bool {
    // Each step moves to an earlier index, so this ends even on malformed parents.
    while let Some(parent) = bvh
        .joints
        .get(joint)
        .and_then(|j| j.parent)
        .filter(|&p| p < joint)
    {
        if parent == ancestor {
            return true;
        }
        joint = parent;
    }
    false
}

fn missing(role: String, tried: &[impl AsRef<str>]) -> MotionError {
    let tried = tried
        .iter()
        .map(AsRef::as_ref)
        .collect::<Vec<_>>()
        .join(", ");
    MotionError::MissingJoint { role, tried }
}

/// Finds the arm's joints by name; a shoulder or wrist not found by name (or not on the
/// elbow's chain) is the nearest joint up or down the chain at a distance from the elbow.
fn arm_joints(bvh: &Bvh, side: Side, rest: &[DVec3]) -> Result<ArmJoints, MotionError> {
    let role = |what: &str| format!("{} {what}", side.name());
    let elbow_names = side_names(side, ELBOW_BONES);
    let elbow =
        find_joint(bvh, &elbow_names).ok_or_else(|| missing(role("elbow"), &elbow_names))?;
    let apart = |j: usize| (rest[j] - rest[elbow]).length() > 0.0;
    let shoulder_names = side_names(side, SHOULDER_BONES);
    let shoulder = find_joint(bvh, &shoulder_names)
        .filter(|&s| is_ancestor(bvh, s, elbow))
        .or_else(|| {
            let mut j = elbow;
            while let Some(p) = bvh.joints[j].parent.filter(|&p| p < j) {
                if apart(p) {
                    return Some(p);
                }
                j = p;
            }
            None
        })
        .ok_or_else(|| missing(role("shoulder"), &shoulder_names))?;
    let wrist_names = side_names(side, WRIST_BONES);
    let wrist = find_joint(bvh, &wrist_names)
        .filter(|&w| is_ancestor(bvh, elbow, w))
        .or_else(|| (elbow + 1..bvh.joints.len()).find(|&j| is_ancestor(bvh, elbow, j) && apart(j)))
        .ok_or_else(|| missing(role("wrist"), &wrist_names))?;
    Ok(ArmJoints {
        shoulder,
        elbow,
        wrist,
    })
}

pub(super) fn skeleton_joints(bvh: &Bvh) -> Result<SkeletonJoints, MotionError> {
    let rest = bvh.global_positions(usize::MAX);
    let hips = find_joint(bvh, HIPS_NAMES)
        .or_else(|| bvh.joints.iter().position(|j| j.parent.is_none()))
        .ok_or_else(|| missing("hips".to_owned(), HIPS_NAMES))?;
    let neck = find_joint(bvh, NECK_NAMES).ok_or_else(|| missing("neck".to_owned(), NECK_NAMES))?;
    let arms = [
        arm_joints(bvh, Side::Left, &rest)?,
        arm_joints(bvh, Side::Right, &rest)?,
    ];
    Ok(SkeletonJoints { hips, neck, arms })
}

/// One BVH frame seen from its torso.
pub(super) struct TorsoView {
    /// Columns: front, left, up, in the BVH's world.
    pub(super) bvh_from_torso: DMat3,
    hips: DVec3,
    /// Upper-arm and forearm directions in the torso frame, left arm then right.
    pub(super) arm_dirs: [(DVec3, DVec3); 2],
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
    Ok(TorsoView {
        bvh_from_torso,
        hips: p[joints.hips],
        arm_dirs: [dirs(left_arm), dirs(right_arm)],
    })
}

/// `angle_deg` plus the multiple of 360 that brings it nearest to `previous_deg`.
pub(super) fn unwrap_deg(angle_deg: f64, previous_deg: f64) -> f64 {
    angle_deg + 360.0 * ((previous_deg - angle_deg) / 360.0).round()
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

/// Index of the BVH frame nearest in time to output frame `k` at `fps`.
pub(super) fn source_frame(bvh: &Bvh, k: usize, fps: f64) -> usize {
    let index = (k as f64 / fps / bvh.frame_time_secs).round();
    (index as usize).min(bvh.frames.len().saturating_sub(1))
}

/// Retargets a BVH clip onto the 8 parameters, resampled to `fps` (nearest BVH frame in
/// time; `round(duration * fps)` frames, at most `max_frames`). Angles out of the joint
/// limits are clamped. [`RootMode::Full`] converts the hips' motion to centimetres with the
/// unit the upper arm's length gives ([`LengthUnit::from_upper_arm`]).
pub fn retarget_bvh(
    bvh: &Bvh,
    fps: f64,
    max_frames: Option<usize>,
    root: RootMode,
) -> Result<MotionClip, MotionError> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(MotionError::BadFps { fps });
    }
    let whole = (bvh.duration_secs() * fps).round().max(1.0) as usize;
    let count = max_frames.map_or(whole, |m| m.min(whole));
    if bvh.frames.is_empty() || count == 0 {
        return Err(MotionError::NoFrames);
    }
    if count > MAX_RETARGET_FRAMES {
        return Err(MotionError::TooLong { count });
    }
    let joints = skeleton_joints(bvh)?;
    let first = torso_view(bvh, &joints, 0)?;
    let cm_per_unit = match root {
        RootMode::Full => {
            let a = joints.arms[0];
            let p = bvh.global_positions(0);
            let length = (p[a.elbow] - p[a.shoulder]).length();
            let unit =
                LengthUnit::from_upper_arm(length).ok_or(MotionError::UnknownUnit { length })?;
            unit.metres() * 100.0
        }
        RootMode::Fixed | RootMode::Yaw => 0.0,
    };
    // World axes of the clip: the first frame's heading is +X, the BVH's +Y is up.
    let heading = |v: &TorsoView| {
        let front = v.bvh_from_torso.x_axis;
        DVec3::new(front.x, 0.0, front.z).try_normalize()
    };
    let world_x = heading(&first).ok_or(MotionError::DegenerateTorso { frame: 0 })?;
    let world_y = DVec3::Y.cross(world_x);
    let mut previous: [Option<ArmAngles>; 2] = [None; 2];
    let mut yaw_deg = 0.0;
    let mut frames = Vec::with_capacity(count);
    for k in 0..count {
        let source = source_frame(bvh, k, fps);
        let view = torso_view(bvh, &joints, source)?;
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
        if let (RootMode::Yaw | RootMode::Full, Some(front)) = (root, heading(&view)) {
            let turned = front.dot(world_y).atan2(front.dot(world_x)).to_degrees();
            yaw_deg = unwrap_deg(turned, yaw_deg);
        }
        let d = (view.hips - first.hips) * cm_per_unit;
        let placement = TorsoPlacement::upright([d.dot(world_x), d.dot(world_y), d.y], yaw_deg);
        frames.push(MotionFrame {
            params_deg,
            placement,
            gesture: BVH_GESTURE.to_owned(),
        });
    }
    Ok(MotionClip { fps, frames })
}
