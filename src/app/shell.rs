//! The workbench's frame around the panels: menu and tool bar, the panel selector, the
//! timeline, the status bar, the autosave-restore offer, and the central area that shows the
//! chosen panel and applies what it asks for.

use super::files::Purpose;
use super::{Level, Panel, WorkbenchApp, demo, level_colour, pose, track};
use crate::engine::change::Change;

impl WorkbenchApp {
    pub(super) fn top_bar_ui(&mut self, ui: &mut egui::Ui) {
        egui::Panel::top("top_bar").show(ui, |ui| {
            egui::MenuBar::new().ui(ui, |ui| {
                self.file_menu_ui(ui);
                ui.menu_button("Edit", |ui| {
                    let (can_undo, can_redo) = self
                        .doc
                        .as_ref()
                        .map_or((false, false), |d| (d.can_undo(), d.can_redo()));
                    if ui
                        .add_enabled(can_undo, egui::Button::new("Undo  (Ctrl+Z)"))
                        .clicked()
                    {
                        self.undo();
                    }
                    if ui
                        .add_enabled(can_redo, egui::Button::new("Redo  (Ctrl+Shift+Z)"))
                        .clicked()
                    {
                        self.redo();
                    }
                });
            });
            ui.horizontal(|ui| {
                ui.heading("voxarm");
                ui.separator();
                let Some(doc) = &self.doc else {
                    ui.label("No project open");
                    return;
                };
                let (can_undo, can_redo, dirty) = (doc.can_undo(), doc.can_redo(), doc.is_dirty());
                let name = doc.project.name.clone();
                let path = doc.path.display().to_string();
                let camera = doc
                    .project
                    .cameras
                    .get(self.calibrate.camera)
                    .map(|c| c.name.clone())
                    .unwrap_or_default();
                if ui.button("Save").clicked() {
                    self.save();
                }
                if ui
                    .add_enabled(can_undo, egui::Button::new("Undo"))
                    .clicked()
                {
                    self.undo();
                }
                if ui
                    .add_enabled(can_redo, egui::Button::new("Redo"))
                    .clicked()
                {
                    self.redo();
                }
                ui.separator();
                for panel in Panel::ALL {
                    ui.selectable_value(&mut self.panel, panel, panel.name());
                }
                ui.separator();
                ui.label(format!(
                    "{name}{}  ·  frame {}  ·  camera {camera}",
                    if dirty { " (unsaved)" } else { "" },
                    self.timeline.frame
                ))
                .on_hover_text(path);
            });
        });
    }

    fn file_menu_ui(&mut self, ui: &mut egui::Ui) {
        ui.menu_button("File", |ui| {
            let start_dir = self
                .doc
                .as_ref()
                .and_then(|d| d.path.parent().map(std::path::Path::to_path_buf));
            if ui.button("New project from footage...").clicked() {
                self.new_project.open = true;
            }
            if ui.button("New studio project...").clicked() {
                self.dialogs.open(Purpose::NewStudio, start_dir.clone());
            }
            if ui.button("Open...").clicked() {
                self.dialogs.open(Purpose::Open, start_dir.clone());
            }
            if ui.button("Open path...").clicked() {
                self.open_path_text = Some(String::new());
            }
            if ui.button("Open the demo").clicked() {
                self.open_demo();
            }
            ui.menu_button("Recent", |ui| {
                if self.recent.paths.is_empty() {
                    ui.weak("(none yet)");
                }
                let mut chosen = None;
                for p in &self.recent.paths {
                    if ui.button(p.display().to_string()).clicked() {
                        chosen = Some(p.clone());
                    }
                }
                if let Some(p) = chosen {
                    self.open_path(&p);
                }
            });
            ui.separator();
            let open = self.doc.is_some();
            if ui
                .add_enabled(open, egui::Button::new("Save  (Ctrl+S)"))
                .clicked()
            {
                self.save();
            }
            if ui
                .add_enabled(open, egui::Button::new("Save As..."))
                .clicked()
            {
                self.dialogs.open(Purpose::SaveAs, start_dir.clone());
            }
            if ui
                .add_enabled(open, egui::Button::new("Export hull (PLY)..."))
                .clicked()
            {
                self.dialogs.open(Purpose::ExportHull, start_dir);
            }
        });
    }

