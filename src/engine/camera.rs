//! The pinhole camera: a 3x4 projection matrix plus optional radial distortion.
//!
//! `pixel ~ image_from_world * [X, Y, Z, 1]^T`, with world points in centimetres in the
//! world frame (right-handed: X the person's front, Y the person's left, Z up) and pixels with
//! the origin at the top-left corner of the image, x right, y down.
//!
//! A matrix is only defined up to scale, sign included. [`Camera::new`] fixes both: it scales
//! the matrix so that the left 3x3 block has a positive determinant and its third row has unit
//! length. Then the third homogeneous coordinate of a projected point is its depth in
//! centimetres along the optical axis, positive in front of the camera, and the RQ
//! decomposition `M = K R` gives a rotation (det +1) and a K with a positive diagonal.
//!
//! Camera frame (for K, R, t): x right, y down, z forward, so `image_from_world = K [R | t]`
//! and `point_in_camera = R * point_in_world + t`. Radial distortion (k1, k2) acts on the
//! normalised camera coordinates `(x/z, y/z)` before K, as in OpenCV.

use glam::{DVec2, DVec3};
use nalgebra::{Matrix3, Matrix3x4, Vector3, Vector4};
use serde::{Deserialize, Serialize};

/// Relative size of `det(M)` (against `|M|^3`) under which the matrix has no usable inverse.
const SINGULAR_DET_REL: f64 = 1e-12;

/// Errors when building a camera from a matrix.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CameraError {
    #[error(
        "camera '{name}': the projection matrix has NaN or infinite entries; solve the calibration again"
    )]
    NonFinite { name: String },
    #[error(
        "camera '{name}': the left 3x3 block of the projection matrix is singular (all points project to a line); calibrate with points spread in depth"
    )]
    Singular { name: String },
    #[error("camera '{name}': image size {width}x{height} px is empty; give the real image size")]
    EmptyImage {
        name: String,
        width: u32,
        height: u32,
    },
}

/// Radial lens distortion on normalised camera coordinates: `x_d = x (1 + k1 r^2 + k2 r^4)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadialDistortion {
    pub k1: f64,
    pub k2: f64,
}

impl RadialDistortion {
    pub fn is_zero(&self) -> bool {
        self.k1 == 0.0 && self.k2 == 0.0
    }

    /// Distorts a normalised point.
    pub fn apply(&self, normalised: DVec2) -> DVec2 {
        let r2 = normalised.length_squared();
        normalised * (1.0 + self.k1 * r2 + self.k2 * r2 * r2)
    }

    /// Inverts [`Self::apply`] by fixed-point iteration (converges for the moderate
    /// distortion of real lenses, |k1 r^2| well under 1).
    pub fn remove(&self, distorted: DVec2) -> DVec2 {
        if self.is_zero() {
            return distorted;
        }
        let mut p = distorted;
        for _ in 0..30 {
            let r2 = p.length_squared();
            let factor = 1.0 + self.k1 * r2 + self.k2 * r2 * r2;
            if factor.abs() < 1e-9 {
                break;
            }
            let next = distorted / factor;
            if (next - p).length_squared() < 1e-26 {
                p = next;
                break;
            }
            p = next;
        }
        p
    }
}

/// A ray in the world: `origin_in_world + s * dir_in_world`, `dir_in_world` of unit length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin_in_world: DVec3,
    pub dir_in_world: DVec3,
}

impl Ray {
    pub fn at(&self, s: f64) -> DVec3 {
        self.origin_in_world + self.dir_in_world * s
    }
}

/// `image_from_world = K [R | t]` with K upper triangular (positive diagonal) and R a rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Decomposition {
    pub k: Matrix3<f64>,
    pub camera_from_world_rotation: Matrix3<f64>,
    pub camera_from_world_translation_cm: Vector3<f64>,
}

/// A calibrated camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub name: String,
    pub image_size_px: [u32; 2],
    image_from_world: Matrix3x4<f64>,
    distortion: RadialDistortion,
    decomposition: Decomposition,
    center_in_world: DVec3,
}

