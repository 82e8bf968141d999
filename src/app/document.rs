//! The open project as the workbench holds it: the project itself, what is derived from it
//! (each camera's solve from its clicks), the undo history, and the autosave side file.
//!
//! Every edit goes through [`Document::edit`], which records the project as it was before,
//! so Undo/Redo covers clicks, thresholds, grid, model and pose alike. Edits with the same
//! key in quick succession (one slider drag) form one undo step.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use crate::engine::calib::{
    CalibConfig, CalibError, CalibReport, Correspondence, Intrinsics, calibrate_camera,
};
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

/// How long an edit waits for its camera's solve before leaving it to a later frame: a DLT
/// solve (under a millisecond) lands at once, a refined one does not hold the UI.
const SOLVE_WAIT: Duration = Duration::from_millis(4);

/// What one camera's solve was made from, to drop a result an edit has made stale.
#[derive(Clone)]
struct SolveInput {
    camera: usize,
    name: String,
    image_size_px: [u32; 2],
    correspondences: Vec<Correspondence>,
    config: CalibConfig,
    intrinsics: Option<Intrinsics>,
}

struct PendingSolve {
    inputs: Vec<SolveInput>,
    results: mpsc::Receiver<Vec<Result<CalibReport, CalibError>>>,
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
    /// The solve running off the UI thread, and the cameras waiting for the next one.
    solving: Option<PendingSolve>,
    queued: Vec<usize>,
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
            solving: None,
            queued: Vec::new(),
            undo: Vec::new(),
            redo: Vec::new(),
            last_edit: None,
            autosaved_generation: 0,
            restore_offer,
        };
        doc.solve_all();
        doc.finish_solves();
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

    /// Solves the cameras `which` again (the others keep their solve) on a thread of its own:
    /// a refined solve with leave-one-out residuals takes ~60 ms a camera, too long for the
    /// UI thread. A solve that ends within [`SOLVE_WAIT`] (a DLT: under a millisecond) lands
    /// at once; a longer one lands through [`Document::poll_solve`] on a later frame.
    fn solve_some(&mut self, which: &[usize]) {
        self.calibration
            .resize_with(self.project.cameras.len(), || {
                Err("not solved yet".to_string())
            });
        for &i in which {
            if !self.queued.contains(&i) {
                self.queued.push(i);
            }
        }
        self.start_solve();
        self.wait_solve(SOLVE_WAIT);
    }

    /// Starts solving the queued cameras unless a solve is running.
    fn start_solve(&mut self) {
        if self.solving.is_some() || self.queued.is_empty() {
            return;
        }
        let config = self.project.calibration;
        let inputs: Vec<SolveInput> = std::mem::take(&mut self.queued)
            .into_iter()
            .filter_map(|i| {
                let cam = self.project.cameras.get(i)?;
                Some(SolveInput {
                    camera: i,
                    name: cam.name.clone(),
                    image_size_px: cam.image_size_px,
                    correspondences: cam.correspondences.clone(),
                    config,
                    intrinsics: cam.intrinsics,
                })
            })
            .collect();
        let (send, results) = mpsc::channel();
        let (work, target) = (inputs.clone(), self.target.clone());
        std::thread::spawn(move || {
            let solved: Vec<_> = work
                .iter()
                .map(|w| {
                    calibrate_camera(
                        &w.name,
                        w.image_size_px,
                        &target,
                        &w.correspondences,
                        &w.config,
                        w.intrinsics.as_ref(),
                    )
                })
                .collect();
            // The document may be gone (the project closed): nothing waits for the result.
            let _ = send.send(solved);
        });
        self.solving = Some(PendingSolve { inputs, results });
    }

    /// Waits up to `budget` for the running solve and takes its result. Returns whether a
    /// solve landed.
    fn wait_solve(&mut self, budget: Duration) -> bool {
        let Some(pending) = &self.solving else {
            return false;
        };
        let solved = match pending.results.recv_timeout(budget) {
            Ok(solved) => solved,
            Err(mpsc::RecvTimeoutError::Timeout) => return false,
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                // The solver thread panicked: say so on its cameras rather than wait for ever.
                let inputs = self.solving.take().map(|p| p.inputs).unwrap_or_default();
                for w in inputs {
                    self.calibration[w.camera] =
                        Err("the solver failed; edit a click to solve again".into());
                }
                return true;
            }
        };
        let Some(PendingSolve { inputs, .. }) = self.solving.take() else {
            return false;
        };
        let mut moved = false;
        for (w, result) in inputs.into_iter().zip(solved) {
            // An edit made while it ran queued the camera again; a stale result is dropped.
            let current = self.project.cameras.get(w.camera).is_some_and(|cam| {
                cam.name == w.name
                    && cam.image_size_px == w.image_size_px
                    && cam.correspondences == w.correspondences
                    && cam.intrinsics == w.intrinsics
            }) && self.project.calibration == w.config;
            if !current {
                continue;
            }
            if let Ok(r) = &result {
                moved |= self.project.cameras[w.camera].store_solve(r);
            }
            self.calibration[w.camera] = result.map_err(|e| e.to_string());
        }
        if moved {
            self.frame_generation += 1;
        }
        self.generation += 1;
        self.start_solve();
        true
    }

    /// Takes a finished solve (call once a UI frame). Returns whether one is still running,
    /// so the caller keeps repainting until it lands.
    pub fn poll_solve(&mut self) -> bool {
        self.wait_solve(Duration::ZERO);
        self.solving.is_some()
    }

    /// Whether camera `camera`'s solve is running or waiting to run.
    pub fn is_solving(&self, camera: usize) -> bool {
        self.queued.contains(&camera)
            || self
                .solving
                .as_ref()
                .is_some_and(|p| p.inputs.iter().any(|w| w.camera == camera))
    }

    /// Waits for every running and queued solve (opening a project, tests).
    pub fn finish_solves(&mut self) {
        while self.solving.is_some() {
            self.wait_solve(Duration::from_secs(3600));
        }
    }

    /// Changes the project through `change`, as one undoable step (merged with the previous
    /// step when it has the same `key` and follows within [`MERGE_WINDOW`]).
    /// What the edit touched is found by comparing the projects; a panel that knows it says
    /// so with [`Document::edit_as`].
    pub fn edit(&mut self, key: &str, change: impl FnOnce(&mut Project)) {
        self.edit_with(key, None, change);
    }

    /// [`Document::edit`] for an edit that declares what it touches (`touched`: the section and
    /// the cameras), so only that is redone. Debug builds check the declaration against the
    /// projects.
    pub fn edit_as(&mut self, key: &str, touched: Change, change: impl FnOnce(&mut Project)) {
        self.edit_with(key, Some(touched), change);
    }

    fn edit_with(
        &mut self,
        key: &str,
        declared: Option<Change>,
        change: impl FnOnce(&mut Project),
    ) {
        let before = self.project.clone();
        change(&mut self.project);
        if self.project == before {
            return;
        }
        let touched = match declared {
            Some(declared) => {
                debug_assert!(
                    declared.covers(&Change::between(&before, &self.project)),
                    "edit {key:?} declared {declared:?} but changed {:?}",
                    Change::between(&before, &self.project)
                );
                declared
            }
            None => Change::between(&before, &self.project),
        };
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
