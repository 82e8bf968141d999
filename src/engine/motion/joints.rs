//! Finding a BVH rig's joints by name: hips, neck, head (if any) and, per arm, shoulder,
//! elbow and wrist.
//!
//! Names are compared lower-case and alphanumeric only, after any `namespace:` prefix
//! (`mixamorig:LeftArm` is `leftarm`) and any known rig prefix ([`RIG_PREFIXES`]:
//! `CC_Base_L_Upperarm` is `lupperarm`). Arm joints are the side word (`left` or `l`,
//! `right` or `r`) before or after a bone word: `LeftForeArm`, `lforearm`, `forearm_l`.
//! Rigs recognised by name (and tested on the clips of `../shared/data/mocap`): CMU as
//! converted by cgspeed (`LeftArm`, `LeftForeArm`, `LeftHand`), the CMU 131 and
//! AnimatedDrawings naming (`LeftCollar`, `LeftShoulder` = upper arm, `LeftElbow`,
//! `LeftWrist`), iClone CC3 (`CC_Base_L_Upperarm`, `CC_Base_NeckTwist01`, `CC_Base_Head`),
//! Mixamo.

use glam::DVec3;

use super::MotionError;
use crate::engine::bvh::Bvh;
use crate::engine::pose::Side;

/// Joints that carry the arm motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct ArmJoints {
    pub(super) shoulder: usize,
    pub(super) elbow: usize,
    pub(super) wrist: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct SkeletonJoints {
    pub(super) hips: usize,
    pub(super) neck: usize,
    /// A joint above the neck on its chain, at a distance from it: the neck-to-head
    /// direction tilts the rendered head. `None` keeps the head rigid on the torso.
    pub(super) head: Option<usize>,
    /// Left, then right.
    pub(super) arms: [ArmJoints; 2],
}

/// Prefixes some exporters put before every joint name (after normalising): iClone's
/// Character Creator (`CC_Base_`), 3ds Max Biped (`Bip01 `, `Bip001 `).
const RIG_PREFIXES: &[&str] = &["ccbase", "bip001", "bip01"];

/// Joint names looked for, in priority order (normalised as in the module docs).
const HIPS_NAMES: &[&str] = &["hips", "hip", "pelvis", "root"];
const NECK_NAMES: &[&str] = &[
    "neck",
    "lowerneck",
    "neck1",
    "neck01",
    "necktwist01",
    "upperneck",
    "spine3",
    "spine2",
    "spine02",
    "chest2",
    "upperchest",
    "chest",
    "spine1",
    "head",
];
const HEAD_NAMES: &[&str] = &["head"];
/// `LeftArm` before `LeftShoulder`: in most rigs `LeftShoulder` is the clavicle, but the CMU
/// clips name the shoulder joint so (their clavicle is `LeftCollar`) and have no `LeftArm`.
const SHOULDER_BONES: &[&str] = &["arm", "uparm", "upperarm", "humerus", "shoulder"];
const ELBOW_BONES: &[&str] = &["forearm", "lowerarm", "elbow", "radius"];
const WRIST_BONES: &[&str] = &["hand", "wrist"];

pub(super) fn normalized(name: &str) -> String {
    let name = name.rsplit(':').next().unwrap_or(name);
    let plain: String = name
        .chars()
        .filter(char::is_ascii_alphanumeric)
        .map(|c| c.to_ascii_lowercase())
        .collect();
    RIG_PREFIXES
        .iter()
        .find_map(|p| plain.strip_prefix(p).filter(|rest| !rest.is_empty()))
        .map_or_else(|| plain.clone(), str::to_owned)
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
    let head = find_joint(bvh, HEAD_NAMES)
        .filter(|&h| is_ancestor(bvh, neck, h) && (rest[h] - rest[neck]).length() > 0.0);
    let arms = [
        arm_joints(bvh, Side::Left, &rest)?,
        arm_joints(bvh, Side::Right, &rest)?,
    ];
    Ok(SkeletonJoints {
        hips,
        neck,
        head,
        arms,
    })
}
