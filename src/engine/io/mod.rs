//! Import of calibrations made elsewhere: each importer turns foreign camera files into a
//! voxarm [`Project`] whose cameras are already calibrated (`image_from_world` set, no
//! correspondences) and whose `images.frames` names the camera's image.
//!
//! - [`middlebury`]: the Middlebury multi-view stereo `*_par.txt` (`P = K [R | t]`, world in
//!   metres), plus that data set's silhouette recipe.
//! - [`pmatrix`]: one plain text 3x4 matrix per camera (12 numbers, whitespace or comma
//!   separated, `#` comments), world in a unit the caller names.
//! - [`opencv`] (cv::FileStorage YAML and JSON) and [`anipose`] (the Anipose / Pose2Sim
//!   TOML): K, distortion, R, t per camera; [`foreign`] holds their common camera and its
//!   conversions.
//! - [`calib_format`]: import into an existing project (cameras matched by name) and export,
//!   in any of the formats above.
//!
//! Conventions: voxarm's world is in centimetres, so a matrix whose world is in another unit
//! is rescaled on the world side, `P_cm = P_unit * diag(s, s, s, 1)` with `s` = units per cm
//! (0.01 for metres). Pixels keep their meaning: origin at the top-left corner, x right,
//! y down, so the centre of the first pixel is (0.5, 0.5); Middlebury files and plain matrices
//! are read and written with the numbers as given. OpenCV and the tools built on it put the
//! centre of the first pixel at (0, 0): [`opencv`] and [`anipose`] shift the principal point
//! by half a pixel each way ([`foreign::PixelOrigin`]). A stored image path is relative to
//! the project file's folder (with `..` where the image lies outside it), absolute only where
//! no relative path exists ([`stored_image_path`]); it is used as a frame "pattern" without
//! `%d`, which [`crate::engine::project::frame_path`] returns unchanged. The project's voxel
//! grid is set to the box most cameras see ([`grid::suggested_grid`]).

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3x4, Matrix4};

use super::camera::{Camera, CameraError, matrix_to_rows};
use super::footage::FootageError;
use super::fsutil::{self, FsError};
use super::project::{CameraImages, Project, ProjectCamera};

pub mod anipose;
pub mod calib_format;
pub mod foreign;
pub mod grid;
pub mod middlebury;
pub mod opencv;
pub mod pmatrix;
pub mod points;
pub mod qualisys;