impl Camera {
    /// Builds a camera from any non-degenerate 3x4 matrix, fixing its scale and sign.
    pub fn new(
        name: impl Into<String>,
        image_size_px: [u32; 2],
        image_from_world: Matrix3x4<f64>,
    ) -> Result<Self, CameraError> {
        let name = name.into();
        if image_size_px[0] == 0 || image_size_px[1] == 0 {
            return Err(CameraError::EmptyImage {
                name,
                width: image_size_px[0],
                height: image_size_px[1],
            });
        }
        if image_from_world.iter().any(|v| !v.is_finite()) {
            return Err(CameraError::NonFinite { name });
        }
        let m: Matrix3<f64> = image_from_world.fixed_view::<3, 3>(0, 0).into_owned();
        let det = m.determinant();
        let scale_ref = m.norm().powi(3);
        let m3_norm = m.row(2).norm();
        let invertible = det.abs() > SINGULAR_DET_REL * scale_ref; // false for NaN too
        if !invertible || m3_norm == 0.0 {
            return Err(CameraError::Singular { name });
        }
        let p = image_from_world * (det.signum() / m3_norm);
        let decomposition =
            decompose(&p).ok_or_else(|| CameraError::Singular { name: name.clone() })?;
        let m: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
        let Some(m_inv) = m.try_inverse() else {
            return Err(CameraError::Singular { name });
        };
        let c = -(m_inv * p.column(3));
        Ok(Self {
            name,
            image_size_px,
            image_from_world: p,
            distortion: RadialDistortion::default(),
            decomposition,
            center_in_world: DVec3::new(c.x, c.y, c.z),
        })
    }

    /// Builds `K [R | t]` from its parts.
    pub fn from_krt(
        name: impl Into<String>,
        image_size_px: [u32; 2],
        k: &Matrix3<f64>,
        camera_from_world_rotation: &Matrix3<f64>,
        camera_from_world_translation_cm: &Vector3<f64>,
    ) -> Result<Self, CameraError> {
        let mut rt = Matrix3x4::zeros();
        rt.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(camera_from_world_rotation);
        rt.set_column(3, camera_from_world_translation_cm);
        Self::new(name, image_size_px, k * rt)
    }

    /// A camera at `eye_in_world` looking at `target_in_world`, image x along `forward x up`.
    /// `focal_px` is the focal length in pixels, the principal point is the image centre.
    pub fn look_at(
        name: impl Into<String>,
        image_size_px: [u32; 2],
        focal_px: f64,
        eye_in_world: DVec3,
        target_in_world: DVec3,
        up_in_world: DVec3,
    ) -> Result<Self, CameraError> {
        let name = name.into();
        let Some(z) = (target_in_world - eye_in_world).try_normalize() else {
            return Err(CameraError::Singular { name });
        };
        // Looking along `up`: fall back to the world X axis as "up" in the image.
        let x = z
            .cross(up_in_world)
            .try_normalize()
            .or_else(|| z.cross(DVec3::X).try_normalize())
            .unwrap_or(DVec3::Y);
        let y = z.cross(x);
        let r = Matrix3::new(x.x, x.y, x.z, y.x, y.y, y.z, z.x, z.y, z.z);
        let eye = Vector3::new(eye_in_world.x, eye_in_world.y, eye_in_world.z);
        let t = -(r * eye);
        let (w, h) = (f64::from(image_size_px[0]), f64::from(image_size_px[1]));
        let k = Matrix3::new(
            focal_px,
            0.0,
            w / 2.0,
            0.0,
            focal_px,
            h / 2.0,
            0.0,
            0.0,
            1.0,
        );
        Self::from_krt(name, image_size_px, &k, &r, &t)
    }

    #[must_use]
    pub fn with_distortion(mut self, distortion: RadialDistortion) -> Self {
        self.distortion = distortion;
        self
    }

    /// The normalised matrix (det of the left 3x3 > 0, third row of that block of unit length).
    pub fn image_from_world(&self) -> &Matrix3x4<f64> {
        &self.image_from_world
    }

    pub fn distortion(&self) -> RadialDistortion {
        self.distortion
    }

    pub fn decomposition(&self) -> &Decomposition {
        &self.decomposition
    }

    pub fn center_in_world(&self) -> DVec3 {
        self.center_in_world
    }

