//! One frame through the method without stopping for one camera: a camera whose image or
//! silhouette cannot be used this frame gets a [`Fault`] and is left out of the carve, which
//! then works on the other cameras (`carve.min_views` and the outside policy count only
//! them). With too few cameras left there is no hull and a frame-wide `too_few_views` fault.
//!
//! Only what is about one camera's frame is a fault: a missing file, one that does not decode
//! or has the wrong size, a black (dropped) image, an empty or full silhouette. What is wrong
//! with the project (a camera without frames, a frame index past the end, a background that
//! does not fit) stays a [`PipelineError`].

use std::time::Instant;

use image::RgbImage;
use rayon::prelude::*;

use super::{FrameMasks, FramePipeline, PipelineError};
use crate::engine::carve::{Blame, CameraMasks, Hull, check_informative};
use crate::engine::fault::{Fault, FaultKind};
use crate::engine::mask::Mask;

/// Brightest 8-bit level a "black" image keeps in [`BLACK_SHARE`] of its pixels (brightest
/// channel): a dropped frame holds the sensor's black level plus its read noise, a few
/// levels (the studio's sensor, sigma 2, keeps 99% of a black frame under 6); any lit scene
/// puts far more than 1% of its pixels tens of levels higher.
pub const BLACK_LEVEL_MAX: u8 = 10;
/// Share of pixels that must be at most [`BLACK_LEVEL_MAX`] (the 99th percentile): the rest
/// may be hot pixels or a burnt-in timestamp of a dropped frame.
pub const BLACK_SHARE: f64 = 0.99;
/// Fewest cameras a frame is carved from: one view alone says nothing about depth.
pub const MIN_CARVE_VIEWS: usize = 2;

/// A decoded frame cut and carved again ([`FramePipeline::recut`]).
pub struct Recut {
    pub outcome: FrameOutcome,
    /// Per camera, the voxels its silhouette alone would have kept but the others carved
    /// away, and the like ([`crate::engine::carve::Carver::blame_partial`]).
    pub blame: Vec<Blame>,
    pub silhouette_ms: f64,
    /// Carve and blame.
    pub carve_ms: f64,
}

/// One frame, carved from the cameras that could be used.
#[derive(Clone, Debug)]
pub struct FrameOutcome {
    /// Per camera, the masks as cut; `None` where the image was unusable (missing,
    /// unreadable, black). A camera with a silhouette fault keeps its mask here (to be
    /// shown) but was left out of the carve: see `carved`.
    pub masks: Vec<Option<FrameMasks>>,
    /// Per camera, whether its masks went into the carve.
    pub carved: Vec<bool>,
    /// `None` when too few cameras were left (a `too_few_views` fault says so).
    pub hull: Option<Hull>,
    /// Cameras left out and why, in camera order; then `too_few_views` if there is no hull.
    pub faults: Vec<Fault>,
}

impl FrameOutcome {
    /// The hull and the faults, without the masks: what the tracking loop keeps of a frame.
    pub fn into_hull(self) -> (Option<Hull>, Vec<Fault>) {
        (self.hull, self.faults)
    }

    /// The carver's view of the cameras that went into the carve (`None`: left out), for
    /// [`crate::engine::carve::Carver::blame_partial`].
    pub fn views(&self) -> Vec<Option<CameraMasks<'_>>> {
        self.masks
            .iter()
            .zip(&self.carved)
            .map(|(m, &carved)| {
                m.as_ref().filter(|_| carved).map(|m| CameraMasks {
                    carve: &m.carve,
                    skin: m.skin.as_ref(),
                })
            })
            .collect()
    }
}

/// Whether an image is (nearly) black: at least [`BLACK_SHARE`] of its pixels have no
/// channel above [`BLACK_LEVEL_MAX`]. An image of no pixel is not black (the size check
/// catches it).
pub fn is_black(image: &RgbImage) -> bool {
    let total = image.pixels().len();
    // Pixels allowed above the level: the share not required to be dark, rounded down.
    let allowed = ((1.0 - BLACK_SHARE) * total as f64).floor() as usize;
    total > 0
        && image
            .pixels()
            .filter(|p| p.0.iter().any(|&v| v > BLACK_LEVEL_MAX))
            .nth(allowed)
            .is_none()
}

/// The fault of a silhouette that says nothing: empty, or foreground everywhere (the
/// threshold [`check_informative`] refuses).
pub fn silhouette_fault(mask: &Mask) -> Option<FaultKind> {
    if mask.is_empty() {
        Some(FaultKind::EmptySilhouette)
    } else if check_informative("", mask).is_err() {
        Some(FaultKind::FullSilhouette)
    } else {
        None
    }
}

/// The fault a load error is, or `None` when it is not about one frame (it stays an error).
fn load_fault(err: &PipelineError) -> Option<FaultKind> {
    match err {
        PipelineError::Image { path, .. } => Some(match path.try_exists() {
            Ok(false) => FaultKind::Missing,
            Ok(true) | Err(_) => FaultKind::Unreadable,
        }),
        PipelineError::ImageSize { .. } | PipelineError::RegionOutside { .. } => {
            Some(FaultKind::Unreadable)
        }
        _ => None,
    }
}

impl FramePipeline {
    /// Camera `c`'s image of frame `index`, or the fault that keeps it out of the frame
    /// (missing, unreadable or wrong size, black).
    pub fn load_image_tolerant(
        &self,
        c: usize,
        index: usize,
    ) -> Result<Result<RgbImage, FaultKind>, PipelineError> {
        match self.load_image(c, index) {
            Ok(image) if is_black(&image) => Ok(Err(FaultKind::Black)),
            Ok(image) => Ok(Ok(image)),
            Err(e) => load_fault(&e).map(Err).ok_or(e),
        }
    }

