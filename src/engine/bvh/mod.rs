//! Biovision hierarchy (BVH) motion files: parsing, writing and forward kinematics.
//!
//! A BVH file has a `HIERARCHY` section (joints, each with an `OFFSET` from its parent, its
//! `CHANNELS` and an optional `End Site`) and a `MOTION` section (`Frames:`, `Frame Time:`
//! and one line per frame holding every joint's channel values, joints in file order).
//! Conventions (the standard ones, as in the CMU release):
//! - rotation channels are in degrees and applied in the listed order as intrinsic rotations:
//!   `CHANNELS 3 Zrotation Xrotation Yrotation` gives `R = Rz * Rx * Ry`;
//! - a joint's global transform is `parent_global * translate(offset + position channels) * R`;
//! - positions stay in the file's own world axes (usually Y up) and length unit (BVH does not
//!   say which one; [`LengthUnit::from_upper_arm`] infers it from a known bone).
//!
//! Length unit of the CMU clips in `../shared/data/mocap/cmu_131` (measured by the tests):
//! their upper arm (named `LeftShoulder` -> `LeftElbow` there; `LeftCollar` is the clavicle)
//! is 4.251 file units long (the right one 4.461), and the hips are about 16 units above the
//! toe tips. Their README says "unit length equals 1 meter", which would make a 4.25 m upper
//! arm: it is wrong. The unit is the CMU ASF length unit, 1/0.45 inch = 5.644 cm
//! (mocap.cs.cmu.edu FAQ), giving upper arms of 24.0 cm and 25.2 cm and hips about 90 cm
//! above the toes; no other common unit (m, cm, mm, inch) gives a plausible human arm.
//!
//! [`parse()`] never panics: any malformed text gives a [`BvhError`] with the line number.
//!
//! Layout: this file holds the types and errors; [`parse()`] lives in `parse.rs`, forward
//! kinematics in `kinematics.rs`, [`Bvh::write`] in `write.rs` and [`LengthUnit`] in
//! `units.rs`.

use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};
use thiserror::Error;

mod kinematics;
mod parse;
mod units;
mod write;

#[cfg(test)]
pub(crate) mod tests;

pub use parse::parse;
pub use units::{LengthUnit, PLAUSIBLE_UPPER_ARM_M, TYPICAL_UPPER_ARM_M};

/// One animated degree of freedom of a joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl Channel {
    pub const ALL: [Channel; 6] = [
        Channel::Xposition,
        Channel::Yposition,
        Channel::Zposition,
        Channel::Xrotation,
        Channel::Yrotation,
        Channel::Zrotation,
    ];

    /// The name used in BVH files, e.g. `Xrotation`.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }

    /// Parses a channel name (case-insensitive, as some exporters write `XROTATION`).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(name))
    }
}

/// One joint of the hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    pub name: String,
    /// Index of the parent in [`Bvh::joints`]; parents come before their children.
    pub parent: Option<usize>,
    /// Position in the parent's frame in the rest pose (file units).
    pub offset: DVec3,
    pub channels: Vec<Channel>,
    /// Offset of the end of the last bone of a chain, if the file gives one.
    pub end_site: Option<DVec3>,
}

/// A BVH motion clip. `frames[f]` holds the values of every joint's channels, joints in
/// the order of `joints` (the order of the file).
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    pub joints: Vec<Joint>,
    pub frame_time_secs: f64,
    pub frames: Vec<Vec<f64>>,
}

/// Position and orientation of a joint in the file's world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointTransform {
    pub position: DVec3,
    pub rotation: DMat3,
}

/// Everything that can go wrong reading a BVH file. Line numbers start at 1.
#[derive(Debug, Error)]
pub enum BvhError {
    /// The file could not be read. (Causes are part of the messages, not `source()`, so
    /// printing the error once says everything.)
    #[error("cannot read BVH file {}: {error}; check that the path exists and is readable", path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// The file was read but its text is not a valid BVH.
    #[error("BVH file {}: {error}", path.display())]
    InFile { path: PathBuf, error: Box<BvhError> },
    /// The text ends before a part that must follow (`missing`).
    #[error(
        "line {line}: the file ends before {missing}; it is truncated: export or download it again"
    )]
    Truncated { line: usize, missing: String },
    /// A word that does not belong where it stands.
    #[error("line {line}: expected {expected} but found `{found}`; fix the BVH syntax there")]
    Unexpected {
        line: usize,
        found: String,
        expected: &'static str,
    },
    /// A `CHANNELS` declaration names something that is not a channel.
    #[error(
        "line {line}: unknown channel `{name}`; use Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation"
    )]
    UnknownChannel { line: usize, name: String },
    /// A value that should be a finite number (`what` says which one) is not.
    #[error("line {line}: `{value}` is not a valid {what}; fix or remove it")]
    NotANumber {
        line: usize,
        value: String,
        what: &'static str,
    },
    /// A frame line (frame numbers start at 0) has `found` values instead of `expected`.
    #[error(
        "line {line}: frame {frame} has {found} values but the CHANNELS declarations add up to {expected}; each frame line needs one value per channel"
    )]
    WrongChannelCount {
        line: usize,
        frame: usize,
        found: usize,
        expected: usize,
    },
    /// `Frames:` declares more frames than the file holds.
    #[error(
        "line {line}: `Frames:` declares {declared} frames but the file holds only {found}; it is truncated: export it again or correct `Frames:`"
    )]
    TooFewFrames {
        line: usize,
        declared: usize,
        found: usize,
    },
    /// There are more frame lines than `Frames:` declares.
    #[error(
        "line {line}: more frame lines than the {declared} that `Frames:` declares; correct `Frames:` or remove the extra lines"
    )]
    TooManyFrames { line: usize, declared: usize },
    /// `Frames: 0`.
    #[error("line {line}: `Frames: 0`; a BVH motion needs at least one frame")]
    ZeroFrames { line: usize },
    /// `Frame Time:` (seconds per frame) is zero or negative.
    #[error(
        "line {line}: frame time {value} s is not positive; write the seconds per frame, e.g. `Frame Time: 0.0083333` for 120 fps"
    )]
    BadFrameTime { line: usize, value: f64 },
    /// No joint has any channel, so frames cannot hold anything.
    #[error("line {line}: no joint declares CHANNELS; a BVH motion needs at least one channel")]
    NoChannels { line: usize },
}
impl Bvh {
    /// Reads and parses a BVH file; errors name the file.
    pub fn load(path: &Path) -> Result<Bvh, BvhError> {
        let bytes = std::fs::read(path).map_err(|error| BvhError::Io {
            path: path.to_owned(),
            error,
        })?;
        parse(&String::from_utf8_lossy(&bytes)).map_err(|e| BvhError::InFile {
            path: path.to_owned(),
            error: Box::new(e),
        })
    }

    /// Index of the first joint called exactly `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Sum of all joints' channel counts: the number of values per frame.
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    pub fn duration_secs(&self) -> f64 {
        self.frames.len() as f64 * self.frame_time_secs
    }
}
