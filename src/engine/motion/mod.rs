//! Motion clips of the 8 arm parameters for the synthetic studio: procedural gestures, and
//! BVH motion capture retargeted onto the arm model.
//!
//! Angles follow [`crate::engine::pose`] (degrees, torso frame: X front, Y left, Z up).
//! Procedural clips ([`procedural()`], in `procedural.rs`) play the five gestures of
//! [`Gesture::SEQUENCE`] as one cycle of keyframes joined by minimum-jerk blends, each
//! gesture blending straight into the next, the arms relaxing (a little away from the body)
//! only between cycles; each blend is stretched when needed so that no angle turns faster
//! than [`PROCEDURAL_PEAK_SPEED_DEG_S`]. The default clip ([`DEFAULT_FRAMES`] at
//! [`DEFAULT_FPS`]) plays all five, for any seed. Their torso stands upright at the origin,
//! the head rigid on it.
//!
//! Retargeting ([`retarget_bvh`], in `retarget.rs`) finds the rig's joints by name
//! (`joints.rs`), skips a rest frame 0 (a T-pose before the motion, found by its jump to
//! frame 1, `rest.rs`), builds a torso frame per BVH frame from the joint positions (up =
//! hips to neck, left = right shoulder to left shoulder made orthogonal to up, front = left
//! x up), expresses the upper-arm and forearm directions in it, inverts them with
//! [`pose::angles_from_directions`] and clamps to [`pose::DEFAULT_LIMITS_DEG`], choosing
//! among the equivalent angle sets (flexion and twist 360 apart, the second Euler solution)
//! the one that, clamped, points the arm best while changing least from the previous frame,
//! so angles never jump by 360.
//!
//! The upper body (`upper_body.rs`) follows the BVH as [`RootMode`] says. The BVH's world is
//! taken as Y up (the BVH standard), the first frame's heading as the studio's +X. With
//! [`RootMode::Yaw`] and [`RootMode::Full`] the torso turns and leans as the BVH torso frame
//! does (so the arms, whose angles are relative to it, land where the BVH has them); each
//! shoulder moves with its clavicle ([`TorsoPlacement::shoulder_offset_cm`]: the BVH
//! shoulder joint in the torso frame relative to its mean over the clip, scaled by the
//! studio's upper arm over the BVH's, each component clamped to
//! +-[`SHOULDER_OFFSET_LIMIT_CM`]); the head tips along the BVH's neck-to-head direction
//! ([`MotionFrame::head_dir_in_torso`], relative to the rig's rest pose, at most
//! [`MAX_HEAD_TILT_DEG`] from upright) when the rig has a head joint. [`RootMode::Full`]
//! adds the hips' displacement, the clip's horizontal path centred on the origin.
//! [`RootMode::Fixed`] keeps the paper's person: upright at the origin, shoulders at rest,
//! head rigid.
//!
//! [`pose::angles_from_directions`]: crate::engine::pose::angles_from_directions
//! [`pose::DEFAULT_LIMITS_DEG`]: crate::engine::pose::DEFAULT_LIMITS_DEG

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::engine::pose::{PARAM_COUNT, TorsoPlacement};

mod joints;
mod procedural;
mod rest;
mod retarget;
mod upper_body;

#[cfg(test)]
mod tests;
#[cfg(test)]
pub(crate) mod upper_body_tests;

pub use procedural::{
    DEFAULT_FPS, DEFAULT_FRAMES, Gesture, MIN_PROCEDURAL_FPS, PROCEDURAL_MAX_ABDUCTION_DEG,
    PROCEDURAL_PEAK_SPEED_DEG_S, procedural,
};
pub use retarget::retarget_bvh;

