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
//! [`parse`] never panics: any malformed text gives a [`BvhError`] with the line number.

use std::fmt;
use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};
use thiserror::Error;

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
    /// The file could not be read.
    #[error("cannot read BVH file {}: {source}; check that the path exists and is readable", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file was read but its text is not a valid BVH.
    #[error("{}: {source}", path.display())]
    InFile {
        path: PathBuf,
        #[source]
        source: Box<BvhError>,
    },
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

/// Parses the text of a BVH file.
pub fn parse(text: &str) -> Result<Bvh, BvhError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut words = Words::new(text);
    words.keyword("HIERARCHY", "`HIERARCHY`")?;
    let mut joints = Vec::new();
    loop {
        let (line, word) = words.need("the `MOTION` section")?;
        if word.eq_ignore_ascii_case("ROOT") {
            parse_joint_tree(&mut words, &mut joints)?;
        } else if word.eq_ignore_ascii_case("MOTION") && !joints.is_empty() {
            break;
        } else {
            let expected = if joints.is_empty() {
                "`ROOT`"
            } else {
                "`ROOT` or `MOTION`"
            };
            return Err(unexpected(line, word, expected));
        }
    }
    let channel_count: usize = joints.iter().map(|j: &Joint| j.channels.len()).sum();
    if channel_count == 0 {
        return Err(BvhError::NoChannels { line: words.line });
    }
    let (frame_time_secs, declared) = parse_motion_header(&mut words)?;
    let frames = parse_frames(&mut words, declared, channel_count)?;
    Ok(Bvh {
        joints,
        frame_time_secs,
        frames,
    })
}

/// Parses one `ROOT` block (the `ROOT` word already read) without recursion, so deeply nested
/// input cannot overflow the stack.
fn parse_joint_tree(words: &mut Words<'_>, joints: &mut Vec<Joint>) -> Result<(), BvhError> {
    enum Open {
        Joint(usize),
        EndSite(usize),
    }
    let mut open = vec![Open::Joint(open_joint(words, joints, None)?)];
    while let Some(top) = open.last() {
        let (in_joint, index) = match *top {
            Open::Joint(i) => (true, i),
            Open::EndSite(i) => (false, i),
        };
        let missing = || format!("the closing `}}` of `{}`", joints[index].name);
        let (line, word) = words.need(&missing())?;
        let upper = word.to_ascii_uppercase();
        match (upper.as_str(), in_joint) {
            ("OFFSET", _) => {
                let mut v = [0.0; 3];
                for x in &mut v {
                    *x = words.number("OFFSET coordinate")?;
                }
                let offset = DVec3::from(v);
                if in_joint {
                    joints[index].offset = offset;
                } else {
                    joints[index].end_site = Some(offset);
                }
            }
            ("CHANNELS", true) => joints[index].channels = parse_channels(words)?,
            ("JOINT", true) => open.push(Open::Joint(open_joint(words, joints, Some(index))?)),
            ("END", true) => {
                words.keyword("Site", "`Site` after `End`")?;
                words.keyword("{", "`{` after `End Site`")?;
                open.push(Open::EndSite(index));
            }
            ("}", _) => {
                open.pop();
            }
            (_, true) => {
                let expected = "`OFFSET`, `CHANNELS`, `JOINT`, `End Site` or `}`";
                return Err(unexpected(line, word, expected));
            }
            (_, false) => return Err(unexpected(line, word, "`OFFSET` or `}` in an End Site")),
        }
    }
    Ok(())
}

/// Reads a joint's name and opening brace and appends the joint.
fn open_joint(
    words: &mut Words<'_>,
    joints: &mut Vec<Joint>,
    parent: Option<usize>,
) -> Result<usize, BvhError> {
    let (_, name) = words.need("a joint name")?;
    words.keyword("{", "`{` after the joint name")?;
    joints.push(Joint {
        name: name.to_owned(),
        parent,
        offset: DVec3::ZERO,
        channels: Vec::new(),
        end_site: None,
    });
    Ok(joints.len() - 1)
}

