//! File > New project from footage: the workbench side of `voxarm new`. One row per camera
//! (a folder of numbered frames, a video or an image, with optional background and
//! calibration shots), or one quad-split source with a camera per quadrant; a preview of each
//! camera's first frame; Create runs [`footage::create`] on a worker thread (a video is decoded
//! there, with progress) and opens the new project.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, channel};

use super::files::{Dialogs, Purpose, Slot};
use super::jobs::Job;
use crate::engine::footage::{self, CameraSource, NewProject, QuadLayout};

/// Width of a preview thumbnail, points.
const PREVIEW_WIDTH: f32 = 160.0;
/// Text fields' width, points.
const PATH_WIDTH: f32 = 300.0;

#[derive(Clone, Debug, Default)]
pub struct CameraRow {
    pub name: String,
    pub source: String,
    pub background: String,
    pub calibration: String,
    /// A folder of chessboard pictures for the lens (`voxarm intrinsics`).
    pub board: String,
}

enum Preview {
    Loading(Receiver<Result<Option<egui::ColorImage>, String>>),
    Ready(egui::TextureHandle),
    Video,
    Failed(String),
}

/// What the App should do after the window was drawn.
#[must_use]
pub enum Command {
    None,
    /// The project was made and saved here: open it, and tell the user the notes (frames left
    /// out, median backgrounds).
    Open(PathBuf, Vec<String>),
}

pub struct NewProjectWindow {
    pub open: bool,
    pub rows: Vec<CameraRow>,
    pub quad: bool,
    pub quad_source: String,
    pub quad_names: [String; 4],
    pub quad_border_px: u32,
    pub quad_background: String,
    pub quad_calibration: String,
    /// The project file to write.
    pub out: String,
    pub replace: bool,
    pub fps: String,
    /// Calibration target file; empty: the built-in 50 cm cube.
    pub target: String,
    pub job: Option<Job<(PathBuf, Vec<String>)>>,
    pub error: Option<String>,
    dialogs: Dialogs,
    previews: HashMap<String, Preview>,
}

impl Default for NewProjectWindow {
    /// Four camera rows, named as the paper's rig.
    fn default() -> Self {
        let names = ["front", "left", "right", "back"].map(String::from);
        Self {
            open: false,
            rows: names
                .iter()
                .map(|n| CameraRow {
                    name: n.clone(),
                    ..CameraRow::default()
                })
                .collect(),
            quad: false,
            quad_source: String::new(),
            quad_names: names,
            quad_border_px: 0,
            quad_background: String::new(),
            quad_calibration: String::new(),
            out: String::new(),
            replace: false,
            fps: String::new(),
            target: String::new(),
            job: None,
            error: None,
            dialogs: Dialogs::default(),
            previews: HashMap::new(),
        }
    }
}

fn optional(text: &str) -> Option<PathBuf> {
    let t = text.trim();
    (!t.is_empty()).then(|| PathBuf::from(t))
}

impl NewProjectWindow {
    /// The engine's description of what the fields say.
    pub fn spec(&self) -> Result<NewProject, String> {
        let out = self.out.trim();
        if out.is_empty() {
            return Err("choose where the project goes (a folder or a .json file)".into());
        }
        let project_path = footage::project_file(Path::new(out));
        let fps = match self.fps.trim() {
            "" => None,
            t => match t.parse::<f64>() {
                Ok(f) if f.is_finite() && f > 0.0 => Some(f),
                _ => return Err(format!("frames per second '{t}' is not a positive number")),
            },
        };
        let (cameras, quad) = if self.quad {
            let cameras = self.quad_names.clone().map(|n| {
                let n = n.trim().to_string();
                (!n.is_empty() && n != "-").then_some(n)
            });
            let quad = QuadLayout {
                source: PathBuf::from(self.quad_source.trim()),
                cameras,
                border_px: self.quad_border_px,
                background: optional(&self.quad_background),
                calibration: optional(&self.quad_calibration),
            };
            (Vec::new(), Some(quad))
        } else {
            let cameras = self
                .rows
                .iter()
                .filter(|r| !r.source.trim().is_empty())
                .map(|r| CameraSource {
                    name: r.name.trim().to_string(),
                    path: PathBuf::from(r.source.trim()),
                    background: optional(&r.background),
                    calibration: optional(&r.calibration),
                    board: optional(&r.board),
                })
                .collect();
            (cameras, None)
        };
        Ok(NewProject {
            project_path,
            name: None,
            cameras,
            quad,
            target: optional(&self.target),
            fps,
        })
    }

    /// How the preview of `source` stands: "loading", "ready", "video" or the error.
    pub fn preview_state(&self, source: &str) -> Option<String> {
        Some(match self.previews.get(source.trim())? {
            Preview::Loading(_) => "loading".into(),
            Preview::Ready(_) => "ready".into(),
            Preview::Video => "video".into(),
            Preview::Failed(e) => e.clone(),
        })
    }

