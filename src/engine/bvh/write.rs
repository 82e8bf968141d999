//! Writing a [`Bvh`] back as BVH text (depth first from each root, tab-indented).

use std::fmt;

use glam::DVec3;

use super::Bvh;

impl Bvh {
    /// Writes the clip as BVH text that [`parse`](fn@super::parse) reads back. Joints are
    /// written depth first from each root (any order of `joints` works; joints not reachable
    /// from a root are left out), whitespace in names becomes `_`, and missing frame values
    /// are written as 0. `parse` rejects what has no frames, no channels or non-finite values.
    pub fn write(&self) -> String {
        self.to_string()
    }

    /// The steps `(joint, depth, opening)` of a depth-first walk from the roots: each joint
    /// is opened, then its children are walked, then it is closed.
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

/// Deepest indentation written: deeper joints are indented no further, so the text of a
/// deep hierarchy stays proportional to its size.
const MAX_INDENT: usize = 32;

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
            let tabs = "\t".repeat(depth.min(MAX_INDENT));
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
