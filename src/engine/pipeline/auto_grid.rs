//! `grid = auto`: a voxel grid sized from the cameras' common view and the person's hull.
//!
//! The project's default grid (the paper's 1.5 x 1.5 x 1 m box) cuts off raised hands and
//! sits wherever the demo put its person. [`auto_grid`] first finds the box every camera
//! sees ([`grid::common_view_box`]): outside it a voxel is judged by fewer cameras and the
//! hull grows phantoms. It carves sampled frames on a coarse grid over that box, keeps the
//! person ([`crate::engine::carve::Hull::person`]: the largest connected part), and returns
//! the box around the person over those frames, grown by [`AUTO_GRID_MARGIN_CM`] and cut to
//! the common view, at the project's voxel size.

use glam::DVec3;

use super::{FramePipeline, PipelineError};
use crate::engine::io::grid;
use crate::engine::project::Project;
use crate::engine::voxel::Grid;

/// Room around the person's hull in the sampled frames: an adult's forearm and hand
/// (~45 cm) raised beyond what the samples saw, so a hand lifted between samples stays in.
pub const AUTO_GRID_MARGIN_CM: f64 = 45.0;
/// Frames carved to find the person (spread over the sequence).
pub const AUTO_GRID_FRAMES: usize = 8;
/// Voxels along the longest side of the coarse search grid (4 cm over a 4 m box).
const COARSE_VOXELS_LONG_SIDE: f64 = 100.0;

#[derive(Debug, thiserror::Error)]
pub enum AutoGridError {
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    #[error(
        "the cameras share no view (no point is inside every camera's image); calibrate them, or set the grid by hand (grid.origin_cm, grid.dims)"
    )]
    NoCommonView,
    #[error(
        "no person was carved in the sampled frames {frames:?} ({reason}); check the silhouettes (voxarm carve --masks) or set the grid by hand"
    )]
    NoPerson { frames: Vec<usize>, reason: String },
}

/// What [`auto_grid`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct AutoGrid {
    pub grid: Grid,
    /// The box every camera sees (cm).
    pub common_view_cm: [[f64; 3]; 2],
    /// The person's box over the frames carved (cm).
    pub person_cm: [[f64; 3]; 2],
    pub frames: Vec<usize>,
}

/// The grid for `project` (see the module docs), from `frames` (or [`AUTO_GRID_FRAMES`]
/// spread over the sequence).
pub fn auto_grid(
    project: &Project,
    project_path: &std::path::Path,
    frames: Option<&[usize]>,
) -> Result<AutoGrid, AutoGridError> {
    let cameras = project.solved_cameras().map_err(PipelineError::from)?;
    let (lo, hi) = grid::common_view_box(&cameras).ok_or(AutoGridError::NoCommonView)?;
    let coarse_cm = (hi - lo).max_element() / COARSE_VOXELS_LONG_SIDE;
    let mut coarse = project.clone();
    coarse.grid = box_grid(lo, hi, coarse_cm);
    let pipeline = FramePipeline::new(coarse, project_path)?;
    let count = pipeline.frame_count();
    let frames: Vec<usize> = match frames {
        Some(f) => f.to_vec(),
        None => {
            let n = count.clamp(1, AUTO_GRID_FRAMES);
            (0..n).map(|i| i * count / n).collect()
        }
    };
    let (mut plo, mut phi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    let mut reasons = Vec::new();
    for &f in &frames {
        let outcome = pipeline.process_tolerant(f)?;
        let Some(hull) = outcome.hull else {
            reasons.push(format!(
                "frame {f}: {}",
                outcome
                    .faults
                    .iter()
                    .map(ToString::to_string)
                    .collect::<Vec<_>>()
                    .join("; ")
            ));
            continue;
        };
        let (person, _) = hull.person(None);
        if let Some([a, b]) = person.bbox_cm() {
            plo = plo.min(DVec3::from(a));
            phi = phi.max(DVec3::from(b));
        }
    }
    if !plo.is_finite() {
        let reason = if reasons.is_empty() {
            "every hull was empty".to_string()
        } else {
            reasons.join("; ")
        };
        return Err(AutoGridError::NoPerson { frames, reason });
    }
    let margin = DVec3::splat(AUTO_GRID_MARGIN_CM);
    let glo = (plo - margin).max(lo);
    let ghi = (phi + margin).min(hi);
    Ok(AutoGrid {
        grid: box_grid(glo, ghi, project.grid.voxel_cm),
        common_view_cm: [lo.to_array(), hi.to_array()],
        person_cm: [plo.to_array(), phi.to_array()],
        frames,
    })
}

/// The grid of voxels of `voxel_cm` that covers the box `lo..hi`.
fn box_grid(lo: DVec3, hi: DVec3, voxel_cm: f64) -> Grid {
    let dims = ((hi - lo) / voxel_cm - DVec3::splat(1e-9))
        .ceil()
        .to_array()
        .map(|v| (v as usize).max(1));
    Grid {
        origin_cm: lo.to_array(),
        voxel_cm,
        dims,
    }
}