    /// Starts making the project on a worker thread.
    pub fn create(&mut self) {
        self.error = None;
        let spec = match self.spec() {
            Ok(spec) => spec,
            Err(e) => {
                self.error = Some(e);
                return;
            }
        };
        if spec.project_path.exists() && !self.replace {
            self.error = Some(format!(
                "{} exists already; tick \"Replace\" to overwrite it (the old file is kept as .bak)",
                spec.project_path.display()
            ));
            return;
        }
        self.job = Some(Job::start("making the project", move |ctx| {
            let report = footage::create(
                &spec,
                &|_, share| ctx.progress((share * 100.0) as usize, 100),
                ctx.cancel_flag(),
            )
            .map_err(|e| e.to_string())?;
            report
                .project
                .save(&spec.project_path)
                .map_err(|e| e.to_string())?;
            Ok((spec.project_path.clone(), report.notes))
        }));
    }

    pub fn ui(&mut self, ctx: &egui::Context) -> Command {
        let mut command = Command::None;
        if let Some((Purpose::Footage(slot, _), Some(path))) = self.dialogs.poll() {
            *self.slot_text(slot) = path.display().to_string();
        }
        if let Some(job) = &mut self.job
            && let Some(result) = job.take_result()
        {
            self.job = None;
            match result {
                Ok((path, notes)) => {
                    self.open = false;
                    command = Command::Open(path, notes);
                }
                Err(e) => self.error = Some(e),
            }
        }
        let mut open = self.open;
        egui::Window::new("New project from footage")
            .open(&mut open)
            .collapsible(false)
            .default_width(720.0)
            .show(ctx, |ui| self.window_ui(ui));
        self.open = open && self.open;
        command
    }

    fn slot_text(&mut self, slot: Slot) -> &mut String {
        match slot {
            Slot::Source(i) => &mut self.rows[i].source,
            Slot::Background(i) => &mut self.rows[i].background,
            Slot::Calibration(i) => &mut self.rows[i].calibration,
            Slot::Board(i) => &mut self.rows[i].board,
            Slot::QuadSource => &mut self.quad_source,
            Slot::QuadBackground => &mut self.quad_background,
            Slot::QuadCalibration => &mut self.quad_calibration,
            Slot::Out => &mut self.out,
            Slot::Target => &mut self.target,
        }
    }

    /// A path field with buttons for the dialogs it may need.
    fn path_ui(&mut self, ui: &mut egui::Ui, slot: Slot, hint: &str, folder: bool, file: bool) {
        let text = self.slot_text(slot);
        ui.add(
            egui::TextEdit::singleline(text)
                .hint_text(hint)
                .desired_width(PATH_WIDTH),
        );
        if folder && ui.small_button("Folder…").clicked() {
            self.dialogs.open(Purpose::Footage(slot, true), None);
        }
        if file && ui.small_button("File…").clicked() {
            self.dialogs.open(Purpose::Footage(slot, false), None);
        }
    }

