//! The project file: everything a session knows about one recording, as versioned JSON.
//!
//! Layout (version 1), paths relative to the project file's folder:
//! ```json
//! {
//!   "version": 1,
//!   "name": "demo",
//!   "target": "target.json",
//!   "calibration": {"method": "dlt", "distortion": false, "leave_one_out": true},
//!   "fps": 30.0,
//!   "frame_count": 150,
//!   "cameras": [{
//!     "name": "front",
//!     "image_size_px": [640, 480],
//!     "image_from_world": [[..4], [..4], [..4]],      // null until calibrated
//!     "distortion": {"k1": 0.0, "k2": 0.0},            // optional
//!     "correspondences": [{"point": "corner_000", "pixel_px": [312.4, 288.9]}],
//!     "images": {"background": "images/front/background.png",
//!                "calibration": "images/front/calibration.png",
//!                "frames": "images/front/frame_%06d.png",
//!                "first_frame": 0,                     // optional: number of frame 0
//!                "region_px": [0, 0, 640, 480]}        // optional: a quadrant of quad footage
//!   }]
//! }
//! ```
//! A file with a higher `version`, or with fields this build does not know, is refused with
//! an error that says so rather than being half-read. Saves are atomic ([`fsutil`]).

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::calib::{
    CalibConfig, CalibError, CalibReport, Correspondence, Intrinsics, calibrate_camera,
};
use super::camera::{Camera, CameraError, RadialDistortion, matrix_from_rows, matrix_to_rows};
use super::carve::CarveConfig;
use super::filter::PoseFilterConfig;
use super::fit::FitConfig;
use super::fsutil::{self, FsError};
use super::marks::PoseMarks;
use super::model::{ArmModel, ModelError};
use super::pose::{BodyPose, PARAM_COUNT, TorsoPlacement};
use super::silhouette::{SilhouetteConfig, SilhouetteOverrides};
use super::target::{Target, TargetError};
use super::voxel::{Grid, GridError};

pub const PROJECT_VERSION: u32 = 1;

#[derive(Debug, thiserror::Error)]
pub enum ProjectError {
    #[error(transparent)]
    Io(#[from] FsError),
    #[error(
        "{path} is not a valid project file: {message}; fix it there, or restore the previous save ({path}.bak)"
    )]
    Parse { path: PathBuf, message: String },
    #[error(
        "{path}: \"version\" is {found}, which no voxarm writes; it must be a whole number from 1 to {supported}: fix the field"
    )]
    BadVersion {
        path: PathBuf,
        found: String,
        supported: u32,
    },
    #[error("{path} has no \"version\" field; is it a voxarm project file?")]
    MissingVersion { path: PathBuf },
    #[error(
        "{path} was written by a newer voxarm (project version {found}); this build reads version {supported}: update voxarm"
    )]
    NewerVersion {
        path: PathBuf,
        found: u64,
        supported: u32,
    },
    #[error("{path}: camera name '{name}' appears twice; give every camera its own name")]
    DuplicateCamera { path: PathBuf, name: String },
    #[error("{path}: the project has no cameras; add at least one")]
    NoCameras { path: PathBuf },
    #[error(
        "camera '{camera}' has no projection matrix yet; calibrate it first (click the cube in the workbench's Calibrate panel, or run `voxarm calibrate`)"
    )]
    NotCalibrated { camera: String },
    #[error(transparent)]
    Camera(#[from] CameraError),
    #[error("{path}: {source}")]
    CameraInFile {
        path: PathBuf,
        #[source]
        source: CameraError,
    },
    #[error(transparent)]
    Target(#[from] TargetError),
    #[error("{path}: {source}")]
    Grid {
        path: PathBuf,
        #[source]
        source: GridError,
    },
    #[error("{path}: {message}")]
    Silhouette { path: PathBuf, message: String },
    #[error(
        "{path}: camera '{camera}' takes a {region:?} px region of its images but its size is {size:?} px; make \"image_size_px\" the region's width and height"
    )]
    Region {
        path: PathBuf,
        camera: String,
        region: [u32; 2],
        size: [u32; 2],
    },
    #[error("{path}: {source}")]
    Model {
        path: PathBuf,
        #[source]
        source: ModelError,
    },
}

