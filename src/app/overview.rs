//! The Overview, where a newcomer lands: the workflow's steps (calibrate, silhouettes and
//! volume, initial pose, track) each with its state and a button to its panel, the next
//! thing to do said in words, the cameras with their calibration, and a thumbnail of each
//! camera's current frame with its silhouette.

use super::shell::PanelContext;
use egui::Color32;

use super::Panel;
use super::document::Document;
use super::frame_worker::FrameData;
use super::track::TrackPanel;
use super::views::{MaskView, camera_grid_ui};
use crate::engine::track::metrics::RunSummary;

/// Where a step stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepState {
    Done,
    /// Started, or done with a warning.
    Partly,
    NotYet,
}

/// One step of the workflow as the Overview shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub panel: Panel,
    pub title: &'static str,
    pub state: StepState,
    /// What is there, or what is missing, in words.
    pub detail: String,
}

/// The workflow's steps for the project as it is now, in order.
pub fn steps(doc: &Document, data: Option<&FrameData>, track: &TrackPanel) -> Vec<Step> {
    let p = &doc.project;
    let solved = doc.calibration.iter().filter(|r| r.is_ok()).count();
    let worst = doc
        .calibration
        .iter()
        .filter_map(|r| r.as_ref().ok())
        .map(|r| r.rms_px)
        .fold(0.0, f64::max);
    let stored = p
        .cameras
        .iter()
        .filter(|c| c.image_from_world.is_some())
        .count();
    let cameras = p.cameras.len();
    let calibrate = Step {
        panel: Panel::Calibrate,
        title: "Calibrate the cameras",
        state: if stored == cameras && cameras > 0 {
            StepState::Done
        } else if stored > 0 || solved > 0 {
            StepState::Partly
        } else {
            StepState::NotYet
        },
        detail: if solved > 0 {
            format!(
                "{stored} of {cameras} cameras calibrated; {solved} solved from their clicks, worst RMS {worst:.2} px"
            )
        } else {
            format!(
                "{stored} of {cameras} cameras calibrated: click the cube's corners in each image (at least 6 points)"
            )
        },
    };
    let volume = match data.map(|d| (&d.hull, &d.faults)) {
        _ if p.frame_count == 0 => Step {
            panel: Panel::Silhouettes,
            title: "Cut the silhouettes, carve the volume",
            state: StepState::NotYet,
            detail: "the project has no frames: add each camera's frame images".into(),
        },
        Some((Ok(hull), faults)) => Step {
            panel: Panel::Volume,
            title: "Cut the silhouettes, carve the volume",
            state: if faults.is_empty() {
                StepState::Done
            } else {
                StepState::Partly
            },
            detail: if faults.is_empty() {
                format!(
                    "this frame: {} voxels carved from {cameras} cameras",
                    hull.count()
                )
            } else {
                format!(
                    "this frame: {} voxels carved, {} left out: {}",
                    hull.count(),
                    faults.len(),
                    super::frame_worker::faults_text(faults)
                )
            },
        },
        Some((Err(reason), _)) => Step {
            panel: Panel::Silhouettes,
            title: "Cut the silhouettes, carve the volume",
            state: StepState::NotYet,
            detail: format!("this frame: {reason}"),
        },
        None => Step {
            panel: Panel::Silhouettes,
            title: "Cut the silhouettes, carve the volume",
            state: StepState::NotYet,
            detail: if stored == cameras && cameras > 0 {
                "the frame is being carved...".into()
            } else {
                "carving needs every camera calibrated".into()
            },
        },
    };
    let pose = Step {
        panel: Panel::Pose,
        title: "Fit the first frame",
        state: if p.initial_pose.is_some() {
            StepState::Done
        } else {
            StepState::NotYet
        },
        detail: match p.initial_pose {
            Some(pose) => format!("initial pose set on frame {}", pose.frame),
            None => "no initial pose: press Auto in the Pose panel, or fit it by hand".into(),
        },
    };
    let tracked = track.result.as_ref();
    let summaries = track.summaries(doc);
    let track_step = Step {
        panel: Panel::Track,
        title: "Track the sequence",
        state: match tracked {
            Some(r) if r.generation == doc.generation => StepState::Done,
            Some(_) => StepState::Partly,
            None => StepState::NotYet,
        },
        detail: match tracked {
            None if track.job.is_some() => "tracking...".into(),
            None => "not tracked yet".into(),
            Some(r) => {
                let lines: Vec<String> = summaries.iter().map(RunSummary::short).collect();
                let stale = if r.generation == doc.generation {
                    ""
                } else {
                    " (the project changed since: track again)"
                };
                format!("{}{stale}", lines.join("; "))
            }
        },
    };
    vec![calibrate, volume, pose, track_step]
}

