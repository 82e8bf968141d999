//! The Calibrate panel: click the target's reference points on a camera's calibration image
//! and see the solve from those clicks live.
//!
//! Image space: px, origin at the top-left corner of the image, x right, y down; pixel
//! (i, j) covers [i, i + 1) x [j, j + 1), so its centre is (i + 0.5, j + 0.5). The view keeps
//! one explicit transform, `image_from_screen` (egui points -> image px), so a click maps to
//! image pixels exactly at any zoom. The panel owns only UI state; edits leave as a
//! [`Command`] the App applies to the project.

use std::collections::HashMap;
use std::path::PathBuf;

use egui::emath::TSTransform;
use egui::{Color32, PointerButton, Pos2, Rect, Sense, Stroke, Vec2, pos2, vec2};
use glam::DVec2;

use super::document::Document as LoadedProject;
use super::shell::PanelContext;
use lens::{LensSolver, checks_ui, lens_ui, placed_ui, snapped};
use overlay::{draw_loupe, draw_solve, to_pos};

mod command;
mod lens;
mod overlay;
use crate::engine::calib::{CalibReport, Method};
use crate::engine::pipeline::{CameraImage, PipelineError, camera_image_path, load_camera_image};
use crate::engine::project::ProjectCamera;
use crate::engine::snap;
pub use command::Command;

/// Residual vectors are a pixel or two long: drawn this many times longer to be seen.
const RESIDUAL_SCALE: f64 = 10.0;
/// Radius of a click marker, screen points.
const MARKER_RADIUS: f32 = 5.0;
/// A left press this close to a marker (screen points) grabs it to drag it.
const GRAB_RADIUS: f32 = 2.0 * MARKER_RADIUS;
/// Width of the side column with the camera selector, points and report.
const SIDE_WIDTH: f32 = 380.0;

/// A camera's calibration image, loaded once.
enum ImageSlot {
    Loaded {
        texture: egui::TextureHandle,
        size_px: [usize; 2],
        /// The pixels, for snapping clicks.
        rgb: std::sync::Arc<image::RgbImage>,
    },
    Missing(String),
}

pub struct CalibratePanel {
    /// Index of the shown camera.
    pub camera: usize,
    /// The reference point the next click places.
    pub selected_point: Option<String>,
    /// egui screen points -> image px.
    pub image_from_screen: TSTransform,
    /// The camera the view was last fitted to (refit when the camera changes).
    fitted_camera: Option<usize>,
    /// The click being dragged to a new place (left drag that started on its marker).
    dragging: Option<String>,
    /// Show the magnifier loupe under the cursor.
    pub loupe: bool,
    images: HashMap<PathBuf, ImageSlot>,
    lens: LensSolver,
}

impl Default for CalibratePanel {
    fn default() -> Self {
        Self {
            camera: 0,
            selected_point: None,
            image_from_screen: TSTransform::IDENTITY,
            fitted_camera: None,
            dragging: None,
            loupe: true,
            images: HashMap::new(),
            lens: LensSolver::default(),
        }
    }
}

impl CalibratePanel {
    /// Image px -> screen points.
    pub fn screen_from_image(&self) -> TSTransform {
        self.image_from_screen.inverse()
    }

