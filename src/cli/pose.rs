//! `voxarm pose PROJECT ...`: the initial pose (first frame, fitted by hand) and the arm
//! model, set by script.
//!
//! - `--from FILE.json`: an initial pose as the project stores it (`{"frame", "placement":
//!   {"position_cm", "yaw_deg"}, "params_deg": [8]}`; what `voxarm pose PROJECT --json`
//!   prints under "initial_pose").
//! - `--set NAME=DEG` (repeatable): one motion parameter, by its name in `engine::pose`
//!   (`left_elbow_flexion=45`).
//! - `--position X,Y,Z` (cm) and `--yaw DEG`: the torso placement.
//! - `--auto`: the whole pose found from frame K's hull alone (`engine::fit::auto`);
//!   `--facing DEG` is the yaw the person faces (the front/back tie-break, default the rest
//!   pose's, +X).
//! - `--joints FILE.json`: the pose from 3D joints (`{"joints_cm": [[S, E, W] left, [S, E,
//!   W] right]}`, world cm) by inverse kinematics within the limits; prints the residuals.
//! - `--marks FILE.json`: the same from the joints marked in the images (`{"frame": K,
//!   "joints": {"left": {"shoulder": {"CAMERA": [u, v], ...}, "elbow": {...}, "wrist":
//!   {...}}, "right": {...}}}`, pixels in two or more cameras each): each joint triangulated
//!   with the project's calibration, its marks' disagreement printed in pixels; the marks are
//!   kept in the project (`pose_marks`) for the workbench's Pose panel.
//! - `--frame K`: the frame to check (and, with an edit, the frame the pose belongs to).
//! - `--model FILE.json`: the arm model (sizes and joint limits, see `assets/models/arm.json`).
//!
//! Edits start from the project's pose (or the rest pose when it has none), are checked
//! against the model's joint limits, and are saved atomically. Without edits it only prints.
//! When the project is calibrated it also carves the pose's frame (or `--frame K`) and prints
//! what the fit sees: the ratios, the score, each arm's confidence and the joints.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;
use serde_json::json;

use super::Outcome;
use crate::engine::carve::Hull;
use crate::engine::fsutil;
use crate::engine::marks::{PoseMarks, Triangulated};
use crate::engine::model::ArmModel;
use crate::engine::pipeline::FramePipeline;
use crate::engine::pose::{BodyPose, PARAM_COUNT, PARAM_NAMES};
use crate::engine::project::{InitialPose, Project};
use crate::engine::track::frame::{self, JointsFile, PoseCheck};

#[derive(Debug, clap::Args)]
#[command(about = "Show or set the initial pose and the arm model of a project")]
pub struct Args {
    pub project: PathBuf,
    /// Start from this pose file (JSON, the project's "initial_pose" layout).
    #[arg(long)]
    pub from: Option<PathBuf>,
    /// A motion parameter in degrees: NAME=DEG (repeat).
    #[arg(long = "set", value_parser = parse_set)]
    pub sets: Vec<(usize, f64)>,
    /// Torso position X,Y,Z in cm.
    #[arg(long, value_parser = parse_position, allow_hyphen_values = true)]
    pub position: Option<[f64; 3]>,
    /// Torso yaw about Z in degrees.
    #[arg(long, allow_hyphen_values = true)]
    pub yaw: Option<f64>,
    /// The frame to check; with an edit, the frame the pose belongs to (tracking starts
    /// there).
    #[arg(long)]
    pub frame: Option<usize>,
    /// Find the whole pose from the frame's hull alone (no prior pose).
    #[arg(long, conflicts_with_all = ["from", "joints"])]
    pub auto: bool,
    /// With --auto: the yaw the person faces (deg), the front/back tie-break.
    #[arg(long, allow_hyphen_values = true, requires = "auto")]
    pub facing: Option<f64>,
    /// Set the pose from 3D joints: {"joints_cm": [[S, E, W] left, [S, E, W] right]} (cm).
    #[arg(long, conflicts_with = "from")]
    pub joints: Option<PathBuf>,
    /// Set the pose from joints marked in the images: {"frame": K, "joints": {"left":
    /// {"shoulder": {"CAMERA": [u, v], ...}, "elbow": {...}, "wrist": {...}}, "right": {...}}}.
    #[arg(long, conflicts_with_all = ["from", "joints", "auto"])]
    pub marks: Option<PathBuf>,
    /// Replace the arm model with this file.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_set(s: &str) -> Result<(usize, f64), String> {
    let Some((name, value)) = s.split_once('=') else {
        return Err(format!("'{s}' is not NAME=DEG"));
    };
    let Some(i) = PARAM_NAMES.iter().position(|n| *n == name.trim()) else {
        return Err(format!(
            "unknown parameter '{name}'; the parameters are {}",
            PARAM_NAMES.join(", ")
        ));
    };
    match value.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok((i, v)),
        _ => Err(format!("'{value}' is not a number of degrees")),
    }
}

