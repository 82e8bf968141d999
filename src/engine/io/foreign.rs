//! A camera as the OpenCV family of tools stores it (K, distortion coefficients, R, t), the
//! checks every parser applies to it, and its conversion to and from voxarm's matrices.
//!
//! `point_in_camera = R * point_in_world + t`, camera frame x right, y down, z forward (as
//! voxarm's), `pixel ~ K * distort(x/z, y/z)`. A [`ForeignCamera`] keeps the file's numbers
//! and conventions; [`ForeignCamera::image_from_world_cm`] turns them into voxarm's:
//!
//! - World unit: `t` is in the file's unit ([`WorldUnit`]) and is rescaled to centimetres.
//! - Pixel centre ([`PixelOrigin`]): OpenCV puts the centre of the first pixel at (0, 0),
//!   voxarm at (0.5, 0.5) (origin at the image's top-left corner). Import adds half a pixel to
//!   the principal point, export takes it off, so a round trip is exact and a world point
//!   lands on the same pixel in both tools.
//! - Distortion: OpenCV's k1, k2 act on `(x/z, y/z)` exactly as voxarm's [`RadialDistortion`].
//!   p1, p2 (tangential), k3..k6 (rational) and s1..s4 (thin prism) have no voxarm
//!   counterpart; [`max_shift_px`] measures how far dropping them moves pixels over the image
//!   so the caller can refuse or warn with a number.
//! - Skew: K[0][1] is kept (voxarm's K has one); OpenCV's own functions ignore it.

use glam::DVec2;
use nalgebra::{Matrix3, Matrix3x4, Rotation3, UnitQuaternion, Vector3};

use super::WorldUnit;
use crate::engine::camera::{Camera, RadialDistortion};

/// Largest entry of `|R^T R - I|` accepted as a rotation. Files that round to 6 decimals
/// stay within a few 1e-6; a real error (a transposed or scaled matrix) is far above.
pub const ROTATION_TOLERANCE: f64 = 1e-5;
/// Largest lower-triangle entry of K relative to its focal length: K must be upper
/// triangular (OpenCV writes exact zeros there).
const K_TRIANGLE_TOLERANCE: f64 = 1e-9;
/// Samples per image side when measuring how far a model change moves pixels: corners, edge
/// midpoints and a grid between them, where distortion is largest.
const SHIFT_SAMPLES: usize = 9;

/// Where a format puts pixel coordinate (0, 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelOrigin {
    /// voxarm, Middlebury, plain matrices: the image's top-left corner (first pixel centre at
    /// (0.5, 0.5)).
    Corner,
    /// OpenCV, Anipose, Pose2Sim: the centre of the first pixel.
    FirstPixelCentre,
}

impl PixelOrigin {
    /// What to add to this format's pixel coordinates to get voxarm's.
    pub fn to_voxarm_px(self) -> f64 {
        match self {
            PixelOrigin::Corner => 0.0,
            PixelOrigin::FirstPixelCentre => 0.5,
        }
    }
}

/// OpenCV's distortion coefficients in its order, the missing ones zero.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OpenCvDistortion {
    /// k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4.
    pub coeffs: [f64; 12],
}

impl OpenCvDistortion {
    pub const NAMES: [&'static str; 12] = [
        "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4",
    ];

    /// From a list as OpenCV writes it: 4, 5, 8, 12 or 14 values (the last two, the tilted
    /// sensor's tau_x and tau_y, must be zero). The error says what is wrong and what to do.
    pub fn from_coefficients(values: &[f64]) -> Result<Self, String> {
        if !matches!(values.len(), 4 | 5 | 8 | 12 | 14) {
            return Err(format!(
                "needs 4, 5, 8, 12 or 14 coefficients (k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4 [tau_x tau_y]]]]), found {}; write them in OpenCV's order",
                values.len()
            ));
        }
        if values.len() == 14 && (values[12] != 0.0 || values[13] != 0.0) {
            return Err(
                "the tilted-sensor terms tau_x, tau_y are not supported; recalibrate without CALIB_TILTED_MODEL"
                    .into(),
            );
        }
        let mut coeffs = [0.0; 12];
        for (slot, v) in coeffs.iter_mut().zip(values) {
            *slot = *v;
        }
        Ok(Self { coeffs })
    }

    pub fn from_radial(d: RadialDistortion) -> Self {
        let mut coeffs = [0.0; 12];
        coeffs[0] = d.k1;
        coeffs[1] = d.k2;
        Self { coeffs }
    }

