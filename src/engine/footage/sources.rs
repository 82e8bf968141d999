//! Cameras' footage sources turned into frames: per camera a folder of numbered frames, a
//! video (decoded into `cache/NAME/` beside the project) or one image; the cameras matched by
//! frame number and every frame's size checked. What `voxarm new` ([`super::create`]) and
//! `voxarm import pmatrix` share.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use super::video::{self, is_video};
use super::{
    FootageError, FrameSequence, IMAGE_EXTENSIONS, common_frames, frame_size, is_image_name,
    scan_folder,
};
use crate::engine::io::stored_image_path;

/// One camera's frames as the project stores them.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraFootage {
    pub name: String,
    /// The frame pattern to store (relative to the project's folder where a relative path
    /// exists, see [`stored_image_path`]).
    pub pattern: String,
    /// Width and height of every frame.
    pub size_px: [u32; 2],
}

/// The cameras' frames, matched by number.
#[derive(Clone, Debug, PartialEq)]
pub struct Footage {
    pub cameras: Vec<CameraFootage>,
    /// The number in the file names of the project's frame 0.
    pub first: usize,
    /// Frames every camera has.
    pub count: usize,
    /// Frames per second of the first video that tells.
    pub fps: Option<f64>,
    /// Frames left out because other cameras lack them, in words.
    pub notes: Vec<String>,
}

/// Reads every camera's source (`(name, path)`) for a project to be saved at `project_path`;
/// videos are decoded into `cache/NAME/` in the project's folder, which must exist.
/// `progress(what, share)` reports as it goes.
pub fn read_cameras(
    sources: &[(String, PathBuf)],
    project_path: &Path,
    progress: &dyn Fn(&str, f32),
    cancel: &AtomicBool,
) -> Result<Footage, FootageError> {
    let folder = match project_path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut fps = None;
    let mut sequences: Vec<(String, FrameSequence)> = Vec::with_capacity(sources.len());
    for (i, (name, path)) in sources.iter().enumerate() {
        if cancel.load(Ordering::Relaxed) {
            return Err(FootageError::Cancelled);
        }
        progress(
            &format!("reading camera {name}"),
            i as f32 / sources.len() as f32,
        );
        let cache = folder.join("cache").join(name);
        let (seq, video_fps) = sequence_of(name, path, &cache, progress, cancel)?;
        fps = fps.or(video_fps);
        sequences.push((name.clone(), seq));
    }
    let common = common_frames(&sequences)?;
    let mut notes = Vec::new();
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
    let mut cameras = Vec::with_capacity(sequences.len());
    for (name, seq) in &sequences {
        cameras.push(CameraFootage {
            name: name.clone(),
            pattern: stored_pattern(name, &seq.pattern, project_path)?,
            size_px: frame_size(name, seq, common.first, common.count)?,
        });
    }
    Ok(Footage {
        cameras,
        first: common.first,
        count: common.count,
        fps,
        notes,
    })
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
        // A lone image is stored as is: a '%' in it would be read as a frame number.
        if path.to_string_lossy().contains('%') {
            return Err(FootageError::UnstorablePath {
                camera: camera.to_string(),
                path: path.to_path_buf(),
            });
        }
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

/// The string stored for a frame pattern (see [`stored_image_path`]). Only the file name may
/// hold a `%` (the pattern's own).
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