/// Reads `n name1 .. nameN` after `CHANNELS`.
fn parse_channels(words: &mut Words<'_>) -> Result<Vec<Channel>, BvhError> {
    let (line, word) = words.need("the channel count")?;
    let n: usize = word.parse().map_err(|_| BvhError::NotANumber {
        line,
        value: word.to_owned(),
        what: "channel count (a whole number)",
    })?;
    let mut channels = Vec::with_capacity(n.min(Channel::ALL.len()));
    for _ in 0..n {
        let (line, name) = words.need("a channel name")?;
        let channel = Channel::from_name(name).ok_or_else(|| BvhError::UnknownChannel {
            line,
            name: name.to_owned(),
        })?;
        channels.push(channel);
    }
    Ok(channels)
}

/// Reads `Frames: n` and `Frame Time: t` (the `MOTION` word already read).
fn parse_motion_header(words: &mut Words<'_>) -> Result<(f64, usize), BvhError> {
    let (line, count) = words.labelled(&["Frames:"], "`Frames:`")?;
    let declared: usize = count.parse().map_err(|_| BvhError::NotANumber {
        line,
        value: count.to_owned(),
        what: "frame count (a whole number)",
    })?;
    if declared == 0 {
        return Err(BvhError::ZeroFrames { line });
    }
    let (line, time) = words.labelled(&["Frame", "Time:"], "`Frame Time:`")?;
    let frame_time = parse_finite(line, time, "frame time in seconds")?;
    if frame_time <= 0.0 {
        return Err(BvhError::BadFrameTime {
            line,
            value: frame_time,
        });
    }
    if let Some(word) = words.rest_of_line().next() {
        return Err(unexpected(line, word, "the end of the `Frame Time:` line"));
    }
    Ok((frame_time, declared))
}

/// Reads the frame lines that follow `Frame Time:`; blank lines are skipped.
fn parse_frames(
    words: &mut Words<'_>,
    declared: usize,
    channel_count: usize,
) -> Result<Vec<Vec<f64>>, BvhError> {
    let mut frames: Vec<Vec<f64>> = Vec::new();
    while let Some((line, text)) = words.next_line() {
        if text.trim().is_empty() {
            continue;
        }
        if frames.len() == declared {
            return Err(BvhError::TooManyFrames { line, declared });
        }
        let found = text.split_whitespace().count();
        if found != channel_count {
            return Err(BvhError::WrongChannelCount {
                line,
                frame: frames.len(),
                found,
                expected: channel_count,
            });
        }
        let values = text
            .split_whitespace()
            .map(|w| parse_finite(line, w, "channel value (a finite number)"))
            .collect::<Result<Vec<f64>, _>>()?;
        frames.push(values);
    }
    if frames.len() < declared {
        return Err(BvhError::TooFewFrames {
            line: words.line,
            declared,
            found: frames.len(),
        });
    }
    Ok(frames)
}

fn parse_finite(line: usize, word: &str, what: &'static str) -> Result<f64, BvhError> {
    match word.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(BvhError::NotANumber {
            line,
            value: word.to_owned(),
            what,
        }),
    }
}

fn unexpected(line: usize, found: &str, expected: &'static str) -> BvhError {
    BvhError::Unexpected {
        line,
        found: found.to_owned(),
        expected,
    }
}

/// Whitespace-separated words of the text with their line numbers.
struct Words<'a> {
    lines: std::iter::Enumerate<std::str::Lines<'a>>,
    words: std::str::SplitWhitespace<'a>,
    /// Number of the line the last word came from (0 before the first line).
    line: usize,
}

impl<'a> Words<'a> {
    fn new(text: &'a str) -> Self {
        Self {
            lines: text.lines().enumerate(),
            words: "".split_whitespace(),
            line: 0,
        }
    }

    fn next_word(&mut self) -> Option<(usize, &'a str)> {
        loop {
            if let Some(word) = self.words.next() {
                return Some((self.line, word));
            }
            let (i, text) = self.lines.next()?;
            self.line = i + 1;
            self.words = text.split_whitespace();
        }
    }

    /// The next word, or a [`BvhError::Truncated`] saying what is `missing`.
    fn need(&mut self, missing: &str) -> Result<(usize, &'a str), BvhError> {
        self.next_word().ok_or_else(|| BvhError::Truncated {
            line: self.line,
            missing: missing.to_owned(),
        })
    }

    /// Reads the word `keyword` (case-insensitive).
    fn keyword(&mut self, keyword: &str, expected: &'static str) -> Result<(), BvhError> {
        let (line, word) = self.need(expected)?;
        if word.eq_ignore_ascii_case(keyword) {
            Ok(())
        } else {
            Err(unexpected(line, word, expected))
        }
    }

