//! The workbench: an eframe window over the engine.
//!
//! This first version shows which project is loaded and its cameras' calibration state
//! (solved live from the stored clicks); the interactive panels build on it. With no project
//! given it opens the built-in demo, rendering it by the studio on first run.

use std::path::{Path, PathBuf};

use crate::engine::calib::{self, CalibReport};
use crate::engine::project::Project;
use crate::engine::target::Target;

mod calibrate;
mod demo;
mod overview;

/// Opens the workbench window (blocks until it is closed).
pub fn run(project: Option<PathBuf>) -> anyhow::Result<()> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("voxarm")
            .with_inner_size([1280.0, 800.0]),
        ..Default::default()
    };
    eframe::run_native(
        "voxarm",
        options,
        Box::new(move |_cc| {
            Ok(Box::new(match project {
                Some(path) => WorkbenchApp::open(&path),
                None => WorkbenchApp::demo(),
            }))
        }),
    )
    .map_err(|e| anyhow::anyhow!("cannot open the workbench window: {e}"))
}

/// A loaded project with what the workbench derived from it.
pub struct LoadedProject {
    pub path: PathBuf,
    pub project: Project,
    pub target: Target,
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
            .map(|cam| solve_camera(&project, &target, cam))
            .collect();
        Ok(Self {
            path: path.to_path_buf(),
            project,
            target,
            calibration,
        })
    }

    /// Solves camera `index` again from its clicks (after they changed).
    pub fn recalibrate(&mut self, index: usize) {
        if let (Some(cam), Some(slot)) = (
            self.project.cameras.get(index),
            self.calibration.get_mut(index),
        ) {
            *slot = solve_camera(&self.project, &self.target, cam);
        }
    }
}

fn solve_camera(
    project: &Project,
    target: &Target,
    cam: &crate::engine::project::ProjectCamera,
) -> Result<CalibReport, String> {
    calib::calibrate(
        &cam.name,
        cam.image_size_px,
        target,
        &cam.correspondences,
        &project.calibration,
    )
    .map_err(|e| e.to_string())
}

/// The panels of the central area.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Panel {
    #[default]
    Overview,
    Calibrate,
}

pub struct WorkbenchApp {
    pub loaded: Option<LoadedProject>,
    /// The demo being rendered on first run.
    pub generating: Option<demo::DemoJob>,
    /// The last error, in words, for the status bar.
    pub status: String,
    pub panel: Panel,
    pub calibrate: calibrate::CalibratePanel,
}

impl WorkbenchApp {
    pub fn open(path: &Path) -> Self {
        match LoadedProject::load(path) {
            Ok(loaded) => Self {
                status: format!("opened {}", path.display()),
                loaded: Some(loaded),
                generating: None,
                panel: Panel::default(),
                calibrate: Default::default(),
            },
            Err(e) => Self {
                loaded: None,
                generating: None,
                status: format!("cannot open {}: {e:#}", path.display()),
                panel: Panel::default(),
                calibrate: Default::default(),
            },
        }
    }

    /// Opens the built-in demo, rendering it in the background if it is not cached yet.
    pub fn demo() -> Self {
        let Some(dir) = demo::demo_dir() else {
            return Self {
                loaded: None,
                generating: None,
                status: "no cache folder on this system: render a demo with `voxarm studio --out DIR` and open it with --project".into(),
                panel: Panel::default(),
                calibrate: Default::default(),
            };
        };
        let path = dir.join("project.json");
        if path.exists() {
            return Self::open(&path);
        }
        Self {
            loaded: None,
            status: format!("rendering the demo into {}", dir.display()),
            generating: Some(demo::DemoJob::start(dir)),
            panel: Panel::default(),
            calibrate: Default::default(),
        }
    }

    /// Writes the project (with the clicks edited here) atomically, keeping a `.bak`.
    pub fn save(&mut self) {
        let Some(loaded) = &self.loaded else {
            return;
        };
        self.status = match loaded.project.save(&loaded.path) {
            Ok(()) => format!("saved {}", loaded.path.display()),
            Err(e) => format!("not saved: {e}"),
        };
    }

    fn poll_demo(&mut self) {
        let Some(job) = &mut self.generating else {
            return;
        };
        let Some(result) = job.take_result() else {
            return;
        };
        self.generating = None;
        match result {
            Ok(path) => *self = Self::open(&path),
            Err(e) => self.status = format!("the demo could not be rendered: {e}"),
        }
    }
}

impl eframe::App for WorkbenchApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.poll_demo();
        let mut save = false;
        egui::Panel::top("top_bar").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.heading("voxarm");
                ui.separator();
                match &self.loaded {
                    Some(l) => {
                        save = ui.button("Save").clicked();
                        ui.label(format!("Project: {}", l.project.name));
                        ui.weak(l.path.display().to_string());
                    }
                    None => {
                        ui.label("No project loaded");
                    }
                }
            });
        });
        if save {
            self.save();
        }
        egui::Panel::bottom("status_bar").show(ui, |ui| {
            ui.label(&self.status);
        });
        let mut command = calibrate::Command::None;
        egui::CentralPanel::default().show(ui, |ui| {
            if let Some(job) = &self.generating {
                job.ui(ui);
            } else if let Some(loaded) = &self.loaded {
                ui.horizontal(|ui| {
                    ui.selectable_value(&mut self.panel, Panel::Overview, "Overview");
                    ui.selectable_value(&mut self.panel, Panel::Calibrate, "Calibrate");
                });
                ui.separator();
                match self.panel {
                    Panel::Overview => overview::ui(ui, loaded),
                    Panel::Calibrate => command = self.calibrate.ui(ui, loaded),
                }
            } else {
                ui.label("Open a project with `voxarm --project PATH/project.json`.");
            }
        });
        if let Some(loaded) = &mut self.loaded {
            command.apply(loaded);
        }
    }
}