    pub(super) fn status_bar_ui(&mut self, ui: &mut egui::Ui) {
        egui::Panel::bottom("status_bar").show(ui, |ui| {
            ui.horizontal(|ui| {
                let colour = level_colour(self.status.level, ui);
                ui.colored_label(colour, &self.status.text);
                if let Some(e) = &self.frame_error {
                    ui.separator();
                    ui.colored_label(
                        ui.visuals().warn_fg_color,
                        format!("frame {}: {e}", self.timeline.frame),
                    );
                } else if self.worker.is_busy() {
                    ui.separator();
                    ui.weak(format!("processing frame {}...", self.timeline.frame));
                }
            });
        });
    }

    pub(super) fn timeline_ui(&mut self, ui: &mut egui::Ui) {
        let count = self.frame_count();
        if count == 0 {
            return;
        }
        egui::Panel::bottom("timeline").show(ui, |ui| {
            ui.horizontal(|ui| {
                let t = &mut self.timeline;
                if ui.button("|<").on_hover_text("First frame").clicked() {
                    t.frame = 0;
                }
                if ui.button("<").on_hover_text("Previous frame").clicked() {
                    t.frame = t.frame.saturating_sub(1);
                }
                let label = if t.playing { "Pause" } else { "Play" };
                if ui.button(label).clicked() {
                    t.playing = !t.playing;
                    if t.playing && t.frame + 1 >= count {
                        t.frame = 0;
                    }
                }
                if ui.button(">").on_hover_text("Next frame").clicked() {
                    t.frame = (t.frame + 1).min(count - 1);
                }
                if ui.button(">|").on_hover_text("Last frame").clicked() {
                    t.frame = count - 1;
                }
                let width = (ui.available_width() - 120.0).max(100.0);
                ui.spacing_mut().slider_width = width;
                ui.add(egui::Slider::new(&mut t.frame, 0..=count - 1).text(format!("of {count}")));
            });
        });
    }

    pub(super) fn restore_offer_ui(&mut self, ctx: &egui::Context) {
        let Some(doc) = &mut self.doc else {
            return;
        };
        if doc.restore_offer.is_none() {
            return;
        }
        let mut choice = None;
        egui::Window::new("Restore unsaved changes?")
            .collapsible(false)
            .resizable(false)
            .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
            .show(ctx, |ui| {
                ui.label(format!(
                    "{} has an autosave with changes that were never saved (the workbench was closed or crashed).",
                    doc.path.display()
                ));
                ui.horizontal(|ui| {
                    if ui.button("Restore them").clicked() {
                        choice = Some(true);
                    }
                    if ui.button("Discard them").clicked() {
                        choice = Some(false);
                    }
                });
            });
        match choice {
            Some(true) => {
                doc.restore_autosave();
                self.set_status(
                    Level::Info,
                    "restored the autosaved changes (Undo takes them back)",
                );
            }
            Some(false) => {
                doc.discard_autosave();
                self.set_status(Level::Info, "discarded the autosaved changes");
            }
            None => {}
        }
    }

    pub(super) fn open_path_ui(&mut self, ctx: &egui::Context) {
        let Some(text) = &mut self.open_path_text else {
            return;
        };
        let mut open = None;
        let mut close = false;
        egui::Window::new("Open path")
            .collapsible(false)
            .show(ctx, |ui| {
                ui.label("Path of a project.json:");
                let edit = ui.add(egui::TextEdit::singleline(text).desired_width(420.0));
                let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
                ui.horizontal(|ui| {
                    if ui.button("Open").clicked() || enter {
                        open = Some(std::path::PathBuf::from(text.trim()));
                    }
                    if ui.button("Cancel").clicked() {
                        close = true;
                    }
                });
            });
        if let Some(path) = open {
            self.open_path_text = None;
            self.open_path(&path);
        } else if close {
            self.open_path_text = None;
        }
    }

    pub(super) fn central_ui(&mut self, ui: &mut egui::Ui) {
        egui::CentralPanel::default().show(ui, |ui| {
            if let Some(job) = &self.studio_job {
                demo::ui(job, ui);
                return;
            }
            if self.doc.is_none() {
                ui.heading("No project open");
                ui.label("File > Open..., File > Open the demo, or start with `voxarm --project PATH/project.json`.");
                return;
            }
            self.panel_ui(ui);
        });
    }

