//! The project overview: cameras, their clicks and their calibration from those clicks.

use super::document::Document as LoadedProject;

pub fn ui(ui: &mut egui::Ui, loaded: &LoadedProject) {
    let p = &loaded.project;
    ui.heading(format!("{} — {} cameras", p.name, p.cameras.len()));
    ui.label(format!(
        "Calibration target: {} · solver: {}",
        p.target.as_ref().map_or_else(
            || "built-in 50 cm cube".to_string(),
            |t| t.display().to_string()
        ),
        p.calibration.method.name()
    ));
    let g = &p.grid;
    ui.label(format!(
        "Frames: {}{} · voxel grid {}x{}x{} at {} cm · carve: {:?} · initial pose: {}",
        p.frame_count,
        p.fps.map_or_else(String::new, |f| format!(" at {f} fps")),
        g.dims[0],
        g.dims[1],
        g.dims[2],
        g.voxel_cm,
        p.carve.volume,
        if p.initial_pose.is_some() {
            "set"
        } else {
            "not set"
        }
    ));
    ui.add_space(8.0);
    egui::Grid::new("cameras")
        .striped(true)
        .num_columns(7)
        .show(ui, |ui| {
            for h in [
                "Camera",
                "Image",
                "Clicks",
                "Stored matrix",
                "RMS (px)",
                "Max (px)",
                "Centre (cm)",
            ] {
                ui.strong(h);
            }
            ui.end_row();
            for (cam, solve) in p.cameras.iter().zip(&loaded.calibration) {
                ui.label(&cam.name);
                ui.label(format!("{}x{}", cam.image_size_px[0], cam.image_size_px[1]));
                ui.label(cam.correspondences.len().to_string());
                ui.label(if cam.image_from_world.is_some() {
                    "yes"
                } else {
                    "not yet"
                });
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