    /// The part voxarm models.
    pub fn radial(&self) -> RadialDistortion {
        RadialDistortion {
            k1: self.coeffs[0],
            k2: self.coeffs[1],
        }
    }

    /// The names of the non-zero terms that voxarm does not model.
    pub fn unmodelled(&self) -> Vec<&'static str> {
        Self::NAMES
            .iter()
            .zip(self.coeffs)
            .skip(2)
            .filter(|&(_, v)| v != 0.0)
            .map(|(n, _)| *n)
            .collect()
    }

    /// k1 k2 p1 p2 k3: what voxarm writes (the rest is always zero then).
    pub fn first_five(&self) -> [f64; 5] {
        [
            self.coeffs[0],
            self.coeffs[1],
            self.coeffs[2],
            self.coeffs[3],
            self.coeffs[4],
        ]
    }

    /// OpenCV's full model on a normalised point (`cv::projectPoints` without the tilt).
    pub fn apply(&self, n: DVec2) -> DVec2 {
        let [k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4] = self.coeffs;
        let (x, y) = (n.x, n.y);
        let r2 = x * x + y * y;
        let r4 = r2 * r2;
        let r6 = r4 * r2;
        let denominator = 1.0 + k4 * r2 + k5 * r4 + k6 * r6;
        let radial = (1.0 + k1 * r2 + k2 * r4 + k3 * r6) / denominator;
        DVec2::new(
            x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x) + s1 * r2 + s2 * r4,
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y + s3 * r2 + s4 * r4,
        )
    }
}

/// One camera read from a foreign file, checked, in the file's conventions.
#[derive(Clone, Debug, PartialEq)]
pub struct ForeignCamera {
    pub name: String,
    /// 1-based line where the camera starts; `None` when the format keeps no positions.
    pub line: Option<usize>,
    /// `None` when the file does not say (the project's size is used then).
    pub image_size_px: Option<[u32; 2]>,
    /// Upper triangular, last row (0, 0, 1), positive focal lengths.
    pub k: Matrix3<f64>,
    pub distortion: OpenCvDistortion,
    /// A rotation within [`ROTATION_TOLERANCE`], kept as written.
    pub camera_from_world_rotation: Matrix3<f64>,
    /// In the file's world unit.
    pub camera_from_world_translation: Vector3<f64>,
}

impl ForeignCamera {
    /// voxarm's `image_from_world`: world in cm, pixel origin at the image's corner.
    pub fn image_from_world_cm(&self, unit: WorldUnit, origin: PixelOrigin) -> Matrix3x4<f64> {
        let t_cm = self.camera_from_world_translation / unit.per_cm();
        let mut rt = Matrix3x4::zeros();
        rt.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&self.camera_from_world_rotation);
        rt.set_column(3, &t_cm);
        shift_principal_point(&self.k, origin.to_voxarm_px()) * rt
    }

    /// A voxarm camera in a file's unit and pixel origin. Its decomposition gives K with a
    /// positive diagonal and `K[2][2] = 1`, and a proper rotation.
    pub fn from_camera(camera: &Camera, unit: WorldUnit, origin: PixelOrigin) -> Self {
        let d = camera.decomposition();
        Self {
            name: camera.name.clone(),
            line: None,
            image_size_px: Some(camera.image_size_px),
            k: shift_principal_point(&d.k, -origin.to_voxarm_px()),
            distortion: OpenCvDistortion::from_radial(camera.distortion()),
            camera_from_world_rotation: d.camera_from_world_rotation,
            camera_from_world_translation: d.camera_from_world_translation_cm * unit.per_cm(),
        }
    }
}

/// `K` with `shift_px` added to the principal point (for `K[2][2] = 1`).
fn shift_principal_point(k: &Matrix3<f64>, shift_px: f64) -> Matrix3<f64> {
    let shift = Matrix3::new(1.0, 0.0, shift_px, 0.0, 1.0, shift_px, 0.0, 0.0, 1.0);
    shift * k
}

