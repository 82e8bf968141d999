//! The Calibrate panel's lens and check rows: whether the camera is placed from a known lens
//! (PnP) and whether clicks snap to the image, each click's snap state, and the warnings of
//! the calibration checks (`engine::calib::checks`) over every solved camera.

use image::RgbImage;

use super::Command;
use crate::app::document::Document as LoadedProject;
use crate::engine::calib::checks::{self, Solved};
use crate::engine::calib::{CalibConfig, Correspondence};
use crate::engine::project::ProjectCamera;
use crate::engine::snap;

/// The camera's lens (from `voxarm intrinsics`) and the snap switch.
pub fn lens_ui(ui: &mut egui::Ui, cam: &ProjectCamera, solver: &mut CalibConfig) {
    match &cam.intrinsics {
        Some(k) => {
            ui.checkbox(
                &mut solver.use_intrinsics,
                "Place by PnP from the lens of the board pictures",
            )
            .on_hover_text(format!(
                "fx {:.1} fy {:.1} px, centre ({:.1}, {:.1}), k1 {:.4} k2 {:.4}; {} pictures, RMS {:.3} px. Only the pose is solved from the clicks.",
                k.fx, k.fy, k.cx, k.cy, k.k1, k.k2, k.images, k.rms_px
            ));
        }
        None => {
            ui.label(
                "No lens from board pictures (run `voxarm intrinsics`): solved by the method above",
            );
        }
    }
    ui.checkbox(
        &mut solver.snap,
        "Snap clicks to the marker or corner under them",
    )
    .on_hover_text("The click as made is kept; 'Unsnap' in the table puts it back");
}

/// The table's "Placed" cell: blank, "yes", or "snapped" with how far.
pub fn placed_ui(ui: &mut egui::Ui, click: Option<&Correspondence>) {
    match click {
        None => {
            ui.label("");
        }
        Some(c) if snap::is_snapped(c) => {
            let moved = c.clicked_px.map_or(0.0, |m| {
                (glam::DVec2::from(m) - glam::DVec2::from(c.pixel_px)).length()
            });
            ui.label("snapped")
                .on_hover_text(format!("moved {moved:.2} px from the click"));
        }
        Some(_) => {
            ui.label("yes");
        }
    }
}

/// A click command with its position snapped to the image (when there is one to snap to).
pub fn snapped(command: Command, image: Option<&RgbImage>) -> Command {
    match (command, image) {
        (
            Command::SetClick {
                camera,
                point,
                pixel_px,
                clicked_px: None,
            },
            Some(rgb),
        ) => Command::SetClick {
            camera,
            point,
            pixel_px: snap::snapped(rgb, pixel_px),
            clicked_px: Some(pixel_px),
        },
        (command, _) => command,
    }
}

/// The checks over every solved camera: a line when all pass, a warning per failure.
pub fn checks_ui(ui: &mut egui::Ui, loaded: &LoadedProject) {
    let solved: Vec<Solved> = loaded
        .project
        .cameras
        .iter()
        .zip(&loaded.calibration)
        .filter_map(|(cam, s)| {
            s.as_ref().ok().map(|r| Solved {
                camera: &r.camera,
                clicks: &cam.correspondences,
            })
        })
        .collect();
    if solved.is_empty() {
        return;
    }
    let results = checks::run(&loaded.target, &solved);
    let failed: Vec<_> = results.iter().filter(|c| !c.ok).collect();
    if failed.is_empty() {
        ui.label(format!(
            "All {} checks pass: target geometry, cameras' agreement, up, in front, not mirrored",
            results.len()
        ));
        return;
    }
    for c in failed {
        let who = c
            .camera
            .as_deref()
            .map_or_else(String::new, |n| format!("{n}: "));
        ui.colored_label(
            ui.visuals().warn_fg_color,
            format!("Check failed: {who}{}", c.message),
        );
    }
}
