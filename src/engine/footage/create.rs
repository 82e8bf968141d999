//! A new project from footage: what `voxarm new` and the workbench's "New project" dialog do.
//!
//! The project made has no matrices, no clicks and no initial pose: it is calibrated from
//! clicks on each camera's calibration image, and its first frame is fitted by hand, like any
//! recording. Its carve mode is the occlusion-aware default (see `engine::carve`).

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use super::video::{self, is_video};
use super::{
    FootageError, FrameSequence, IMAGE_EXTENSIONS, common_frames, frame_size, is_image_name,
    scan_folder,
};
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

/// Resolves one source path into its frames (decoding a video into the cache).
fn sequence_of(
    camera: &str,
    path: &Path,
    cache_dir: &Path,
    progress: &dyn Fn(&str, f32),
    cancel: &AtomicBool,
) -> Result<(FrameSequence, Option<f64>), FootageError> {
    if !path.exists() {
        return Err(FootageError::NotFound {
            camera: camera.to_string(),
            path: path.to_path_buf(),
        });
    }
    if path.is_dir() {
        return Ok((scan_folder(camera, path)?, None));
    }
    if is_video(path) {
        let label = format!("decoding {} (camera {camera})", path.display());
        let decoded = video::decode(
            path,
            cache_dir,
            &|n| progress(&format!("{label}: {n} frames"), 0.0),
            cancel,
        )?;
        return Ok((decoded.frames, decoded.fps));
    }
    if is_image_name(&path.to_string_lossy()) {
        return Ok((FrameSequence::single(path), None));
    }
    Err(FootageError::UnknownSource {
        camera: camera.to_string(),
        path: path.to_path_buf(),
        extensions: format!(
            "images: {}; video: {}",
            IMAGE_EXTENSIONS.join(" "),
            video::VIDEO_EXTENSIONS.join(" ")
        ),
    })
}

/// The string stored for a frame pattern: relative to the project folder when inside it.
/// Only the file name may hold a `%` (the pattern's own).
fn stored_pattern(
    camera: &str,
    pattern: &Path,
    project_path: &Path,
) -> Result<String, FootageError> {
    let unstorable = || FootageError::UnstorablePath {
        camera: camera.to_string(),
        path: pattern.to_path_buf(),
    };
    let dir = match pattern.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let stored_dir = stored_image_path(dir, project_path);
    let (Some(dir_text), Some(file)) = (
        stored_dir.to_str(),
        pattern.file_name().and_then(|f| f.to_str()),
    ) else {
        return Err(unstorable());
    };
    if dir_text.contains('%') {
        return Err(unstorable());
    }
    Ok(stored_dir.join(file).to_string_lossy().into_owned())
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
    let mut notes = Vec::new();
    let mut fps = spec.fps;
    // One sequence per camera; quad cameras share one.
    let mut sequences: Vec<(String, FrameSequence)> = Vec::new();
    if let Some(quad) = &spec.quad {
        let (seq, video_fps) = sequence_of(
            "quad",
            &quad.source,
            &folder.join("cache").join("quad"),
            progress,
            cancel,
        )?;
        fps = fps.or(video_fps);
        sequences.push(("quad".into(), seq));
    } else {
        for (i, cam) in spec.cameras.iter().enumerate() {
            if cancel.load(Ordering::Relaxed) {
                return Err(FootageError::Cancelled);
            }
            progress(
                &format!("reading camera {}", cam.name),
                i as f32 / spec.cameras.len() as f32,
            );
            let cache = folder.join("cache").join(&cam.name);
            let (seq, video_fps) = sequence_of(&cam.name, &cam.path, &cache, progress, cancel)?;
            fps = fps.or(video_fps);
            sequences.push((cam.name.clone(), seq));
        }
    }
    let common = common_frames(&sequences)?;
    for ((name, _), extra) in sequences.iter().zip(&common.extra) {
        if let Some(file) = extra.first() {
            notes.push(format!(
                "camera '{name}': {} frame(s) that other cameras lack are left out (e.g. {})",
                extra.len(),
                file.display()
            ));
        }
    }
    progress("checking image sizes", 0.9);
    let mut sizes = Vec::new();
    for (name, seq) in &sequences {
        sizes.push(frame_size(name, seq, common.first, common.count)?);
    }
    let cameras = if let Some(quad) = &spec.quad {
        quad_cameras(quad, &sequences[0].1, sizes[0], common.first, project_path)?
    } else {
        let mut cameras = Vec::new();
        for ((cam, (_, seq)), size) in spec.cameras.iter().zip(&sequences).zip(&sizes) {
            let still = |what, p: &Option<PathBuf>| {
                p.as_deref()
                    .map(|p| still_image(&cam.name, what, p, *size, project_path))
                    .transpose()
            };
            cameras.push(ProjectCamera {
                name: cam.name.clone(),
                image_size_px: *size,
                image_from_world: None,
                distortion: Default::default(),
                correspondences: Vec::new(),
                images: CameraImages {
                    background: still("background", &cam.background)?,
                    calibration: still("calibration", &cam.calibration)?,
                    frames: Some(stored_pattern(&cam.name, &seq.pattern, project_path)?),
                    first_frame: common.first,
                    region_px: None,
                },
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
    project.frame_count = common.count;
    project.fps = fps;
    if let Some(target) = &spec.target {
        Target::load(target).map_err(super::super::project::ProjectError::from)?;
        project.target = Some(stored_image_path(target, project_path));
    }
    if common.count == 1 {
        notes.push(
            "the footage has a single frame: it can be carved and fitted, not tracked".into(),
        );
    }
    Ok(NewProjectReport {
        project,
        first_number: common.first,
        notes,
    })
}

fn quad_cameras(
    quad: &QuadLayout,
    seq: &FrameSequence,
    size: [u32; 2],
    first_frame: usize,
    project_path: &Path,
) -> Result<Vec<ProjectCamera>, FootageError> {
    let frames = stored_pattern("quad", &seq.pattern, project_path)?;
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
            },
            silhouette: Default::default(),
        });
    }
    Ok(cameras)
}