    fn number(&mut self, what: &'static str) -> Result<f64, BvhError> {
        let (line, word) = self.need(what)?;
        parse_finite(line, word, what)
    }

    /// Reads the label words (the last may be glued to the value, as in `Frames:12`) and
    /// returns the value word.
    fn labelled(
        &mut self,
        label: &[&str],
        expected: &'static str,
    ) -> Result<(usize, &'a str), BvhError> {
        for (i, part) in label.iter().enumerate() {
            let (line, word) = self.need(expected)?;
            let glued = word
                .get(..part.len())
                .filter(|head| head.eq_ignore_ascii_case(part))
                .map(|_| &word[part.len()..]);
            match glued {
                Some(rest) if i + 1 == label.len() && !rest.is_empty() => return Ok((line, rest)),
                Some("") => {}
                _ => return Err(unexpected(line, word, expected)),
            }
        }
        self.need("a value after the label")
    }

    /// The words left on the current line.
    fn rest_of_line(&mut self) -> std::str::SplitWhitespace<'a> {
        std::mem::replace(&mut self.words, "".split_whitespace())
    }

    /// Drops what is left of the current line and returns the next whole line.
    fn next_line(&mut self) -> Option<(usize, &'a str)> {
        self.words = "".split_whitespace();
        let (i, text) = self.lines.next()?;
        self.line = i + 1;
        Some((self.line, text))
    }
}

