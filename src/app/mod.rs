//! The workbench: an eframe window over the engine.
//!
//! The App owns the open [`Document`] (project, derived calibration, undo history,
//! autosave), the frame worker that processes the current frame off the UI thread, the
//! long-running jobs (studio rendering, tracking, the automatic pose) and one struct per
//! panel. Panels own only UI state and return `#[must_use]` commands that the App applies
//! after drawing. With no project given the workbench opens the built-in demo, rendering it
//! on first run.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use egui::{Color32, Key, KeyboardShortcut, Modifiers};

pub mod calibrate;
mod demo;
pub mod document;
pub mod files;
pub mod frame_worker;
pub mod jobs;
pub mod new_project;
mod overview;
pub mod pose;
pub mod silhouettes;
pub mod skin_learn;
mod tour;
pub mod track;
pub mod viewport;
pub mod views;
pub mod volume;

pub use document::Document;
use files::{Dialogs, Purpose, Recent};
use frame_worker::{FrameData, FrameWorker, Request};
use jobs::Job;
use viewport::Viewport;
use views::FrameTextures;

/// The autosave side file is written at most this often while there are unsaved changes.
const AUTOSAVE_EVERY: Duration = Duration::from_secs(2);
/// Frame rate of playback when the project does not say.
const DEFAULT_FPS: f64 = 30.0;
/// How often the UI looks for the worker's answer while it is busy.
const WORKER_POLL: Duration = Duration::from_millis(30);

/// Opens the workbench window (blocks until it is closed).
pub fn run(project: Option<PathBuf>, screenshots: Option<PathBuf>) -> anyhow::Result<()> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("voxarm")
            .with_inner_size([1400.0, 860.0]),
        ..Default::default()
    };
    eframe::run_native(
        "voxarm",
        options,
        Box::new(move |cc| {
            let viewport = Viewport::new(cc.wgpu_render_state.as_ref());
            let mut app = WorkbenchApp::new(viewport, Recent::load_user());
            match project {
                Some(path) => app.open_path(&path),
                None => app.open_demo(),
            }
            app.tour = screenshots.map(tour::Tour::new);
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("cannot open the workbench window: {e}"))
}

/// The panels of the central area.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Panel {
    #[default]
    Overview,
    Calibrate,
    Silhouettes,
    Volume,
    Pose,
    Track,
}

impl Panel {
    pub const ALL: [Panel; 6] = [
        Panel::Overview,
        Panel::Calibrate,
        Panel::Silhouettes,
        Panel::Volume,
        Panel::Pose,
        Panel::Track,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Panel::Overview => "Overview",
            Panel::Calibrate => "Calibrate",
            Panel::Silhouettes => "Silhouettes",
            Panel::Volume => "Volume",
            Panel::Pose => "Pose",
            Panel::Track => "Track",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    Info,
    Warning,
    Error,
}

/// The status bar: the last thing that happened, in words.
#[derive(Clone, Debug)]
pub struct Status {
    pub text: String,
    pub level: Level,
}

/// The current frame and playback.
#[derive(Clone, Debug)]
pub struct Timeline {
    pub frame: usize,
    pub playing: bool,
    last_step: Instant,
}

impl Default for Timeline {
    fn default() -> Self {
        Self {
            frame: 0,
            playing: false,
            last_step: Instant::now(),
        }
    }
}

pub struct WorkbenchApp {
    pub doc: Option<Document>,
    /// The studio rendering a project (the demo on first run, or File > New studio project).
    pub studio_job: Option<Job<PathBuf>>,
    pub status: Status,
    pub panel: Panel,
    pub calibrate: calibrate::CalibratePanel,
    pub silhouettes: silhouettes::SilhouettesPanel,
    pub volume: volume::VolumePanel,
    pub pose: pose::PosePanel,
    pub track: track::TrackPanel,
    pub timeline: Timeline,
    worker: FrameWorker,
    /// The last processed frame (possibly of an older generation while the next one runs).
    pub frame_data: Option<FrameData>,
    pub frame_error: Option<String>,
    textures: Option<FrameTextures>,
    dialogs: Dialogs,
    pub recent: Recent,
    /// The "Open path" window's text, while it is open.
    open_path_text: Option<String>,
    /// File > New project from footage.
    pub new_project: new_project::NewProjectWindow,
    last_autosave: Instant,
    /// `--screenshots DIR`: visiting every panel to save a screenshot of each.
    tour: Option<tour::Tour>,
}

impl WorkbenchApp {
    pub fn new(viewport: Viewport, recent: Recent) -> Self {
        Self {
            doc: None,
            studio_job: None,
            status: Status {
                text: "ready".into(),
                level: Level::Info,
            },
            panel: Panel::default(),
            calibrate: calibrate::CalibratePanel::default(),
            silhouettes: silhouettes::SilhouettesPanel::default(),
            volume: volume::VolumePanel::new(viewport),
            pose: pose::PosePanel::default(),
            track: track::TrackPanel::new(),
            timeline: Timeline::default(),
            worker: FrameWorker::start(),
            frame_data: None,
            frame_error: None,
            textures: None,
            dialogs: Dialogs::default(),
            recent,
            open_path_text: None,
            new_project: new_project::NewProjectWindow::default(),
            last_autosave: Instant::now(),
            tour: None,
        }
    }

