//! [`export`]: a project's calibrated cameras in a foreign format (conventions in the parent
//! module). Everything is checked before the first file is written; every file is written
//! atomically ([`fsutil::write_atomic`], the previous version kept as `.bak`).

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Matrix4, Vector4};

use super::{CalibFormat, CalibOptions, NEGLIGIBLE_SHIFT_PX};
use crate::engine::camera::Camera;
use crate::engine::fsutil::{self, FsError};
use crate::engine::io::foreign::{self, ForeignCamera};
use crate::engine::io::middlebury::{self, PAR_SUFFIX, ParCamera};
use crate::engine::io::{anipose, opencv, pmatrix};
use crate::engine::project::{Project, ProjectCamera, ProjectError};

#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error(transparent)]
    Io(#[from] FsError),
    #[error(transparent)]
    Project(#[from] ProjectError),
    #[error(
        "no camera of the project is calibrated; run `voxarm calibrate` or `voxarm calib import` first"
    )]
    NothingCalibrated,
    /// The format cannot hold part of the camera and dropping it would move pixels.
    #[error(
        "camera '{camera}': {format} cannot hold {what}, which moves pixels by up to {shift_px:.2} px; pass --lossy to write the camera without it"
    )]
    Lossy {
        camera: String,
        format: &'static str,
        what: &'static str,
        shift_px: f64,
    },
    #[error("camera '{camera}': {rule}; rename the camera")]
    BadName { camera: String, rule: &'static str },
    #[error(
        "{path} is a file; pmatrix writes one NAME.txt per camera into a folder: name a folder"
    )]
    NotAFolder { path: PathBuf },
    #[error(
        "voxarm reads {format} calibrations but does not write them; export to opencv-yaml, anipose or pmatrix instead"
    )]
    ImportOnly { format: &'static str },
    #[error("cannot create the folder {path}: {io}; check the path and its permissions")]
    CreateDir { path: PathBuf, io: std::io::Error },
}

/// What an export wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportReport {
    pub files: Vec<PathBuf>,
    /// The cameras written, in project order.
    pub cameras: Vec<String>,
    /// Cameras without a calibration (not written).
    pub skipped: Vec<String>,
    /// What people should know: skipped cameras, dropped terms, file naming.
    pub warnings: Vec<String>,
}

const YAML_KEY_RULE: &str = "an OpenCV YAML key holds only letters, digits, '_' and '-' and starts with a letter or '_' (opencv-json takes any name)";
const PAR_NAME_RULE: &str = "a Middlebury image name cannot hold spaces, commas or '#'";
const FILE_NAME_RULE: &str =
    "the name must make a file name (no '/', '\\', control characters; not '.' or '..')";

/// Writes the project's calibrated cameras to `path` (a file; for `pmatrix` a folder, for
/// `middlebury` a file or a folder that gets `<project>_par.txt`).
pub fn export(
    project: &Project,
    path: &Path,
    format: CalibFormat,
    options: &CalibOptions,
) -> Result<ExportReport, ExportError> {
    let mut report = ExportReport {
        files: Vec::new(),
        cameras: Vec::new(),
        skipped: Vec::new(),
        warnings: Vec::new(),
    };
    let mut cameras: Vec<(&ProjectCamera, Camera)> = Vec::new();
    for pc in &project.cameras {
        if pc.image_from_world.is_none() {
            report.skipped.push(pc.name.clone());
            report.warnings.push(format!(
                "camera '{}' is not calibrated; not exported",
                pc.name
            ));
            continue;
        }
        cameras.push((pc, pc.camera()?));
    }
    if cameras.is_empty() {
        return Err(ExportError::NothingCalibrated);
    }
    let mut warnings = Vec::new();
    let mut lossy = |camera: &Camera, what: &'static str, shift_px: f64| {
        check_lossy(camera, what, shift_px, format, options.lossy, &mut warnings)
    };
    let unit = options.unit;
    let files: Vec<(PathBuf, String)> = match format {
        CalibFormat::Qualisys => {
            return Err(ExportError::ImportOnly {
                format: format.name(),
            });
        }
        CalibFormat::OpencvYaml | CalibFormat::OpencvJson | CalibFormat::Anipose => {
            let mut out = Vec::with_capacity(cameras.len());
            for (_, cam) in &cameras {
                if format == CalibFormat::OpencvYaml && !opencv::is_yaml_key(&cam.name) {
                    return Err(bad_name(cam, YAML_KEY_RULE));
                }
                lossy(
                    cam,
                    "the skew K[0][1] (OpenCV ignores it)",
                    skew_shift_px(cam),
                )?;
                out.push(ForeignCamera::from_camera(cam, unit, format.pixel_origin()));
            }
            let text = match format {
                CalibFormat::OpencvYaml => opencv::write_yaml(&out),
                CalibFormat::OpencvJson => opencv::write_json(&out),
                _ => anipose::write(&out, unit),
            };
            vec![(path.to_path_buf(), text)]
        }
        CalibFormat::Middlebury => {
            let mut par = Vec::with_capacity(cameras.len());
            for (i, (pc, cam)) in cameras.iter().enumerate() {
                lossy(cam, "radial distortion", distortion_shift_px(cam))?;
                let image = image_name(pc);
                if image.contains(|c: char| c.is_whitespace() || c == ',' || c == '#') {
                    return Err(bad_name(cam, PAR_NAME_RULE));
                }
                let d = cam.decomposition();
                par.push(ParCamera {
                    line: i + 2,
                    image,
                    k: d.k,
                    camera_from_world_rotation: d.camera_from_world_rotation,
                    camera_from_world_translation_m: d.camera_from_world_translation_cm
                        * unit.per_cm(),
                });
            }
            let target = if path.is_dir() {
                path.join(format!("{}{PAR_SUFFIX}", safe_file_name(&project.name)))
            } else {
                path.to_path_buf()
            };
            if !target.to_string_lossy().ends_with(PAR_SUFFIX) {
                warnings.push(format!(
                    "{} does not end with {PAR_SUFFIX}: importing its folder will not find it (name the file itself)",
                    target.display()
                ));
            }
            vec![(target, middlebury::write_par(&par))]
        }
        CalibFormat::Pmatrix => {
            if path.exists() && !path.is_dir() {
                return Err(ExportError::NotAFolder {
                    path: path.to_path_buf(),
                });
            }
            let mut out = Vec::with_capacity(cameras.len());
            let s = unit.per_cm();
            let to_unit = Matrix4::from_diagonal(&Vector4::new(1.0 / s, 1.0 / s, 1.0 / s, 1.0));
            for (_, cam) in &cameras {
                lossy(cam, "radial distortion", distortion_shift_px(cam))?;
                if !is_file_name(&cam.name) {
                    return Err(bad_name(cam, FILE_NAME_RULE));
                }
                let p = cam.image_from_world() * to_unit;
                out.push((
                    path.join(format!("{}.txt", cam.name)),
                    pmatrix::write_matrix(&p, unit),
                ));
            }
            std::fs::create_dir_all(path).map_err(|io| ExportError::CreateDir {
                path: path.to_path_buf(),
                io,
            })?;
            out
        }
    };
    report.warnings.extend(warnings);
    for (file, text) in files {
        fsutil::write_atomic(&file, text.as_bytes())?;
        report.files.push(file);
    }
    report.cameras = cameras.iter().map(|(_, c)| c.name.clone()).collect();
    Ok(report)
}