impl Bvh {
    /// Reads and parses a BVH file; errors name the file.
    pub fn load(path: &Path) -> Result<Bvh, BvhError> {
        let bytes = std::fs::read(path).map_err(|source| BvhError::Io {
            path: path.to_owned(),
            source,
        })?;
        parse(&String::from_utf8_lossy(&bytes)).map_err(|e| BvhError::InFile {
            path: path.to_owned(),
            source: Box::new(e),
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

    /// Global transforms of every joint at `frame`. A frame index past the end, or a frame
    /// row too short for a joint's channels, gives that joint its rest pose (channels 0).
    /// A joint whose parent does not come before it is treated as a root.
    pub fn global_transforms(&self, frame: usize) -> Vec<JointTransform> {
        let values = self.frames.get(frame).map_or(&[][..], Vec::as_slice);
        let mut out: Vec<JointTransform> = Vec::with_capacity(self.joints.len());
        let mut first_channel = 0;
        for (i, joint) in self.joints.iter().enumerate() {
            let end = first_channel + joint.channels.len();
            let channel_values = values.get(first_channel..end).unwrap_or(&[]);
            first_channel = end;
            let (translation, rotation) = joint.local_transform(channel_values);
            let parent = joint.parent.filter(|&p| p < i).and_then(|p| out.get(p));
            out.push(match parent {
                Some(p) => JointTransform {
                    position: p.position + p.rotation * translation,
                    rotation: p.rotation * rotation,
                },
                None => JointTransform {
                    position: translation,
                    rotation,
                },
            });
        }
        out
    }

    /// Global positions of every joint at `frame` (see [`Bvh::global_transforms`]).
    pub fn global_positions(&self, frame: usize) -> Vec<DVec3> {
        self.global_transforms(frame)
            .iter()
            .map(|t| t.position)
            .collect()
    }

    /// Global rotations of every joint at `frame` (see [`Bvh::global_transforms`]).
    pub fn global_rotations(&self, frame: usize) -> Vec<DMat3> {
        self.global_transforms(frame)
            .iter()
            .map(|t| t.rotation)
            .collect()
    }

    /// Writes the clip as BVH text that [`parse`] reads back. Joints are written depth first
    /// from each root (any order of `joints` works; joints not reachable from a root are
    /// left out), whitespace in names becomes `_`, and missing frame values are written as
    /// 0. `parse` rejects what has no frames, no channels or non-finite values.
    pub fn write(&self) -> String {
        self.to_string()
    }

    /// Joints in depth-first order from the roots, each with its depth.
    fn depth_first(&self) -> Vec<(usize, usize, bool)> {
        let n = self.joints.len();
        let mut children = vec![Vec::new(); n];
        let mut roots = Vec::new();
        for (i, joint) in self.joints.iter().enumerate() {
            match joint.parent {
                Some(p) if p < n && p != i => children[p].push(i),
                Some(_) => {}
                None => roots.push(i),
            }
        }
        // (joint, depth, opening?) steps: an opening step pushes its close, then its children.
        let mut steps: Vec<(usize, usize, bool)> =
            roots.iter().rev().map(|&r| (r, 0, true)).collect();
        let mut order = Vec::with_capacity(2 * n);
        while let Some((i, depth, opening)) = steps.pop() {
            order.push((i, depth, opening));
            if opening {
                steps.push((i, depth, false));
                steps.extend(children[i].iter().rev().map(|&c| (c, depth + 1, true)));
            }
        }
        order
    }
}

impl Joint {
    /// Translation and rotation relative to the parent for this joint's channel values.
    fn local_transform(&self, values: &[f64]) -> (DVec3, DMat3) {
        let mut translation = self.offset;
        let mut rotation = DMat3::IDENTITY;
        for (channel, &v) in self.channels.iter().zip(values) {
            match channel {
                Channel::Xposition => translation.x += v,
                Channel::Yposition => translation.y += v,
                Channel::Zposition => translation.z += v,
                Channel::Xrotation => rotation *= DMat3::from_rotation_x(v.to_radians()),
                Channel::Yrotation => rotation *= DMat3::from_rotation_y(v.to_radians()),
                Channel::Zrotation => rotation *= DMat3::from_rotation_z(v.to_radians()),
            }
        }
        (translation, rotation)
    }
}

impl fmt::Display for Bvh {
    /// The BVH text of [`Bvh::write`]; numbers use Rust's shortest exact representation, so
    /// parsing gives back the same values.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let steps = self.depth_first();
        let mut first_channel = Vec::with_capacity(self.joints.len());
        let mut next = 0;
        for joint in &self.joints {
            first_channel.push(next);
            next += joint.channels.len();
        }
        let v = |p: DVec3| format!("{} {} {}", p.x, p.y, p.z);
        writeln!(f, "HIERARCHY")?;
        for &(i, depth, opening) in &steps {
            let joint = &self.joints[i];
            let tabs = "\t".repeat(depth);
            if !opening {
                if let Some(end) = joint.end_site {
                    writeln!(
                        f,
                        "{tabs}\tEnd Site\n{tabs}\t{{\n{tabs}\t\tOFFSET {}\n{tabs}\t}}",
                        v(end)
                    )?;
                }
                writeln!(f, "{tabs}}}")?;
                continue;
            }
            let keyword = if depth == 0 { "ROOT" } else { "JOINT" };
            let mut name = joint.name.split_whitespace().collect::<Vec<_>>().join("_");
            if name.is_empty() {
                name = format!("joint{i}");
            }
            writeln!(
                f,
                "{tabs}{keyword} {name}\n{tabs}{{\n{tabs}\tOFFSET {}",
                v(joint.offset)
            )?;
            if !joint.channels.is_empty() {
                write!(f, "{tabs}\tCHANNELS {}", joint.channels.len())?;
                for c in &joint.channels {
                    write!(f, " {}", c.name())?;
                }
                writeln!(f)?;
            }
        }
        writeln!(
            f,
            "MOTION\nFrames: {}\nFrame Time: {}",
            self.frames.len(),
            self.frame_time_secs
        )?;
        for row in &self.frames {
            let mut separator = "";
            for &(i, _, _) in steps.iter().filter(|&&(_, _, opening)| opening) {
                let start = first_channel[i];
                for k in start..start + self.joints[i].channels.len() {
                    write!(f, "{separator}{}", row.get(k).copied().unwrap_or(0.0))?;
                    separator = " ";
                }
            }
            writeln!(f)?;
        }
        Ok(())
    }
}

/// Typical shoulder-to-elbow length of an adult (joint centres, about 0.18 of the height).
pub const TYPICAL_UPPER_ARM_M: f64 = 0.30;
/// Upper-arm lengths accepted as human: from a child of about 1 m to beyond the tallest
/// adults (0.19 * 2.3 m).
pub const PLAUSIBLE_UPPER_ARM_M: [f64; 2] = [0.18, 0.45];

/// Length units found in BVH files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LengthUnit {
    Metre,
    Centimetre,
    Millimetre,
    Inch,
    /// The CMU ASF unit, 1/0.45 inch (used by the CMU BVH conversions).
    CmuAsf,
}

impl LengthUnit {
    pub const ALL: [LengthUnit; 5] = [
        LengthUnit::Metre,
        LengthUnit::Centimetre,
        LengthUnit::Millimetre,
        LengthUnit::Inch,
        LengthUnit::CmuAsf,
    ];