    /// A workbench on `path` with no GPU view and no recent-projects file (tests).
    pub fn open(path: &Path) -> Self {
        let mut app = Self::new(Viewport::new(None), Recent::default());
        app.open_path(path);
        app
    }

    /// A workbench on the built-in demo with no GPU view (tests).
    pub fn demo() -> Self {
        let mut app = Self::new(Viewport::new(None), Recent::default());
        app.open_demo();
        app
    }

    pub fn set_status(&mut self, level: Level, text: impl Into<String>) {
        self.status = Status {
            text: text.into(),
            level,
        };
    }

    /// Opens a project file (the current one stays open if that fails).
    pub fn open_path(&mut self, path: &Path) {
        match Document::load(path) {
            Ok(doc) => {
                let shown = doc.path.display().to_string();
                if let Some(e) = self.recent.add(&doc.path) {
                    self.set_status(Level::Warning, format!("opened {shown}; recent list: {e}"));
                } else if doc.restore_offer.is_some() {
                    self.set_status(
                        Level::Warning,
                        format!("opened {shown}: it has unsaved changes from an earlier session"),
                    );
                } else {
                    self.set_status(Level::Info, format!("opened {shown}"));
                }
                self.timeline.frame = doc
                    .project
                    .initial_pose
                    .map_or(0, |p| p.frame)
                    .min(doc.project.frame_count.saturating_sub(1));
                self.doc = Some(doc);
                self.frame_data = None;
                self.frame_error = None;
                self.textures = None;
                self.track = track::TrackPanel::new();
                self.pose.forget_project();
                self.worker.reset();
            }
            Err(e) => self.set_status(
                Level::Error,
                format!("cannot open {}: {e:#}", path.display()),
            ),
        }
    }

    /// Opens the built-in demo, rendering it in the background if it is not cached yet.
    pub fn open_demo(&mut self) {
        let Some(dir) = demo::demo_dir() else {
            self.set_status(
                Level::Error,
                "no cache folder on this system: render a demo with `voxarm studio --out DIR` and open it with --project",
            );
            return;
        };
        let path = dir.join("project.json");
        if path.exists() {
            self.open_path(&path);
        } else {
            self.set_status(
                Level::Info,
                format!("rendering the demo into {}", dir.display()),
            );
            self.studio_job = Some(demo::start(dir));
        }
    }

    /// Writes the project atomically (keeping a `.bak`).
    pub fn save(&mut self) {
        let Some(doc) = &mut self.doc else {
            return;
        };
        let result = doc.save();
        let shown = doc.path.display().to_string();
        match result {
            Ok(()) => self.set_status(Level::Info, format!("saved {shown}")),
            Err(e) => self.set_status(
                Level::Error,
                format!("not saved: {e:#}; your changes are still here and in the autosave file"),
            ),
        }
    }

    pub fn save_as(&mut self, path: &Path) {
        let Some(doc) = &mut self.doc else {
            return;
        };
        match doc.save_as(path) {
            Ok(()) => {
                let shown = doc.path.display().to_string();
                let saved = doc.path.clone();
                self.worker.reset();
                let _ = self.recent.add(&saved);
                self.set_status(Level::Info, format!("saved as {shown}"));
            }
            Err(e) => self.set_status(Level::Error, format!("not saved: {e:#}")),
        }
    }