/// Errors of the importers. Line numbers are 1-based.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error(transparent)]
    Io(#[from] FsError),
    /// A camera's footage (frame folder, video, image) could not be read.
    #[error(transparent)]
    Footage(#[from] FootageError),
    /// A line (or a whole matrix file) has the wrong number of values.
    #[error("{path}:{line}: {what} needs {expected} values, found {found}; fix that line")]
    ValueCount {
        path: PathBuf,
        line: usize,
        /// What the values describe, e.g. "a camera line (name + K, R, t)".
        what: &'static str,
        expected: usize,
        found: usize,
    },
    #[error("{path}:{line}: '{token}' is not a number; write plain decimal numbers")]
    NotANumber {
        path: PathBuf,
        line: usize,
        token: String,
    },
    #[error("{path}:{line}: '{token}' is not a finite number; the calibration is broken there")]
    NonFinite {
        path: PathBuf,
        line: usize,
        token: String,
    },
    /// The first line of a `*_par.txt` must be the number of images.
    #[error(
        "{path}:{line}: expected the number of images alone on the line, found '{found}'; the first line of a Middlebury *_par.txt is the image count"
    )]
    BadCountLine {
        path: PathBuf,
        line: usize,
        found: String,
    },
    #[error(
        "{path}: the first line declares {declared} images but {found} camera lines follow; correct the count or restore the missing lines"
    )]
    CountMismatch {
        path: PathBuf,
        declared: usize,
        found: usize,
    },
    #[error(
        "{path}:{line}: camera '{camera}' has a singular projection matrix (its left 3x3 block has no inverse); check the numbers on that line"
    )]
    Singular {
        path: PathBuf,
        line: usize,
        camera: String,
    },
    #[error("{path}:{line}: {source}")]
    Camera {
        path: PathBuf,
        line: usize,
        source: CameraError,
    },
    #[error(
        "camera '{camera}': cannot read the image {path}: {message}; put the image there or name the right file"
    )]
    MissingImage {
        camera: String,
        path: PathBuf,
        message: String,
    },
    #[error(
        "camera '{camera}': the image size is unknown; pass --size WxH or give the camera an image"
    )]
    NoImageSize { camera: String },
    #[error(
        "camera '{camera}': the given size {given:?} px differs from the image {path} ({actual:?} px); drop --size or use the right image"
    )]
    SizeMismatch {
        camera: String,
        path: PathBuf,
        given: [u32; 2],
        actual: [u32; 2],
    },
    /// The project stores frame paths as printf-style patterns: a `%` would be expanded.
    #[error(
        "camera '{camera}': the image path {path} contains '%' or is not UTF-8 and cannot be stored as a frame pattern; rename it"
    )]
    UnstorablePath { camera: String, path: PathBuf },
    #[error("camera name '{name}' appears twice; give every camera its own name")]
    DuplicateCamera { name: String },
    #[error("nothing to import: give at least one camera")]
    NoCameras,
    #[error("no *_par.txt file in {dir}; is it a Middlebury data set folder?")]
    NoParFile { dir: PathBuf },
    #[error("{dir} holds several *_par.txt files ({found}); keep one per folder")]
    SeveralParFiles { dir: PathBuf, found: String },
    #[error("cannot list {dir}: {io}; check the path")]
    ListDir { dir: PathBuf, io: std::io::Error },
    /// The file is not valid YAML, JSON or TOML, or not the subset voxarm reads.
    #[error("{path}{at}: {message}")]
    Syntax {
        path: PathBuf,
        at: At,
        /// What is wrong and what to write instead.
        message: String,
    },
    #[error("{path}{at}: camera '{camera}' has no {field}; add it")]
    MissingField {
        path: PathBuf,
        at: At,
        camera: String,
        /// The field and the names it may have, e.g. "camera_matrix (or K)".
        field: String,
    },
    #[error("{path}{at}: camera '{camera}', {field}: {problem}")]
    BadField {
        path: PathBuf,
        at: At,
        camera: String,
        field: String,
        /// What is wrong and what to do, e.g. "needs 9 numbers (3x3), found 6; ...".
        problem: String,
    },
    #[error(
        "{path}{at}: camera '{camera}': the distortion terms {terms} move pixels by up to {shift_px:.2} px, and voxarm models only the radial k1, k2; recalibrate without them (OpenCV: CALIB_ZERO_TANGENT_DIST | CALIB_FIX_K3) or pass --lossy to drop them"
    )]
    UnmodelledDistortion {
        path: PathBuf,
        at: At,
        camera: String,
        terms: String,
        shift_px: f64,
    },
    #[error(
        "{path}{at}: camera '{camera}' is {file_px:?} px in the file but {project_px:?} px in the project; import the calibration made for these images"
    )]
    ImageSizeMismatch {
        path: PathBuf,
        at: At,
        camera: String,
        file_px: [u32; 2],
        project_px: [u32; 2],
    },
    #[error(
        "{path}: no camera in the file matches one of the project (file: {in_file}; project: {in_project}); rename the cameras in one of them"
    )]
    NoMatchingCamera {
        path: PathBuf,
        in_file: String,
        in_project: String,
    },
    #[error("{path}: no camera found; {hint}")]
    NoCamerasIn { path: PathBuf, hint: &'static str },
    /// The camera's numbers passed their checks but make no usable projection.
    #[error("{path}{at}: {source}")]
    Unusable {
        path: PathBuf,
        at: At,
        source: CameraError,
    },
}

/// Where a value sits in a file, for messages: `:LINE` after the path, or nothing when the
/// format's parser keeps no positions (JSON; the messages then name the camera and field).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct At(pub Option<usize>);

impl std::fmt::Display for At {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(line) => write!(f, ":{line}"),
            None => Ok(()),
        }
    }
}

/// The length unit of a foreign calibration's world.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum WorldUnit {
    Metre,
    #[default]
    Centimetre,
    Millimetre,
}

impl WorldUnit {
    pub const ALL: [WorldUnit; 3] = [
        WorldUnit::Metre,
        WorldUnit::Centimetre,
        WorldUnit::Millimetre,
    ];

