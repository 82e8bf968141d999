//! The BVH parser: a word reader that tracks line numbers, and one function per section.
//! Nothing here panics or recurses: malformed text gives a [`BvhError`] with its line.

use glam::DVec3;

use super::{Bvh, BvhError, Channel, Joint};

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
        let Some((line, word)) = words.next_word() else {
            return Err(BvhError::Truncated {
                line: words.line,
                missing: format!("the closing `}}` of `{}`", joints[index].name),
            });
        };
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
