//! `voxarm calibrate PROJECT`: solve every camera from its stored correspondences and write
//! the matrices back into the project (atomically).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::DVec3;

use anyhow::Context;
use serde_json::json;

use super::Outcome;
use crate::engine::calib::{self, Method};
use crate::engine::project::Project;
use crate::engine::snap;
use crate::engine::studio::truth::Truth;
use crate::engine::voxel::Grid;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The project file (project.json).
    pub project: PathBuf,
    /// Solver: paper (eq. 5 as published), dlt (normalised, default) or refined (dlt + LM).
    #[arg(long, value_parser = parse_method)]
    pub method: Option<Method>,
    /// With `--method refined`: also estimate radial distortion k1, k2.
    #[arg(long)]
    pub distortion: bool,
    /// Leave the clicks where they were made (default: snap every click not snapped before
    /// to the marker centre or corner under it, as `calibration.snap` says).
    #[arg(long)]
    pub no_snap: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_method(s: &str) -> Result<Method, String> {
    Method::ALL
        .into_iter()
        .find(|m| m.name() == s)
        .ok_or_else(|| format!("unknown method '{s}': use paper, dlt or refined"))
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    let mut project = Project::load(&args.project)?;
    let target = project.load_target(&args.project)?;
    let mut config = project.calibration;
    if let Some(method) = args.method {
        config.method = method;
    }
    config.distortion |= args.distortion;
    if config.distortion && config.method != Method::Refined {
        anyhow::bail!(
            "--distortion needs --method refined (only the refined solver models the lens)"
        );
    }
    // A studio project carries its truth: then report how far each solved centre is from it.
    let truth = Truth::load(&Project::resolve(&args.project, Path::new("truth.json"))).ok();
    let mut cameras_json = Vec::new();
    let mut text = String::new();
    let mut failures = 0;
    // Cameras solved from their clicks alone whose centre is poorly fixed (the board tip).
    let mut loose = Vec::new();
    let mut snaps = Vec::new();
    for cam in &mut project.cameras {
        let summary = if config.snap && !args.no_snap {
            snap::snap_camera_clicks(cam, &args.project)
                .with_context(|| format!("snapping the clicks of camera '{}'", cam.name))?
        } else {
            None
        };
        if let Some(s) = &summary
            && s.snapped > 0
        {
            let _ = writeln!(
                text,
                "{}: {} clicks snapped to the image (moved {:.2} px on average), {} left as made",
                cam.name, s.snapped, s.mean_shift_px, s.kept
            );
        }
        snaps.push(summary);
    }
    let reports = project.solve_cameras(&target, &config);
    let solved: Vec<calib::checks::Solved> = project
        .cameras
        .iter()
        .zip(&reports)
        .filter_map(|(cam, r)| {
            r.as_ref().ok().map(|r| calib::checks::Solved {
                camera: &r.camera,
                clicks: &cam.correspondences,
            })
        })
        .collect();
    let checks = calib::checks::run(&target, &solved);
    drop(solved);
    for ((cam, report), snapped) in project.cameras.iter().zip(reports).zip(&snaps) {
        let snap_json = snapped.as_ref().map(|s| {
            json!({"snapped": s.snapped, "kept": s.kept, "earlier": s.earlier, "mean_shift_px": s.mean_shift_px})
        });
        match report {
            Ok(r) => {
                if r.method != Method::Pnp && r.center_sigma_cm.is_some_and(|s| s > LOOSE_CENTRE_CM)
                {
                    loose.push(cam.name.clone());
                }
                let c = r.camera.center_in_world();
                let loo: Vec<Option<f64>> = r.points.iter().map(|p| p.loo_px).collect();
                let truth_camera = truth
                    .as_ref()
                    .and_then(|t| t.camera(&cam.name))
                    .and_then(|t| t.camera().ok());
                let center_err_cm = truth_camera
                    .as_ref()
                    .map(|t| (c - t.center_in_world()).length());
                // The working volume: the default voxel grid's box.
                let grid = Grid::default();
                let volume_err = truth_camera.as_ref().and_then(|t| {
                    calib::volume_error_px(
                        &r.camera,
                        t,
                        DVec3::from(grid.origin_cm),
                        grid.max_cm(),
                        VOLUME_LATTICE_STEPS,
                    )
                });
                write_text(&mut text, &cam.name, &r);
                if let (Some(e), Some((mean, max))) = (center_err_cm, volume_err) {
                    let _ = writeln!(
                        text,
                        "  against the truth: centre {e:.2} cm off; the working volume projects {mean:.2} px off on average, {max:.2} px at most"
                    );
                }
                cameras_json.push(json!({
                    "method": r.method.name(),
                    "snap": snap_json,
                    "center_err_cm": center_err_cm,
                    "volume_err_px": volume_err.map(|(mean, max)| json!({"mean": mean, "max": max})),
                    "name": cam.name,
                    "points": r.points.len(),
                    "rms_px": r.rms_px,
                    "max_px": r.max_px,
                    "center_cm": [c.x, c.y, c.z],
                    "condition": r.condition,
                    "center_sigma_cm": r.center_sigma_cm,
                    "loo_px": loo,
                }));
            }
            Err(e) => {
                failures += 1;
                cameras_json.push(json!({ "name": cam.name, "error": e.to_string() }));
                let _ = writeln!(text, "{}: NOT SOLVED: {e}", cam.name);
            }
        }
    }
    for c in checks.iter().filter(|c| !c.ok) {
        let who = c
            .camera
            .as_deref()
            .map_or_else(String::new, |n| format!("{n}: "));
        let _ = writeln!(text, "WARNING ({}): {who}{}", c.check, c.message);
    }
    if !loose.is_empty() {
        let _ = writeln!(
            text,
            "tip: {} may sit more than {LOOSE_CENTRE_CM} cm off along the view (see each centre's +-); film a chessboard with each camera and run `voxarm intrinsics` to place them by PnP",
            loose.join(", ")
        );
    }
    let passed = checks.iter().filter(|c| c.ok).count();
    let _ = writeln!(
        text,
        "checks: {passed} of {} passed (triangulated target geometry, cameras' agreement, up direction, in front, not mirrored)",
        checks.len()
    );
    project.calibration = config;
    project.save(&args.project).with_context(|| {
        format!(
            "saving the calibrated project to {}",
            args.project.display()
        )
    })?;
    let _ = writeln!(
        text,
        "wrote {} ({} of {} cameras solved; method {}, pnp for cameras with a lens from `voxarm intrinsics`)",
        args.project.display(),
        project.cameras.len() - failures,
        project.cameras.len(),
        config.method.name()
    );
    Ok(Outcome {
        json: json!({ "method": config.method.name(), "cameras": cameras_json, "checks": checks }),
        text,
        exit_code: i32::from(failures > 0) * 2,
    })
}

