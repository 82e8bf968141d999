//! The Calibrate panel's lens and check rows: the board of the lens pictures and the lens
//! solve from them (`voxarm intrinsics`, as a job), whether the camera is placed from its lens
//! (PnP) and whether clicks snap to the image, each click's snap state, and the warnings of
//! the calibration checks (`engine::calib::checks`) over every solved camera.

use image::RgbImage;

use super::Command;
use crate::app::document::Document as LoadedProject;
use crate::app::jobs::Job;
use crate::engine::calib::board::{BoardSpec, Markers};
use crate::engine::calib::checks::{self, Solved};
use crate::engine::calib::intrinsics::Intrinsics;
use crate::engine::calib::{CalibConfig, Correspondence};
use crate::engine::lens::solve_camera_lens;
use crate::engine::project::ProjectCamera;
use crate::engine::snap;

/// What a lens solve found: the lenses by camera index, and a line per camera (and per
/// skipped picture) saying how it went.
struct LensSolves {
    lenses: Vec<(usize, Intrinsics)>,
    report: Vec<String>,
}

/// The lens solve from every camera's board pictures, off the UI thread.
#[derive(Default)]
pub struct LensSolver {
    job: Option<Job<LensSolves>>,
    /// What the last solve said, a line per camera (and per skipped picture).
    report: Vec<String>,
}

impl LensSolver {
    /// The board editor, the solve button (or the running solve) and the last report;
    /// a finished solve comes back as one undoable [`Command::SetLenses`].
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        doc: &LoadedProject,
        solver: &mut CalibConfig,
    ) -> Command {
        let mut command = Command::None;
        if let Some(result) = self.job.as_mut().and_then(Job::take_result) {
            self.job = None;
            match result {
                Ok(solved) => {
                    self.report = solved.report;
                    if !solved.lenses.is_empty() {
                        command = Command::SetLenses(solved.lenses);
                    }
                }
                Err(e) => self.report = vec![e],
            }
        }
        ui.collapsing("Lens from board pictures", |ui| {
            board_ui(ui, &mut solver.board);
            let with_boards: Vec<usize> = (0..doc.project.cameras.len())
                .filter(|&i| doc.project.cameras[i].images.board.is_some())
                .collect();
            match &self.job {
                Some(job) => job.progress_ui(ui, "cameras"),
                None if with_boards.is_empty() => {
                    ui.label("No camera has board pictures: give each camera's folder in New project (or `voxarm new --board NAME=DIR`).");
                }
                None => {
                    if ui
                        .button(format!("Solve {} lenses from their board pictures", with_boards.len()))
                        .on_hover_text("Finds the board in every picture, solves K, k1, k2 (Zhang, then LM); undoable")
                        .clicked()
                    {
                        self.start(doc, *solver, with_boards);
                    }
                }
            }
            for line in &self.report {
                ui.label(line);
            }
        });
        command
    }

    fn start(&mut self, doc: &LoadedProject, solver: CalibConfig, cameras: Vec<usize>) {
        let mut project = doc.project.clone();
        project.calibration = solver;
        let path = doc.path.clone();
        self.job = Some(Job::start("solving lenses", move |ctx| {
            let total = cameras.len();
            let mut out = LensSolves {
                lenses: Vec::new(),
                report: Vec::new(),
            };
            for (done, &i) in cameras.iter().enumerate() {
                if ctx.cancel_flag().load(std::sync::atomic::Ordering::Relaxed) {
                    return Err("lens solve cancelled; nothing changed".into());
                }
                ctx.progress(done, total);
                let solve = solve_camera_lens(&project, &path, i);
                let name = &solve.camera;
                match &solve.result {
                    Ok(r) => {
                        let k = r.intrinsics;
                        out.lenses.push((i, k));
                        out.report.push(format!(
                            "{name}: {} of {} pictures, RMS {:.3} px; fx {:.1} fy {:.1} px, k1 {:.4}",
                            k.images, solve.images, k.rms_px, k.fx, k.fy, k.k1
                        ));
                    }
                    Err(e) => out.report.push(format!("{name}: not solved: {e}")),
                }
                out.report.extend(
                    solve
                        .skipped
                        .iter()
                        .map(|s| format!("{name}: skipped {}: {}", s.image, s.reason)),
                );
            }
            ctx.progress(total, total);
            Ok(out)
        }));
    }
}

/// The printed board: chessboard or ChArUco, its inner corners and square.
fn board_ui(ui: &mut egui::Ui, board: &mut BoardSpec) {
    ui.horizontal(|ui| {
        ui.label("Board");
        let mut charuco = board.markers.is_some();
        ui.selectable_value(&mut charuco, false, "Chessboard");
        ui.selectable_value(&mut charuco, true, "ChArUco")
            .on_hover_text("OpenCV's layout: an ArUco marker in every white square; the marker size and dictionary are calibration.board.markers");
        if charuco != board.markers.is_some() {
            board.markers = charuco.then(Markers::default);
        }
    });
    ui.horizontal(|ui| {
        let across = ui.label("Inner corners across");
        ui.add(egui::DragValue::new(&mut board.inner_corners[0]).range(2..=40))
            .labelled_by(across.id);
        let down = ui.label("down");
        ui.add(egui::DragValue::new(&mut board.inner_corners[1]).range(2..=40))
            .labelled_by(down.id);
    });
    ui.horizontal(|ui| {
        let square = ui.label("Square side");
        ui.add(
            egui::DragValue::new(&mut board.square_cm)
                .range(0.2..=50.0)
                .speed(0.05)
                .suffix(" cm"),
        )
        .labelled_by(square.id);
    });
}

/// The camera's lens (from the board pictures) and the snap switch.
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
                "No lens yet (solve one from board pictures below): solved by the method above",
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
