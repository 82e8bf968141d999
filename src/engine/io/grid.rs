//! A voxel grid for imported cameras: the box seen by most of them.
//!
//! An imported calibration comes without a working volume, and the project's default (the
//! paper's 1.5 m box around a person) is wrong for, say, a 9 cm figurine. The cameras tell
//! where they look: the point nearest to all optical axes (least squares), and around it the
//! region that at least half the cameras see (in front, inside the image), sampled on a
//! coarse lattice. The grid is that region's box, one lattice step larger on every side,
//! cut into [`GRID_VOXELS_LONG_SIDE`] voxels along its longest side.

use glam::{DMat3, DVec3};

use crate::engine::camera::Camera;
use crate::engine::voxel::Grid;

/// Voxels along the longest side of a suggested grid: 1 % of the extent, fine enough to
/// see the object, ~1 M voxels in all.
pub const GRID_VOXELS_LONG_SIDE: usize = 100;
/// Samples per axis of the search lattice (48^3 ~ 110 k projections per camera).
const SEARCH_SAMPLES: usize = 48;
/// The search cube's half side, in units of the cameras' half field of view at their
/// median distance: room for views that look past each other.
const SEARCH_HALF_SIDE_FOV: f64 = 2.0;

/// The grid seen by at least half the cameras, or `None` when they share no view (parallel
/// optical axes, or no point seen by half of them).
pub fn suggested_grid(cameras: &[Camera]) -> Option<Grid> {
    let (lo, hi) = seen_box(cameras, cameras.len().div_ceil(2))?;
    let voxel_cm = (hi - lo).max_element() / GRID_VOXELS_LONG_SIDE as f64;
    // The epsilon keeps float noise from adding a voxel to the longest side.
    let dims = ((hi - lo) / voxel_cm - DVec3::splat(1e-9))
        .ceil()
        .to_array()
        .map(|v| (v as usize).max(1));
    Some(Grid {
        origin_cm: lo.to_array(),
        voxel_cm,
        dims,
    })
}

/// The box (min, max corner) of the region every camera sees (in front, inside the image),
/// one lattice step larger on every side; `None` when there is none.
pub fn common_view_box(cameras: &[Camera]) -> Option<(DVec3, DVec3)> {
    seen_box(cameras, cameras.len())
}

/// The box of the lattice points around the cameras' meeting point that at least `need`
/// cameras see, grown by a lattice step.
fn seen_box(cameras: &[Camera], need: usize) -> Option<(DVec3, DVec3)> {
    let centre = nearest_to_axes(cameras)?;
    let mut distances: Vec<f64> = cameras
        .iter()
        .map(|c| (c.center_in_world() - centre).length())
        .collect();
    distances.sort_by(f64::total_cmp);
    let distance = distances[distances.len() / 2];
    let half_fov = cameras
        .iter()
        .map(|c| {
            let k = &c.decomposition().k;
            let [w, h] = c.image_size_px.map(f64::from);
            (w / 2.0 / k[(0, 0)]).max(h / 2.0 / k[(1, 1)])
        })
        .fold(0.0, f64::max);
    let half_side = distance * half_fov * SEARCH_HALF_SIDE_FOV;
    if !(half_side.is_finite() && half_side > 0.0) {
        return None;
    }
    let step = 2.0 * half_side / SEARCH_SAMPLES as f64;
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for k in 0..SEARCH_SAMPLES {
        for j in 0..SEARCH_SAMPLES {
            for i in 0..SEARCH_SAMPLES {
                let offset = DVec3::new(i as f64, j as f64, k as f64) + DVec3::splat(0.5);
                let p = centre - DVec3::splat(half_side) + offset * step;
                let seen = cameras
                    .iter()
                    .filter(|c| c.project(p).is_some_and(|px| c.in_image(px)))
                    .count();
                if seen >= need {
                    lo = lo.min(p);
                    hi = hi.max(p);
                }
            }
        }
    }
    if !lo.is_finite() {
        return None;
    }
    Some((lo - DVec3::splat(step), hi + DVec3::splat(step)))
}

/// The point with the least summed squared distance to the cameras' optical axes.
fn nearest_to_axes(cameras: &[Camera]) -> Option<DVec3> {
    let mut a = DMat3::ZERO;
    let mut b = DVec3::ZERO;
    for cam in cameras {
        let r = &cam.decomposition().camera_from_world_rotation;
        let axis = DVec3::new(r[(2, 0)], r[(2, 1)], r[(2, 2)]);
        // Projector onto the plane normal to the axis: I - d d^T.
        let p = DMat3::IDENTITY - DMat3::from_cols(axis * axis.x, axis * axis.y, axis * axis.z);
        a += p;
        b += p * cam.center_in_world();
    }
    // Parallel axes (or one camera) leave the system singular: no meeting point.
    if a.determinant().abs() < 1e-9 * cameras.len().pow(3) as f64 {
        return None;
    }
    let x = a.inverse() * b;
    x.is_finite().then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ring_of_cameras_gets_a_grid_around_what_they_all_see() {
        let target = DVec3::new(3.0, -2.0, 10.0);
        let cameras: Vec<Camera> = (0..8)
            .map(|i| {
                let a = f64::from(i) * std::f64::consts::TAU / 8.0;
                let eye = target + DVec3::new(60.0 * a.cos(), 60.0 * a.sin(), 15.0);
                Camera::look_at(format!("c{i}"), [640, 480], 3000.0, eye, target, DVec3::Z).unwrap()
            })
            .collect();
        assert!((nearest_to_axes(&cameras).unwrap() - target).length() < 1e-6);
        let grid = suggested_grid(&cameras).unwrap();
        grid.validate().unwrap();
        let lo = DVec3::from(grid.origin_cm);
        let hi = grid.max_cm();
        assert!(lo.cmple(target).all() && hi.cmpge(target).all());
        // Each view spans 60 cm * 320 / 3000 = 6.4 cm either side of the centre; a box
        // seen by half the ring is of that order, not the default 1.5 m.
        let extent = (hi - lo).max_element();
        assert!((5.0..40.0).contains(&extent), "extent {extent} cm");
        assert_eq!(grid.dims.iter().copied().max(), Some(GRID_VOXELS_LONG_SIDE));
        assert_eq!(
            suggested_grid(&cameras[..1]),
            None,
            "one camera has no meeting point"
        );
    }
}
