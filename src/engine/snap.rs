//! Clicks snapped to the calibration image: each click moves to the marker centre or corner
//! under it ([`crate::engine::calib::subpix::snap`]), the click as made kept beside it
//! (`clicked_px`) so the panel can show both and undo the snap. A click with nothing to snap
//! to within [`MAX_SNAP_SHIFT_PX`] stays as made. `clicked_px` equal to `pixel_px` marks a
//! click that was looked at and left as made (nothing under it, or the snap undone), so it
//! is not snapped again.

use glam::DVec2;
use image::RgbImage;

use super::calib::Correspondence;
use super::calib::subpix::{self, Picture};
use super::pipeline::{CameraImage, PipelineError, load_camera_image};
use super::project::ProjectCamera;

/// A click more than this from any feature is taken as meant (a careful click is within a
/// pixel or two; a marker's radius is 3 to 6 px).
pub const MAX_SNAP_SHIFT_PX: f64 = 4.0;

/// Where a click lands after snapping: the `pixel_px` of its [`Correspondence`] (the click
/// itself when there is nothing to snap to; `clicked_px` is the click).
pub fn snapped(image: &RgbImage, click_px: [f64; 2]) -> [f64; 2] {
    subpix::snap(
        Picture::Rgb(image),
        DVec2::from(click_px),
        MAX_SNAP_SHIFT_PX,
    )
    .map_or(click_px, |s| s.position_px.to_array())
}

/// Is this click snapped (away from where it was made)?
pub fn is_snapped(click: &Correspondence) -> bool {
    click.clicked_px.is_some_and(|c| c != click.pixel_px)
}

/// What snapping one camera's clicks did.
#[derive(Clone, Debug, PartialEq)]
pub struct SnapSummary {
    /// Clicks newly snapped.
    pub snapped: usize,
    /// Clicks with nothing to snap to (left as made).
    pub kept: usize,
    /// Clicks snapped before (left alone).
    pub earlier: usize,
    /// Mean distance a newly snapped click moved, px.
    pub mean_shift_px: f64,
}

/// Snaps every click of `cam` that was not snapped before; `Ok(None)` when the camera has no
/// calibration image.
pub fn snap_camera_clicks(
    cam: &mut ProjectCamera,
    project_path: &std::path::Path,
) -> Result<Option<SnapSummary>, PipelineError> {
    let Some(image) = load_camera_image(project_path, cam, CameraImage::Calibration)? else {
        return Ok(None);
    };
    Ok(Some(snap_clicks(&mut cam.correspondences, &image)))
}

/// [`snap_camera_clicks`] on clicks and their image.
pub fn snap_clicks(clicks: &mut [Correspondence], image: &RgbImage) -> SnapSummary {
    let mut summary = SnapSummary {
        snapped: 0,
        kept: 0,
        earlier: 0,
        mean_shift_px: 0.0,
    };
    let mut shift = 0.0;
    for c in clicks.iter_mut() {
        if c.clicked_px.is_some() {
            summary.earlier += 1;
            continue;
        }
        let clicked_px = c.pixel_px;
        let pixel_px = snapped(image, clicked_px);
        if pixel_px != clicked_px {
            summary.snapped += 1;
            shift += (DVec2::from(pixel_px) - DVec2::from(clicked_px)).length();
        } else {
            summary.kept += 1;
        }
        c.pixel_px = pixel_px;
        c.clicked_px = Some(clicked_px);
    }
    summary.mean_shift_px = shift / summary.snapped.max(1) as f64;
    summary
}

/// Puts a snapped click back where it was clicked (and keeps it there).
pub fn unsnap(click: &mut Correspondence) {
    if let Some(original) = click.clicked_px {
        click.pixel_px = original;
    }
}