    pub fn ui(&mut self, ui: &mut egui::Ui, ctx: &PanelContext) -> Command {
        let loaded = ctx.doc;
        let cameras = &loaded.project.cameras;
        if cameras.is_empty() {
            ui.label("This project has no cameras.");
            return Command::None;
        }
        self.camera = self.camera.min(cameras.len() - 1);
        let mut command = Command::None;
        egui::Panel::left("calibrate_side")
            .default_size(SIDE_WIDTH)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    command = self.side_ui(ui, loaded);
                });
            });
        let image_command = self.image_ui(ui, loaded);
        if image_command != Command::None {
            command = image_command;
        }
        command
    }

    /// Camera selector, the reference points with their residuals, and the solve summary.
    fn side_ui(&mut self, ui: &mut egui::Ui, loaded: &LoadedProject) -> Command {
        let cameras = &loaded.project.cameras;
        ui.horizontal(|ui| {
            egui::ComboBox::from_label("Camera")
                .selected_text(cameras[self.camera].name.as_str())
                .show_ui(ui, |ui| {
                    for (i, cam) in cameras.iter().enumerate() {
                        ui.selectable_value(&mut self.camera, i, cam.name.as_str());
                    }
                });
            if ui.button("Fit view").clicked() {
                self.fitted_camera = None;
            }
            ui.checkbox(&mut self.loupe, "Loupe");
        });
        let mut solver = loaded.project.calibration;
        ui.horizontal(|ui| {
            ui.label("Solver");
            for m in Method::ALL {
                ui.selectable_value(&mut solver.method, m, m.name());
            }
        });
        if solver.method == Method::Refined {
            ui.checkbox(
                &mut solver.distortion,
                "Estimate radial distortion (k1, k2)",
            );
        } else {
            solver.distortion = false;
        }
        lens_ui(ui, &cameras[self.camera], &mut solver);
        let lens_command = self.lens.ui(ui, loaded, &mut solver);
        let solver_command = (lens_command != Command::None)
            .then_some(lens_command)
            .or_else(|| {
                (solver != loaded.project.calibration).then_some(Command::SetSolver(solver))
            });
        let cam = &cameras[self.camera];
        let solve = loaded.calibration.get(self.camera);
        let report = solve.and_then(|s| s.as_ref().ok());
        match solve {
            Some(Ok(r)) => summary_ui(ui, r),
            Some(Err(e)) => {
                ui.colored_label(ui.visuals().warn_fg_color, format!("No solve: {e}"));
            }
            None => {}
        }
        checks_ui(ui, loaded);
        ui.separator();
        ui.label("Choose a point, then click it on the image.");
        let mut command = solver_command.unwrap_or(Command::None);
        egui::Grid::new("calibrate_points")
            .striped(true)
            .num_columns(5)
            .show(ui, |ui| {
                for h in ["Point", "Placed", "Residual (px)", "Leave-one-out (px)", ""] {
                    ui.strong(h);
                }
                ui.end_row();
                for tp in &loaded.target.points {
                    let selected = self.selected_point.as_deref() == Some(tp.name.as_str());
                    if ui.selectable_label(selected, tp.name.as_str()).clicked() {
                        self.selected_point = (!selected).then(|| tp.name.clone());
                    }
                    let click = cam.correspondences.iter().find(|c| c.point == tp.name);
                    let placed = click.is_some();
                    placed_ui(ui, click);
                    let pr = report.and_then(|r| r.points.iter().find(|p| p.point == tp.name));
                    ui.label(pr.map_or_else(String::new, |p| format!("{:.2}", p.residual_px)));
                    ui.label(
                        pr.and_then(|p| p.loo_px)
                            .map_or_else(String::new, |v| format!("{v:.2}")),
                    );
                    ui.horizontal(|ui| {
                        if placed && ui.button("Delete").clicked() {
                            command = Command::DeleteClick {
                                camera: self.camera,
                                point: tp.name.clone(),
                            };
                        }
                        if click.is_some_and(snap::is_snapped)
                            && ui
                                .button("Unsnap")
                                .on_hover_text("Put this point back where it was clicked")
                                .clicked()
                        {
                            command = Command::Unsnap {
                                camera: self.camera,
                                point: tp.name.clone(),
                            };
                        }
                    });
                    ui.end_row();
                }
            });
        // Below the table, so nothing above moves while a slow (refined) solve runs.
        if loaded.is_solving(self.camera) {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label("Solving this camera again: the figures above are the last solve");
            });
        }
        command
    }

    /// The image with zoom, pan, clicking and the overlays.
    fn image_ui(&mut self, ui: &mut egui::Ui, loaded: &LoadedProject) -> Command {
        let cam = &loaded.project.cameras[self.camera];
        let slot = self.image_slot(ui.ctx(), &loaded.path, cam);
        let mut size_px = [cam.image_size_px[0] as usize, cam.image_size_px[1] as usize];
        match slot {
            ImageSlot::Loaded { size_px: s, .. } if *s != size_px => {
                ui.colored_label(
                    ui.visuals().warn_fg_color,
                    format!(
                        "The image is {}x{} but the project says {}x{}",
                        s[0], s[1], size_px[0], size_px[1]
                    ),
                );
                size_px = *s;
            }
            ImageSlot::Missing(why) => {
                ui.colored_label(ui.visuals().warn_fg_color, why.as_str());
            }
            ImageSlot::Loaded { .. } => {}
        }
        ui.label(format!(
            "Residual vectors drawn x{RESIDUAL_SCALE:.0}. Wheel: zoom · drag with the right or middle button (or the left with no point chosen): pan"
        ));
        let texture = match slot {
            ImageSlot::Loaded { texture, .. } => Some(texture.id()),
            ImageSlot::Missing(_) => None,
        };
        let snap_image = match slot {
            ImageSlot::Loaded { rgb, .. } if loaded.project.calibration.snap => Some(rgb.clone()),
            _ => None,
        };
        let (response, painter) = ui.allocate_painter(ui.available_size(), Sense::click_and_drag());
        let canvas = response.rect;
        let image_size = vec2(size_px[0] as f32, size_px[1] as f32);
        if self.fitted_camera != Some(self.camera) {
            self.image_from_screen = super::views::fit_view(canvas, image_size).inverse();
            self.fitted_camera = Some(self.camera);
        }
        let drag_command = snapped(self.drag_click(&response, cam), snap_image.as_deref());
        self.zoom_and_pan(ui, &response);

        let screen_from_image = self.screen_from_image();
        let image_rect = screen_from_image * Rect::from_min_size(Pos2::ZERO, image_size);
        let painter = painter.with_clip_rect(canvas);
        match texture {
            Some(id) => {
                painter.image(
                    id,
                    image_rect,
                    Rect::from_min_max(pos2(0.0, 0.0), pos2(1.0, 1.0)),
                    Color32::WHITE,
                );
            }
            None => {
                painter.rect_filled(image_rect, 0.0, Color32::from_gray(40));
            }
        }
        let report = loaded
            .calibration
            .get(self.camera)
            .and_then(|s| s.as_ref().ok());
        if let Some(report) = report {
            draw_solve(&painter, &screen_from_image, loaded, report);
        }
        self.draw_clicks(&painter, &screen_from_image, cam, report);
        if self.loupe
            && let (Some(id), Some(cursor)) = (texture, response.hover_pos())
        {
            draw_loupe(
                &painter,
                canvas,
                id,
                image_size,
                self.image_from_screen * cursor,
                cursor,
            );
        }
        if drag_command != Command::None {
            return drag_command;
        }
        let click_command = self.place_click(&response, image_size);
        snapped(click_command, snap_image.as_deref())
    }

    /// A left click on the image places the chosen point there.
    fn place_click(&self, response: &egui::Response, image_size: Vec2) -> Command {
        let Some(point) = &self.selected_point else {
            return Command::None;
        };
        if !response.clicked() {
            return Command::None;
        }
        let Some(pos) = response.interact_pointer_pos() else {
            return Command::None;
        };
        let in_image = self.image_from_screen * pos;
        let inside = (0.0..=image_size.x).contains(&in_image.x)
            && (0.0..=image_size.y).contains(&in_image.y);
        if !inside {
            return Command::None;
        }
        Command::SetClick {
            camera: self.camera,
            point: point.clone(),
            pixel_px: [f64::from(in_image.x), f64::from(in_image.y)],
            clicked_px: None,
        }
    }

    fn zoom_and_pan(&mut self, ui: &egui::Ui, response: &egui::Response) {
        let pan_with_primary = self.selected_point.is_none() && self.dragging.is_none();
        let screen_from_image =
            super::views::zoom_and_pan(ui, response, self.screen_from_image(), pan_with_primary);
        self.image_from_screen = screen_from_image.inverse();
    }

    /// Left drag that starts on a click's marker moves that click (and selects its point).
    fn drag_click(&mut self, response: &egui::Response, cam: &ProjectCamera) -> Command {
        if response.drag_started_by(PointerButton::Primary)
            && let Some(press) = response.interact_pointer_pos()
        {
            let screen_from_image = self.screen_from_image();
            self.dragging = cam
                .correspondences
                .iter()
                .map(|c| {
                    let at = screen_from_image * to_pos(DVec2::from(c.pixel_px));
                    (at.distance(press), c)
                })
                .filter(|(d, _)| *d <= GRAB_RADIUS)
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(_, c)| c.point.clone());
            if self.dragging.is_some() {
                self.selected_point.clone_from(&self.dragging);
            }
        }
        if response.drag_stopped() {
            self.dragging = None;
            return Command::None;
        }
        let (Some(point), Some(pos)) = (&self.dragging, response.interact_pointer_pos()) else {
            return Command::None;
        };
        if !response.dragged_by(PointerButton::Primary) {
            return Command::None;
        }
        let in_image = self.image_from_screen * pos;
        Command::SetClick {
            camera: self.camera,
            point: point.clone(),
            pixel_px: [f64::from(in_image.x), f64::from(in_image.y)],
            clicked_px: None,
        }
    }

    fn draw_clicks(
        &self,
        painter: &egui::Painter,
        screen_from_image: &TSTransform,
        cam: &ProjectCamera,
        report: Option<&CalibReport>,
    ) {
        let text_color = Color32::from_rgb(255, 255, 160);
        for c in &cam.correspondences {
            let at = *screen_from_image * to_pos(DVec2::from(c.pixel_px));
            let selected = self.selected_point.as_deref() == Some(c.point.as_str());
            let color = if selected {
                Color32::from_rgb(255, 120, 0)
            } else {
                Color32::YELLOW
            };
            if snap::is_snapped(c)
                && let Some(clicked) = c.clicked_px
            {
                // Where the click was made: a small grey cross, joined to the snapped point.
                let made = *screen_from_image * to_pos(DVec2::from(clicked));
                let grey = Stroke::new(1.5, Color32::from_gray(200));
                painter.line_segment([made - vec2(3.0, 3.0), made + vec2(3.0, 3.0)], grey);
                painter.line_segment([made - vec2(3.0, -3.0), made + vec2(3.0, -3.0)], grey);
                painter.line_segment([made, at], Stroke::new(1.0, Color32::from_gray(200)));
            }
            painter.circle_stroke(at, MARKER_RADIUS, Stroke::new(2.0, color));
            if let Some(p) = report.and_then(|r| r.points.iter().find(|p| p.point == c.point)) {
                let clicked = DVec2::from(p.clicked_px);
                let tip = clicked + (DVec2::from(p.projected_px) - clicked) * RESIDUAL_SCALE;
                painter.line_segment(
                    [at, *screen_from_image * to_pos(tip)],
                    Stroke::new(2.0, Color32::from_rgb(255, 0, 255)),
                );
            }
            painter.text(
                at + vec2(MARKER_RADIUS + 2.0, -MARKER_RADIUS),
                egui::Align2::LEFT_BOTTOM,
                &c.point,
                egui::FontId::proportional(11.0),
                text_color,
            );
        }
    }

    /// The loaded image for this camera, reading the file the first time it is asked for.
    fn image_slot(
        &mut self,
        ctx: &egui::Context,
        project_path: &std::path::Path,
        cam: &ProjectCamera,
    ) -> &ImageSlot {
        let Some(path) = camera_image_path(project_path, &cam.images, CameraImage::Calibration)
        else {
            let key = PathBuf::from(format!("<none>/{}", cam.name));
            return self.images.entry(key).or_insert_with(|| {
                ImageSlot::Missing(format!(
                    "Camera '{}' has no calibration image in the project; clicks are drawn on a blank canvas",
                    cam.name
                ))
            });
        };
        self.images
            .entry(path)
            .or_insert_with(|| load_image(ctx, project_path, cam))
    }
}

