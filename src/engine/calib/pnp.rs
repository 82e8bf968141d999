//! A camera placed from the cube clicks when its lens is known (from a board): the pose alone,
//! 6 unknowns instead of the DLT's 11, so the clicks no longer have to fix the focal length
//! and the camera cannot slide along its view.
//!
//! Start: the DLT of the undistorted normalised clicks, `M ~ s [R | t]`; the sign that makes
//! `det(M_3x3)` positive, the nearest rotation by SVD, `t` scaled by the mean singular value.
//! Then Levenberg-Marquardt on the pixel reprojection error (lens distortion included).

use glam::{DVec2, DVec3};
use nalgebra::Matrix3x4;

use super::intrinsics::Intrinsics;
use super::refine::{self, Free};
use crate::engine::camera::Camera;

/// The camera `name` placed from its clicks with the lens `lens`; `None` when the points do
/// not determine a pose (they are checked for count and coplanarity before).
pub fn place(
    name: &str,
    image_size_px: [u32; 2],
    lens: &Intrinsics,
    world: &[DVec3],
    pixels: &[DVec2],
) -> Option<(Camera, f64)> {
    let normalised: Vec<DVec2> = pixels.iter().map(|p| lens.normalised(*p)).collect();
    let (m, condition) = super::linear::solve_dlt(world, &normalised)?;
    let m: Matrix3x4<f64> = if m.fixed_view::<3, 3>(0, 0).determinant() < 0.0 {
        -m
    } else {
        m
    };
    let a = m.fixed_view::<3, 3>(0, 0).into_owned();
    let svd = a.svd(true, true);
    let rotation = svd.u? * svd.v_t?;
    let scale = svd.singular_values.mean();
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    let translation = m.column(3) / scale;
    let start = Camera::from_krt(name, image_size_px, &lens.k(), &rotation, &translation)
        .ok()?
        .with_distortion(lens.distortion());
    let free = pose_only(lens);
    let camera = refine::refine_robust(&start, world, pixels, free)?;
    Some((camera, condition))
}

/// What a PnP solve moves: the pose, with this lens.
pub fn pose_only(lens: &Intrinsics) -> Free {
    Free::Pose {
        k: lens.k(),
        distortion: lens.distortion(),
    }
}