    pub fn metres(self) -> f64 {
        match self {
            LengthUnit::Metre => 1.0,
            LengthUnit::Centimetre => 0.01,
            LengthUnit::Millimetre => 0.001,
            LengthUnit::Inch => 0.0254,
            LengthUnit::CmuAsf => 0.0254 / 0.45,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            LengthUnit::Metre => "metre",
            LengthUnit::Centimetre => "centimetre",
            LengthUnit::Millimetre => "millimetre",
            LengthUnit::Inch => "inch",
            LengthUnit::CmuAsf => "CMU ASF unit (1/0.45 inch)",
        }
    }

    /// The unit that makes an upper arm of `length` file units closest (in ratio) to
    /// [`TYPICAL_UPPER_ARM_M`], if that length is within [`PLAUSIBLE_UPPER_ARM_M`].
    pub fn from_upper_arm(length: f64) -> Option<Self> {
        let misfit = |u: &LengthUnit| (length * u.metres() / TYPICAL_UPPER_ARM_M).ln().abs();
        let best = Self::ALL
            .into_iter()
            .filter(|u| misfit(u).is_finite())
            .min_by(|a, b| misfit(a).total_cmp(&misfit(b)))?;
        let metres = length * best.metres();
        (PLAUSIBLE_UPPER_ARM_M[0]..=PLAUSIBLE_UPPER_ARM_M[1])
            .contains(&metres)
            .then_some(best)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// `../shared/data` seen from the crate root (in a scratch crate: `/work/shared/data`);
    /// `None`, after printing why, when it is absent.
    pub(crate) fn shared_data_dir() -> Option<PathBuf> {
        let beside_crate = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data"));
        let dir = [beside_crate, PathBuf::from("/work/shared/data")]
            .into_iter()
            .find(|d| d.is_dir());
        if dir.is_none() {
            println!("SKIPPED: ../shared/data absent");
        }
        dir
    }

    /// The three CMU clips of subject 131 as (file stem, clip), sorted by name.
    pub(crate) fn cmu_clips() -> Option<Vec<(String, Bvh)>> {
        let dir = shared_data_dir()?.join("mocap/cmu_131");
        let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .filter_map(|entry| Some(entry.ok()?.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "bvh"))
            .collect();
        paths.sort();
        assert_eq!(
            paths.len(),
            3,
            "expected 131_01..03.bvh in {}",
            dir.display()
        );
        let load = |p: &PathBuf| {
            let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned());
            (
                stem.unwrap_or_default(),
                Bvh::load(p).unwrap_or_else(|e| panic!("{e}")),
            )
        };
        Some(paths.iter().map(load).collect())
    }

