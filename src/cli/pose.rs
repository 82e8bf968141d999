//! `voxarm pose PROJECT ...`: the initial pose (first frame, fitted by hand) and the arm
//! model, set by script.
//!
//! - `--from FILE.json`: an initial pose as the project stores it (`{"frame", "placement":
//!   {"position_cm", "yaw_deg"}, "params_deg": [8]}`; what `voxarm pose PROJECT --json`
//!   prints under "initial_pose").
//! - `--set NAME=DEG` (repeatable): one motion parameter, by its name in `engine::pose`
//!   (`left_elbow_flexion=45`).
//! - `--position X,Y,Z` (cm) and `--yaw DEG`: the torso placement; `--frame K`: the frame
//!   the pose belongs to.
//! - `--model FILE.json`: the arm model (sizes and joint limits, see `assets/models/arm.json`).
//!
//! Edits start from the project's pose (or the rest pose when it has none), are checked
//! against the model's joint limits, and are saved atomically. Without edits it only prints.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;
use serde_json::json;

use super::Outcome;
use crate::engine::fsutil;
use crate::engine::model::ArmModel;
use crate::engine::pose::{PARAM_COUNT, PARAM_NAMES};
use crate::engine::project::{InitialPose, Project};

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
    /// The frame the pose belongs to (tracking starts there).
    #[arg(long)]
    pub frame: Option<usize>,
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

/// The pose after the arguments' edits, not yet checked.
fn edited_pose(args: &Args, project: &Project) -> anyhow::Result<InitialPose> {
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
            .unwrap_or_else(|| project.rest_pose(args.frame.unwrap_or(0))),
    };
    for &(i, v) in &args.sets {
        pose.params_deg[i] = v;
    }
    if let Some(p) = args.position {
        pose.placement.position_cm = p;
    }
    if let Some(yaw) = args.yaw {
        pose.placement.yaw_deg = yaw;
    }
    if let Some(frame) = args.frame {
        pose.frame = frame;
    }
    Ok(pose)
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    let mut project = Project::load(&args.project)?;
    if let Some(file) = &args.model {
        let model = ArmModel::load(file)?;
        project.model = model;
    }
    let edits = args.from.is_some()
        || !args.sets.is_empty()
        || args.position.is_some()
        || args.yaw.is_some()
        || args.frame.is_some();
    if edits {
        let pose = edited_pose(args, &project)?;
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
        project.initial_pose = Some(pose);
    } else if args.model.is_some()
        && let Some(pose) = &project.initial_pose
    {
        project
            .model
            .check_pose(&pose.params_deg)
            .context("the project's initial pose is outside the new model's joint limits; set a pose inside them too (--set)")?;
    }
    let changed = edits || args.model.is_some();
    if changed {
        project
            .save(&args.project)
            .with_context(|| format!("saving {}", args.project.display()))?;
    }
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
    if changed {
        let _ = writeln!(text, "saved {}", args.project.display());
    }
    Ok(Outcome {
        json: json!({
            "project": args.project.display().to_string(),
            "initial_pose": project.initial_pose,
            "saved": changed,
        }),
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
