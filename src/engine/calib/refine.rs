//! Levenberg-Marquardt refinement of a camera on the reprojection error in pixels.
//!
//! Parameters ([`Free::All`]): `fx, skew, cx, fy, cy` (K with K33 = 1), the rotation as a
//! rotation vector (3), the translation in cm (3), and optionally radial distortion `k1, k2`.
//! With the lens known from a board ([`Free::Pose`]) only the rotation and translation move.
//! The Jacobian is taken by central differences (at most 13 parameters x 2n residuals: cheap,
//! and exact enough for a problem this small).

use glam::{DVec2, DVec3};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

use super::lm;
use crate::engine::camera::{Camera, RadialDistortion};

/// What the refinement may move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Free {
    /// K, the pose and (optionally) k1, k2.
    All { distortion: bool },
    /// The pose alone; K and the lens are known.
    Pose {
        k: Matrix3<f64>,
        distortion: RadialDistortion,
    },
}

struct Model<'a> {
    name: &'a str,
    size: [u32; 2],
    world: &'a [DVec3],
    pixels: &'a [DVec2],
    free: Free,
    /// Per point, the square root of its weight (1 for all but the robust rounds).
    root_weights: Vec<f64>,
}

impl<'a> Model<'a> {
    /// The model of `camera`'s clicks, every point weighted 1.
    fn new(camera: &'a Camera, world: &'a [DVec3], pixels: &'a [DVec2], free: Free) -> Self {
        Self {
            name: &camera.name,
            size: camera.image_size_px,
            world,
            pixels,
            free,
            root_weights: vec![1.0; world.len()],
        }
    }

    fn camera(&self, p: &DVector<f64>) -> Option<Camera> {
        let (k, pose, distortion) = match self.free {
            Free::All { distortion } => (
                Matrix3::new(p[0], p[1], p[2], 0.0, p[3], p[4], 0.0, 0.0, 1.0),
                5,
                distortion.then(|| RadialDistortion {
                    k1: p[11],
                    k2: p[12],
                }),
            ),
            Free::Pose { k, distortion } => (k, 0, Some(distortion)),
        };
        let r = Rotation3::from_scaled_axis(Vector3::new(p[pose], p[pose + 1], p[pose + 2]));
        let t = Vector3::new(p[pose + 3], p[pose + 4], p[pose + 5]);
        let camera = Camera::from_krt(self.name, self.size, &k, r.matrix(), &t).ok()?;
        Some(match distortion {
            Some(d) => camera.with_distortion(d),
            None => camera,
        })
    }

    fn residuals(&self, p: &DVector<f64>) -> Option<DVector<f64>> {
        let camera = self.camera(p)?;
        let mut r = DVector::zeros(2 * self.world.len());
        for (i, (w, px)) in self.world.iter().zip(self.pixels).enumerate() {
            let (proj, depth) = camera.project_with_depth(*w);
            if depth <= 0.0 || !proj.is_finite() {
                return None;
            }
            let w = self.root_weights[i];
            r[2 * i] = (proj.x - px.x) * w;
            r[2 * i + 1] = (proj.y - px.y) * w;
        }
        Some(r)
    }

    fn jacobian(&self, p: &DVector<f64>) -> Option<DMatrix<f64>> {
        lm::numeric_jacobian(p, 2 * self.world.len(), |q| self.residuals(q))
    }

    /// The camera this model's least squares lead to from `start`.
    fn solve(&self, start: &Camera) -> Option<Camera> {
        let p = lm::minimise(
            parameters(start, self.free),
            |p| self.residuals(p),
            |p| self.jacobian(p),
        )?;
        self.camera(&p)
    }
}

/// Refines `initial` on the pixel reprojection error, moving what `free` allows.
pub fn refine(initial: &Camera, world: &[DVec3], pixels: &[DVec2], free: Free) -> Option<Camera> {
    Model::new(initial, world, pixels, free).solve(initial)
}