    /// How many of this unit make one centimetre.
    pub fn per_cm(self) -> f64 {
        match self {
            WorldUnit::Metre => 0.01,
            WorldUnit::Centimetre => 1.0,
            WorldUnit::Millimetre => 10.0,
        }
    }

    /// The unit's symbol: `m`, `cm` or `mm`.
    pub fn symbol(self) -> &'static str {
        match self {
            WorldUnit::Metre => "m",
            WorldUnit::Centimetre => "cm",
            WorldUnit::Millimetre => "mm",
        }
    }

    /// The unit with this symbol.
    pub fn from_symbol(symbol: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|u| u.symbol() == symbol)
    }
}

/// Rescales a projection matrix's world to centimetres: `P_cm = P_unit * diag(s, s, s, 1)`.
pub fn image_from_world_cm(image_from_world: &Matrix3x4<f64>, unit: WorldUnit) -> Matrix3x4<f64> {
    let s = unit.per_cm();
    image_from_world * Matrix4::from_diagonal(&nalgebra::Vector4::new(s, s, s, 1.0))
}

/// The values of a line: the text before any `#`, split at whitespace and commas.
pub(crate) fn tokens(line: &str) -> impl Iterator<Item = &str> {
    let content = line.split('#').next().unwrap_or("");
    content
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
}

/// Parses one finite number, naming the file and line when it is not one.
pub(crate) fn number(token: &str, path: &Path, line: usize) -> Result<f64, ImportError> {
    let Ok(v) = token.parse::<f64>() else {
        return Err(ImportError::NotANumber {
            path: path.to_path_buf(),
            line,
            token: token.to_string(),
        });
    };
    if !v.is_finite() {
        return Err(ImportError::NonFinite {
            path: path.to_path_buf(),
            line,
            token: token.to_string(),
        });
    }
    Ok(v)
}

/// Width and height of an image from its header (the pixels are not decoded).
pub fn image_size_px(camera: &str, path: &Path) -> Result<[u32; 2], ImportError> {
    image::image_dimensions(path)
        .map(|(w, h)| [w, h])
        .map_err(|e| ImportError::MissingImage {
            camera: camera.to_string(),
            path: path.to_path_buf(),
            message: e.to_string(),
        })
}

/// The path to store for `image`: relative to the project file's folder, going up with `..`
/// where the image lies outside it ([`fsutil::relative_path`]; both resolved through symbolic
/// links, so [`Project::resolve`] finds the same file). Absolute where no relative path
/// exists (another drive), and when the image or the folder does not exist yet, unless the
/// image lies inside the folder.
pub fn stored_image_path(image: &Path, project_path: &Path) -> PathBuf {
    let folder = match project_path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let (image, folder) = match (std::fs::canonicalize(image), std::fs::canonicalize(&folder)) {
        (Ok(image), Ok(folder)) => return fsutil::relative_path(&folder, &image).unwrap_or(image),
        (image_c, folder_c) => (
            image_c.unwrap_or_else(|_| absolute(image)),
            folder_c.unwrap_or_else(|_| absolute(&folder)),
        ),
    };
    match image.strip_prefix(&folder) {
        Ok(relative) => relative.to_path_buf(),
        Err(_) => image,
    }
}

fn absolute(path: &Path) -> PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}

/// One imported camera before it joins a project.
pub(crate) struct ImportedCamera {
    pub name: String,
    /// Where the camera came from, for messages: file and line.
    pub source: (PathBuf, usize),
    pub image_size_px: [u32; 2],
    pub image_from_world_cm: Matrix3x4<f64>,
    pub image: Option<PathBuf>,
}

