//! File dialogs off the UI thread, and the list of recent projects.
//!
//! rfd's dialogs block the thread that opens them, so each runs on its own thread and the
//! answer comes back through a channel the App polls. Without a desktop portal (a bare X
//! server) rfd finds no dialog and answers "nothing picked"; File > Open path... takes a
//! typed path instead.
//!
//! Recent projects live in `CONFIG_DIR/voxarm/recent.json` (written atomically).

use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, channel};

use crate::engine::fsutil;

/// Recent projects remembered.
const MAX_RECENT: usize = 10;

/// What a picked path is for.
/// Which field of the New project window a file dialog fills.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    Source(usize),
    Background(usize),
    Calibration(usize),
    Board(usize),
    QuadSource,
    QuadBackground,
    QuadCalibration,
    Out,
    Target,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    Open,
    SaveAs,
    /// A folder to render a new studio project into.
    NewStudio,
    ExportHull,
    ExportTrack(super::track::ExportFormat),
    /// A field of the New project window: a folder (`true`) or a file.
    Footage(Slot, bool),
}

#[derive(Default)]
pub struct Dialogs {
    waiting: Option<(Purpose, Receiver<Option<PathBuf>>)>,
}

impl Dialogs {
    pub fn is_open(&self) -> bool {
        self.waiting.is_some()
    }

    /// Opens the dialog for `purpose` (unless one is open already).
    pub fn open(&mut self, purpose: Purpose, start_dir: Option<PathBuf>) {
        if self.waiting.is_some() {
            return;
        }
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let mut dialog = rfd::FileDialog::new();
            if let Some(dir) = start_dir {
                dialog = dialog.set_directory(dir);
            }
            let picked = match purpose {
                Purpose::Open => dialog
                    .set_title("Open a voxarm project")
                    .add_filter("voxarm project", &["json"])
                    .pick_file(),
                Purpose::SaveAs => dialog
                    .set_title("Save the project as")
                    .add_filter("voxarm project", &["json"])
                    .set_file_name("project.json")
                    .save_file(),
                Purpose::NewStudio => dialog
                    .set_title("Folder for a new studio project")
                    .pick_folder(),
                Purpose::ExportHull => dialog
                    .set_title("Export the hull")
                    .add_filter("PLY mesh", &["ply"])
                    .set_file_name("hull.ply")
                    .save_file(),
                Purpose::Footage(_, true) => dialog.set_title("Choose a folder").pick_folder(),
                Purpose::Footage(_, false) => dialog.set_title("Choose a file").pick_file(),
                Purpose::ExportTrack(format) => dialog
                    .set_title("Export the tracked motion")
                    .add_filter(format.extension(), &[format.extension()])
                    .set_file_name(format!("motion.{}", format.extension()))
                    .save_file(),
            };
            // The App may have gone away meanwhile: nobody is left to tell.
            let _ = tx.send(picked);
        });
        self.waiting = Some((purpose, rx));
    }

    /// The picked path once the dialog closed (`None` inside: cancelled or no dialog).
    pub fn poll(&mut self) -> Option<(Purpose, Option<PathBuf>)> {
        let (purpose, rx) = self.waiting.as_ref()?;
        let purpose = *purpose;
        let answer = match rx.try_recv() {
            Ok(picked) => picked,
            Err(std::sync::mpsc::TryRecvError::Empty) => return None,
            Err(std::sync::mpsc::TryRecvError::Disconnected) => None,
        };
        self.waiting = None;
        Some((purpose, answer))
    }
}

/// The recent projects, newest first, persisted to a file (or not at all, in tests).
#[derive(Default)]
pub struct Recent {
    pub paths: Vec<PathBuf>,
    file: Option<PathBuf>,
}

impl Recent {
    /// The user's list (empty when there is no config folder or no file yet).
    pub fn load_user() -> Self {
        let Some(file) = dirs::config_dir().map(|d| d.join("voxarm").join("recent.json")) else {
            return Self::default();
        };
        let paths = fsutil::read_to_string(&file)
            .ok()
            .and_then(|t| serde_json::from_str::<Vec<PathBuf>>(&t).ok())
            .unwrap_or_default();
        Self {
            paths,
            file: Some(file),
        }
    }

    /// Puts `path` first; returns why the list could not be written, if it could not.
    pub fn add(&mut self, path: &Path) -> Option<String> {
        self.paths.retain(|p| p != path);
        self.paths.insert(0, path.to_path_buf());
        self.paths.truncate(MAX_RECENT);
        let file = self.file.as_ref()?;
        let text = serde_json::to_string_pretty(&self.paths).unwrap_or_default();
        if let Some(dir) = file.parent()
            && let Err(e) = std::fs::create_dir_all(dir)
        {
            return Some(format!("cannot create {}: {e}", dir.display()));
        }
        fsutil::write_atomic(file, text.as_bytes())
            .err()
            .map(|e| e.to_string())
    }
}