/// Rounds of re-weighting in [`refine_robust`], and Huber's threshold in robust standard
/// deviations (1.4826 x the median residual).
const ROBUST_ROUNDS: usize = 3;
const HUBER_K: f64 = 2.0;
/// The robust scale never drops below this (px): exact clicks would make every point an outlier.
const MIN_ROBUST_SCALE_PX: f64 = 0.05;

/// [`refine`], then re-weighted rounds (Huber): a click far off the others' consensus (a
/// marker half hidden by a rod, snapped off its centre) counts less instead of pulling the
/// camera.
pub fn refine_robust(
    initial: &Camera,
    world: &[DVec3],
    pixels: &[DVec2],
    free: Free,
) -> Option<Camera> {
    let mut camera = refine(initial, world, pixels, free)?;
    for _ in 0..ROBUST_ROUNDS {
        let errors: Vec<f64> = world
            .iter()
            .zip(pixels)
            .map(|(w, px)| {
                camera
                    .project(*w)
                    .map_or(f64::INFINITY, |p| (p - *px).length())
            })
            .collect();
        let mut sorted = errors.clone();
        sorted.sort_by(f64::total_cmp);
        let scale = (1.4826 * sorted[sorted.len() / 2]).max(MIN_ROBUST_SCALE_PX);
        let root_weights = errors
            .iter()
            .map(|&e| {
                if e <= HUBER_K * scale {
                    1.0
                } else {
                    (HUBER_K * scale / e).sqrt()
                }
            })
            .collect();
        let model = Model {
            root_weights,
            ..Model::new(initial, world, pixels, free)
        };
        camera = model.solve(&camera)?;
    }
    Some(camera)
}

/// The parameter vector of a camera (see the module docs).
fn parameters(camera: &Camera, free: Free) -> DVector<f64> {
    let d = camera.decomposition();
    let k = d.k;
    let rvec = Rotation3::from_matrix_unchecked(d.camera_from_world_rotation).scaled_axis();
    let t = d.camera_from_world_translation_cm;
    let pose = [rvec.x, rvec.y, rvec.z, t.x, t.y, t.z];
    let mut values = Vec::with_capacity(13);
    if let Free::All { .. } = free {
        values.extend([k[(0, 0)], k[(0, 1)], k[(0, 2)], k[(1, 1)], k[(1, 2)]]);
    }
    values.extend(pose);
    if let Free::All { distortion: true } = free {
        let dist = camera.distortion();
        values.extend([dist.k1, dist.k2]);
    }
    DVector::from_vec(values)
}

/// First-order standard error of the camera centre (cm): the click noise, estimated from the
/// residuals, propagated through the camera model linearised at the solution,
/// `sqrt(trace(J_c (J^T J)^-1 J_c^T) s^2)`. `None` without redundancy (2n equal to the
/// parameter count).
pub fn center_sigma_cm(
    camera: &Camera,
    world: &[DVec3],
    pixels: &[DVec2],
    free: Free,
) -> Option<f64> {
    let model = Model::new(camera, world, pixels, free);
    let p = parameters(camera, free);
    let dof = (2 * world.len()).checked_sub(p.len()).filter(|&d| d > 0)?;
    let r = model.residuals(&p)?;
    let s2 = r.norm_squared() / dof as f64;
    let j = model.jacobian(&p)?;
    let cov = (j.transpose() * &j).try_inverse()? * s2;
    let center = |p: &DVector<f64>| model.camera(p).map(|c| c.center_in_world());
    let mut jc = DMatrix::zeros(3, p.len());
    for c in 0..p.len() {
        let h = lm::step(p[c]);
        let mut plus = p.clone();
        plus[c] += h;
        let mut minus = p.clone();
        minus[c] -= h;
        let d = (center(&plus)? - center(&minus)?) / (2.0 * h);
        jc.set_column(c, &Vector3::new(d.x, d.y, d.z));
    }
    let cov_c = &jc * cov * jc.transpose();
    let trace = cov_c.trace();
    (trace >= 0.0).then(|| trace.sqrt())
}