    /// Every camera's image of a frame (in parallel), each an image or its fault.
    pub fn load_frame_tolerant(
        &self,
        index: usize,
    ) -> Result<Vec<Result<RgbImage, FaultKind>>, PipelineError> {
        (0..self.project.cameras.len())
            .into_par_iter()
            .map(|c| self.load_image_tolerant(c, index))
            .collect()
    }

    /// Silhouettes of the cameras with an image (`Some`, one entry per camera).
    pub fn silhouettes_tolerant(
        &self,
        images: &[Option<&RgbImage>],
    ) -> Result<Vec<Option<FrameMasks>>, PipelineError> {
        images
            .par_iter()
            .zip(&self.cutters)
            .zip(&self.project.cameras)
            .map(|((image, cutter), cam)| image.map(|i| self.cut(cutter, cam, i)).transpose())
            .collect()
    }

    /// Leaves out the cameras without masks or with a silhouette that says nothing, and
    /// carves from the others; `faults` are the frame's faults so far (from loading).
    pub fn carve_tolerant(
        &self,
        masks: Vec<Option<FrameMasks>>,
        mut faults: Vec<Fault>,
    ) -> Result<FrameOutcome, PipelineError> {
        let cameras = &self.project.cameras;
        let mut carved = vec![false; masks.len()];
        for ((m, cam), carved) in masks.iter().zip(cameras).zip(&mut carved) {
            let Some(m) = m else { continue };
            match silhouette_fault(&m.carve) {
                Some(kind) => faults.push(Fault::new(cam.name.clone(), kind)),
                None => *carved = true,
            }
        }
        faults.sort_by_key(|f| cameras.iter().position(|c| c.name == f.camera));
        let present = carved.iter().filter(|&&c| c).count();
        let needed = self.project.carve.min_views.max(MIN_CARVE_VIEWS);
        let mut outcome = FrameOutcome {
            masks,
            carved,
            hull: None,
            faults,
        };
        // A clean frame carves as `process` does, whatever the camera count.
        if !outcome.faults.is_empty() && present < needed {
            outcome.faults.push(Fault::too_few_views());
            return Ok(outcome);
        }
        let hull = self
            .carver
            .carve_partial(&outcome.views(), &self.project.carve)?;
        outcome.hull = Some(hull);
        Ok(outcome)
    }

    /// Silhouettes, carve and the per-camera blame of a decoded frame (`None`: that camera's
    /// image could not be used, `load_faults` say why): what the workbench redoes after an
    /// edit of the silhouettes or the carve, on the images it keeps, and what
    /// `voxarm bench --edits` times.
    pub fn recut(
        &self,
        images: &[Option<&RgbImage>],
        load_faults: Vec<Fault>,
    ) -> Result<Recut, PipelineError> {
        let t = Instant::now();
        let masks = self.silhouettes_tolerant(images)?;
        let silhouette_ms = t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let outcome = self.carve_tolerant(masks, load_faults)?;
        let blame = if outcome.hull.is_some() {
            self.carver
                .blame_partial(&outcome.views(), &self.project.carve)?
        } else {
            Vec::new()
        };
        Ok(Recut {
            outcome,
            blame,
            silhouette_ms,
            carve_ms: t.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// Decode, silhouettes and carve of one frame, leaving out the cameras with a fault
    /// (see the module doc). Errors only for what is not about this frame.
    pub fn process_tolerant(&self, index: usize) -> Result<FrameOutcome, PipelineError> {
        let loaded = self.load_frame_tolerant(index)?;
        let faults = loaded
            .iter()
            .zip(&self.project.cameras)
            .filter_map(|(l, cam)| l.as_ref().err().map(|&k| Fault::new(cam.name.clone(), k)))
            .collect();
        let images: Vec<Option<&RgbImage>> = loaded.iter().map(|l| l.as_ref().ok()).collect();
        let masks = self.silhouettes_tolerant(&images)?;
        self.carve_tolerant(masks, faults)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An image whose first `bright` pixels (row-major) are at `level`, the rest at `dark`.
    fn image_with(bright: usize, level: u8, dark: u8) -> RgbImage {
        RgbImage::from_fn(20, 10, |x, y| {
            let i = (y * 20 + x) as usize;
            image::Rgb([if i < bright { level } else { dark }; 3])
        })
    }

    #[test]
    fn black_is_the_99th_percentile_at_the_sensor_noise() {
        // 200 pixels: 1% is 2 pixels.
        assert!(is_black(&image_with(0, 0, 0)));
        assert!(is_black(&image_with(0, 0, BLACK_LEVEL_MAX)));
        assert!(is_black(&image_with(2, 255, 3)), "two hot pixels");
        assert!(
            !is_black(&image_with(3, 255, 3)),
            "three bright pixels: 1.5%"
        );
        assert!(!is_black(&image_with(0, 0, BLACK_LEVEL_MAX + 1)));
        // One channel above the level is enough (a dark blue room is not black).
        let blue = RgbImage::from_pixel(20, 10, image::Rgb([2, 2, 40]));
        assert!(!is_black(&blue));
        assert!(!is_black(&RgbImage::new(0, 0)));
    }

    #[test]
    fn an_empty_or_full_silhouette_is_a_fault() {
        assert_eq!(
            silhouette_fault(&Mask::empty(8, 6)),
            Some(FaultKind::EmptySilhouette)
        );
        assert_eq!(
            silhouette_fault(&Mask::from_fn(8, 6, |_, _| true)),
            Some(FaultKind::FullSilhouette)
        );
        assert_eq!(silhouette_fault(&Mask::from_fn(8, 6, |x, _| x < 4)), None);
    }
}