    fn status_text(&self) -> String {
        match (&self.frame_error, self.worker.is_busy()) {
            (Some(e), _) => e.clone(),
            (None, true) => format!("processing frame {}...", self.timeline.frame),
            (None, false) => String::new(),
        }
    }

    fn panel_ui(&mut self, ui: &mut egui::Ui) {
        let status = self.status_text();
        let Some(doc) = self.doc.as_mut() else {
            return;
        };
        let data = self.frame_data.as_ref();
        let textures = self.textures.as_ref();
        let frame = self.timeline.frame;
        let ctx = PanelContext {
            doc,
            data,
            textures,
            frame,
            status: &status,
        };
        let command = match self.panel {
            Panel::Overview => match super::overview::ui(ui, &ctx, &self.track) {
                Some(panel) => PanelCommand::Open(panel),
                None => return,
            },
            Panel::Calibrate => PanelCommand::Calibrate(self.calibrate.ui(ui, &ctx)),
            Panel::Silhouettes => PanelCommand::Silhouettes(self.silhouettes.ui(ui, &ctx)),
            Panel::Volume => PanelCommand::Volume(self.volume.ui(ui, &ctx)),
            Panel::Pose => PanelCommand::Pose(self.pose.ui(ui, &ctx, &mut self.volume)),
            Panel::Track => PanelCommand::Track(self.track.ui(ui, &ctx, &mut self.volume)),
        };
        self.apply(command);
    }

    /// Applies what a panel asked for: the one place a panel's command changes the project,
    /// the timeline, the dialogs or the status line.
    fn apply(&mut self, command: PanelCommand) {
        let Some(doc) = self.doc.as_mut() else {
            return;
        };
        let data = self.frame_data.as_ref();
        match command {
            PanelCommand::Open(panel) => self.panel = panel,
            PanelCommand::Calibrate(command) => command.apply(doc),
            PanelCommand::Silhouettes(command) => command.apply(doc),
            PanelCommand::Volume(command) => command.apply(doc),
            PanelCommand::Pose(pose::Command::Auto) => {
                let (level, text) = match self.pose.start_auto(doc, data, self.timeline.frame) {
                    Ok(text) => (Level::Info, text),
                    Err(text) => (Level::Warning, text),
                };
                self.status.text = text;
                self.status.level = level;
            }
            PanelCommand::Pose(command) => {
                if let Some(text) = command.apply(doc, data) {
                    self.status.text = text;
                    self.status.level = Level::Info;
                }
            }
            PanelCommand::Track(command) => match command {
                track::Command::None => {}
                track::Command::SetFilter(f) => {
                    doc.edit_as("filter", Change::pose(), |p| p.filter = f);
                }
                track::Command::SetFit(f) => doc.edit_as("fit", Change::pose(), |p| p.fit = f),
                track::Command::GoTo(f) => {
                    self.timeline.frame = f.min(doc.project.frame_count.saturating_sub(1));
                }
                track::Command::Export(format) => {
                    let dir = doc.path.parent().map(std::path::Path::to_path_buf);
                    self.dialogs.open(Purpose::ExportTrack(format), dir);
                }
                track::Command::ExportHull => {
                    let dir = doc.path.parent().map(std::path::Path::to_path_buf);
                    self.dialogs.open(Purpose::ExportHull, dir);
                }
            },
        }
    }
}

/// A command of a panel, applied by [`WorkbenchApp::apply`].
enum PanelCommand {
    /// Show another panel (the Overview's "Open ..." buttons).
    Open(Panel),
    Calibrate(super::calibrate::Command),
    Silhouettes(super::silhouettes::Command),
    Volume(super::volume::Command),
    Pose(pose::Command),
    Track(track::Command),
}

/// A panel's settings column on the left, scrolling, `width` points wide.
pub fn side_column<R>(
    ui: &mut egui::Ui,
    id: &'static str,
    width: f32,
    add: impl FnOnce(&mut egui::Ui) -> R,
) -> R {
    egui::Panel::left(id)
        .default_size(width)
        .show(ui, |ui| egui::ScrollArea::vertical().show(ui, add).inner)
        .inner
}

/// What a panel draws from: the project, the current frame's data and textures, the frame
/// shown and the status text for an image area still waiting.
pub struct PanelContext<'a> {
    pub doc: &'a super::Document,
    pub data: Option<&'a super::frame_worker::FrameData>,
    pub textures: Option<&'a super::views::FrameTextures>,
    pub frame: usize,
    pub status: &'a str,
}