    /// Depth of a world point along the optical axis in cm (positive in front).
    pub fn depth_cm(&self, point_in_world: DVec3) -> f64 {
        let r = self.image_from_world.row(2);
        r[0] * point_in_world.x + r[1] * point_in_world.y + r[2] * point_in_world.z + r[3]
    }

    /// Projects a world point to pixels (with distortion); `None` if it is not in front.
    pub fn project(&self, point_in_world: DVec3) -> Option<DVec2> {
        let (px, depth) = self.project_with_depth(point_in_world);
        (depth > 0.0).then_some(px)
    }

    /// Projects a world point without the front test: (pixel, depth in cm).
    pub fn project_with_depth(&self, point_in_world: DVec3) -> (DVec2, f64) {
        let x = Vector4::new(point_in_world.x, point_in_world.y, point_in_world.z, 1.0);
        if self.distortion.is_zero() {
            let h = self.image_from_world * x;
            return (DVec2::new(h.x / h.z, h.y / h.z), h.z);
        }
        let d = &self.decomposition;
        let c = d.camera_from_world_rotation * Vector3::new(x.x, x.y, x.z)
            + d.camera_from_world_translation_cm;
        let normalised = self.distortion.apply(DVec2::new(c.x / c.z, c.y / c.z));
        (self.pixel_from_normalised(normalised), c.z)
    }

    /// The ray from the camera centre through a pixel position (distortion removed).
    pub fn ray_through(&self, pixel_px: DVec2) -> Ray {
        let d = &self.decomposition;
        let normalised = self.normalised_from_pixel(pixel_px);
        let in_camera = Vector3::new(normalised.x, normalised.y, 1.0);
        let in_world = d.camera_from_world_rotation.transpose() * in_camera;
        let dir = DVec3::new(in_world.x, in_world.y, in_world.z);
        Ray {
            origin_in_world: self.center_in_world,
            dir_in_world: dir.try_normalize().unwrap_or(DVec3::X),
        }
    }

    /// Is the pixel position inside the image rectangle?
    pub fn in_image(&self, pixel_px: DVec2) -> bool {
        pixel_px.x >= 0.0
            && pixel_px.y >= 0.0
            && pixel_px.x < f64::from(self.image_size_px[0])
            && pixel_px.y < f64::from(self.image_size_px[1])
    }

    fn pixel_from_normalised(&self, normalised: DVec2) -> DVec2 {
        let k = &self.decomposition.k;
        DVec2::new(
            k[(0, 0)] * normalised.x + k[(0, 1)] * normalised.y + k[(0, 2)],
            k[(1, 1)] * normalised.y + k[(1, 2)],
        )
    }

    fn normalised_from_pixel(&self, pixel_px: DVec2) -> DVec2 {
        let k = &self.decomposition.k;
        let y = (pixel_px.y - k[(1, 2)]) / k[(1, 1)];
        let x = (pixel_px.x - k[(0, 2)] - k[(0, 1)] * y) / k[(0, 0)];
        self.distortion.remove(DVec2::new(x, y))
    }
}

/// RQ decomposition of the left 3x3 block: `M = K R`, K with positive diagonal and
/// `K[2][2] = 1` after the caller's normalisation, R a rotation. `p` must have det(M) > 0.
fn decompose(p: &Matrix3x4<f64>) -> Option<Decomposition> {
    let m: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
    // RQ from QR: with J the row-reversal permutation, (J M)^T = Q U gives
    // M = (J U^T J) (J Q^T), an upper-triangular times an orthogonal matrix.
    let j = Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
    let qr = (j * m).transpose().qr();
    let mut k = j * qr.r().transpose() * j;
    let mut r = j * qr.q().transpose();
    // Make K's diagonal positive: K D and D R with D = diag(sign K_ii), D D = I.
    for i in 0..3 {
        if k[(i, i)] < 0.0 {
            for row in 0..3 {
                k[(row, i)] = -k[(row, i)];
            }
            for col in 0..3 {
                r[(i, col)] = -r[(i, col)];
            }
        }
    }
    if r.determinant() < 0.0 || k[(2, 2)] <= 0.0 {
        return None;
    }
    let scale = k[(2, 2)];
    let k = k / scale;
    let k_inv = k.try_inverse()?;
    let t = k_inv * p.column(3) / scale;
    Some(Decomposition {
        k,
        camera_from_world_rotation: r,
        camera_from_world_translation_cm: t,
    })
}