/// Image files of one camera.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraImages {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub background: Option<PathBuf>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<PathBuf>,
    /// Frame path pattern with a printf-style index, e.g. `images/front/frame_%06d.png`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frames: Option<String>,
    /// Chessboard pictures for the lens (`voxarm intrinsics`): a printf-style pattern
    /// numbered from 0 or 1 (`images/front/boards/board_%03d.png`) or a folder (every image in it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub board: Option<String>,
    /// The number in the file name of the project's frame 0 (footage numbered from 1 has
    /// `first_frame: 1`).
    #[serde(default, skip_serializing_if = "is_default")]
    pub first_frame: usize,
    /// The part of every image of this camera that is this camera's picture, `[x, y, w, h]`
    /// px: one quadrant of quad-split footage (the switcher put 4 cameras into one frame).
    /// `None`: the whole image. `w, h` equal `image_size_px`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region_px: Option<[u32; 4]>,
}

impl CameraImages {
    /// The stored path of the project's frame `index` (before resolving against the project
    /// folder), or `None` when the camera has no frames.
    pub fn frame_file(&self, index: usize) -> Option<String> {
        let pattern = self.frames.as_ref()?;
        // Saturating: a `first_frame` near usize::MAX names files that do not exist (and
        // says so when they are opened) instead of overflowing.
        Some(frame_path(pattern, self.first_frame.saturating_add(index)))
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProjectCamera {
    pub name: String,
    pub image_size_px: [u32; 2],
    #[serde(default)]
    pub image_from_world: Option<[[f64; 4]; 3]>,
    #[serde(default, skip_serializing_if = "RadialDistortion::is_zero")]
    pub distortion: RadialDistortion,
    #[serde(default)]
    pub correspondences: Vec<Correspondence>,
    #[serde(default)]
    pub images: CameraImages,
    /// The lens from board images (`voxarm intrinsics`); with it the camera is placed by PnP.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intrinsics: Option<Intrinsics>,
    /// This camera's replacements for the shared silhouette settings.
    #[serde(default, skip_serializing_if = "is_default")]
    pub silhouette: SilhouetteOverrides,
}

fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

impl ProjectCamera {
    /// Takes the matrix and lens of a solve of this camera. Returns whether they moved.
    pub fn store_solve(&mut self, report: &CalibReport) -> bool {
        let matrix = Some(matrix_to_rows(report.camera.image_from_world()));
        let distortion = report.camera.distortion();
        let moved = self.image_from_world != matrix || self.distortion != distortion;
        self.image_from_world = matrix;
        self.distortion = distortion;
        moved
    }

    /// The calibrated camera, or an error saying it needs calibrating.
    pub fn camera(&self) -> Result<Camera, ProjectError> {
        let Some(rows) = &self.image_from_world else {
            return Err(ProjectError::NotCalibrated {
                camera: self.name.clone(),
            });
        };
        Ok(
            Camera::new(&self.name, self.image_size_px, matrix_from_rows(rows))?
                .with_distortion(self.distortion),
        )
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Project {
    pub version: u32,
    pub name: String,
    /// Calibration target file; `None` means the built-in 50 cm cube.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<PathBuf>,
    #[serde(default)]
    pub calibration: CalibConfig,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fps: Option<f64>,
    #[serde(default)]
    pub frame_count: usize,
    /// The voxel space (default: the paper's 1 cm, 150 x 150 x 100).
    #[serde(default)]
    pub grid: Grid,
    /// Silhouette settings shared by every camera (each may override some).
    #[serde(default)]
    pub silhouette: SilhouetteConfig,
    #[serde(default)]
    pub carve: CarveConfig,
    /// The arm model (default: `assets/models/arm.json`).
    #[serde(default)]
    pub model: ArmModel,
    #[serde(default)]
    pub fit: FitConfig,
    /// The AR Kalman filter of the motion parameters.
    #[serde(default)]
    pub filter: PoseFilterConfig,
    /// The first frame's pose, fitted by hand (or written by the studio); tracking starts here.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_pose: Option<InitialPose>,
    /// Joints marked in the images to set the initial pose from (the Pose panel's marks,
    /// [`crate::engine::marks`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose_marks: Option<PoseMarks>,
    pub cameras: Vec<ProjectCamera>,
}

/// The hand-fitted first frame: the torso's placement (fixed while tracking) and the 8
/// motion parameters (degrees, see `engine::pose`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialPose {
    #[serde(default)]
    pub frame: usize,
    pub placement: TorsoPlacement,
    pub params_deg: [f64; PARAM_COUNT],
}

impl InitialPose {
    /// The torso and arm angles, without the frame.
    pub fn body(&self) -> BodyPose {
        BodyPose {
            placement: self.placement,
            params_deg: self.params_deg,
        }
    }
}

#[derive(Deserialize)]
struct VersionProbe {
    version: Option<serde_json::Value>,
}

impl Project {
    pub fn new(name: impl Into<String>, cameras: Vec<ProjectCamera>) -> Self {
        Self {
            version: PROJECT_VERSION,
            name: name.into(),
            target: None,
            calibration: CalibConfig::default(),
            fps: None,
            frame_count: 0,
            grid: Grid::default(),
            silhouette: SilhouetteConfig::default(),
            carve: CarveConfig::default(),
            model: ArmModel::default(),
            fit: FitConfig::default(),
            filter: PoseFilterConfig::default(),
            initial_pose: None,
            pose_marks: None,
            cameras,
        }
    }

    pub fn load(path: &Path) -> Result<Self, ProjectError> {
        let text = fsutil::read_to_string(path)?;
        Self::from_json(&text, path)
    }

    /// Parses project JSON; `path` is only used in messages.
    pub fn from_json(text: &str, path: &Path) -> Result<Self, ProjectError> {
        let parse_err = |e: serde_json::Error| ProjectError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        let probe: VersionProbe = serde_json::from_str(text).map_err(parse_err)?;
        let Some(version) = probe.version else {
            return Err(ProjectError::MissingVersion {
                path: path.to_path_buf(),
            });
        };
        let Some(version) = version.as_u64().filter(|&v| v >= 1) else {
            return Err(ProjectError::BadVersion {
                path: path.to_path_buf(),
                found: version.to_string(),
                supported: PROJECT_VERSION,
            });
        };
        if version > u64::from(PROJECT_VERSION) {
            return Err(ProjectError::NewerVersion {
                path: path.to_path_buf(),
                found: version,
                supported: PROJECT_VERSION,
            });
        }
        let project: Project = serde_json::from_str(text).map_err(|e| {
            let message = e.to_string();
            let message = if message.starts_with("unknown field") {
                format!(
                    "{message}; the file may come from a newer voxarm or have a typo in a field name"
                )
            } else {
                message
            };
            ProjectError::Parse {
                path: path.to_path_buf(),
                message,
            }
        })?;
        project.validate(path)?;
        Ok(project)
    }

    fn validate(&self, path: &Path) -> Result<(), ProjectError> {
        if self.cameras.is_empty() {
            return Err(ProjectError::NoCameras {
                path: path.to_path_buf(),
            });
        }
        self.grid.validate().map_err(|source| ProjectError::Grid {
            path: path.to_path_buf(),
            source,
        })?;
        let model_err = |source| ProjectError::Model {
            path: path.to_path_buf(),
            source,
        };
        self.model.validate().map_err(model_err)?;
        if let Some(initial) = &self.initial_pose {
            self.model
                .check_pose(&initial.params_deg)
                .map_err(model_err)?;
        }
        let mut names = HashSet::new();
        for cam in &self.cameras {
            if !names.insert(cam.name.as_str()) {
                return Err(ProjectError::DuplicateCamera {
                    path: path.to_path_buf(),
                    name: cam.name.clone(),
                });
            }
            let [w, h] = cam.image_size_px;
            if w == 0 || h == 0 {
                return Err(ProjectError::CameraInFile {
                    path: path.to_path_buf(),
                    source: CameraError::EmptyImage {
                        name: cam.name.clone(),
                        width: w,
                        height: h,
                    },
                });
            }
            if cam.image_from_world.is_some() {
                cam.camera().map_err(|e| match e {
                    ProjectError::Camera(source) => ProjectError::CameraInFile {
                        path: path.to_path_buf(),
                        source,
                    },
                    other => other,
                })?;
            }
            if let Some([_, _, w, h]) = cam.images.region_px
                && [w, h] != cam.image_size_px
            {
                return Err(ProjectError::Region {
                    path: path.to_path_buf(),
                    camera: cam.name.clone(),
                    region: [w, h],
                    size: cam.image_size_px,
                });
            }
            self.silhouette
                .with_overrides(&cam.silhouette)
                .validate()
                .map_err(|e| ProjectError::Silhouette {
                    path: path.to_path_buf(),
                    message: format!("camera '{}': {e}", cam.name),
                })?;
        }
        Ok(())
    }

    pub fn to_json(&self) -> String {
        // Serialising plain data with string keys cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }

    /// Saves atomically (temp file + rename, previous version kept as `.bak`).
    pub fn save(&self, path: &Path) -> Result<(), ProjectError> {
        Ok(fsutil::write_atomic(path, self.to_json().as_bytes())?)
    }

    /// Resolves a path stored in the project against the project file's folder.
    pub fn resolve(project_path: &Path, stored: &Path) -> PathBuf {
        if stored.is_absolute() {
            stored.to_path_buf()
        } else {
            project_path
                .parent()
                .unwrap_or_else(|| Path::new("."))
                .join(stored)
        }
    }

    /// The same project with every stored relative path (target, images) made absolute
    /// against `project_path`'s folder, so it can be saved anywhere else ("Save As").
    pub fn with_absolute_paths(&self, project_path: &Path) -> Self {
        let abs = |p: &Path| Self::resolve(project_path, p);
        let mut out = self.clone();
        out.target = out.target.as_deref().map(abs);
        for cam in &mut out.cameras {
            let images = &mut cam.images;
            images.background = images.background.as_deref().map(abs);
            images.calibration = images.calibration.as_deref().map(abs);
            images.frames = images
                .frames
                .as_deref()
                .map(|f| abs(Path::new(f)).to_string_lossy().into_owned());
        }
        out
    }

    /// The calibration target (the built-in cube when none is named).
    pub fn load_target(&self, project_path: &Path) -> Result<Target, ProjectError> {
        match &self.target {
            Some(stored) => Ok(Target::load(&Self::resolve(project_path, stored))?),
            None => Ok(Target::cube50()),
        }
    }

    pub fn camera(&self, name: &str) -> Option<&ProjectCamera> {
        self.cameras.iter().find(|c| c.name == name)
    }

    /// A starting pose for a project that has none: arms hanging, torso at the grid's centre
    /// (in X and Y) at the height the default grid is built around (its origin 20 cm below
    /// the waist), every joint at 0 deg or the nearest limit.
    pub fn rest_pose(&self, frame: usize) -> InitialPose {
        let g = &self.grid;
        let centre = |a: usize| g.origin_cm[a] + 0.5 * g.dims[a] as f64 * g.voxel_cm;
        let mut params_deg = [0.0; PARAM_COUNT];
        self.model.clamp(&mut params_deg);
        InitialPose {
            frame,
            placement: TorsoPlacement::upright([centre(0), centre(1), g.origin_cm[2] + 20.0], 0.0),
            params_deg,
        }
    }

    /// Solves every camera from its clicks on `target` with `config`, each solved matrix
    /// (and lens distortion) stored in the project; a camera that cannot be solved keeps the
    /// matrix it has (e.g. an imported one). One report per camera, in order: what
    /// `voxarm calibrate`, the workbench and the tests all call.
    pub fn solve_cameras(
        &mut self,
        target: &Target,
        config: &CalibConfig,
    ) -> Vec<Result<CalibReport, CalibError>> {
        (0..self.cameras.len())
            .map(|i| self.solve_camera(i, target, config))
            .collect()
    }

    /// [`Self::solve_cameras`] for camera `index` alone (an edit of its clicks).
    pub fn solve_camera(
        &mut self,
        index: usize,
        target: &Target,
        config: &CalibConfig,
    ) -> Result<CalibReport, CalibError> {
        let cam = &mut self.cameras[index];
        let report = calibrate_camera(
            &cam.name,
            cam.image_size_px,
            target,
            &cam.correspondences,
            config,
            cam.intrinsics.as_ref(),
        );
        if let Ok(r) = &report {
            cam.store_solve(r);
        }
        report
    }

    /// Every camera, calibrated; an error names the first that is not.
    pub fn solved_cameras(&self) -> Result<Vec<Camera>, ProjectError> {
        self.cameras.iter().map(ProjectCamera::camera).collect()
    }
}

/// Longest file name common file systems accept (ext4, NTFS, APFS: 255 bytes).
const MAX_FRAME_NAME_BYTES: usize = 255;

/// Expands a printf-style frame pattern (`%d`, `%06d`) with an index.
pub fn frame_path(pattern: &str, index: usize) -> String {
    let Some(start) = pattern.find('%') else {
        return pattern.to_string();
    };
    let rest = &pattern[start + 1..];
    let Some(d) = rest.find('d') else {
        return pattern.to_string();
    };
    // No file system takes a name over 255 bytes, so wider padding can only make a name
    // that fails to open (with an error naming it); the cap keeps `%99999999999d` from
    // asking for gigabytes of zeros.
    let width: usize = rest[..d]
        .trim_start_matches('0')
        .parse()
        .unwrap_or(0)
        .min(MAX_FRAME_NAME_BYTES);
    format!(
        "{}{:0width$}{}",
        &pattern[..start],
        index,
        &rest[d + 1..],
        width = width
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Project {
        Project::new(
            "t",
            vec![ProjectCamera {
                name: "front".into(),
                image_size_px: [640, 480],
                image_from_world: None,
                distortion: RadialDistortion::default(),
                correspondences: vec![Correspondence {
                    point: "corner_000".into(),
                    pixel_px: [1.0, 2.0],
                    clicked_px: None,
                }],
                images: CameraImages::default(),
                intrinsics: None,
                silhouette: SilhouetteOverrides::default(),
            }],
        )
    }

    #[test]
    fn round_trips_through_json() {
        let p = sample();
        let back = Project::from_json(&p.to_json(), Path::new("p.json")).unwrap();
        assert_eq!(back, p);
    }

    #[test]
    fn newer_versions_and_unknown_fields_are_refused_with_a_reason() {
        let json = sample()
            .to_json()
            .replace("\"version\": 1", "\"version\": 2");
        assert!(matches!(
            Project::from_json(&json, Path::new("p.json")),
            Err(ProjectError::NewerVersion { found: 2, .. })
        ));
        let json = sample()
            .to_json()
            .replacen("\"name\"", "\"colour\": 1, \"name\"", 1);
        let err = Project::from_json(&json, Path::new("p.json")).unwrap_err();
        assert!(err.to_string().contains("newer voxarm"), "{err}");
        assert!(matches!(
            Project::from_json("{\"name\": 1}", Path::new("p.json")),
            Err(ProjectError::MissingVersion { .. })
        ));
    }

    #[test]
    fn frame_patterns_expand() {
        assert_eq!(frame_path("a/frame_%06d.png", 12), "a/frame_000012.png");
        assert_eq!(frame_path("f%d.png", 7), "f7.png");
    }
}