/// Checks nine row-major values as a camera matrix and returns it with `K[2][2] = 1`.
pub fn check_k(values: &[f64; 9]) -> Result<Matrix3<f64>, String> {
    let k = Matrix3::from_row_slice(values);
    if k.iter().any(|v| !v.is_finite()) {
        return Err("has NaN or infinite entries; the calibration is broken".into());
    }
    if !(k[(2, 2)] > 0.0) {
        return Err(format!(
            "the last row must be 0 0 1, found {} {} {}; write a pinhole camera matrix",
            k[(2, 0)],
            k[(2, 1)],
            k[(2, 2)]
        ));
    }
    let k = k / k[(2, 2)];
    if k.iter().any(|v| !v.is_finite()) {
        return Err("overflows when scaled to K[2][2] = 1; write K with K[2][2] = 1".into());
    }
    if !(k[(0, 0)] > 0.0 && k[(1, 1)] > 0.0) {
        return Err(format!(
            "the focal lengths fx = {}, fy = {} must be positive; write K as [fx s cx; 0 fy cy; 0 0 1]",
            k[(0, 0)],
            k[(1, 1)]
        ));
    }
    let limit = K_TRIANGLE_TOLERANCE * k[(0, 0)].max(k[(1, 1)]);
    if k[(1, 0)].abs() > limit || k[(2, 0)].abs() > limit || k[(2, 1)].abs() > limit {
        return Err(
            "is not upper triangular; write K as [fx s cx; 0 fy cy; 0 0 1] (is it transposed?)"
                .into(),
        );
    }
    Ok(k)
}

/// Checks that a matrix is a rotation: finite, orthonormal within [`ROTATION_TOLERANCE`],
/// determinant +1.
pub fn check_rotation(r: &Matrix3<f64>) -> Result<(), String> {
    if r.iter().any(|v| !v.is_finite()) {
        return Err("has NaN or infinite entries; the calibration is broken".into());
    }
    let off = (r.transpose() * r - Matrix3::identity()).abs().max();
    if !(off <= ROTATION_TOLERANCE) {
        return Err(format!(
            "is not a rotation (R^T R differs from the identity by {off:.1e}, more than {ROTATION_TOLERANCE:.0e}); write the rotation matrix with more digits, or its Rodrigues vector"
        ));
    }
    if r.determinant() < 0.0 {
        return Err(
            "is a reflection (determinant -1), not a rotation; is the world frame left-handed or an axis flipped?"
                .into(),
        );
    }
    Ok(())
}

/// The rotation of a Rodrigues vector (axis times angle in radians), as `cv::Rodrigues`.
pub fn rotation_from_rodrigues(v: &Vector3<f64>) -> Matrix3<f64> {
    Rotation3::from_scaled_axis(*v).into_inner()
}

/// The Rodrigues vector of a rotation, through a quaternion with `atan2` for the angle (stable
/// near 0 and near pi, where `acos` and the matrix's skew part lose digits).
pub fn rodrigues_from_rotation(r: &Matrix3<f64>) -> Vector3<f64> {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
    let (w, v) = (q.scalar(), q.vector().into_owned());
    // q and -q are the same rotation: take w >= 0 so the angle is in [0, pi].
    let (w, v) = if w < 0.0 { (-w, -v) } else { (w, v) };
    let s = v.norm();
    if s == 0.0 {
        return Vector3::zeros();
    }
    v * (2.0 * s.atan2(w) / s)
}

/// Pixel of a normalised point through an upper-triangular K.
pub fn pixel(k: &Matrix3<f64>, n: DVec2) -> DVec2 {
    DVec2::new(
        k[(0, 0)] * n.x + k[(0, 1)] * n.y + k[(0, 2)],
        k[(1, 1)] * n.y + k[(1, 2)],
    )
}

/// The largest distance in pixels between two projections `a` and `b` (normalised point to
/// pixel) of the rays through a grid of pixels over the image (K's inverse gives the rays).
pub fn max_shift_px(
    k: &Matrix3<f64>,
    image_size_px: [u32; 2],
    a: impl Fn(DVec2) -> DVec2,
    b: impl Fn(DVec2) -> DVec2,
) -> f64 {
    let Some(k_inv) = k.try_inverse() else {
        return f64::INFINITY;
    };
    let [w, h] = image_size_px.map(f64::from);
    let steps = (SHIFT_SAMPLES - 1) as f64;
    let mut worst: f64 = 0.0;
    for i in 0..SHIFT_SAMPLES {
        for j in 0..SHIFT_SAMPLES {
            let p = k_inv * Vector3::new(w * i as f64 / steps, h * j as f64 / steps, 1.0);
            let n = DVec2::new(p.x / p.z, p.y / p.z);
            let d = (a(n) - b(n)).length();
            // NaN (a model that blows up) counts as an infinite shift.
            worst = if d.is_nan() {
                f64::INFINITY
            } else {
                worst.max(d)
            };
        }
    }
    worst
}

#[cfg(test)]
mod tests;
