//! Levenberg-Marquardt refinement of a DLT camera on the reprojection error in pixels.
//!
//! Parameters: `fx, skew, cx, fy, cy` (K with K33 = 1), the rotation as a rotation vector
//! (3), the translation in cm (3), and optionally radial distortion `k1, k2`. The Jacobian is
//! taken by central differences (13 parameters x 2n residuals: cheap, and exact enough for a
//! problem this small). Marquardt's diagonal scaling copes with the parameters' mixed units.

use glam::{DVec2, DVec3};
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

use crate::engine::camera::{Camera, RadialDistortion};

const MAX_ITERATIONS: usize = 200;
/// Stop when a step lowers the cost by less than this share.
const RELATIVE_DECREASE_STOP: f64 = 1e-14;

struct Model<'a> {
    name: &'a str,
    size: [u32; 2],
    world: &'a [DVec3],
    pixels: &'a [DVec2],
    with_distortion: bool,
}

impl Model<'_> {
    fn camera(&self, p: &DVector<f64>) -> Option<Camera> {
        let k = Matrix3::new(p[0], p[1], p[2], 0.0, p[3], p[4], 0.0, 0.0, 1.0);
        let r = Rotation3::from_scaled_axis(Vector3::new(p[5], p[6], p[7]));
        let t = Vector3::new(p[8], p[9], p[10]);
        let camera = Camera::from_krt(self.name, self.size, &k, r.matrix(), &t).ok()?;
        Some(if self.with_distortion {
            camera.with_distortion(RadialDistortion {
                k1: p[11],
                k2: p[12],
            })
        } else {
            camera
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
            r[2 * i] = proj.x - px.x;
            r[2 * i + 1] = proj.y - px.y;
        }
        Some(r)
    }

    fn jacobian(&self, p: &DVector<f64>) -> Option<DMatrix<f64>> {
        let mut j = DMatrix::zeros(2 * self.world.len(), p.len());
        for c in 0..p.len() {
            let h = 1e-6 * p[c].abs().max(1e-2);
            let mut plus = p.clone();
            plus[c] += h;
            let mut minus = p.clone();
            minus[c] -= h;
            let d = (self.residuals(&plus)? - self.residuals(&minus)?) / (2.0 * h);
            j.set_column(c, &d);
        }
        Some(j)
    }
}

/// Refines `initial` (from the DLT) on the pixel reprojection error.
pub fn refine(
    initial: &Camera,
    world: &[DVec3],
    pixels: &[DVec2],
    with_distortion: bool,
) -> Option<Camera> {
    let values = parameters(initial, with_distortion);
    let model = Model {
        name: &initial.name,
        size: initial.image_size_px,
        world,
        pixels,
        with_distortion,
    };
    let mut p = values;
    let mut r = model.residuals(&p)?;
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3;
    for _ in 0..MAX_ITERATIONS {
        let j = model.jacobian(&p)?;
        let jtj = j.transpose() * &j;
        let g = j.transpose() * &r;
        let mut improved = false;
        while lambda < 1e12 {
            let mut a = jtj.clone();
            for i in 0..a.nrows() {
                a[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
            }
            let Some(step) = a.lu().solve(&(-&g)) else {
                lambda *= 10.0;
                continue;
            };
            let candidate = &p + &step;
            if let Some(r_new) = model.residuals(&candidate) {
                let new_cost = r_new.norm_squared();
                if new_cost < cost {
                    let decrease = (cost - new_cost) / cost.max(1e-300);
                    p = candidate;
                    r = r_new;
                    cost = new_cost;
                    lambda = (lambda / 10.0).max(1e-12);
                    improved = decrease > RELATIVE_DECREASE_STOP;
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    model.camera(&p)
}

/// The parameter vector of a camera (see the module docs).
fn parameters(camera: &Camera, with_distortion: bool) -> DVector<f64> {
    let d = camera.decomposition();
    let k = d.k;
    let rvec = Rotation3::from_matrix_unchecked(d.camera_from_world_rotation).scaled_axis();
    let t = d.camera_from_world_translation_cm;
    let mut values = vec![
        k[(0, 0)],
        k[(0, 1)],
        k[(0, 2)],
        k[(1, 1)],
        k[(1, 2)],
        rvec.x,
        rvec.y,
        rvec.z,
        t.x,
        t.y,
        t.z,
    ];
    if with_distortion {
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
    with_distortion: bool,
) -> Option<f64> {
    let model = Model {
        name: &camera.name,
        size: camera.image_size_px,
        world,
        pixels,
        with_distortion,
    };
    let p = parameters(camera, with_distortion);
    let dof = (2 * world.len()).checked_sub(p.len()).filter(|&d| d > 0)?;
    let r = model.residuals(&p)?;
    let s2 = r.norm_squared() / dof as f64;
    let j = model.jacobian(&p)?;
    let cov = (j.transpose() * &j).try_inverse()? * s2;
    let center = |p: &DVector<f64>| model.camera(p).map(|c| c.center_in_world());
    let mut jc = DMatrix::zeros(3, p.len());
    for c in 0..p.len() {
        let h = 1e-6 * p[c].abs().max(1e-2);
        let mut plus = p.clone();
        plus[c] += h;
        let mut minus = p.clone();
        minus[c] -= h;
        let d = (center(&plus)? - center(&minus)?) / (2.0 * h);
        jc.set_column(c, &nalgebra::Vector3::new(d.x, d.y, d.z));
    }
    let cov_c = &jc * cov * jc.transpose();
    let trace = cov_c.trace();
    (trace >= 0.0).then(|| trace.sqrt())
}
