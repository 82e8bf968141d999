//! A new project from footage: what `voxarm new` and the workbench's "New project" dialog do.
//!
//! The project made has no matrices, no clicks and no initial pose: it is calibrated from
//! clicks on each camera's calibration image, and its first frame is fitted by hand, like any
//! recording. Its carve mode is the occlusion-aware default (see `engine::carve`).

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use super::FootageError;
use super::sources::{CameraFootage, read_cameras};
use crate::engine::io::stored_image_path;
use crate::engine::project::{CameraImages, Project, ProjectCamera};
use crate::engine::target::Target;

/// Quad-split footage: every image holds 4 cameras, one per quadrant.
#[derive(Clone, Debug, PartialEq)]
pub struct QuadLayout {
    /// A folder of numbered quad frames, a video, or one image.
    pub source: PathBuf,
    /// The camera in each quadrant: top-left, top-right, bottom-left, bottom-right (`None`:
    /// an unused quadrant).
    pub cameras: [Option<String>; 4],
    /// Pixels cut from every side of each quadrant (the switcher's borders and labels).
    pub border_px: u32,
    /// A quad image of the empty scene, for every camera's background.
    pub background: Option<PathBuf>,
    /// A quad image of the calibration cube, for every camera's calibration image.
    pub calibration: Option<PathBuf>,
}

/// One camera's footage: a folder of numbered frames, a video file or a single image.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraSource {
    pub name: String,
    pub path: PathBuf,
    pub background: Option<PathBuf>,
    pub calibration: Option<PathBuf>,
    /// A folder of chessboard pictures for the lens (`voxarm intrinsics`).
    pub board: Option<PathBuf>,
}

/// Everything needed to make a project from footage.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NewProject {
    /// The project file to make (its folder holds the video frame cache).
    pub project_path: PathBuf,
    /// Project name (default: the project folder's name).
    pub name: Option<String>,
    pub cameras: Vec<CameraSource>,
    pub quad: Option<QuadLayout>,
    /// Calibration target file (default: the built-in 50 cm cube).
    pub target: Option<PathBuf>,
    pub fps: Option<f64>,
}

/// The project made, and what the user should know about it.
#[derive(Clone, Debug)]
pub struct NewProjectReport {
    pub project: Project,
    /// The number in the file names of the project's frame 0.
    pub first_number: usize,
    /// Things left out or filled in (extra frames, median backgrounds), in words.
    pub notes: Vec<String>,
}

fn spec_err(message: impl Into<String>) -> FootageError {
    FootageError::Spec(message.into())
}

impl NewProject {
    /// The cameras' names, from `cameras` or the quad layout, checked to be usable and unique.
    fn camera_names(&self) -> Result<Vec<String>, FootageError> {
        let names: Vec<String> = match &self.quad {
            Some(_) if !self.cameras.is_empty() => {
                return Err(spec_err(
                    "give either cameras of their own (--camera) or one quad-split source (--quad), not both",
                ));
            }
            Some(quad) => quad.cameras.iter().flatten().cloned().collect(),
            None => self.cameras.iter().map(|c| c.name.clone()).collect(),
        };
        if names.is_empty() {
            return Err(spec_err(
                "no camera given: add --camera NAME=FOLDER_OR_VIDEO for each camera (or --quad with --quad-cameras)",
            ));
        }
        let mut seen = HashSet::new();
        for name in &names {
            if name.trim().is_empty() || name.contains(['/', '\\', '%']) {
                return Err(spec_err(format!(
                    "camera name '{name}' cannot be used: give a non-empty name without / \\ or %"
                )));
            }
            if !seen.insert(name) {
                return Err(spec_err(format!(
                    "camera name '{name}' appears twice; give every camera its own name"
                )));
            }
        }
        Ok(names)
    }

    fn folder(&self) -> PathBuf {
        match self.project_path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        }
    }
}

