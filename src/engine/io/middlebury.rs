//! The Middlebury multi-view stereo data sets (Seitz, Curless, Diebel, Scharstein, Szeliski).
//!
//! A data set folder holds PNG images and `<name>_par.txt`: a first line with the image
//! count, then one line per image, `imgname.png k11 k12 k13 k21 k22 k23 k31 k32 k33 r11 r12
//! r13 r21 r22 r23 r31 r32 r33 t1 t2 t3`, with `P = K [R | t]`, world in metres, pixel origin
//! top-left. [`import_dir`] turns it into a project (world in cm, one camera per image, named
//! after the image's file stem). `<name>_good_silhouette_images.txt`, when present, lists the
//! images whose silhouettes the authors found reliable ([`good_silhouettes`]). [`write_par`]
//! writes cameras back in the same layout (used by `calib export --format middlebury`).
//!
//! Silhouettes are not part of the data; the README gives a recipe for its black background,
//! which [`silhouette`] follows: threshold the colour at 0.19 of full scale, dilate by 10 px,
//! erode by 7 px. The imported project keys that backdrop itself
//! ([`SilhouetteMode::Backdrop`]), so it carves as it is.

use std::path::{Path, PathBuf};

use image::{GrayImage, RgbImage};
use imageproc::distance_transform::Norm;
use imageproc::morphology::{dilate_mut, erode_mut};
use nalgebra::{Matrix3, Matrix3x4, Vector3};

use super::{ImportError, ImportedCamera, WorldUnit, build_project, image_size_px, number, tokens};
use crate::engine::fsutil;
use crate::engine::mask::Mask;
use crate::engine::project::Project;
use crate::engine::silhouette::SilhouetteMode;

/// Suffix of the calibration file in a data set folder.
pub const PAR_SUFFIX: &str = "_par.txt";
/// Suffix of the list of images with reliable silhouettes.
pub const GOOD_SILHOUETTES_SUFFIX: &str = "_good_silhouette_images.txt";
/// Values on a camera line: the image name, K (9), R (9), t (3).
const VALUES_PER_CAMERA: usize = 1 + 9 + 9 + 3;

/// One camera line of a `*_par.txt`.
#[derive(Clone, Debug, PartialEq)]
pub struct ParCamera {
    /// 1-based line in the file.
    pub line: usize,
    /// Image file name, relative to the file's folder.
    pub image: String,
    pub k: Matrix3<f64>,
    pub camera_from_world_rotation: Matrix3<f64>,
    pub camera_from_world_translation_m: Vector3<f64>,
}

impl ParCamera {
    /// The camera name: the image's file stem (`dinoSR0001.png` -> `dinoSR0001`).
    pub fn name(&self) -> String {
        stem(&self.image)
    }

    /// `K [R | t]` with the world in metres, as published.
    pub fn image_from_world_m(&self) -> Matrix3x4<f64> {
        let mut rt = Matrix3x4::zeros();
        rt.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&self.camera_from_world_rotation);
        rt.set_column(3, &self.camera_from_world_translation_m);
        self.k * rt
    }
}

fn stem(file: &str) -> String {
    Path::new(file)
        .file_stem()
        .map_or_else(|| file.to_string(), |s| s.to_string_lossy().into_owned())
}

