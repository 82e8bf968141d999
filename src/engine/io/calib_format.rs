//! Calibration exchange with voxarm's neighbours: [`import_into`] an existing project (the
//! cameras matched by name) and [`export`] a project's calibrated cameras, in any
//! [`CalibFormat`].
//!
//! | format | file | default unit | pixel (0, 0) | distortion |
//! |---|---|---|---|---|
//! | `opencv-yaml` | cv::FileStorage YAML, one mapping per camera ([`super::opencv`]) | mm | first pixel centre | k1 k2 p1 p2 k3 (.. s4) |
//! | `opencv-json` | the same in JSON | mm | first pixel centre | as above |
//! | `anipose` | Anipose / Pose2Sim TOML ([`super::anipose`]) | mm (Pose2Sim: m) | first pixel centre | as above |
//! | `middlebury` | `*_par.txt` ([`super::middlebury`]), a file or its folder | m | corner, numbers as given | none |
//! | `pmatrix` | a folder of `NAME.txt` 3x4 matrices, or one file ([`super::pmatrix`]) | cm | corner, numbers as given | none |
//! | `qualisys` | QTM `*.qca.txt` XML ([`super::qualisys`]) | mm | first pixel centre | k1 k2 k3 p1 p2 |
//!
//! Conventions: voxarm's world is in cm, a file's in [`CalibOptions::unit`]. OpenCV-family
//! principal points move by half a pixel each way ([`super::foreign::PixelOrigin`]), so round
//! trips are exact. What a target model cannot hold is measured in pixels over the image
//! ([`foreign::max_shift_px`]): up to [`NEGLIGIBLE_SHIFT_PX`] it is dropped silently, beyond it
//! the import or export is refused unless [`CalibOptions::lossy`], which drops it with a
//! warning. That covers OpenCV's p1, p2, k3.. on import (voxarm models k1, k2), voxarm's
//! skew on export to the OpenCV family (whose functions ignore K[0][1]), and voxarm's radial
//! distortion on export to the formats without distortion.
//!
//! Import replaces `image_from_world` and `distortion` of every matched camera and leaves
//! everything else (clicks, images) alone. It checks everything before it changes anything.
//! A file camera without a project camera, and the reverse, are warnings that name them; no
//! match at all, a different image size, or an unusable camera is an error.

use std::path::{Path, PathBuf};

use nalgebra::Matrix3x4;

use super::foreign::{self, ForeignCamera, PixelOrigin};
use super::{At, ImportError, WorldUnit, middlebury, pmatrix};
use crate::engine::camera::{Camera, RadialDistortion, matrix_to_rows};
use crate::engine::fsutil;
use crate::engine::project::Project;

mod export;
pub use export::{ExportError, ExportReport, export};

/// Largest pixel shift that dropping a term may cause without a word: a tenth of a pixel,
/// well under the half-pixel accuracy of clicked calibration points.
pub const NEGLIGIBLE_SHIFT_PX: f64 = 0.1;
/// Camera spreads (largest distance between two imported camera centres) outside this range
/// are worth a warning: a wrong `unit` scales the world by 10 to 1000, which makes a room-sized
/// rig (1-20 m) look like a few centimetres or a few kilometres.
pub const PLAUSIBLE_SPREAD_CM: [f64; 2] = [10.0, 10_000.0];

/// A calibration file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CalibFormat {
    OpencvYaml,
    OpencvJson,
    Anipose,
    Middlebury,
    Pmatrix,
    Qualisys,
}

