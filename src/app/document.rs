//! The open project as the workbench holds it: the project itself, what is derived from it
//! (each camera's solve from its clicks), the undo history, and the autosave side file.
//!
//! Every edit goes through [`Document::edit`], which records the project as it was before,
//! so Undo/Redo covers clicks, thresholds, grid, model and pose alike. Edits with the same
//! key in quick succession (one slider drag) form one undo step.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::engine::calib::CalibReport;
use crate::engine::change::Change;
use crate::engine::fsutil;
use crate::engine::project::Project;
use crate::engine::studio::truth::Truth;
use crate::engine::target::Target;

/// Edits of the same key closer than this in time merge into one undo step (a slider drag
/// sends one edit per frame).
const MERGE_WINDOW: Duration = Duration::from_millis(800);
/// Undo steps kept; a project is a few kB, so this is at most a few MB.
const MAX_UNDO: usize = 500;

/// The autosave side file of a project: `NAME.json.autosave` beside it.
pub fn autosave_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".autosave");
    path.with_file_name(name)
}

pub struct Document {
    pub path: PathBuf,
    pub project: Project,
    pub target: Target,
    /// Per camera: the solve from its clicks, or why it cannot be solved.
    pub calibration: Vec<Result<CalibReport, String>>,
    /// Ground truth when the project comes from the studio (`truth.json` beside it).
    pub truth: Option<Truth>,
    /// Bumped by every change of `project` (edits, undo, redo).
    pub generation: u64,
    /// Bumped only by the changes the current frame's volume depends on
    /// ([`Change::volume`]): the frame worker's key, so a pose or fit edit does not cut and
    /// carve again.
    pub frame_generation: u64,
    undo: Vec<Project>,
    redo: Vec<Project>,
    last_edit: Option<(String, Instant)>,
    /// The project as last saved (or loaded).
    saved: Project,
    autosaved_generation: u64,
    /// An autosave newer than the project, found on opening: offer to restore it.
    pub restore_offer: Option<Project>,
}

impl Document {
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let path = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
        let project = Project::load(&path)?;
        let target = project.load_target(&path)?;
        let truth = Truth::load(&Project::resolve(&path, Path::new("truth.json"))).ok();
        let restore_offer = Project::load(&autosave_path(&path))
            .ok()
            .filter(|p| *p != project);
        let mut doc = Self {
            path,
            saved: project.clone(),
            project,
            target,
            calibration: Vec::new(),
            truth,
            generation: 0,
            frame_generation: 0,
            undo: Vec::new(),
            redo: Vec::new(),
            last_edit: None,
            autosaved_generation: 0,
            restore_offer,
        };
        doc.solve_all();
        // The matrices solved from the stored clicks are derived data, not an edit.
        doc.saved = doc.project.clone();
        Ok(doc)
    }

    /// Solves every camera from its clicks; a solved camera's matrix goes into the project
    /// (a camera without enough clicks keeps the matrix it has, e.g. an imported one).
    fn solve_all(&mut self) {
        let all: Vec<usize> = (0..self.project.cameras.len()).collect();
        self.solve_some(&all);
    }

    /// Solves the cameras `which` again (the others keep their solve).
    fn solve_some(&mut self, which: &[usize]) {
        let config = self.project.calibration;
        self.calibration
            .resize_with(self.project.cameras.len(), || {
                Err("not solved yet".to_string())
            });
        for &i in which {
            self.calibration[i] = self
                .project
                .solve_camera(i, &self.target, &config)
                .map_err(|e| e.to_string());
        }
    }

    /// Changes the project through `change`, as one undoable step (merged with the previous
    /// step when it has the same `key` and follows within [`MERGE_WINDOW`]).
    pub fn edit(&mut self, key: &str, change: impl FnOnce(&mut Project)) {
        let before = self.project.clone();
        change(&mut self.project);
        if self.project == before {
            return;
        }
        let touched = Change::between(&before, &self.project);
        self.changed(&before, &touched);
        let now = Instant::now();
        let merge = self
            .last_edit
            .as_ref()
            .is_some_and(|(k, t)| k == key && now.duration_since(*t) < MERGE_WINDOW);
        if !merge {
            self.undo.push(before);
            if self.undo.len() > MAX_UNDO {
                self.undo.remove(0);
            }
        }
        self.redo.clear();
        self.last_edit = Some((key.to_string(), now));
    }

    /// After `project` changed from `before` by `touched`: the cameras whose clicks changed
    /// are solved again, and the frame generation moves when the volume depends on the
    /// change (a solved camera's new matrix included).
    fn changed(&mut self, before: &Project, touched: &Change) {
        self.solve_some(&touched.solve);
        let matrices_moved = self
            .project
            .cameras
            .iter()
            .zip(&before.cameras)
            .any(|(a, b)| a.image_from_world != b.image_from_world || a.distortion != b.distortion);
        if touched.volume || matrices_moved || self.project.cameras.len() != before.cameras.len() {
            self.frame_generation += 1;
        }
        self.generation += 1;
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    pub fn undo(&mut self) -> bool {
        let Some(previous) = self.undo.pop() else {
            return false;
        };
        let touched = Change::between(&self.project, &previous);
        let before = std::mem::replace(&mut self.project, previous);
        self.last_edit = None;
        self.changed(&before, &touched);
        self.redo.push(before);
        true
    }

    pub fn redo(&mut self) -> bool {
        let Some(next) = self.redo.pop() else {
            return false;
        };
        let touched = Change::between(&self.project, &next);
        let before = std::mem::replace(&mut self.project, next);
        self.last_edit = None;
        self.changed(&before, &touched);
        self.undo.push(before);
        true
    }

    /// Unsaved changes exist.
    pub fn is_dirty(&self) -> bool {
        self.project != self.saved
    }

    /// Writes the project atomically (keeping a `.bak`) and drops the autosave.
    pub fn save(&mut self) -> anyhow::Result<()> {
        self.project.save(&self.path)?;
        self.saved = self.project.clone();
        self.remove_autosave();
        Ok(())
    }

    /// Saves under a new name; relative image paths are made absolute so they still resolve.
    pub fn save_as(&mut self, path: &Path) -> anyhow::Result<()> {
        let path = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
        let moved = self.project.with_absolute_paths(&self.path);
        moved.save(&path)?;
        self.remove_autosave();
        self.project = moved;
        self.saved = self.project.clone();
        self.path = path;
        self.generation += 1;
        self.frame_generation += 1;
        Ok(())
    }

    /// Writes the autosave side file when the project changed since the last one.
    pub fn autosave(&mut self) -> anyhow::Result<()> {
        if self.autosaved_generation == self.generation {
            return Ok(());
        }
        self.autosaved_generation = self.generation;
        if self.is_dirty() {
            fsutil::write_atomic(
                &autosave_path(&self.path),
                self.project.to_json().as_bytes(),
            )?;
        }
        Ok(())
    }

    /// Takes the autosaved project found on opening, as an undoable edit.
    pub fn restore_autosave(&mut self) {
        if let Some(restored) = self.restore_offer.take() {
            self.edit("restore autosave", |p| *p = restored);
        }
    }

    pub fn discard_autosave(&mut self) {
        self.restore_offer = None;
        self.remove_autosave();
    }

    fn remove_autosave(&self) {
        // Nothing to remove is the common case; any other failure leaves a stale side file
        // that the next open offers again, which loses nothing.
        let _ = std::fs::remove_file(autosave_path(&self.path));
    }
}