    fn window_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.selectable_value(&mut self.quad, false, "A source per camera");
            ui.selectable_value(&mut self.quad, true, "Quad-split (4 cameras in one frame)");
        });
        ui.separator();
        if self.quad {
            self.quad_ui(ui);
        } else {
            self.rows_ui(ui);
        }
        ui.separator();
        ui.horizontal(|ui| {
            ui.label("Project");
            self.path_ui(
                ui,
                Slot::Out,
                "folder for project.json, or a .json file",
                true,
                false,
            );
            ui.checkbox(&mut self.replace, "Replace");
        });
        ui.horizontal(|ui| {
            ui.label("Calibration target");
            self.path_ui(
                ui,
                Slot::Target,
                "target .json (empty: the 50 cm cube)",
                false,
                true,
            );
        });
        ui.horizontal(|ui| {
            ui.label("Frames per second");
            ui.add(
                egui::TextEdit::singleline(&mut self.fps)
                    .hint_text("the video's")
                    .desired_width(60.0),
            );
        });
        if let Some(e) = &self.error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
        match &self.job {
            Some(job) => job.progress_ui(ui, "%"),
            None => {
                if ui.button("Create").clicked() {
                    self.create();
                }
            }
        }
    }

    fn rows_ui(&mut self, ui: &mut egui::Ui) {
        ui.label("Each camera: a folder of numbered frames (PNG/JPEG/TIFF/BMP), a video (decoded with ffmpeg) or one image. Empty rows are left out.");
        for i in 0..self.rows.len() {
            ui.horizontal(|ui| {
                ui.vertical(|ui| {
                    ui.horizontal(|ui| {
                        ui.add(
                            egui::TextEdit::singleline(&mut self.rows[i].name)
                                .hint_text("camera name")
                                .desired_width(70.0),
                        );
                        self.path_ui(ui, Slot::Source(i), "frames folder or video", true, true);
                    });
                    ui.horizontal(|ui| {
                        ui.add_space(78.0);
                        self.path_ui(
                            ui,
                            Slot::Background(i),
                            "background image (optional)",
                            false,
                            true,
                        );
                    });
                    ui.horizontal(|ui| {
                        ui.add_space(78.0);
                        self.path_ui(
                            ui,
                            Slot::Calibration(i),
                            "calibration image (optional)",
                            false,
                            true,
                        );
                    });
                    ui.horizontal(|ui| {
                        ui.add_space(78.0);
                        self.path_ui(
                            ui,
                            Slot::Board(i),
                            "chessboard pictures folder (optional, for the lens)",
                            true,
                            false,
                        );
                    });
                });
                let (name, source) = (self.rows[i].name.clone(), self.rows[i].source.clone());
                self.preview_ui(ui, &name, &source);
            });
            ui.add_space(4.0);
        }
        if ui.button("Add a camera").clicked() {
            let name = format!("camera{}", self.rows.len() + 1);
            self.rows.push(CameraRow {
                name,
                ..CameraRow::default()
            });
        }
    }

    fn quad_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.label("Source");
            self.path_ui(
                ui,
                Slot::QuadSource,
                "folder of quad frames, or a video",
                true,
                true,
            );
        });
        egui::Grid::new("quad_names").show(ui, |ui| {
            for (q, label) in ["top-left", "top-right", "bottom-left", "bottom-right"]
                .iter()
                .enumerate()
            {
                ui.label(*label);
                ui.add(
                    egui::TextEdit::singleline(&mut self.quad_names[q])
                        .hint_text("- for none")
                        .desired_width(90.0),
                );
                if q % 2 == 1 {
                    ui.end_row();
                }
            }
        });
        ui.horizontal(|ui| {
            ui.label("Border to cut from each quadrant");
            ui.add(
                egui::DragValue::new(&mut self.quad_border_px)
                    .range(0..=200)
                    .suffix(" px"),
            );
        });
        ui.horizontal(|ui| {
            ui.label("Background");
            self.path_ui(
                ui,
                Slot::QuadBackground,
                "quad image of the empty scene (optional)",
                false,
                true,
            );
        });
        ui.horizontal(|ui| {
            ui.label("Calibration");
            self.path_ui(
                ui,
                Slot::QuadCalibration,
                "quad image of the cube (optional)",
                false,
                true,
            );
        });
        let source = self.quad_source.clone();
        self.preview_ui(ui, "quad", &source);
    }

    /// The first frame of a source as a thumbnail, read on a worker thread.
    fn preview_ui(&mut self, ui: &mut egui::Ui, camera: &str, source: &str) {
        let source = source.trim();
        if source.is_empty() {
            ui.allocate_space(egui::vec2(PREVIEW_WIDTH, 10.0));
            return;
        }
        let key = source.to_string();
        let entry = self.previews.entry(key.clone()).or_insert_with(|| {
            let (tx, rx) = channel();
            let (camera, path) = (camera.to_string(), PathBuf::from(source));
            let ctx = ui.ctx().clone();
            std::thread::spawn(move || {
                let _ = tx.send(load_preview(&camera, &path));
                ctx.request_repaint();
            });
            Preview::Loading(rx)
        });
        if let Preview::Loading(rx) = entry
            && let Ok(result) = rx.try_recv()
        {
            *entry = match result {
                Ok(Some(image)) => Preview::Ready(ui.ctx().load_texture(
                    format!("preview/{key}"),
                    image,
                    egui::TextureOptions::LINEAR,
                )),
                Ok(None) => Preview::Video,
                Err(e) => Preview::Failed(e),
            };
        }
        match entry {
            Preview::Loading(_) => {
                ui.spinner();
            }
            Preview::Ready(texture) => {
                let size = texture.size_vec2();
                let scale = PREVIEW_WIDTH / size.x.max(1.0);
                ui.image((texture.id(), size * scale));
            }
            Preview::Video => {
                ui.weak("video: its frames are decoded on Create");
            }
            Preview::Failed(e) => {
                ui.colored_label(ui.visuals().warn_fg_color, e.as_str());
            }
        }
    }
}

/// The first frame of a source, shrunk to a thumbnail.
fn load_preview(camera: &str, path: &Path) -> Result<Option<egui::ColorImage>, String> {
    let Some(file) = footage::first_frame_file(camera, path).map_err(|e| e.to_string())? else {
        return Ok(None);
    };
    let image = image::open(&file).map_err(|e| format!("cannot read {}: {e}", file.display()))?;
    let thumb = image
        .thumbnail(2 * PREVIEW_WIDTH as u32, 2 * PREVIEW_WIDTH as u32)
        .to_rgba8();
    let size = [thumb.width() as usize, thumb.height() as usize];
    Ok(Some(egui::ColorImage::from_rgba_unmultiplied(
        size,
        thumb.as_raw(),
    )))
}
