//! `voxarm intrinsics PROJECT [--camera NAME]`: each camera's lens from its chessboard
//! pictures, stored in the project (atomically) for `voxarm calibrate` to place the camera
//! by PnP.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde_json::json;

use super::Outcome;
use crate::engine::lens::{self, CameraLens};
use crate::engine::project::Project;
use crate::engine::studio::truth::Truth;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The project file (project.json).
    pub project: PathBuf,
    /// Only this camera (default: every camera with board pictures).
    #[arg(long)]
    pub camera: Option<String>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    let mut project = Project::load(&args.project)?;
    let indices: Vec<usize> = match &args.camera {
        Some(name) => vec![
            project
                .cameras
                .iter()
                .position(|c| &c.name == name)
                .with_context(|| {
                    let names: Vec<&str> =
                        project.cameras.iter().map(|c| c.name.as_str()).collect();
                    format!(
                        "no camera '{name}' in the project; its cameras are {}",
                        names.join(", ")
                    )
                })?,
        ],
        None => (0..project.cameras.len()).collect(),
    };
    let truth = Truth::load(&Project::resolve(&args.project, Path::new("truth.json"))).ok();
    let solves: Vec<CameraLens> = indices
        .iter()
        .map(|&i| lens::solve_camera_lens(&project, &args.project, i))
        .collect();
    let mut text = String::new();
    let mut cameras_json = Vec::new();
    let mut failures = 0;
    for (&index, solve) in indices.iter().zip(&solves) {
        let skipped: Vec<_> = solve
            .skipped
            .iter()
            .map(|s| json!({"image": s.image, "reason": s.reason}))
            .collect();
        for s in &solve.skipped {
            let _ = writeln!(text, "{}: skipped {}: {}", solve.camera, s.image, s.reason);
        }
        match &solve.result {
            Ok(report) => {
                let k = report.intrinsics;
                // A studio project: how far the focal length and centre are from the truth.
                let truth_k = truth
                    .as_ref()
                    .and_then(|t| t.camera(&solve.camera))
                    .and_then(|t| t.camera().ok())
                    .map(|c| c.decomposition().k);
                let focal_err =
                    truth_k.map(|t| (k.fx - t[(0, 0)]).abs().max((k.fy - t[(1, 1)]).abs()));
                let _ = writeln!(
                    text,
                    "{}: {} of {} board pictures, RMS {:.3} px; fx {:.2} fy {:.2} px, centre ({:.2}, {:.2}) px, k1 {:.4} k2 {:.4}{}",
                    solve.camera,
                    k.images,
                    solve.images,
                    k.rms_px,
                    k.fx,
                    k.fy,
                    k.cx,
                    k.cy,
                    k.k1,
                    k.k2,
                    focal_err.map_or_else(String::new, |e| format!(
                        " (focal length {e:.2} px from the truth)"
                    )),
                );
                project.cameras[index].intrinsics = Some(k);
                let views: Vec<_> = report
                    .views
                    .iter()
                    .map(|v| {
                        json!({"image": v.name, "corners": v.corners, "rms_px": v.rms_px,
                            "max_px": v.max_px, "distance_cm": v.distance_cm, "tilt_deg": v.tilt_deg,
                            "corner_residuals_px": v.corner_residuals_px})
                    })
                    .collect();
                cameras_json.push(json!({
                    "name": solve.camera, "images": k.images, "listed": solve.images,
                    "rms_px": k.rms_px, "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy,
                    "k1": k.k1, "k2": k.k2, "focal_err_px": focal_err,
                    "views": views, "skipped": skipped,
                }));
            }
            Err(e) => {
                failures += 1;
                let _ = writeln!(text, "{}: NOT SOLVED: {e}", solve.camera);
                cameras_json.push(
                    json!({"name": solve.camera, "error": e.to_string(), "skipped": skipped}),
                );
            }
        }
    }
    let solved = solves.len() - failures;
    if solved > 0 {
        project
            .save(&args.project)
            .with_context(|| format!("saving the lenses to {}", args.project.display()))?;
        let _ = writeln!(
            text,
            "wrote {} ({solved} of {} cameras' lenses); `voxarm calibrate` now places them by PnP",
            args.project.display(),
            solves.len()
        );
    }
    Ok(Outcome {
        json: json!({ "cameras": cameras_json }),
        text,
        exit_code: i32::from(failures > 0) * 2,
    })
}