/// Validates the cameras (names unique, matrices usable) and builds the project.
pub(crate) fn build_project(
    name: &str,
    cameras: Vec<ImportedCamera>,
    project_path: &Path,
) -> Result<Project, ImportError> {
    if cameras.is_empty() {
        return Err(ImportError::NoCameras);
    }
    let mut out: Vec<ProjectCamera> = Vec::with_capacity(cameras.len());
    let mut solved = Vec::with_capacity(cameras.len());
    for cam in cameras {
        if out.iter().any(|c| c.name == cam.name) {
            return Err(ImportError::DuplicateCamera { name: cam.name });
        }
        let (path, line) = cam.source;
        let camera = Camera::new(&cam.name, cam.image_size_px, cam.image_from_world_cm).map_err(
            |source| match source {
                CameraError::Singular { name } => ImportError::Singular {
                    path: path.clone(),
                    line,
                    camera: name,
                },
                source => ImportError::Camera {
                    path: path.clone(),
                    line,
                    source,
                },
            },
        )?;
        let frames = match &cam.image {
            Some(image) => {
                let stored = stored_image_path(image, project_path);
                match stored.to_str() {
                    Some(s) if !s.contains('%') => Some(s.to_string()),
                    _ => {
                        return Err(ImportError::UnstorablePath {
                            camera: cam.name,
                            path: stored,
                        });
                    }
                }
            }
            None => None,
        };
        out.push(ProjectCamera {
            name: cam.name,
            image_size_px: cam.image_size_px,
            image_from_world: Some(matrix_to_rows(camera.image_from_world())),
            distortion: camera.distortion(),
            correspondences: Vec::new(),
            images: CameraImages {
                frames,
                ..CameraImages::default()
            },
            intrinsics: None,
            silhouette: Default::default(),
        });
        solved.push(camera);
    }
    let mut project = Project::new(name, out);
    if let Some(grid) = grid::suggested_grid(&solved) {
        project.grid = grid;
    }
    // Each camera has one image, which its frame "pattern" names.
    project.frame_count = usize::from(project.cameras.iter().any(|c| c.images.frames.is_some()));
    Ok(project)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use glam::DVec3;

    #[test]
    fn a_metre_world_is_rescaled_to_centimetres() {
        let k = nalgebra::Matrix3::new(800.0, 0.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 1.0);
        let mut rt = Matrix3x4::identity();
        rt[(2, 3)] = 2.0; // 2 m in front
        let p_m = k * rt;
        let p_cm = image_from_world_cm(&p_m, WorldUnit::Metre);
        let cam = Camera::new("c", [640, 480], p_cm).unwrap();
        let point_m = nalgebra::Vector4::new(0.1, -0.05, 0.3, 1.0);
        let h = p_m * point_m;
        let px = cam.project(DVec3::new(10.0, -5.0, 30.0)).unwrap();
        assert_relative_eq!(px.x, h.x / h.z, epsilon = 1e-9);
        assert_relative_eq!(px.y, h.y / h.z, epsilon = 1e-9);
        // After Camera::new's normalisation the depth is in centimetres: 2.3 m = 230 cm.
        assert_relative_eq!(
            cam.depth_cm(DVec3::new(10.0, -5.0, 30.0)),
            230.0,
            epsilon = 1e-9
        );
        assert_relative_eq!(
            cam.center_in_world(),
            DVec3::new(0.0, 0.0, -200.0),
            epsilon = 1e-9
        );
    }

    #[test]
    fn tokens_split_at_commas_and_whitespace_and_drop_comments() {
        let t: Vec<&str> = tokens(" 1, 2\t3 ,4 # 5 6").collect();
        assert_eq!(t, ["1", "2", "3", "4"]);
        assert_eq!(tokens("# only a comment").count(), 0);
    }

    #[test]
    fn images_inside_the_project_folder_are_stored_relative() {
        let dir = std::env::temp_dir().join(format!("voxarm-io-rel-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("img")).unwrap();
        std::fs::create_dir_all(dir.join("takes/one")).unwrap();
        let image = dir.join("img/a.png");
        std::fs::write(&image, b"x").unwrap();
        assert_eq!(
            stored_image_path(&image, &dir.join("project.json")),
            Path::new("img/a.png")
        );
        // Beside the project's folder: up and down again, and found again from there.
        let project = dir.join("takes/one/project.json");
        let stored = stored_image_path(&image, &project);
        assert_eq!(stored, Path::new("../../img/a.png"));
        assert_eq!(
            std::fs::read(Project::resolve(&project, &stored)).unwrap(),
            b"x"
        );
        let elsewhere = stored_image_path(&image, Path::new("/nonexistent-voxarm/p.json"));
        assert!(elsewhere.is_absolute() && elsewhere.ends_with("img/a.png"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