fn parse_position(s: &str) -> Result<[f64; 3], String> {
    let values: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(|| format!("'{s}' is not X,Y,Z in cm"))?;
    <[f64; 3]>::try_from(values).map_err(|_| format!("'{s}' needs 3 numbers, X,Y,Z in cm"))
}

/// Reads a `--marks` file and triangulates every joint with the project's cameras.
fn triangulate_marks(
    file: &std::path::Path,
    project: &Project,
) -> anyhow::Result<(PoseMarks, Triangulated)> {
    let text = fsutil::read_to_string(file)?;
    let marks: PoseMarks = serde_json::from_str(&text).with_context(|| {
        format!(
            "{} is not a marks file: it needs \"joints\": {{\"left\": {{\"shoulder\": {{\"CAMERA\": [u, v], ...}}, \"elbow\": {{...}}, \"wrist\": {{...}}}}, \"right\": {{...}}}} (pixels), and may give \"frame\"",
            file.display()
        )
    })?;
    let cameras = project
        .solved_cameras()
        .context("--marks triangulates with the calibration: calibrate the project first (`voxarm calibrate`)")?;
    let triangulated = marks
        .triangulate(&cameras)
        .with_context(|| format!("{}", file.display()))?;
    Ok((marks, triangulated))
}

/// The pose after the arguments' edits, not yet checked, and the joints' residuals (cm) when
/// it came from `--joints` or `--marks` (`marks`: the triangulated marks). `frame`: the frame
/// asked for (`--frame`, else the marks').
fn edited_pose(
    args: &Args,
    project: &Project,
    marks: Option<&(PoseMarks, Triangulated)>,
    frame: Option<usize>,
) -> anyhow::Result<(InitialPose, Option<[[f64; 3]; 2]>)> {
    let mut pose = match &args.from {
        Some(file) => {
            let text = fsutil::read_to_string(file)?;
            serde_json::from_str::<InitialPose>(&text).with_context(|| {
                format!(
                    "{} is not a pose file: it needs \"placement\" {{\"position_cm\", \"yaw_deg\"}} and \"params_deg\" ({PARAM_COUNT} numbers)",
                    file.display()
                )
            })?
        }
        None => project
            .initial_pose
            .unwrap_or_else(|| project.rest_pose(frame.unwrap_or(0))),
    };
    let mut residual = None;
    let mut joints_cm = marks.map(|(_, t)| t.joints_cm);
    if let Some(file) = &args.joints {
        let text = fsutil::read_to_string(file)?;
        let joints: JointsFile = serde_json::from_str(&text).with_context(|| {
            format!(
                "{} is not a joints file: it needs \"joints_cm\": [[shoulder, elbow, wrist] of the left arm, [...] of the right], each [x, y, z] in cm",
                file.display()
            )
        })?;
        if !joints
            .joints_cm
            .iter()
            .flatten()
            .flatten()
            .all(|v| v.is_finite())
        {
            anyhow::bail!(
                "{} has a joint coordinate that is not finite",
                file.display()
            );
        }
        joints_cm = Some(joints.joints_cm);
    }
    if let Some(joints_cm) = joints_cm {
        let previous = BodyPose {
            placement: pose.placement,
            params_deg: pose.params_deg,
        };
        let fit = frame::pose_from_joints(&project.model, &joints_cm, &previous);
        pose.placement = fit.pose.placement;
        pose.params_deg = fit.pose.params_deg;
        residual = Some(fit.residual_cm);
    }
    for &(i, v) in &args.sets {
        pose.params_deg[i] = v;
    }
    if let Some(p) = args.position {
        pose.placement.position_cm = p;
    }
    if let Some(yaw) = args.yaw {
        pose.placement.yaw_deg = yaw;
    }
    if let Some(frame) = frame {
        pose.frame = frame;
    }
    Ok((pose, residual))
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    let mut project = Project::load(&args.project)?;
    if let Some(file) = &args.model {
        let model = ArmModel::load(file)?;
        project.model = model;
    }
    let marks = match &args.marks {
        Some(file) => Some(triangulate_marks(file, &project)?),
        None => None,
    };
    let marked_frame = marks.as_ref().and_then(|(m, _)| m.frame);
    if let (Some(given), Some(marked)) = (args.frame, marked_frame)
        && given != marked
    {
        anyhow::bail!(
            "the marks are of frame {marked} but --frame gives {given}; leave --frame out or mark that frame"
        );
    }
    let edits = args.from.is_some()
        || args.joints.is_some()
        || marks.is_some()
        || !args.sets.is_empty()
        || args.position.is_some()
        || args.yaw.is_some();
    let asked_frame = args.frame.or(marked_frame);
    let check_frame = asked_frame
        .or(project.initial_pose.map(|p| p.frame))
        .unwrap_or(0);
    if project.frame_count > 0 && check_frame >= project.frame_count {
        anyhow::bail!(
            "frame {check_frame} is past the end of the sequence ({} frames); give --frame below that",
            project.frame_count
        );
    }
    // The frame --auto carved, kept for the check below.
    let mut carved: Option<(usize, Hull)> = None;
    let mut hypotheses = None;
    if args.auto {
        let p = FramePipeline::new(project.clone(), &args.project)
            .context("--auto carves the frame: calibrate the project first (`voxarm calibrate`)")?;
        let hull = frame::frame_hull(&p, check_frame)?;
        let (auto, _) = frame::auto_on_hull(&project, &hull, check_frame, args.facing)?;
        let mut pose = InitialPose {
            frame: check_frame,
            placement: auto.result.placement,
            params_deg: auto.result.params_deg,
        };
        for &(i, v) in &args.sets {
            pose.params_deg[i] = v;
        }
        project.model.check_pose(&pose.params_deg)?;
        project.initial_pose = Some(pose);
        hypotheses = Some(auto.hypotheses);
        carved = Some((check_frame, hull));
    }
    let mut residual = None;
    if edits && !args.auto {
        let (pose, r) = edited_pose(args, &project, marks.as_ref(), asked_frame)?;
        residual = r;
        if !pose
            .params_deg
            .iter()
            .chain(&pose.placement.position_cm)
            .all(|v| v.is_finite())
            || !pose.placement.yaw_deg.is_finite()
        {
            anyhow::bail!("the pose has a number that is not finite; give plain numbers");
        }
        project
            .model
            .check_pose(&pose.params_deg)
            .context("the pose is outside the model's joint limits")?;
        if project.frame_count > 0 && pose.frame >= project.frame_count {
            anyhow::bail!(
                "frame {} is past the end of the sequence ({} frames); give --frame below that",
                pose.frame,
                project.frame_count
            );
        }
        if let Some((m, _)) = &marks {
            // Kept in the project: the workbench's Pose panel shows them to correct.
            project.pose_marks = Some(PoseMarks {
                frame: Some(pose.frame),
                ..m.clone()
            });
        }
        project.initial_pose = Some(pose);
    } else if args.model.is_some()
        && let Some(pose) = &project.initial_pose
    {
        project
            .model
            .check_pose(&pose.params_deg)
            .context("the project's initial pose is outside the new model's joint limits; set a pose inside them too (--set)")?;
    }
    let changed = edits || args.auto || args.model.is_some();
    if changed {
        project
            .save(&args.project)
            .with_context(|| format!("saving {}", args.project.display()))?;
    }
    // What the fit sees of the (new) pose on the frame, when the frame can be carved.
    let checked: Option<Result<PoseCheck, String>> = project.initial_pose.map(|pose| {
        let frame_index = if edits || args.auto {
            pose.frame
        } else {
            check_frame
        };
        let hull = match carved.take() {
            Some((f, hull)) if f == frame_index => hull,
            _ => {
                let pipeline = FramePipeline::new(project.clone(), &args.project)
                    .map_err(|e| e.to_string())?;
                frame::frame_hull(&pipeline, frame_index).map_err(|e| e.to_string())?
            }
        };
        let scorer = frame::scorer_for(&project, &hull);
        let body = BodyPose {
            placement: pose.placement,
            params_deg: pose.params_deg,
        };
        Ok(frame::check(&project, &scorer, frame_index, &body))
    });
    let mut text = String::new();
    match &project.initial_pose {
        Some(pose) => {
            let [x, y, z] = pose.placement.position_cm;
            let _ = writeln!(
                text,
                "frame {}: torso at ({x:.1}, {y:.1}, {z:.1}) cm, yaw {:.1} deg",
                pose.frame, pose.placement.yaw_deg
            );
            for (name, v) in PARAM_NAMES.iter().zip(pose.params_deg) {
                let _ = writeln!(text, "  {name} = {v:.2} deg");
            }
        }
        None => text.push_str(
            "no initial pose yet: set one with --set/--from or in the workbench's Pose panel\n",
        ),
    }
    if let Some((_, m)) = &marks {
        for (side, r) in ["left", "right"].iter().zip(&m.marks_px) {
            let _ = writeln!(
                text,
                "  {side} marks off their triangulation by up to: shoulder {:.1}, elbow {:.1}, wrist {:.1} px",
                r[0], r[1], r[2]
            );
        }
    }
    if let Some(r) = &residual {
        for (side, r) in ["left", "right"].iter().zip(r) {
            let _ = writeln!(
                text,
                "  {side} joints off by: shoulder {:.1}, elbow {:.1}, wrist {:.1} cm",
                r[0], r[1], r[2]
            );
        }
    }
    match &checked {
        Some(Ok(c)) => {
            let _ = writeln!(
                text,
                "on frame {}: score {:.3}, ratios {:.2} {:.2} {:.2} {:.2}{}, confidence left {:.2}, right {:.2}",
                c.frame,
                c.score,
                c.ratios[0],
                c.ratios[1],
                c.ratios[2],
                c.ratios[3],
                if c.low_match { " (low match)" } else { "" },
                c.confidence[0],
                c.confidence[1],
            );
            for (side, j) in ["left", "right"].iter().zip(&c.joints_cm) {
                let p = |v: [f64; 3]| format!("({:.1}, {:.1}, {:.1})", v[0], v[1], v[2]);
                let _ = writeln!(
                    text,
                    "  {side}: shoulder {}, elbow {}, wrist {} cm",
                    p(j[0]),
                    p(j[1]),
                    p(j[2])
                );
            }
        }
        Some(Err(why)) => {
            let _ = writeln!(text, "not checked against the frame: {why}");
        }
        None => {}
    }
    if changed {
        let _ = writeln!(text, "saved {}", args.project.display());
    }
    let (check_json, check_error) = match checked {
        Some(Ok(c)) => (Some(c), None),
        Some(Err(e)) => (None, Some(e)),
        None => (None, None),
    };
    let mut out = json!({
        "project": args.project.display().to_string(),
        "initial_pose": project.initial_pose,
        "saved": changed,
    });
    if let Some(c) = check_json {
        for (k, v) in [
            ("frame", json!(c.frame)),
            ("placement", json!(c.placement)),
            ("params_deg", json!(c.params_deg)),
            ("ratios", json!(c.ratios)),
            ("score", json!(c.score)),
            ("low_match", json!(c.low_match)),
            ("confidence", json!(c.confidence)),
            ("joints_cm", json!(c.joints_cm)),
        ] {
            out[k] = v;
        }
    }
    if let Some(e) = check_error {
        out["check_error"] = json!(e);
    }
    if let Some((_, m)) = &marks {
        out["marked_joints_cm"] = json!(m.joints_cm);
        out["marks_px"] = json!(m.marks_px);
    }
    if let Some(r) = residual {
        out["residual_cm"] = json!(r);
    }
    if let Some(h) = hypotheses {
        out["hypotheses"] = json!(h);
    }
    Ok(Outcome {
        json: out,
        text,
        exit_code: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameter_settings_and_positions_parse() {
        assert_eq!(parse_set("left_elbow_flexion=45").unwrap(), (3, 45.0));
        assert!(
            parse_set("left_knee=4")
                .unwrap_err()
                .contains("right_elbow_flexion")
        );
        assert!(parse_set("left_elbow_flexion=inf").is_err());
        assert_eq!(parse_position("1,-2,3.5").unwrap(), [1.0, -2.0, 3.5]);
        assert!(parse_position("1,2").is_err());
    }
}