/// The first step not done: what to do next.
pub fn next_step(steps: &[Step]) -> Option<&Step> {
    steps.iter().find(|s| s.state != StepState::Done)
}

/// The Overview; returns the panel to go to when a step's button was pressed.
pub fn ui(ui: &mut egui::Ui, ctx: &PanelContext, track: &TrackPanel) -> Option<Panel> {
    let (doc, data, textures) = (ctx.doc, ctx.data, ctx.textures);
    let p = &doc.project;
    let mut goto = None;
    ui.heading(format!("{} — {} cameras", p.name, p.cameras.len()));
    ui.label(format!(
        "{} frames{} · voxel grid {}x{}x{} at {} cm · target: {}",
        p.frame_count,
        p.fps.map_or_else(String::new, |f| format!(" at {f} fps")),
        p.grid.dims[0],
        p.grid.dims[1],
        p.grid.dims[2],
        p.grid.voxel_cm,
        p.target.as_ref().map_or_else(
            || "built-in 50 cm cube".to_string(),
            |t| t.display().to_string()
        ),
    ));
    ui.add_space(6.0);
    let steps = steps(doc, data, track);
    let next = next_step(&steps).map(|s| s.panel);
    match next_step(&steps) {
        Some(step) => ui.colored_label(
            ui.visuals().warn_fg_color,
            format!("Next: {} — {}", step.title.to_lowercase(), step.detail),
        ),
        None => ui.colored_label(
            Color32::LIGHT_GREEN,
            "Every step is done: export the motion from the Track panel (CSV, JSON, BVH)",
        ),
    };
    ui.add_space(4.0);
    egui::Grid::new("workflow")
        .num_columns(4)
        .spacing([12.0, 6.0])
        .show(ui, |ui| {
            for (i, step) in steps.iter().enumerate() {
                let (mark, colour) = match step.state {
                    StepState::Done => ("done", Color32::LIGHT_GREEN),
                    StepState::Partly => ("partly", ui.visuals().warn_fg_color),
                    StepState::NotYet => ("to do", Color32::GRAY),
                };
                ui.strong(format!("{}. {}", i + 1, step.title));
                ui.colored_label(colour, mark);
                let button = egui::Button::new(format!("Open {}", step.panel.name()))
                    .selected(next == Some(step.panel));
                if ui.add(button).clicked() {
                    goto = Some(step.panel);
                }
                ui.label(&step.detail);
                ui.end_row();
            }
        });
    ui.add_space(8.0);
    ui.separator();
    cameras_ui(ui, doc);
    ui.add_space(8.0);
    match textures {
        Some(t) => {
            ui.label(format!(
                "Frame {}: each camera's image with its silhouette",
                t.frame
            ));
            let names: Vec<String> = p.cameras.iter().map(|c| c.name.clone()).collect();
            camera_grid_ui(ui, t, &names, MaskView::Overlay, |_, _, _| {});
        }
        None if p.frame_count > 0 => {
            ui.weak("The cameras' images appear here once the frame is loaded.");
        }
        None => {}
    }
    goto
}

/// The cameras, their clicks and their calibration from those clicks.
fn cameras_ui(ui: &mut egui::Ui, doc: &Document) {
    egui::Grid::new("cameras")
        .striped(true)
        .num_columns(9)
        .show(ui, |ui| {
            for h in [
                "Camera",
                "Image",
                "Clicks",
                "Stored matrix",
                "Lens",
                "Solved by",
                "RMS (px)",
                "Max (px)",
                "Centre (cm)",
            ] {
                ui.strong(h);
            }
            ui.end_row();
            for (cam, solve) in doc.project.cameras.iter().zip(&doc.calibration) {
                ui.label(&cam.name);
                ui.label(format!("{}x{}", cam.image_size_px[0], cam.image_size_px[1]));
                ui.label(cam.correspondences.len().to_string());
                ui.label(if cam.image_from_world.is_some() {
                    "yes"
                } else {
                    "not yet"
                });
                ui.label(cam.intrinsics.as_ref().map_or_else(
                    || "-".to_string(),
                    |k| format!("{} boards, {:.2} px", k.images, k.rms_px),
                ));
                ui.label(solve.as_ref().map_or("-", |r| r.method.name()));
                match solve {
                    Ok(r) => {
                        let c = r.camera.center_in_world();
                        ui.label(format!("{:.3}", r.rms_px));
                        ui.label(format!("{:.3}", r.max_px));
                        ui.label(format!("({:.1}, {:.1}, {:.1})", c.x, c.y, c.z));
                    }
                    Err(e) => {
                        ui.label("-");
                        ui.label("-");
                        ui.colored_label(ui.visuals().warn_fg_color, e);
                    }
                }
                ui.end_row();
            }
        });
}