/// Passes a negligible shift; a larger one is an error, or with `lossy` a warning.
fn check_lossy(
    camera: &Camera,
    what: &'static str,
    shift_px: f64,
    format: CalibFormat,
    lossy: bool,
    warnings: &mut Vec<String>,
) -> Result<(), ExportError> {
    if shift_px <= NEGLIGIBLE_SHIFT_PX {
        Ok(())
    } else if lossy {
        warnings.push(format!(
            "camera '{}': written without {what}, which moves pixels by up to {shift_px:.2} px",
            camera.name
        ));
        Ok(())
    } else {
        Err(ExportError::Lossy {
            camera: camera.name.clone(),
            format: format.name(),
            what,
            shift_px,
        })
    }
}

fn bad_name(cam: &Camera, rule: &'static str) -> ExportError {
    ExportError::BadName {
        camera: cam.name.clone(),
        rule,
    }
}

/// How far ignoring K's skew moves pixels (OpenCV's projection uses fx, fy, cx, cy only).
fn skew_shift_px(cam: &Camera) -> f64 {
    let k = cam.decomposition().k;
    let mut no_skew: Matrix3<f64> = k;
    no_skew[(0, 1)] = 0.0;
    foreign::max_shift_px(
        &k,
        cam.image_size_px,
        |n| foreign::pixel(&k, n),
        |n| foreign::pixel(&no_skew, n),
    )
}

/// How far dropping the radial distortion moves pixels.
fn distortion_shift_px(cam: &Camera) -> f64 {
    let d = cam.distortion();
    if d.is_zero() {
        return 0.0;
    }
    let k = cam.decomposition().k;
    foreign::max_shift_px(
        &k,
        cam.image_size_px,
        |n| foreign::pixel(&k, d.apply(n)),
        |n| foreign::pixel(&k, n),
    )
}

/// The image a camera's par line names: its single frame file when that is named after the
/// camera (as the Middlebury importer makes it), else `NAME.png`.
fn image_name(pc: &ProjectCamera) -> String {
    let own = pc.images.frames.as_deref().and_then(|f| {
        let p = Path::new(f);
        let named_after = p.file_stem().is_some_and(|s| s == pc.name.as_str());
        (!f.contains('%') && named_after)
            .then(|| p.file_name().map(|n| n.to_string_lossy().into_owned()))
            .flatten()
    });
    own.unwrap_or_else(|| format!("{}.png", pc.name))
}

fn is_file_name(name: &str) -> bool {
    !name.is_empty()
        && name != "."
        && name != ".."
        && !name.contains(|c: char| c == '/' || c == '\\' || c.is_control())
}

fn safe_file_name(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() {
        "calibration".into()
    } else {
        s
    }
}
