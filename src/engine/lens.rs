//! Each camera's lens from its chessboard pictures (`images.board`): find the board in every
//! picture (in parallel), skip and name the pictures where it is not found or that have
//! another size than the camera's, solve [`crate::engine::calib::intrinsics`].

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::calib::board::{self, BoardSpec};
use super::calib::intrinsics::{BoardView, IntrinsicsError, IntrinsicsReport, solve_intrinsics};
use super::project::{Project, ProjectCamera, frame_path};

/// Pattern indices tried before giving up on a board pattern that names no file.
const FIRST_INDICES: usize = 2;
/// Image files a board folder may hold.
const IMAGE_EXTENSIONS: [&str; 6] = ["png", "jpg", "jpeg", "bmp", "tif", "tiff"];

/// A board picture left out of the solve, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Skipped {
    pub image: String,
    pub reason: String,
}

/// One camera's lens solve.
#[derive(Debug)]
pub struct CameraLens {
    pub camera: String,
    /// Board pictures listed.
    pub images: usize,
    pub skipped: Vec<Skipped>,
    pub result: Result<IntrinsicsReport, LensError>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LensError {
    #[error(
        "camera '{camera}' has no board pictures; set images.board (a folder, or a pattern such as images/{camera}/boards/board_%03d.png), e.g. with `voxarm new --board {camera}=DIR`"
    )]
    NoBoardImages { camera: String },
    #[error("camera '{camera}': {message}")]
    BoardFolder { camera: String, message: String },
    #[error(transparent)]
    Solve(#[from] IntrinsicsError),
}

/// The board pictures of a camera, resolved against the project file's folder.
pub fn board_files(cam: &ProjectCamera, project_path: &Path) -> Result<Vec<PathBuf>, LensError> {
    let no_images = || LensError::NoBoardImages {
        camera: cam.name.clone(),
    };
    let stored = cam.images.board.as_deref().ok_or_else(no_images)?;
    let resolved = Project::resolve(project_path, Path::new(stored));
    if stored.contains('%') {
        let pattern = resolved.to_string_lossy().into_owned();
        let mut files = Vec::new();
        for index in 0.. {
            let path = PathBuf::from(frame_path(&pattern, index));
            if path.is_file() {
                files.push(path);
            } else if !files.is_empty() || index >= FIRST_INDICES {
                break;
            }
        }
        return if files.is_empty() {
            Err(LensError::BoardFolder {
                camera: cam.name.clone(),
                message: format!("no file matches the board pattern {pattern}"),
            })
        } else {
            Ok(files)
        };
    }
    let entries = std::fs::read_dir(&resolved).map_err(|e| LensError::BoardFolder {
        camera: cam.name.clone(),
        message: format!(
            "cannot list the board folder {}: {e}; check images.board",
            resolved.display()
        ),
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_file()
                && p.extension()
                    .and_then(|e| e.to_str())
                    .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(no_images());
    }
    Ok(files)
}

/// Finds the board in one picture of camera `cam`.
fn view_of(path: &Path, size_px: [u32; 2], spec: &BoardSpec) -> Result<BoardView, Skipped> {
    let name = path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let skip = |reason: String| Skipped {
        image: name.clone(),
        reason,
    };
    let image = image::open(path).map_err(|e| skip(format!("unreadable: {e}")))?;
    if [image.width(), image.height()] != size_px {
        return Err(skip(format!(
            "{}x{} px, the camera's images are {}x{}; a picture of another camera?",
            image.width(),
            image.height(),
            size_px[0],
            size_px[1]
        )));
    }
    let corners =
        board::find_board(&image.to_luma8(), spec).map_err(|miss| skip(miss.to_string()))?;
    if corners.len() < super::calib::intrinsics::MIN_BOARD_CORNERS {
        return Err(skip(format!(
            "only {} board corners found, {} needed",
            corners.len(),
            super::calib::intrinsics::MIN_BOARD_CORNERS
        )));
    }
    Ok(BoardView { name, corners })
}

/// Solves the lens of camera `index` from its board pictures.
pub fn solve_camera_lens(project: &Project, project_path: &Path, index: usize) -> CameraLens {
    let cam = &project.cameras[index];
    let spec = project.calibration.board;
    let files = match board_files(cam, project_path) {
        Ok(f) => f,
        Err(e) => {
            return CameraLens {
                camera: cam.name.clone(),
                images: 0,
                skipped: Vec::new(),
                result: Err(e),
            };
        }
    };
    let found: Vec<Result<BoardView, Skipped>> = files
        .par_iter()
        .map(|p| view_of(p, cam.image_size_px, &spec))
        .collect();
    let mut views = Vec::new();
    let mut skipped = Vec::new();
    for f in found {
        match f {
            Ok(v) => views.push(v),
            Err(s) => skipped.push(s),
        }
    }
    let result = solve_intrinsics(&cam.name, cam.image_size_px, &views, spec.square_cm)
        .map_err(LensError::from);
    CameraLens {
        camera: cam.name.clone(),
        images: files.len(),
        skipped,
        result,
    }
}

/// What the workbench's demo does after rendering, the two steps a user runs first on a new
/// project (`voxarm intrinsics`, then the snapping of `voxarm calibrate`): every camera with
/// board pictures gets its lens, every click is snapped; saved atomically. A camera whose
/// lens cannot be solved keeps none (it is then solved by its method, as before).
pub fn solve_lenses_and_snap(project_path: &Path) -> Result<Project, String> {
    let mut project = Project::load(project_path).map_err(|e| e.to_string())?;
    let solves: Vec<CameraLens> = (0..project.cameras.len())
        .filter(|&i| project.cameras[i].images.board.is_some())
        .map(|i| solve_camera_lens(&project, project_path, i))
        .collect();
    for solve in solves {
        if let (Ok(report), Some(cam)) = (
            &solve.result,
            project.cameras.iter_mut().find(|c| c.name == solve.camera),
        ) {
            cam.intrinsics = Some(report.intrinsics);
        }
    }
    if project.calibration.snap {
        for cam in &mut project.cameras {
            super::snap::snap_camera_clicks(cam, project_path).map_err(|e| e.to_string())?;
        }
    }
    project.save(project_path).map_err(|e| e.to_string())?;
    Ok(project)
}
