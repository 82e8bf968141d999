//! Someone's own recordings: folders of numbered frames, video files and quad-split footage,
//! turned into a new project ([`create`]).
//!
//! - A camera's frames are one folder of numbered image files (PNG/JPEG/TIFF/BMP, anything
//!   `image` reads): the largest group of files whose names differ only in one run of digits
//!   (`cam1/img_0001.png`, `cam1/img_0002.png`, ...) is the sequence; it is stored as a
//!   printf-style pattern (`img_%04d.png`) and the number of its first file.
//! - A video is decoded once by the system `ffmpeg` into a frame cache beside the project
//!   (`cache/NAME/frame_%06d.jpg`); see [`video`].
//! - Quad-split footage (a quad switcher put 4 cameras into one frame, one quadrant each) is
//!   split on load: every camera stores the same files and its quadrant as `region_px`, so
//!   nothing is copied.
//!
//! Frames are matched across cameras by the number in their names: the project's frames are
//! the numbers every camera has. A number missing inside that run is an error that names the
//! file; frames only some cameras have are reported and left out. Every frame's header is read
//! to check that a camera's images all have one size.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

pub mod create;
pub mod sources;
pub mod video;

pub use create::{CameraSource, NewProject, NewProjectReport, QuadLayout, create};
pub use sources::{CameraFootage, Footage, read_cameras};

/// Image file extensions a frame folder may hold (lower case).
pub const IMAGE_EXTENSIONS: [&str; 6] = ["png", "jpg", "jpeg", "tif", "tiff", "bmp"];
/// How many names an error lists before "and N more".
const NAMES_SHOWN: usize = 5;

#[derive(Debug, thiserror::Error)]
pub enum FootageError {
    #[error("camera '{camera}': cannot read the folder {path}: {message}; check the path")]
    ReadDir {
        camera: String,
        path: PathBuf,
        message: String,
    },
    #[error(
        "camera '{camera}': {path} holds no numbered image files (PNG/JPEG/TIFF/BMP named like frame_0001.png); point at the folder of that camera's frames"
    )]
    NoFrames { camera: String, path: PathBuf },
    #[error("camera '{camera}': {path} does not exist; check the path")]
    NotFound { camera: String, path: PathBuf },
    #[error(
        "camera '{camera}': {path} is neither a folder of frames, an image nor a video file ({extensions}); give one of those"
    )]
    UnknownSource {
        camera: String,
        path: PathBuf,
        extensions: String,
    },
    #[error(
        "camera '{camera}': frame files are not numbered the same way ({first} and {other}); rename them to one numbering (e.g. frame_0001.png ...)"
    )]
    MixedNumbering {
        camera: String,
        first: String,
        other: String,
    },
    #[error(
        "camera '{camera}': {count} frame(s) missing inside the sequence: {names}; add them, or take only the frames before the gap"
    )]
    MissingFrames {
        camera: String,
        count: usize,
        names: String,
    },
    #[error(
        "no frame number is shared by every camera ({ranges}); the cameras' frames must be numbered alike"
    )]
    NoCommonFrames { ranges: String },
    #[error(
        "camera '{camera}': cannot read the image {path}: {message}; replace or remove that file"
    )]
    Unreadable {
        camera: String,
        path: PathBuf,
        message: String,
    },
    #[error(
        "camera '{camera}': {count} image(s) differ in size from the first frame {first} ({size_w}x{size_h} px): {names}; every image of one camera must have one size"
    )]
    MixedSizes {
        camera: String,
        first: PathBuf,
        size_w: u32,
        size_h: u32,
        count: usize,
        names: String,
    },
    #[error(
        "camera '{camera}': the {what} image {path} is {got_w}x{got_h} px but the camera's frames are {want_w}x{want_h} px; use an image from the same camera"
    )]
    ImageSize {
        camera: String,
        what: &'static str,
        path: PathBuf,
        got_w: u32,
        got_h: u32,
        want_w: u32,
        want_h: u32,
    },
    #[error(
        "camera '{camera}': the path {path} contains '%' or is not UTF-8 and cannot be stored as a frame pattern; rename the folder or files"
    )]
    UnstorablePath { camera: String, path: PathBuf },
    #[error(transparent)]
    Video(#[from] video::VideoError),
    #[error("{0}")]
    Spec(String),
    #[error(transparent)]
    Project(#[from] super::project::ProjectError),
    #[error("cancelled")]
    Cancelled,
}

/// One camera's numbered image files.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameSequence {
    /// The folder and printf-style file name pattern, e.g. `/data/cam1/img_%04d.png`.
    pub pattern: PathBuf,
    /// The frame numbers present, ascending.
    pub numbers: Vec<usize>,
}