/// A centre uncertainty above this (cm) gets the board tip.
const LOOSE_CENTRE_CM: f64 = 1.0;

/// Points per axis of the lattice on which solved and true cameras are compared.
const VOLUME_LATTICE_STEPS: usize = 9;

/// Points whose leave-one-out residual is this many times the RMS are flagged as suspects.
const SUSPECT_LOO_FACTOR: f64 = 3.0;

fn write_text(text: &mut String, name: &str, r: &calib::CalibReport) {
    let c = r.camera.center_in_world();
    let _ = writeln!(
        text,
        "{name} ({}): {} points, RMS {:.3} px, max {:.3} px, condition {:.3e}, centre ({:.2}, {:.2}, {:.2}) cm{}",
        r.method.name(),
        r.points.len(),
        r.rms_px,
        r.max_px,
        r.condition,
        c.x,
        c.y,
        c.z,
        r.center_sigma_cm
            .map_or_else(String::new, |s| format!(" +- {s:.2} cm"))
    );
    for p in &r.points {
        let loo = p
            .loo_px
            .map_or_else(|| "-".to_string(), |v| format!("{v:.3}"));
        let suspect = p
            .loo_px
            .is_some_and(|v| v > SUSPECT_LOO_FACTOR * r.rms_px.max(0.5));
        let _ = writeln!(
            text,
            "  {:<12} residual {:>8.3} px  leave-one-out {:>8} px{}",
            p.point,
            p.residual_px,
            loo,
            if suspect { "  <- check this click" } else { "" }
        );
    }
}