/// Parses a `*_par.txt` (`path` is only used in messages). Blank lines and `#` comments are
/// skipped; the count line must match the number of camera lines.
pub fn parse_par(text: &str, path: &Path) -> Result<Vec<ParCamera>, ImportError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, tokens(l).collect::<Vec<_>>()))
        .filter(|(_, t)| !t.is_empty());
    let Some((count_line, count_tokens)) = lines.next() else {
        return Err(ImportError::BadCountLine {
            path: path.to_path_buf(),
            line: 1,
            found: String::new(),
        });
    };
    let declared = match count_tokens.as_slice() {
        [n] => n.parse::<usize>().ok(),
        _ => None,
    };
    let Some(declared) = declared else {
        return Err(ImportError::BadCountLine {
            path: path.to_path_buf(),
            line: count_line,
            found: count_tokens.join(" "),
        });
    };
    // The count comes from the file: reserve for the lines that are there, not for it.
    let mut cameras = Vec::new();
    for (line, t) in lines {
        if t.len() != VALUES_PER_CAMERA {
            return Err(ImportError::ValueCount {
                path: path.to_path_buf(),
                line,
                what: "a camera line (image name, K 3x3, R 3x3, t 3)",
                expected: VALUES_PER_CAMERA,
                found: t.len(),
            });
        }
        let mut v = [0.0; VALUES_PER_CAMERA - 1];
        for (slot, token) in v.iter_mut().zip(&t[1..]) {
            *slot = number(token, path, line)?;
        }
        cameras.push(ParCamera {
            line,
            image: t[0].to_string(),
            k: Matrix3::from_row_slice(&v[0..9]),
            camera_from_world_rotation: Matrix3::from_row_slice(&v[9..18]),
            camera_from_world_translation_m: Vector3::from_row_slice(&v[18..21]),
        });
    }
    if cameras.len() != declared {
        return Err(ImportError::CountMismatch {
            path: path.to_path_buf(),
            declared,
            found: cameras.len(),
        });
    }
    Ok(cameras)
}

/// Writes cameras as a `*_par.txt` ([`parse_par`] reads it back exactly: every number is
/// written with as many digits as it needs). The translation is written as stored: metres
/// for real Middlebury data, whatever unit the caller converted to otherwise.
pub fn write_par(cameras: &[ParCamera]) -> String {
    let mut out = format!("{}\n", cameras.len());
    for cam in cameras {
        let k = &cam.k;
        let r = &cam.camera_from_world_rotation;
        let values = (0..9)
            .map(|i| k[(i / 3, i % 3)])
            .chain((0..9).map(|i| r[(i / 3, i % 3)]))
            .chain(cam.camera_from_world_translation_m.iter().copied());
        out.push_str(&cam.image);
        for v in values {
            out.push(' ');
            out.push_str(&v.to_string());
        }
        out.push('\n');
    }
    out
}

/// Files of `dir` whose name ends with `suffix`, sorted.
fn files_ending_with(dir: &Path, suffix: &str) -> Result<Vec<PathBuf>, ImportError> {
    let entries = std::fs::read_dir(dir).map_err(|io| ImportError::ListDir {
        dir: dir.to_path_buf(),
        io,
    })?;
    let mut found: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            p.is_file()
                && p.file_name()
                    .is_some_and(|n| n.to_string_lossy().ends_with(suffix))
        })
        .collect();
    found.sort();
    Ok(found)
}