impl CalibFormat {
    pub const ALL: [CalibFormat; 6] = [
        CalibFormat::OpencvYaml,
        CalibFormat::OpencvJson,
        CalibFormat::Anipose,
        CalibFormat::Middlebury,
        CalibFormat::Pmatrix,
        CalibFormat::Qualisys,
    ];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            CalibFormat::OpencvYaml => "opencv-yaml",
            CalibFormat::OpencvJson => "opencv-json",
            CalibFormat::Anipose => "anipose",
            CalibFormat::Middlebury => "middlebury",
            CalibFormat::Pmatrix => "pmatrix",
            CalibFormat::Qualisys => "qualisys",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The unit assumed when none is given: the usual one of the tools that write the format
    /// (OpenCV and Anipose boards are mostly measured in mm; Middlebury is defined in m).
    pub fn default_unit(self) -> WorldUnit {
        match self {
            CalibFormat::OpencvYaml
            | CalibFormat::OpencvJson
            | CalibFormat::Anipose
            | CalibFormat::Qualisys => WorldUnit::Millimetre,
            CalibFormat::Middlebury => WorldUnit::Metre,
            CalibFormat::Pmatrix => WorldUnit::Centimetre,
        }
    }

    pub fn pixel_origin(self) -> PixelOrigin {
        match self {
            CalibFormat::OpencvYaml
            | CalibFormat::OpencvJson
            | CalibFormat::Anipose
            | CalibFormat::Qualisys => PixelOrigin::FirstPixelCentre,
            CalibFormat::Middlebury | CalibFormat::Pmatrix => PixelOrigin::Corner,
        }
    }
}

/// How to read or write a file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibOptions {
    /// The length unit of the file's world.
    pub unit: WorldUnit,
    /// Drop what the target model cannot hold, with a warning, instead of refusing.
    pub lossy: bool,
}

impl CalibOptions {
    /// The format's default unit, nothing dropped.
    pub fn for_format(format: CalibFormat) -> Self {
        Self {
            unit: format.default_unit(),
            lossy: false,
        }
    }
}

/// What an import changed.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportReport {
    /// The file read (for a folder, the folder).
    pub source: PathBuf,
    /// Project cameras that took the file's calibration, in project order.
    pub updated: Vec<String>,
    /// File cameras without a project camera of that name (skipped).
    pub not_in_project: Vec<String>,
    /// Project cameras the file does not have (their calibration is kept).
    pub not_in_file: Vec<String>,
    /// What people should know: skipped cameras, dropped terms, reset distortion.
    pub warnings: Vec<String>,
}

/// A camera read from any format, in voxarm's conventions.
struct Incoming {
    name: String,
    source: PathBuf,
    at: At,
    image_size_px: Option<[u32; 2]>,
    image_from_world_cm: Matrix3x4<f64>,
    /// The file's camera, for the OpenCV family (its distortion may hold unmodelled terms).
    foreign: Option<ForeignCamera>,
}

impl Incoming {
    fn distortion(&self) -> RadialDistortion {
        self.foreign
            .as_ref()
            .map(|f| f.distortion.radial())
            .unwrap_or_default()
    }
}