    /// Two joints, two frames; line 17 is the second frame.
    const SMALL: &str = "HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Chest
\t{
\t\tOFFSET 0 0 10
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 0 5
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.5
1 2 3 0 0 0 0 0 0
1 2 3 90 90 0 0 0 0
";

    #[test]
    fn small_file_parses_with_intrinsic_rotations() {
        let bvh = parse(SMALL).unwrap();
        assert_eq!(bvh.joints.len(), 2);
        assert_eq!(bvh.joints[1].parent, Some(0));
        assert_eq!(bvh.joints[1].end_site, Some(DVec3::new(0.0, 0.0, 5.0)));
        assert_eq!(bvh.channel_count(), 9);
        assert_relative_eq!(bvh.duration_secs(), 1.0);
        let rest = bvh.global_positions(0);
        assert_relative_eq!(rest[1], DVec3::new(1.0, 2.0, 13.0), epsilon = 1e-12);
        // Intrinsic Z then X: after turning 90 about Z, the new X axis is the old Y, and
        // turning 90 about the old Y takes the chest's +Z offset to +X. (Extrinsic order
        // would take it to -Y instead.)
        let turned = bvh.global_transforms(1);
        assert_relative_eq!(
            turned[1].position,
            DVec3::new(11.0, 2.0, 3.0),
            epsilon = 1e-12
        );
        assert_relative_eq!(turned[1].rotation * DVec3::Z, DVec3::X, epsilon = 1e-12);
        // Past the end: the rest pose rather than a panic.
        assert_eq!(bvh.global_positions(7)[1], DVec3::new(0.0, 0.0, 10.0));
    }

    #[test]
    fn malformed_files_give_the_right_error() {
        let before_motion = &SMALL[..SMALL.find("MOTION").unwrap()];
        assert!(matches!(
            parse(before_motion),
            Err(BvhError::Truncated { .. })
        ));
        let unclosed = SMALL.replacen("\t}\n}\n", "\t}\n", 1);
        let unclosed = &unclosed[..unclosed.find("MOTION").unwrap()];
        assert!(matches!(parse(unclosed), Err(BvhError::Truncated { .. })));
        let one_frame = &SMALL[..SMALL.find("1 2 3 90").unwrap()];
        assert!(matches!(
            parse(one_frame),
            Err(BvhError::TooFewFrames {
                declared: 2,
                found: 1,
                ..
            })
        ));
        let short_line = SMALL.replace("1 2 3 90 90 0 0 0 0", "1 2 3 90 90 0 0 0");
        assert!(matches!(
            parse(&short_line),
            Err(BvhError::WrongChannelCount {
                line: 20,
                frame: 1,
                found: 8,
                expected: 9
            })
        ));
        let text_value = SMALL.replace("1 2 3 90", "1 2 x 90");
        assert!(matches!(
            parse(&text_value),
            Err(BvhError::NotANumber { line: 20, .. })
        ));
        let nan = SMALL.replace("1 2 3 90", "1 2 NaN 90");
        assert!(matches!(parse(&nan), Err(BvhError::NotANumber { .. })));
        let bad_channel = SMALL.replace(
            "Xrotation Yrotation\n\tJOINT",
            "Xrotation Wrotation\n\tJOINT",
        );
        assert!(matches!(
            parse(&bad_channel),
            Err(BvhError::UnknownChannel { line: 5, .. })
        ));
        let zero = SMALL.replace("Frames: 2", "Frames: 0");
        assert!(matches!(
            parse(&zero),
            Err(BvhError::ZeroFrames { line: 17 })
        ));
        let negative = SMALL.replace("Frame Time: 0.5", "Frame Time: -0.5");
        assert!(matches!(
            parse(&negative),
            Err(BvhError::BadFrameTime { line: 18, .. })
        ));
        let extra = format!("{SMALL}1 2 3 0 0 0 0 0 0\n");
        assert!(matches!(
            parse(&extra),
            Err(BvhError::TooManyFrames { line: 21, .. })
        ));
        let no_hierarchy = SMALL.replace("HIERARCHY", "HIERARCHX");
        assert!(matches!(
            parse(&no_hierarchy),
            Err(BvhError::Unexpected { line: 1, .. })
        ));
    }

    #[test]
    fn no_input_makes_the_parser_panic() {
        // Every prefix, then many random corruptions of a valid file.
        for end in (0..=SMALL.len()).filter(|&i| SMALL.is_char_boundary(i)) {
            let _ = parse(&SMALL[..end]);
        }
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let pieces = [
            "{",
            "}",
            " ",
            "\n",
            "-",
            "1e999",
            "nan",
            "JOINT",
            "End",
            "é",
            "99999999999999999999",
        ];
        for _ in 0..2000 {
            let mut text = SMALL.to_owned();
            for _ in 0..rng.random_range(1..4) {
                let at = rng.random_range(0..text.len());
                if text.is_char_boundary(at) && text.is_char_boundary(at + 1) {
                    text.replace_range(at..at + 1, pieces[rng.random_range(0..pieces.len())]);
                }
            }
            if let Ok(bvh) = parse(&text) {
                let _ = bvh.global_positions(0);
                let _ = parse(&bvh.write());
            }
        }
    }

    #[test]
    fn load_errors_name_the_file() {
        let missing = Path::new("/nonexistent/voxarm/clip.bvh");
        let err = Bvh::load(missing).unwrap_err();
        assert!(matches!(err, BvhError::Io { .. }));
        assert!(err.to_string().contains("/nonexistent/voxarm/clip.bvh"));
        let path = std::env::temp_dir().join(format!("voxarm_bvh_test_{}.bvh", std::process::id()));
        std::fs::write(&path, SMALL.replace("Frames: 2", "Frames: 3")).unwrap();
        let err = Bvh::load(&path).unwrap_err();
        std::fs::remove_file(&path).ok();
        let message = err.to_string();
        assert!(message.contains(&*path.to_string_lossy()) && message.contains("truncated"));
    }

    fn assert_same_clip(a: &Bvh, b: &Bvh) {
        assert_eq!(a.joints.len(), b.joints.len());
        for (ja, jb) in a.joints.iter().zip(&b.joints) {
            assert_eq!(
                (&ja.name, ja.parent, &ja.channels),
                (&jb.name, jb.parent, &jb.channels)
            );
            assert_relative_eq!(ja.offset, jb.offset, epsilon = 1e-6);
            assert_eq!(ja.end_site.is_some(), jb.end_site.is_some());
        }
        assert_relative_eq!(a.frame_time_secs, b.frame_time_secs, max_relative = 1e-6);
        assert_eq!(a.frames.len(), b.frames.len());
        for (fa, fb) in a.frames.iter().zip(&b.frames) {
            assert_eq!(fa.len(), fb.len());
            for (va, vb) in fa.iter().zip(fb) {
                assert_relative_eq!(va, vb, epsilon = 1e-6);
            }
        }
    }

    #[test]
    fn write_then_parse_gives_the_clip_back() {
        let small = parse(SMALL).unwrap();
        assert_same_clip(&small, &parse(&small.write()).unwrap());
        let Some(clips) = cmu_clips() else { return };
        for (_, bvh) in &clips {
            assert_same_clip(bvh, &parse(&bvh.write()).unwrap());
        }
    }

    #[test]
    fn cmu_clips_parse_with_rigid_bones() {
        let Some(clips) = cmu_clips() else { return };
        for (name, bvh) in &clips {
            assert_eq!(bvh.joints.len(), 31, "{name}");
            assert_eq!(bvh.channel_count(), 96, "{name}");
            assert!(
                bvh.frames.len() > 900,
                "{name}: {} frames",
                bvh.frames.len()
            );
            // `.0083333` is 1/120 s written with 5 significant digits.
            assert_relative_eq!(bvh.frame_time_secs, 1.0 / 120.0, max_relative = 1e-4);
            // Rigid bones: rotations keep lengths, so only rounding (~1e-14) may change them.
            let rest = bvh.global_positions(0);
            for frame in 0..bvh.frames.len() {
                let now = bvh.global_positions(frame);
                for (i, joint) in bvh.joints.iter().enumerate() {
                    let Some(p) = joint.parent else { continue };
                    let length = (now[i] - now[p]).length();
                    let rest_length = (rest[i] - rest[p]).length();
                    assert_relative_eq!(length, rest_length, max_relative = 1e-6, epsilon = 1e-9);
                }
            }
        }
    }

    #[test]
    fn cmu_length_unit_is_found_from_the_upper_arm() {
        let Some(clips) = cmu_clips() else { return };
        for (name, bvh) in &clips {
            let positions = bvh.global_positions(0);
            for (shoulder, elbow) in [
                ("LeftShoulder", "LeftElbow"),
                ("RightShoulder", "RightElbow"),
            ] {
                let (Some(s), Some(e)) = (bvh.joint_index(shoulder), bvh.joint_index(elbow)) else {
                    panic!("{name}: no {shoulder} -> {elbow}");
                };
                let length = (positions[e] - positions[s]).length();
                let unit = LengthUnit::from_upper_arm(length);
                println!(
                    "{name}: {shoulder} -> {elbow} = {length:.5} units = {:.4} m",
                    length * LengthUnit::CmuAsf.metres()
                );
                assert_eq!(unit, Some(LengthUnit::CmuAsf), "{name}: {length}");
                for other in [LengthUnit::Metre, LengthUnit::Centimetre, LengthUnit::Inch] {
                    let metres = length * other.metres();
                    assert!(
                        !(PLAUSIBLE_UPPER_ARM_M[0]..=PLAUSIBLE_UPPER_ARM_M[1]).contains(&metres)
                    );
                }
            }
        }
    }

    #[test]
    fn length_units_are_told_apart() {
        for unit in LengthUnit::ALL {
            assert_eq!(LengthUnit::from_upper_arm(0.31 / unit.metres()), Some(unit));
        }
        assert_eq!(LengthUnit::from_upper_arm(0.0), None);
        assert_eq!(LengthUnit::from_upper_arm(f64::NAN), None);
    }
}