/// Checks a still image (background, calibration) against the camera's full frame size and
/// returns the path to store.
fn still_image(
    camera: &str,
    what: &'static str,
    path: &Path,
    frame_size: [u32; 2],
    project_path: &Path,
) -> Result<PathBuf, FootageError> {
    let (w, h) = image::image_dimensions(path).map_err(|e| FootageError::Unreadable {
        camera: camera.to_string(),
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    if [w, h] != frame_size {
        return Err(FootageError::ImageSize {
            camera: camera.to_string(),
            what,
            path: path.to_path_buf(),
            got_w: w,
            got_h: h,
            want_w: frame_size[0],
            want_h: frame_size[1],
        });
    }
    Ok(stored_image_path(path, project_path))
}

/// The quadrant `q` (0 top-left, 1 top-right, 2 bottom-left, 3 bottom-right) of a frame of
/// `size` px less `border` px on every side, as `[x, y, w, h]`.
pub fn quadrant(size: [u32; 2], q: usize, border: u32) -> Option<[u32; 4]> {
    let (half_w, half_h) = (size[0] / 2, size[1] / 2);
    let w = half_w.checked_sub(2 * border).filter(|&w| w > 0)?;
    let h = half_h.checked_sub(2 * border).filter(|&h| h > 0)?;
    let x = (q as u32 % 2) * half_w + border;
    let y = (q as u32 / 2) * half_h + border;
    Some([x, y, w, h])
}

/// Makes the project (not saved: the caller saves it at `spec.project_path`). Video is decoded
/// into `cache/NAME/` beside the project file; `progress(what, share)` reports as it goes.
pub fn create(
    spec: &NewProject,
    progress: &dyn Fn(&str, f32),
    cancel: &AtomicBool,
) -> Result<NewProjectReport, FootageError> {
    let names = spec.camera_names()?;
    let folder = spec.folder();
    std::fs::create_dir_all(&folder).map_err(|e| FootageError::ReadDir {
        camera: names[0].clone(),
        path: folder.clone(),
        message: format!("cannot create the project folder: {e}"),
    })?;
    let project_path = &spec.project_path;
    // Quad cameras share one source, read as the camera "quad" (cache/quad/ for a video).
    let sources: Vec<(String, PathBuf)> = match &spec.quad {
        Some(quad) => vec![("quad".into(), quad.source.clone())],
        None => spec
            .cameras
            .iter()
            .map(|c| (c.name.clone(), c.path.clone()))
            .collect(),
    };
    let footage = read_cameras(&sources, project_path, progress, cancel)?;
    let mut notes = footage.notes.clone();
    let fps = spec.fps.or(footage.fps);
    let cameras = if let Some(quad) = &spec.quad {
        quad_cameras(quad, &footage.cameras[0], footage.first, project_path)?
    } else {
        let mut cameras = Vec::new();
        for cam in &spec.cameras {
            if let Some(board) = &cam.board
                && !board.is_dir()
            {
                return Err(spec_err(format!(
                    "camera '{}': the board pictures {} are not a folder; give the folder of its chessboard pictures",
                    cam.name,
                    board.display()
                )));
            }
        }
        for (cam, frames) in spec.cameras.iter().zip(&footage.cameras) {
            let still = |what, p: &Option<PathBuf>| {
                p.as_deref()
                    .map(|p| still_image(&cam.name, what, p, frames.size_px, project_path))
                    .transpose()
            };
            cameras.push(ProjectCamera {
                name: cam.name.clone(),
                image_size_px: frames.size_px,
                image_from_world: None,
                distortion: Default::default(),
                correspondences: Vec::new(),
                images: CameraImages {
                    background: still("background", &cam.background)?,
                    calibration: still("calibration", &cam.calibration)?,
                    frames: Some(frames.pattern.clone()),
                    first_frame: footage.first,
                    region_px: None,
                    board: cam.board.as_deref().map(|p| {
                        stored_image_path(p, project_path)
                            .to_string_lossy()
                            .into_owned()
                    }),
                },
                intrinsics: None,
                silhouette: Default::default(),
            });
        }
        cameras
    };
    for cam in &cameras {
        if cam.images.background.is_none() {
            notes.push(format!(
                "camera '{}' has no background image: voxarm uses the per-pixel median of frames spread over the sequence (fine when the person moves; give a background shot otherwise)",
                cam.name
            ));
        }
        if cam.images.calibration.is_none() {
            notes.push(format!(
                "camera '{}' has no calibration image: its clicks go on a blank canvas until you add one",
                cam.name
            ));
        }
    }
    let name = spec.name.clone().unwrap_or_else(|| {
        std::fs::canonicalize(&folder)
            .ok()
            .and_then(|f| f.file_name().map(|n| n.to_string_lossy().into_owned()))
            .unwrap_or_else(|| "footage".into())
    });
    let mut project = Project::new(name, cameras);
    project.frame_count = footage.count;
    project.fps = fps;
    if let Some(target) = &spec.target {
        Target::load(target).map_err(super::super::project::ProjectError::from)?;
        project.target = Some(stored_image_path(target, project_path));
    }
    if footage.count == 1 {
        notes.push(
            "the footage has a single frame: it can be carved and fitted, not tracked".into(),
        );
    }
    Ok(NewProjectReport {
        project,
        first_number: footage.first,
        notes,
    })
}

fn quad_cameras(
    quad: &QuadLayout,
    footage: &CameraFootage,
    first_frame: usize,
    project_path: &Path,
) -> Result<Vec<ProjectCamera>, FootageError> {
    let (frames, size) = (footage.pattern.clone(), footage.size_px);
    let still = |what, p: &Option<PathBuf>| {
        p.as_deref()
            .map(|p| still_image("quad", what, p, size, project_path))
            .transpose()
    };
    let background = still("background", &quad.background)?;
    let calibration = still("calibration", &quad.calibration)?;
    let mut cameras = Vec::new();
    for (q, name) in quad.cameras.iter().enumerate() {
        let Some(name) = name else { continue };
        let Some(region) = quadrant(size, q, quad.border_px) else {
            return Err(spec_err(format!(
                "the quad frames are {}x{} px: a border of {} px leaves nothing of each quadrant; use a smaller border",
                size[0], size[1], quad.border_px
            )));
        };
        cameras.push(ProjectCamera {
            name: name.clone(),
            image_size_px: [region[2], region[3]],
            image_from_world: None,
            distortion: Default::default(),
            correspondences: Vec::new(),
            images: CameraImages {
                background: background.clone(),
                calibration: calibration.clone(),
                frames: Some(frames.clone()),
                first_frame,
                region_px: Some(region),
                board: None,
            },
            intrinsics: None,
            silhouette: Default::default(),
        });
    }
    Ok(cameras)
}