/// The one `*_par.txt` of a data set folder.
pub fn find_par_file(dir: &Path) -> Result<PathBuf, ImportError> {
    let mut found = files_ending_with(dir, PAR_SUFFIX)?;
    match found.len() {
        0 => Err(ImportError::NoParFile {
            dir: dir.to_path_buf(),
        }),
        1 => Ok(found.remove(0)),
        _ => Err(ImportError::SeveralParFiles {
            dir: dir.to_path_buf(),
            found: found
                .iter()
                .filter_map(|p| p.file_name())
                .map(|n| n.to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join(", "),
        }),
    }
}

/// Imports a data set folder as a project to be saved at `project_path` (which decides how
/// image paths are stored). Image sizes come from the PNG headers.
pub fn import_dir(dir: &Path, project_path: &Path) -> Result<Project, ImportError> {
    let par_path = find_par_file(dir)?;
    import_par_file(&par_path, project_path)
}

/// Imports one `*_par.txt`; images are looked up beside it.
pub fn import_par_file(par_path: &Path, project_path: &Path) -> Result<Project, ImportError> {
    let text = fsutil::read_to_string(par_path)?;
    let parsed = parse_par(&text, par_path)?;
    let folder = par_path.parent().unwrap_or_else(|| Path::new("."));
    let mut cameras = Vec::with_capacity(parsed.len());
    for cam in &parsed {
        let name = cam.name();
        let image = folder.join(&cam.image);
        let image_size_px = image_size_px(&name, &image)?;
        cameras.push(ImportedCamera {
            name,
            source: (par_path.to_path_buf(), cam.line),
            image_size_px,
            image_from_world_cm: super::image_from_world_cm(
                &cam.image_from_world_m(),
                WorldUnit::Metre,
            ),
            image: Some(image),
        });
    }
    let file_name = par_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = file_name.strip_suffix(PAR_SUFFIX).unwrap_or(&file_name);
    let mut project = build_project(name, cameras, project_path)?;
    // The data sets are shot on a black backdrop and come with no background image.
    project.silhouette.mode = SilhouetteMode::Backdrop;
    Ok(project)
}

/// The camera names (image stems) listed in the folder's `*_good_silhouette_images.txt`,
/// `None` when the data set has no such list.
pub fn good_silhouettes(dir: &Path) -> Result<Option<Vec<String>>, ImportError> {
    let Some(path) = files_ending_with(dir, GOOD_SILHOUETTES_SUFFIX)?
        .into_iter()
        .next()
    else {
        return Ok(None);
    };
    let text = fsutil::read_to_string(&path)?;
    Ok(Some(
        text.lines().flat_map(tokens).map(stem).collect::<Vec<_>>(),
    ))
}

/// How a pixel's colour becomes one brightness value in 0..1.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Brightness {
    /// `0.2989 R + 0.5870 G + 0.1140 B` (Rec. 601), what Matlab's `im2bw` thresholds.
    Luminance,
    /// The brightest channel: a saturated dark colour still counts as foreground.
    MaxChannel,
}

impl Brightness {
    fn of(self, rgb: [u8; 3]) -> f64 {
        let [r, g, b] = rgb.map(|c| f64::from(c) / 255.0);
        match self {
            Brightness::Luminance => 0.2989 * r + 0.5870 * g + 0.1140 * b,
            Brightness::MaxChannel => r.max(g).max(b),
        }
    }
}

/// The data sets' silhouette recipe (README: "thresholded at 0.19, dilated by 10 pixels,
/// eroded by 7 pixels").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SilhouetteRecipe {
    /// Foreground where the brightness exceeds this share of full scale.
    pub threshold: f64,
    pub brightness: Brightness,
    /// Dilation radius (Euclidean disc), px.
    pub dilate_px: u8,
    /// Erosion radius after the dilation, px.
    pub erode_px: u8,
}

impl Default for SilhouetteRecipe {
    /// The README's numbers. The net 3 px growth keeps the silhouettes conservative (a
    /// visual hull must contain the object); the luminance is what `im2bw` uses in the
    /// authors' Matlab.
    fn default() -> Self {
        Self {
            threshold: 0.19,
            brightness: Brightness::Luminance,
            dilate_px: 10,
            erode_px: 7,
        }
    }
}

/// Cuts a silhouette from an image on a black background (see [`SilhouetteRecipe`]).
pub fn silhouette(image: &RgbImage, recipe: &SilhouetteRecipe) -> Mask {
    let (w, h) = image.dimensions();
    let mut gray = GrayImage::from_fn(w, h, |x, y| {
        let on = recipe.brightness.of(image.get_pixel(x, y).0) > recipe.threshold;
        image::Luma([if on { 255 } else { 0 }])
    });
    if recipe.dilate_px > 0 {
        dilate_mut(&mut gray, Norm::L2, recipe.dilate_px);
    }
    if recipe.erode_px > 0 {
        erode_mut(&mut gray, Norm::L2, recipe.erode_px);
    }
    let (w, h) = (w as usize, h as usize);
    Mask::from_bytes(w, h, gray.into_raw()).unwrap_or_else(|| Mask::empty(w, h))
}

#[cfg(test)]
mod tests;