impl FrameSequence {
    /// The file of frame number `n`.
    pub fn file(&self, n: usize) -> PathBuf {
        PathBuf::from(super::project::frame_path(
            &self.pattern.to_string_lossy(),
            n,
        ))
    }

    /// A single image used as a one-frame sequence (its name is stored as is).
    pub fn single(file: &Path) -> Self {
        Self {
            pattern: file.to_path_buf(),
            numbers: vec![0],
        }
    }
}

/// A file name split around its last run of digits: `img_0012.png` -> ("img_", "0012", ".png").
fn split_number(name: &str) -> Option<(&str, &str, &str)> {
    let end = name.rfind(|c: char| c.is_ascii_digit())? + 1;
    let start = name[..end]
        .rfind(|c: char| !c.is_ascii_digit())
        .map_or(0, |i| i + 1);
    Some((&name[..start], &name[start..end], &name[end..]))
}

/// The project file an output path names: a `.json` file as is, a folder's `project.json`.
pub fn project_file(out: &Path) -> PathBuf {
    if out.extension().is_some_and(|e| e == "json") {
        out.to_path_buf()
    } else {
        out.join("project.json")
    }
}

pub(crate) fn is_image_name(name: &str) -> bool {
    Path::new(name)
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// Finds the numbered frame sequence in a folder: the largest group of image files whose names
/// differ only in their last run of digits. Files outside that group (a `background.png`, say)
/// are ignored.
pub fn scan_folder(camera: &str, dir: &Path) -> Result<FrameSequence, FootageError> {
    let entries = std::fs::read_dir(dir).map_err(|e| FootageError::ReadDir {
        camera: camera.to_string(),
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    // (prefix, suffix) -> [(digits, number)]
    let mut groups: BTreeMap<(String, String), Vec<(String, usize)>> = BTreeMap::new();
    for entry in entries.flatten() {
        let Ok(name) = entry.file_name().into_string() else {
            continue;
        };
        if !is_image_name(&name) || !entry.path().is_file() {
            continue;
        }
        let Some((prefix, digits, suffix)) = split_number(&name) else {
            continue;
        };
        // Numbers too long for usize are not frame numbers.
        let Ok(n) = digits.parse::<usize>() else {
            continue;
        };
        groups
            .entry((prefix.to_string(), suffix.to_string()))
            .or_default()
            .push((digits.to_string(), n));
    }
    let Some(((prefix, suffix), mut files)) = groups
        .into_iter()
        .max_by_key(|(key, files)| (files.len(), std::cmp::Reverse(key.clone())))
    else {
        return Err(FootageError::NoFrames {
            camera: camera.to_string(),
            path: dir.to_path_buf(),
        });
    };
    files.sort_by_key(|(_, n)| *n);
    let width = files.iter().map(|(d, _)| d.len()).min().unwrap_or(1);
    let spec = if width > 1 || files.iter().any(|(d, _)| d.starts_with('0') && d.len() > 1) {
        format!("%0{width}d")
    } else {
        "%d".to_string()
    };
    let name_of = |digits: &str| format!("{prefix}{digits}{suffix}");
    for (digits, n) in &files {
        if *digits != format!("{n:0width$}") {
            return Err(FootageError::MixedNumbering {
                camera: camera.to_string(),
                first: name_of(&files[0].0),
                other: name_of(digits),
            });
        }
    }
    let pattern_name = format!("{prefix}{spec}{suffix}");
    if prefix.contains('%') || suffix.contains('%') || dir.to_str().is_none_or(|d| d.contains('%'))
    {
        return Err(FootageError::UnstorablePath {
            camera: camera.to_string(),
            path: dir.join(pattern_name),
        });
    }
    Ok(FrameSequence {
        pattern: dir.join(pattern_name),
        numbers: files.into_iter().map(|(_, n)| n).collect(),
    })
}

/// Lists names for an error message: the first few, then "and N more".
fn list_names(names: &[String]) -> String {
    let mut text = names
        .iter()
        .take(NAMES_SHOWN)
        .cloned()
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > NAMES_SHOWN {
        text.push_str(&format!(" and {} more", names.len() - NAMES_SHOWN));
    }
    text
}

/// The frames every camera has, matched by number.
#[derive(Clone, Debug, PartialEq)]
pub struct CommonFrames {
    pub first: usize,
    pub count: usize,
    /// Per camera, the files left out because other cameras lack their number.
    pub extra: Vec<Vec<PathBuf>>,
}

/// Matches cameras' sequences by frame number: the shared run is from the largest first number
/// to the smallest last one; a gap inside it is an error naming the missing files.
pub fn common_frames(cameras: &[(String, FrameSequence)]) -> Result<CommonFrames, FootageError> {
    let ranges = || {
        cameras
            .iter()
            .map(|(name, s)| {
                format!(
                    "{name}: {}..{}",
                    s.numbers.first().copied().unwrap_or(0),
                    s.numbers.last().copied().unwrap_or(0)
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let first = cameras
        .iter()
        .filter_map(|(_, s)| s.numbers.first().copied())
        .max()
        .unwrap_or(0);
    let last = cameras
        .iter()
        .filter_map(|(_, s)| s.numbers.last().copied())
        .min()
        .unwrap_or(0);
    if cameras.iter().any(|(_, s)| s.numbers.is_empty()) || last < first {
        return Err(FootageError::NoCommonFrames { ranges: ranges() });
    }
    let mut extra = Vec::new();
    for (name, seq) in cameras {
        let present: std::collections::HashSet<usize> = seq.numbers.iter().copied().collect();
        let missing: Vec<String> = (first..=last)
            .filter(|n| !present.contains(n))
            .map(|n| seq.file(n).display().to_string())
            .collect();
        if !missing.is_empty() {
            return Err(FootageError::MissingFrames {
                camera: name.clone(),
                count: missing.len(),
                names: list_names(&missing),
            });
        }
        extra.push(
            seq.numbers
                .iter()
                .filter(|&&n| n < first || n > last)
                .map(|&n| seq.file(n))
                .collect(),
        );
    }
    Ok(CommonFrames {
        first,
        count: last - first + 1,
        extra,
    })
}

/// Reads the header of every frame in `first..first + count` (in parallel) and returns their
/// one size; unreadable files and files of another size are errors that name them.
pub fn frame_size(
    camera: &str,
    seq: &FrameSequence,
    first: usize,
    count: usize,
) -> Result<[u32; 2], FootageError> {
    let files: Vec<PathBuf> = (first..first + count).map(|n| seq.file(n)).collect();
    let sizes: Vec<Result<(u32, u32), FootageError>> = files
        .par_iter()
        .map(|path| {
            image::image_dimensions(path).map_err(|e| FootageError::Unreadable {
                camera: camera.to_string(),
                path: path.clone(),
                message: e.to_string(),
            })
        })
        .collect();
    let mut first_size = None;
    let mut odd = Vec::new();
    for (path, size) in files.iter().zip(sizes) {
        let size = size?;
        match first_size {
            None => first_size = Some(size),
            Some(s) if s != size => odd.push(format!("{} ({}x{})", path.display(), size.0, size.1)),
            Some(_) => {}
        }
    }
    let Some((w, h)) = first_size else {
        return Err(FootageError::NoFrames {
            camera: camera.to_string(),
            path: seq.pattern.clone(),
        });
    };
    if w == 0 || h == 0 {
        return Err(FootageError::Unreadable {
            camera: camera.to_string(),
            path: files[0].clone(),
            message: "the image is empty (0 pixels)".into(),
        });
    }
    if !odd.is_empty() {
        return Err(FootageError::MixedSizes {
            camera: camera.to_string(),
            first: files[0].clone(),
            size_w: w,
            size_h: h,
            count: odd.len(),
            names: list_names(&odd),
        });
    }
    Ok([w, h])
}

/// The first frame's file of a source (folder or image), for a preview; `Ok(None)` for a
/// video, whose frames exist only once it is decoded.
pub fn first_frame_file(camera: &str, path: &Path) -> Result<Option<PathBuf>, FootageError> {
    if !path.exists() {
        return Err(FootageError::NotFound {
            camera: camera.to_string(),
            path: path.to_path_buf(),
        });
    }
    if path.is_dir() {
        let seq = scan_folder(camera, path)?;
        return Ok(seq.numbers.first().map(|&n| seq.file(n)));
    }
    if video::is_video(path) {
        return Ok(None);
    }
    Ok(Some(path.to_path_buf()))
}

#[cfg(test)]
mod tests;