/// Serialises a matrix as three rows of four numbers (the project and truth file layout).
pub fn matrix_to_rows(m: &Matrix3x4<f64>) -> [[f64; 4]; 3] {
    let mut rows = [[0.0; 4]; 3];
    for (r, row) in rows.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = m[(r, c)];
        }
    }
    rows
}

pub fn matrix_from_rows(rows: &[[f64; 4]; 3]) -> Matrix3x4<f64> {
    Matrix3x4::from_fn(|r, c| rows[r][c])
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn front_camera() -> Camera {
        Camera::look_at(
            "front",
            [640, 480],
            800.0,
            DVec3::new(350.0, 0.0, 20.0),
            DVec3::new(0.0, 0.0, 10.0),
            DVec3::Z,
        )
        .unwrap()
    }

    #[test]
    fn front_camera_sees_the_persons_left_on_the_right_and_up_on_top() {
        let cam = front_camera();
        let centre = cam.project(DVec3::new(0.0, 0.0, 10.0)).unwrap();
        let left = cam.project(DVec3::new(0.0, 30.0, 10.0)).unwrap();
        let up = cam.project(DVec3::new(0.0, 0.0, 60.0)).unwrap();
        assert_relative_eq!(centre.x, 320.0, epsilon = 1e-9);
        assert_relative_eq!(centre.y, 240.0, epsilon = 1e-9);
        assert!(left.x > centre.x);
        assert!(up.y < centre.y);
    }

    #[test]
    fn scale_and_sign_are_fixed_and_decomposition_round_trips() {
        let cam = front_camera();
        let flipped = Camera::new("f", [640, 480], cam.image_from_world() * -3.7).unwrap();
        assert_relative_eq!(
            flipped.image_from_world(),
            cam.image_from_world(),
            epsilon = 1e-9
        );
        let d = flipped.decomposition();
        assert_relative_eq!(
            d.camera_from_world_rotation.determinant(),
            1.0,
            epsilon = 1e-12
        );
        assert!(d.k[(0, 0)] > 0.0 && d.k[(1, 1)] > 0.0);
        assert_relative_eq!(d.k[(0, 0)], 800.0, epsilon = 1e-9);
        let p = DVec3::new(10.0, -20.0, 30.0);
        let axis = (DVec3::new(0.0, 0.0, 10.0) - DVec3::new(350.0, 0.0, 20.0)).normalize_or_zero();
        let expected_depth = (p - DVec3::new(350.0, 0.0, 20.0)).dot(axis);
        assert_relative_eq!(flipped.depth_cm(p), expected_depth, epsilon = 1e-9);
        assert_relative_eq!(
            flipped.center_in_world(),
            DVec3::new(350.0, 0.0, 20.0),
            epsilon = 1e-9
        );
    }

    #[test]
    fn ray_through_a_projection_passes_through_the_point() {
        let cam = front_camera().with_distortion(RadialDistortion { k1: -0.2, k2: 0.05 });
        let p = DVec3::new(-20.0, 45.0, 50.0);
        let px = cam.project(p).unwrap();
        let ray = cam.ray_through(px);
        let s = (p - ray.origin_in_world).dot(ray.dir_in_world);
        assert!((ray.at(s) - p).length() < 1e-6);
    }

    #[test]
    fn points_behind_do_not_project() {
        let cam = front_camera();
        assert!(cam.project(DVec3::new(500.0, 0.0, 20.0)).is_none());
    }

    #[test]
    fn degenerate_matrices_are_errors() {
        let zero = Matrix3x4::zeros();
        assert!(matches!(
            Camera::new("z", [640, 480], zero),
            Err(CameraError::Singular { .. })
        ));
        let mut nan = *front_camera().image_from_world();
        nan[(1, 1)] = f64::NAN;
        assert!(matches!(
            Camera::new("n", [640, 480], nan),
            Err(CameraError::NonFinite { .. })
        ));
    }
}