    pub fn undo(&mut self) {
        if let Some(doc) = &mut self.doc
            && doc.undo()
        {
            self.set_status(Level::Info, "undone");
        }
    }

    pub fn redo(&mut self) {
        if let Some(doc) = &mut self.doc
            && doc.redo()
        {
            self.set_status(Level::Info, "redone");
        }
    }

    /// The frame worker has answered for the project as it is now.
    pub fn frame_is_current(&self) -> bool {
        match (&self.doc, &self.frame_data) {
            (Some(doc), Some(d)) => {
                d.generation == doc.frame_generation && d.frame == self.timeline.frame
            }
            _ => false,
        }
    }

    pub fn frame_count(&self) -> usize {
        self.doc.as_ref().map_or(0, |d| d.project.frame_count)
    }

    fn poll_jobs(&mut self) {
        if let Some(job) = &mut self.studio_job
            && let Some(result) = job.take_result()
        {
            self.studio_job = None;
            match result {
                Ok(path) => self.open_path(&path),
                Err(e) => {
                    self.set_status(Level::Error, format!("the studio could not render: {e}"));
                }
            }
        }
        if let Some(doc) = &self.doc
            && let Some(text) = self.track.poll(doc)
        {
            let level = if self.track.error.is_some() {
                Level::Error
            } else {
                Level::Info
            };
            self.set_status(level, text);
        }
        if let Some(doc) = &mut self.doc
            && let Some((level, text)) = self.pose.poll(doc)
        {
            self.set_status(level, text);
        }
        if let Some((purpose, picked)) = self.dialogs.poll() {
            match picked {
                Some(path) => self.picked(purpose, &path),
                None => self.set_status(
                    Level::Warning,
                    "no file chosen (cancelled, or no file dialog on this desktop: use File > Open path...)",
                ),
            }
        }
    }

    fn picked(&mut self, purpose: Purpose, path: &Path) {
        match purpose {
            Purpose::Open => self.open_path(path),
            Purpose::SaveAs => self.save_as(path),
            Purpose::NewStudio => {
                self.studio_job = Some(demo::start(path.to_path_buf()));
            }
            Purpose::ExportHull => self.export_hull(path),
            // The New project window runs its own dialogs.
            Purpose::Footage(..) => {}
            Purpose::ExportTrack(format) => {
                let (Some(doc), Some(run)) = (&self.doc, self.track.primary()) else {
                    return;
                };
                match track::export_run(run, &doc.project, format, path) {
                    Ok(()) => self.set_status(Level::Info, format!("wrote {}", path.display())),
                    Err(e) => self.set_status(Level::Error, format!("not written: {e:#}")),
                }
            }
        }
    }

    fn export_hull(&mut self, path: &Path) {
        let Some(Ok(hull)) = self.frame_data.as_ref().map(|d| &d.hull) else {
            self.set_status(Level::Warning, "no carved volume to export yet");
            return;
        };
        let mesh = crate::engine::hull_export::surface_mesh(&hull.grid, &hull.set);
        match crate::engine::hull_export::write_mesh_ply(path, &mesh, Default::default()) {
            Ok(()) => self.set_status(Level::Info, format!("wrote {}", path.display())),
            Err(e) => self.set_status(Level::Error, format!("not written: {e}")),
        }
    }

    /// Asks the worker for the current frame when what it has is stale; takes its answer.
    fn pump_worker(&mut self, ctx: &egui::Context) {
        if let Some(answer) = self.worker.poll() {
            match answer.result {
                Ok(data) => {
                    self.textures = Some(FrameTextures::new(ctx, &data));
                    self.frame_error = match &data.hull {
                        Err(e) => Some(e.clone()),
                        Ok(_) if !data.faults.is_empty() => Some(format!(
                            "carved without {}",
                            frame_worker::faults_text(&data.faults)
                        )),
                        Ok(_) => None,
                    };
                    self.frame_data = Some(data);
                }
                Err(e) => {
                    self.frame_error = Some(e);
                    self.frame_data = None;
                    self.textures = None;
                }
            }
        }
        let Some(doc) = &self.doc else {
            return;
        };
        if doc.project.frame_count == 0 {
            return;
        }
        // Keyed by the frame generation: a pose, model or fit edit keeps the volume.
        let wanted = (doc.frame_generation, self.timeline.frame);
        let have = self.frame_data.as_ref().map(|d| (d.generation, d.frame));
        if have != Some(wanted) {
            self.worker.request(Request {
                project: doc.project.clone(),
                path: doc.path.clone(),
                frame: self.timeline.frame,
                generation: doc.frame_generation,
            });
        }
        if self.worker.is_busy() {
            ctx.request_repaint_after(WORKER_POLL);
        }
    }

