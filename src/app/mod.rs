//! The workbench: an eframe window over the engine.
//!
//! This first version shows which project is loaded and its cameras' calibration state
//! (solved live from the stored clicks); the interactive panels build on it.

use std::path::{Path, PathBuf};

use crate::engine::calib::{self, CalibReport};
use crate::engine::project::Project;

mod overview;

/// The project the workbench opens when none is given: the hand-written example.
pub fn default_project_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/examples/four_cameras/project.json")
}

/// Opens the workbench window (blocks until it is closed).
pub fn run(project: Option<PathBuf>) -> anyhow::Result<()> {
    let path = project.unwrap_or_else(default_project_path);
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("voxarm")
            .with_inner_size([1280.0, 800.0]),
        ..Default::default()
    };
    eframe::run_native(
        "voxarm",
        options,
        Box::new(move |_cc| Ok(Box::new(WorkbenchApp::open(&path)))),
    )
    .map_err(|e| anyhow::anyhow!("cannot open the workbench window: {e}"))
}

/// A loaded project with what the workbench derived from it.
pub struct LoadedProject {
    pub path: PathBuf,
    pub project: Project,
    /// Per camera: the solve from its clicks, or why it cannot be solved.
    pub calibration: Vec<Result<CalibReport, String>>,
}

impl LoadedProject {
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let project = Project::load(path)?;
        let target = project.load_target(path)?;
        let calibration = project
            .cameras
            .iter()
            .map(|cam| {
                calib::calibrate(
                    &cam.name,
                    cam.image_size_px,
                    &target,
                    &cam.correspondences,
                    &project.calibration,
                )
                .map_err(|e| e.to_string())
            })
            .collect();
        Ok(Self {
            path: path.to_path_buf(),
            project,
            calibration,
        })
    }
}

pub struct WorkbenchApp {
    pub loaded: Option<LoadedProject>,
    /// The last error, in words, for the status bar.
    pub status: String,
}

impl WorkbenchApp {
    pub fn open(path: &Path) -> Self {
        match LoadedProject::load(path) {
            Ok(loaded) => Self {
                status: format!("opened {}", path.display()),
                loaded: Some(loaded),
            },
            Err(e) => Self {
                loaded: None,
                status: format!("cannot open {}: {e:#}", path.display()),
            },
        }
    }
}

impl eframe::App for WorkbenchApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        egui::Panel::top("top_bar").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.heading("voxarm");
                ui.separator();
                match &self.loaded {
                    Some(l) => {
                        ui.label(format!("Project: {}", l.project.name));
                        ui.weak(l.path.display().to_string());
                    }
                    None => {
                        ui.label("No project loaded");
                    }
                }
            });
        });
        egui::Panel::bottom("status_bar").show(ui, |ui| {
            ui.label(&self.status);
        });
        egui::CentralPanel::default().show(ui, |ui| match &self.loaded {
            Some(loaded) => overview::ui(ui, loaded),
            None => {
                ui.label("Open a project with `voxarm --project PATH/project.json`.");
            }
        });
    }
}