/// Reads `path` in `format` and sets the calibration of the project's cameras of the same
/// names. On error the project is unchanged.
pub fn import_into(
    project: &mut Project,
    path: &Path,
    format: CalibFormat,
    options: &CalibOptions,
) -> Result<ImportReport, ImportError> {
    let incoming = read(path, format, options.unit)?;
    for (i, cam) in incoming.iter().enumerate() {
        if incoming[..i].iter().any(|c| c.name == cam.name) {
            return Err(ImportError::DuplicateCamera {
                name: cam.name.clone(),
            });
        }
    }
    let mut report = ImportReport {
        source: path.to_path_buf(),
        updated: Vec::new(),
        not_in_project: Vec::new(),
        not_in_file: Vec::new(),
        warnings: Vec::new(),
    };
    let mut updates = Vec::new();
    let mut centres = Vec::new();
    for cam in &incoming {
        let Some(index) = project.cameras.iter().position(|c| c.name == cam.name) else {
            report.not_in_project.push(cam.name.clone());
            continue;
        };
        let pc = &project.cameras[index];
        if let Some(file_px) = cam.image_size_px
            && file_px != pc.image_size_px
        {
            if is_codec_crop(file_px, pc.image_size_px) {
                report.warnings.push(format!(
                    "camera '{}' is {}x{} px in the file but {}x{} px in the footage; taken as the same sensor with the right or bottom edge cut (video codecs pad and crop to 16 px blocks), pixel (0, 0) at the same place",
                    cam.name, file_px[0], file_px[1], pc.image_size_px[0], pc.image_size_px[1]
                ));
            } else {
                return Err(ImportError::ImageSizeMismatch {
                    path: cam.source.clone(),
                    at: cam.at,
                    camera: cam.name.clone(),
                    file_px,
                    project_px: pc.image_size_px,
                });
            }
        }
        check_unmodelled(cam, pc.image_size_px, options.lossy, &mut report.warnings)?;
        let distortion = cam.distortion();
        let camera = Camera::new(&cam.name, pc.image_size_px, cam.image_from_world_cm)
            .map_err(|source| ImportError::Unusable {
                path: cam.source.clone(),
                at: cam.at,
                source,
            })?
            .with_distortion(distortion);
        if cam.foreign.is_none() && !pc.distortion.is_zero() {
            report.warnings.push(format!(
                "camera '{}': {} has no distortion, so its k1, k2 were reset to 0",
                cam.name,
                format.name()
            ));
        }
        centres.push(camera.center_in_world());
        updates.push((index, matrix_to_rows(camera.image_from_world()), distortion));
    }
    if updates.is_empty() {
        let names = |v: Vec<&str>| v.join(", ");
        return Err(ImportError::NoMatchingCamera {
            path: path.to_path_buf(),
            in_file: names(incoming.iter().map(|c| c.name.as_str()).collect()),
            in_project: names(project.cameras.iter().map(|c| c.name.as_str()).collect()),
        });
    }
    if let Some(w) = spread_warning(&centres, options.unit) {
        report.warnings.push(w);
    }
    updates.sort_by_key(|u| u.0);
    for (index, rows, distortion) in updates {
        let pc = &mut project.cameras[index];
        pc.image_from_world = Some(rows);
        pc.distortion = distortion;
        report.updated.push(pc.name.clone());
    }
    for name in &report.not_in_project {
        report.warnings.push(format!(
            "camera '{name}' is in the file but not in the project; skipped"
        ));
    }
    for pc in &project.cameras {
        if !report.updated.contains(&pc.name) {
            report.not_in_file.push(pc.name.clone());
            report.warnings.push(format!(
                "camera '{}' is not in the file; it keeps its calibration",
                pc.name
            ));
        }
    }
    Ok(report)
}

/// Largest difference per side between a file's image size and the footage's that is taken
/// as the same image with an edge cut: video encoders work in 16 x 16 blocks and pad the
/// picture to a multiple of 16 (1080 -> 1088), which decoders may or may not crop again.
pub const CODEC_CROP_PX: u32 = 16;

/// Same top-left pixel, sides differing by less than [`CODEC_CROP_PX`].
fn is_codec_crop(file_px: [u32; 2], footage_px: [u32; 2]) -> bool {
    file_px
        .iter()
        .zip(footage_px)
        .all(|(&a, b)| a.abs_diff(b) < CODEC_CROP_PX)
}

/// A warning when the cameras' spread suggests the wrong unit (see [`PLAUSIBLE_SPREAD_CM`]).
fn spread_warning(centres: &[glam::DVec3], unit: WorldUnit) -> Option<String> {
    let spread_cm = centres
        .iter()
        .flat_map(|a| centres.iter().map(move |b| a.distance(*b)))
        .fold(0.0, f64::max);
    let [low, high] = PLAUSIBLE_SPREAD_CM;
    (centres.len() >= 2 && !(low..=high).contains(&spread_cm)).then(|| {
        format!(
            "the cameras are up to {spread_cm:.3} cm apart with the file read in {}; if the rig is not that size, import again with the right --unit",
            unit.symbol()
        )
    })
}