    fn autosave(&mut self) {
        if self.last_autosave.elapsed() < AUTOSAVE_EVERY {
            return;
        }
        self.last_autosave = Instant::now();
        if let Some(doc) = &mut self.doc
            && let Err(e) = doc.autosave()
        {
            self.status = Status {
                text: format!("autosave failed: {e:#}"),
                level: Level::Warning,
            };
        }
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        let undo = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
        let redo = KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
        let redo_y = KeyboardShortcut::new(Modifiers::COMMAND, Key::Y);
        let save = KeyboardShortcut::new(Modifiers::COMMAND, Key::S);
        // Redo first: Ctrl+Shift+Z also matches a plain Ctrl+Z check.
        if ctx.input_mut(|i| i.consume_shortcut(&redo) || i.consume_shortcut(&redo_y)) {
            self.redo();
        }
        if ctx.input_mut(|i| i.consume_shortcut(&undo)) {
            self.undo();
        }
        if ctx.input_mut(|i| i.consume_shortcut(&save)) {
            self.save();
        }
    }

    fn step_playback(&mut self, ctx: &egui::Context) {
        if !self.timeline.playing {
            return;
        }
        let count = self.frame_count();
        let fps = self
            .doc
            .as_ref()
            .and_then(|d| d.project.fps)
            .unwrap_or(DEFAULT_FPS);
        let period = Duration::from_secs_f64(1.0 / fps.max(1.0));
        // Never run ahead of the worker: each shown frame is a processed frame.
        if self.timeline.last_step.elapsed() >= period
            && (self.frame_is_current() || self.panel == Panel::Track)
        {
            self.timeline.last_step = Instant::now();
            if self.timeline.frame + 1 >= count {
                self.timeline.playing = false;
            } else {
                self.timeline.frame += 1;
            }
        }
        ctx.request_repaint_after(period / 2);
    }
}

mod shell;

impl eframe::App for WorkbenchApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.poll_jobs();
        if let Some(doc) = &mut self.doc
            && doc.poll_solve()
        {
            // A refined solve runs off the UI thread; look again until it lands.
            ctx.request_repaint_after(WORKER_POLL);
        }
        if self.pose.auto_job.is_some() {
            // Collect the automatic pose even when the Pose panel is not shown.
            ctx.request_repaint_after(jobs::PROGRESS_REPAINT);
        }
        self.shortcuts(&ctx);
        self.step_playback(&ctx);
        self.pump_worker(&ctx);
        self.autosave();
        self.top_bar_ui(ui);
        self.status_bar_ui(ui);
        if self.doc.is_some() && self.studio_job.is_none() {
            self.timeline_ui(ui);
        }
        self.restore_offer_ui(&ctx);
        self.open_path_ui(&ctx);
        if let new_project::Command::Open(path, notes) = self.new_project.ui(&ctx) {
            self.open_path(&path);
            if self.doc.is_some() && !notes.is_empty() {
                self.set_status(Level::Warning, format!("new project: {}", notes.join("; ")));
            }
        }
        self.central_ui(ui);
        if let Some(mut tour) = self.tour.take() {
            let done = tour.step(self, &ctx);
            if done {
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            } else {
                self.tour = Some(tour);
            }
        }
    }
}

/// The colour of a status line.
fn level_colour(level: Level, ui: &egui::Ui) -> Color32 {
    match level {
        Level::Info => ui.visuals().text_color(),
        Level::Warning => ui.visuals().warn_fg_color,
        Level::Error => ui.visuals().error_fg_color,
    }
}