/// Most frames [`retarget_bvh`] makes (over 9 hours at 30 fps): more means a broken
/// `Frame Time` rather than a real clip.
pub const MAX_RETARGET_FRAMES: usize = 1_000_000;
/// Gesture label of retargeted frames.
pub const BVH_GESTURE: &str = "bvh";
/// Largest shoulder offset (cm, each component) a retargeted clip gives: the clavicle turns
/// about +-25 deg from its mean at the sternoclavicular joint (elevation and depression,
/// protraction and retraction), moving the end of a 15 cm clavicle by about
/// 15 * sin 25 = 6 cm; more means the BVH's spine or scale misleads, not a clavicle.
pub const SHOULDER_OFFSET_LIMIT_CM: f64 = 6.0;
/// Largest tilt of the retargeted head from upright (deg): the neck bends about 50 deg
/// forward, 60 back and 45 sideways; a mocap head beyond that is a misplaced joint.
pub const MAX_HEAD_TILT_DEG: f64 = 60.0;
/// The head upright on the torso: [`MotionFrame::head_dir_in_torso`] of a rigid head.
pub const HEAD_UPRIGHT: [f64; 3] = [0.0, 0.0, 1.0];

fn head_upright() -> [f64; 3] {
    HEAD_UPRIGHT
}

/// One frame: the 8 parameters (see [`crate::engine::pose`]), where the torso stands and
/// how it leans, where the head tips, and what it does.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MotionFrame {
    pub params_deg: [f64; PARAM_COUNT],
    pub placement: TorsoPlacement,
    /// Unit direction from the neck to the head in the torso frame: the studio's neck and
    /// head turn from upright ([`HEAD_UPRIGHT`]) to it about the neck's base.
    #[serde(default = "head_upright")]
    pub head_dir_in_torso: [f64; 3],
    /// Name of the gesture ([`Gesture::name`]) or [`BVH_GESTURE`].
    pub gesture: String,
}

/// Frames sampled at `fps`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MotionClip {
    pub fps: f64,
    pub frames: Vec<MotionFrame>,
}

impl MotionClip {
    pub fn duration_secs(&self) -> f64 {
        self.frames.len() as f64 / self.fps
    }
}

/// How much of the BVH root's motion the clip keeps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum RootMode {
    /// The torso stays upright at the origin facing +X, shoulders at rest, head rigid.
    #[default]
    Fixed,
    /// The torso turns and leans as the BVH's torso does (heading relative to the first
    /// frame), the shoulders and head follow the BVH's; the waist stays at the origin.
    Yaw,
    /// As [`RootMode::Yaw`], plus the hips' displacement: horizontal with the clip's path
    /// centred on the origin, vertical relative to the first frame.
    Full,
}

/// Everything that can go wrong retargeting a BVH clip.
#[derive(Debug, Error)]
pub enum MotionError {
    /// The requested frame rate is not a positive number.
    #[error("frame rate {fps} is not a positive number of frames per second; ask for e.g. 30")]
    BadFps { fps: f64 },
    /// `max_frames` is `Some(0)`, or the BVH has no frames.
    #[error("no frames to retarget; pass max_frames of at least 1 (or None) and a BVH with frames")]
    NoFrames,
    /// The clip would have `count` frames, more than [`MAX_RETARGET_FRAMES`].
    #[error("the clip would have {count} frames; check the BVH's Frame Time or pass max_frames")]
    TooLong { count: usize },
    /// No joint plays this role; `tried` lists the names looked for.
    #[error(
        "the BVH has no {role} joint (looked for {tried}); rename that joint to one of these names"
    )]
    MissingJoint { role: String, tried: String },
    /// The torso frame is undefined: hips, neck and shoulders coincide or line up.
    #[error(
        "BVH frame {frame}: hips, neck and shoulders do not span a torso (they coincide or line up); check the skeleton's offsets"
    )]
    DegenerateTorso { frame: usize },
    /// A segment of an arm has zero length, so its direction is undefined.
    #[error(
        "BVH frame {frame}: the {side} arm has a zero-length segment; check the skeleton's offsets"
    )]
    DegenerateArm { frame: usize, side: &'static str },
    /// The upper arm's length (file units) fits no known length unit.
    #[error(
        "the upper arm is {length} file units long, a human length in none of m, cm, mm, inches or CMU units; rescale the file or use RootMode::Yaw"
    )]
    UnknownUnit { length: f64 },
}
