//! One frame through the method: decode each camera's image, cut its silhouettes, carve.
//!
//! [`FramePipeline::new`] does the slow, once-per-project work (the carver's voxel-to-pixel
//! tables, the backgrounds: the project's background images, or the per-pixel median of
//! frames spread over the sequence where a camera has none); the per-frame calls are the hot
//! path the workbench runs while a slider moves.

use std::path::{Path, PathBuf};

use image::RgbImage;
use rayon::prelude::*;

use super::carve::{ArmVolume, CameraMasks, CarveError, Carver, Hull, check_informative};
use super::mask::Mask;
use super::project::{CameraImages, Project, ProjectCamera, ProjectError};
use super::silhouette::{SilhouetteCutter, SilhouetteError, median_background};

pub mod auto_grid;
pub mod clean_plate;
mod tolerant;

pub use tolerant::{
    BLACK_LEVEL_MAX, BLACK_SHARE, FrameOutcome, MIN_CARVE_VIEWS, Recut, is_black, silhouette_fault,
};

/// Frames sampled for a median background when a camera has no background image.
const MEDIAN_BACKGROUND_FRAMES: usize = 25;
/// Share of the sampled frames a median background needs usable (not missing, unreadable or
/// black) to leave the others out: the median gives the room's colour where the room shows in
/// most of the frames used, and with most of the sample unusable the sequence is broken
/// rather than a few frames dropped.
const MEDIAN_BACKGROUND_MIN_SHARE: f64 = 0.5;

#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Project(#[from] ProjectError),
    #[error(transparent)]
    Carve(#[from] CarveError),
    #[error("camera '{camera}': {source}")]
    Silhouette {
        camera: String,
        #[source]
        source: SilhouetteError,
    },
    #[error(
        "cannot read image {path}: {message}; check that the file exists and is a PNG/JPEG/TIFF/BMP"
    )]
    Image { path: PathBuf, message: String },
    #[error(
        "image {path} is {got_w}x{got_h} px but camera '{camera}' is {want_w}x{want_h}; use this camera's own images"
    )]
    ImageSize {
        path: PathBuf,
        camera: String,
        got_w: u32,
        got_h: u32,
        want_w: u32,
        want_h: u32,
    },
    #[error(
        "camera '{camera}' has no frame images in the project; add its \"images.frames\" pattern"
    )]
    NoFrames { camera: String },
    #[error(
        "image {path} is {got_w}x{got_h} px, too small for camera '{camera}''s region {region:?} ([x, y, w, h] px); use the footage the project was made from or fix \"region_px\""
    )]
    RegionOutside {
        path: PathBuf,
        camera: String,
        region: [u32; 4],
        got_w: u32,
        got_h: u32,
    },
    #[error(
        "camera '{camera}': only {usable} of the {sampled} frames sampled for its median background are usable (frame {index} is {kind}); give the camera a background image or check its footage"
    )]
    BackgroundFrames {
        camera: String,
        usable: usize,
        sampled: usize,
        /// The first unusable frame, and its fault ([`crate::engine::fault::FaultKind::name`]).
        index: usize,
        kind: &'static str,
    },
    #[error("frame {index} is past the end of the sequence ({count} frames)")]
    FrameOutOfRange { index: usize, count: usize },
}

/// The masks of one camera for one frame.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameMasks {
    /// What the hull is carved with.
    pub carve: Mask,
    /// Skin (occlusion-aware mode only).
    pub skin: Option<Mask>,
}

impl FrameMasks {
    /// The carver's view of a frame's masks.
    pub fn views(masks: &[FrameMasks]) -> Vec<CameraMasks<'_>> {
        masks
            .iter()
            .map(|m| CameraMasks {
                carve: &m.carve,
                skin: m.skin.as_ref(),
            })
            .collect()
    }
}

pub struct FramePipeline {
    pub project: Project,
    project_path: PathBuf,
    pub carver: Carver,
    cutters: Vec<SilhouetteCutter>,
}