fn load_image(
    ctx: &egui::Context,
    project_path: &std::path::Path,
    cam: &ProjectCamera,
) -> ImageSlot {
    match load_camera_image(project_path, cam, CameraImage::Calibration) {
        Ok(Some(rgb)) => {
            let rgba = image::DynamicImage::ImageRgb8(rgb.clone()).to_rgba8();
            let size_px = [rgba.width() as usize, rgba.height() as usize];
            let color = egui::ColorImage::from_rgba_unmultiplied(size_px, rgba.as_raw());
            let options = egui::TextureOptions {
                // Nearest when zoomed in, so single pixels can be aimed at.
                magnification: egui::TextureFilter::Nearest,
                ..egui::TextureOptions::LINEAR
            };
            let name = format!("calibration/{}/{}", project_path.display(), cam.name);
            let texture = ctx.load_texture(name, color, options);
            ImageSlot::Loaded {
                texture,
                size_px,
                rgb: std::sync::Arc::new(rgb),
            }
        }
        Ok(None) => ImageSlot::Missing(format!("Camera '{}' has no calibration image", cam.name)),
        Err(PipelineError::Image { path, message }) => ImageSlot::Missing(format!(
            "Cannot read the calibration image {}: {message}",
            path.display()
        )),
        Err(e) => ImageSlot::Missing(format!("Cannot show the calibration image: {e}")),
    }
}

fn summary_ui(ui: &mut egui::Ui, r: &CalibReport) {
    ui.label(format!(
        "Solved by {} · RMS {:.3} px · max {:.3} px · condition {:.3e}",
        r.method.name(),
        r.rms_px,
        r.max_px,
        r.condition
    ));
    if let Some(s) = r.center_sigma_cm {
        ui.label(format!("Camera centre uncertainty ±{s:.2} cm"));
    }
}