/// Refuses (or, `lossy`, warns about) OpenCV terms that move pixels beyond the negligible.
fn check_unmodelled(
    cam: &Incoming,
    image_size_px: [u32; 2],
    lossy: bool,
    warnings: &mut Vec<String>,
) -> Result<(), ImportError> {
    let Some(f) = &cam.foreign else {
        return Ok(());
    };
    let terms = f.distortion.unmodelled();
    if terms.is_empty() {
        return Ok(());
    }
    let radial = f.distortion.radial();
    let shift_px = foreign::max_shift_px(
        &f.k,
        image_size_px,
        |n| foreign::pixel(&f.k, f.distortion.apply(n)),
        |n| foreign::pixel(&f.k, radial.apply(n)),
    );
    if shift_px <= NEGLIGIBLE_SHIFT_PX {
        return Ok(());
    }
    if !lossy {
        return Err(ImportError::UnmodelledDistortion {
            path: cam.source.clone(),
            at: cam.at,
            camera: cam.name.clone(),
            terms: terms.join(", "),
            shift_px,
        });
    }
    warnings.push(format!(
        "camera '{}': dropped the distortion terms {}, which move pixels by up to {shift_px:.2} px",
        cam.name,
        terms.join(", ")
    ));
    Ok(())
}

/// Every camera of the file (or folder) in voxarm's conventions.
fn read(path: &Path, format: CalibFormat, unit: WorldUnit) -> Result<Vec<Incoming>, ImportError> {
    let from_foreign = |cams: Vec<ForeignCamera>, source: &Path| {
        cams.into_iter()
            .map(|f| Incoming {
                name: f.name.clone(),
                source: source.to_path_buf(),
                at: At(f.line),
                image_size_px: f.image_size_px,
                image_from_world_cm: f.image_from_world_cm(unit, format.pixel_origin()),
                foreign: Some(f),
            })
            .collect()
    };
    match format {
        CalibFormat::OpencvYaml
        | CalibFormat::OpencvJson
        | CalibFormat::Anipose
        | CalibFormat::Qualisys => {
            let text = fsutil::read_to_string(path)?;
            let cams = match format {
                CalibFormat::OpencvYaml => super::opencv::parse_yaml(&text, path)?,
                CalibFormat::OpencvJson => super::opencv::parse_json(&text, path)?,
                CalibFormat::Qualisys => super::qualisys::parse(&text, path)?,
                _ => super::anipose::parse(&text, path)?,
            };
            Ok(from_foreign(cams, path))
        }
        CalibFormat::Middlebury => {
            let par = if path.is_dir() {
                middlebury::find_par_file(path)?
            } else {
                path.to_path_buf()
            };
            let text = fsutil::read_to_string(&par)?;
            let cams = middlebury::parse_par(&text, &par)?;
            Ok(cams
                .iter()
                .map(|c| Incoming {
                    name: c.name(),
                    source: par.clone(),
                    at: At(Some(c.line)),
                    image_size_px: None,
                    image_from_world_cm: super::image_from_world_cm(&c.image_from_world_m(), unit),
                    foreign: None,
                })
                .collect())
        }
        CalibFormat::Pmatrix => {
            let files = if path.is_dir() {
                matrix_files(path)?
            } else {
                vec![path.to_path_buf()]
            };
            let mut out = Vec::with_capacity(files.len());
            for file in files {
                let text = fsutil::read_to_string(&file)?;
                let (m, line) = pmatrix::parse_matrix(&text, &file)?;
                out.push(Incoming {
                    name: file_stem(&file),
                    at: At(Some(line)),
                    source: file,
                    image_size_px: None,
                    image_from_world_cm: super::image_from_world_cm(&m, unit),
                    foreign: None,
                });
            }
            Ok(out)
        }
    }
}

/// The `*.txt` files of a folder, sorted; an error when there are none.
fn matrix_files(dir: &Path) -> Result<Vec<PathBuf>, ImportError> {
    let entries = std::fs::read_dir(dir).map_err(|io| ImportError::ListDir {
        dir: dir.to_path_buf(),
        io,
    })?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "txt"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(ImportError::NoCamerasIn {
            path: dir.to_path_buf(),
            hint: "put one NAME.txt with the 3x4 matrix of camera NAME in the folder",
        });
    }
    Ok(files)
}

fn file_stem(path: &Path) -> String {
    path.file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned())
}

#[cfg(test)]
mod tests;