/// Loads an image as 8-bit RGB, checking its size against the camera's.
pub fn load_rgb(path: &Path, camera: &str, size: [u32; 2]) -> Result<RgbImage, PipelineError> {
    load_rgb_region(path, camera, size, None)
}

/// Which of a camera's images.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraImage {
    Background,
    Calibration,
    /// The project's frame with this index (0-based, see [`CameraImages::frame_file`]).
    Frame(usize),
}

/// The file of one of a camera's images (resolved against the project file's folder), or
/// `None` when the project names none.
pub fn camera_image_path(
    project_path: &Path,
    images: &CameraImages,
    which: CameraImage,
) -> Option<PathBuf> {
    let stored = match which {
        CameraImage::Background => images.background.clone()?,
        CameraImage::Calibration => images.calibration.clone()?,
        CameraImage::Frame(index) => PathBuf::from(images.frame_file(index)?),
    };
    Some(Project::resolve(project_path, &stored))
}

/// Loads one of a camera's images as 8-bit RGB, cut to the camera's region (quad-split
/// footage) and checked against its size. `Ok(None)` when the project names no such image.
pub fn load_camera_image(
    project_path: &Path,
    cam: &ProjectCamera,
    which: CameraImage,
) -> Result<Option<RgbImage>, PipelineError> {
    let Some(path) = camera_image_path(project_path, &cam.images, which) else {
        return Ok(None);
    };
    load_rgb_region(&path, &cam.name, cam.image_size_px, cam.images.region_px).map(Some)
}

/// Like [`load_rgb`], keeping only `region` (`[x, y, w, h]` px) of the file when given.
pub fn load_rgb_region(
    path: &Path,
    camera: &str,
    size: [u32; 2],
    region: Option<[u32; 4]>,
) -> Result<RgbImage, PipelineError> {
    load_with_alpha(path, camera, size, region).map(|(rgb, _)| rgb)
}

/// [`load_rgb_region`], and the pixels that are transparent (alpha 0) when the file has an
/// alpha channel: where `voxarm background` never saw the scene free of the person.
fn load_with_alpha(
    path: &Path,
    camera: &str,
    size: [u32; 2],
    region: Option<[u32; 4]>,
) -> Result<(RgbImage, Option<Mask>), PipelineError> {
    let mut img = image::open(path).map_err(|e| PipelineError::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    if let Some([x, y, w, h]) = region {
        let (full_w, full_h) = (img.width(), img.height());
        if u64::from(x) + u64::from(w) > u64::from(full_w)
            || u64::from(y) + u64::from(h) > u64::from(full_h)
        {
            return Err(PipelineError::RegionOutside {
                path: path.to_path_buf(),
                camera: camera.to_string(),
                region: [x, y, w, h],
                got_w: full_w,
                got_h: full_h,
            });
        }
        img = img.crop_imm(x, y, w, h);
    }
    if (img.width(), img.height()) != (size[0], size[1]) {
        return Err(PipelineError::ImageSize {
            path: path.to_path_buf(),
            camera: camera.to_string(),
            got_w: img.width(),
            got_h: img.height(),
            want_w: size[0],
            want_h: size[1],
        });
    }
    let transparent = img.color().has_alpha().then(|| {
        let rgba = img.to_rgba8();
        let w = rgba.width() as usize;
        Mask::from_fn(w, rgba.height() as usize, |x, y| {
            rgba.get_pixel(x as u32, y as u32)[3] == 0
        })
    });
    Ok((img.to_rgb8(), transparent))
}

impl FramePipeline {
    pub fn new(project: Project, project_path: &Path) -> Result<Self, PipelineError> {
        let cameras = project.solved_cameras()?;
        let carver = Carver::new(project.grid, cameras)?;
        let mut pipeline = Self {
            project,
            project_path: project_path.to_path_buf(),
            carver,
            cutters: Vec::new(),
        };
        pipeline.cutters = (0..pipeline.project.cameras.len())
            .into_par_iter()
            .map(|c| pipeline.cutter(c))
            .collect::<Result<_, _>>()?;
        Ok(pipeline)
    }

    /// Takes a changed project, redoing only what the change needs: the carver's tables when
    /// the grid or a camera's matrix changed, the cutters (backgrounds) when silhouette
    /// settings or images changed. The workbench calls this on every edit.
    pub fn reconfigure(&mut self, project: Project) -> Result<(), PipelineError> {
        let old = std::mem::replace(&mut self.project, project);
        let geometry_changed = old.grid != self.project.grid
            || old.cameras.len() != self.project.cameras.len()
            || old.cameras.iter().zip(&self.project.cameras).any(|(a, b)| {
                a.image_from_world != b.image_from_world
                    || a.distortion != b.distortion
                    || a.image_size_px != b.image_size_px
            });
        if geometry_changed {
            self.carver = Carver::new(self.project.grid, self.project.solved_cameras()?)?;
        }
        // A camera's background comes from its images (or the median of its frames): only a
        // change of those, or a volume mode that now needs a background, loads it again;
        // settings alone are taken in place.
        let reload: Vec<bool> = (0..self.project.cameras.len())
            .map(|c| {
                let (a, b) = (old.cameras.get(c), &self.project.cameras[c]);
                geometry_changed
                    || old.frame_count != self.project.frame_count
                    || a.is_none_or(|a| a.images != b.images)
                    || (old.carve.volume != self.project.carve.volume
                        && self.project.carve.volume == ArmVolume::OcclusionAware)
            })
            .collect();
        if self.cutters.len() != reload.len() || reload.iter().all(|&r| r) {
            self.cutters = (0..self.project.cameras.len())
                .into_par_iter()
                .map(|c| self.cutter(c))
                .collect::<Result<_, _>>()?;
            return Ok(());
        }
        for (c, &reload) in reload.iter().enumerate() {
            let cam = &self.project.cameras[c];
            let config = self.project.silhouette.with_overrides(&cam.silhouette);
            if reload {
                self.cutters[c] = self.cutter(c)?;
            } else if *self.cutters[c].config() != config {
                // A mode that needs a background this cutter lacks: build it anew.
                if self.cutters[c].reconfigure(config).is_err() {
                    self.cutters[c] = self.cutter(c)?;
                }
            }
        }
        Ok(())
    }

    pub fn frame_count(&self) -> usize {
        self.project.frame_count
    }

    fn cutter(&self, c: usize) -> Result<SilhouetteCutter, PipelineError> {
        let cam = &self.project.cameras[c];
        let config = self.project.silhouette.with_overrides(&cam.silhouette);
        let stored = camera_image_path(&self.project_path, &cam.images, CameraImage::Background);
        let (background, unknown) = match stored {
            Some(path) => {
                let (image, unknown) =
                    load_with_alpha(&path, &cam.name, cam.image_size_px, cam.images.region_px)?;
                (Some(image), unknown)
            }
            None if config.mode.needs_background()
                || self.project.carve.volume == ArmVolume::OcclusionAware =>
            {
                let frames = self.median_frames(c)?;
                let median =
                    median_background(&frames).map_err(|source| PipelineError::Silhouette {
                        camera: cam.name.clone(),
                        source,
                    })?;
                (Some(median), None)
            }
            None => (None, None),
        };
        SilhouetteCutter::new(config, background)
            .and_then(|cutter| cutter.with_unknown(unknown.as_ref()))
            .map_err(|source| PipelineError::Silhouette {
                camera: cam.name.clone(),
                source,
            })
    }

    /// The frames of camera `c` its median background is made of: [`MEDIAN_BACKGROUND_FRAMES`]
    /// spread over the sequence, without the missing, unreadable or black ones while at least
    /// [`MEDIAN_BACKGROUND_MIN_SHARE`] of them are usable.
    fn median_frames(&self, c: usize) -> Result<Vec<RgbImage>, PipelineError> {
        let count = self.frame_count();
        let n = count.min(MEDIAN_BACKGROUND_FRAMES);
        let mut frames = Vec::with_capacity(n);
        let mut first_fault = None;
        for i in 0..n {
            // i < n <= count, so the index is below count (u128: no overflow on the way).
            let index = (i as u128 * count as u128 / n as u128) as usize;
            match self.load_image_tolerant(c, index)? {
                Ok(image) => frames.push(image),
                Err(kind) => {
                    first_fault.get_or_insert((index, kind));
                }
            }
        }
        if let Some((index, kind)) = first_fault
            && (frames.len() as f64) < MEDIAN_BACKGROUND_MIN_SHARE * n as f64
        {
            // Name the first unusable frame: its load error when it has one.
            let cam = &self.project.cameras[c];
            return Err(match self.load_image(c, index) {
                Err(e) => e,
                Ok(_) => PipelineError::BackgroundFrames {
                    camera: cam.name.clone(),
                    usable: frames.len(),
                    sampled: n,
                    index,
                    kind: kind.name(),
                },
            });
        }
        Ok(frames)
    }

    /// Decodes camera `c`'s image of frame `index`.
    pub fn load_image(&self, c: usize, index: usize) -> Result<RgbImage, PipelineError> {
        let cam = &self.project.cameras[c];
        if index >= self.frame_count() {
            return Err(PipelineError::FrameOutOfRange {
                index,
                count: self.frame_count(),
            });
        }
        load_camera_image(&self.project_path, cam, CameraImage::Frame(index))?.ok_or_else(|| {
            PipelineError::NoFrames {
                camera: cam.name.clone(),
            }
        })
    }

    /// Decodes every camera's image of a frame (in parallel).
    pub fn load_frame(&self, index: usize) -> Result<Vec<RgbImage>, PipelineError> {
        (0..self.project.cameras.len())
            .into_par_iter()
            .map(|c| self.load_image(c, index))
            .collect()
    }

    /// Silhouettes of every camera (in parallel), as the carve mode needs them.
    pub fn silhouettes(&self, images: &[RgbImage]) -> Result<Vec<FrameMasks>, PipelineError> {
        images
            .par_iter()
            .zip(&self.cutters)
            .zip(&self.project.cameras)
            .map(|((image, cutter), cam)| self.cut(cutter, cam, image))
            .collect()
    }

    /// One camera's masks of one image, as the carve mode needs them.
    fn cut(
        &self,
        cutter: &SilhouetteCutter,
        cam: &ProjectCamera,
        image: &RgbImage,
    ) -> Result<FrameMasks, PipelineError> {
        let err = |source| PipelineError::Silhouette {
            camera: cam.name.clone(),
            source,
        };
        Ok(match self.project.carve.volume {
            ArmVolume::Silhouette => FrameMasks {
                carve: cutter.mask(image).map_err(err)?,
                skin: None,
            },
            ArmVolume::OcclusionAware => {
                let m = cutter.masks(image).map_err(err)?;
                FrameMasks {
                    carve: m.foreground,
                    skin: Some(m.skin),
                }
            }
        })
    }

    pub fn carve(&self, masks: &[FrameMasks]) -> Result<Hull, PipelineError> {
        for (m, cam) in masks.iter().zip(&self.project.cameras) {
            check_informative(&cam.name, &m.carve)?;
        }
        Ok(self
            .carver
            .carve(&FrameMasks::views(masks), &self.project.carve)?)
    }

    /// Decode, silhouettes and carve of one frame.
    pub fn process(&self, index: usize) -> Result<(Vec<FrameMasks>, Hull), PipelineError> {
        let images = self.load_frame(index)?;
        let masks = self.silhouettes(&images)?;
        let hull = self.carve(&masks)?;
        Ok((masks, hull))
    }
}
