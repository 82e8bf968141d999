//! The linear solvers: the paper's eq. 5 and the Hartley-normalised DLT, with the
//! normalising similarities the homographies of [`super::intrinsics`] share.

use glam::{DVec2, DVec3};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix3x4, Matrix4};

/// The paper's eq. 5: `C34 = 1`, normal equations on raw coordinates.
/// Returns the matrix and `cond(A^T A)`.
pub fn solve_paper(world: &[DVec3], pixels: &[DVec2]) -> Option<(Matrix3x4<f64>, f64)> {
    let n = world.len();
    let mut a = DMatrix::<f64>::zeros(2 * n, 11);
    let mut r = DVector::<f64>::zeros(2 * n);
    for (i, (w, p)) in world.iter().zip(pixels).enumerate() {
        let (x, y, z) = (w.x, w.y, w.z);
        let row_u = [
            x,
            y,
            z,
            1.0,
            0.0,
            0.0,
            0.0,
            0.0,
            -x * p.x,
            -y * p.x,
            -z * p.x,
        ];
        let row_v = [
            0.0,
            0.0,
            0.0,
            0.0,
            x,
            y,
            z,
            1.0,
            -x * p.y,
            -y * p.y,
            -z * p.y,
        ];
        for c in 0..11 {
            a[(2 * i, c)] = row_u[c];
            a[(2 * i + 1, c)] = row_v[c];
        }
        r[2 * i] = p.x;
        r[2 * i + 1] = p.y;
    }
    let normal = a.transpose() * &a;
    let rhs = a.transpose() * r;
    let s = normal.singular_values();
    let condition = s.max() / s.min();
    let c = normal.lu().solve(&rhs)?;
    if c.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let m = Matrix3x4::new(
        c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10], 1.0,
    );
    Some((m, condition))
}

/// Hartley-normalised homogeneous DLT. Returns the matrix and `sigma_1 / sigma_11`.
pub fn solve_dlt(world: &[DVec3], pixels: &[DVec2]) -> Option<(Matrix3x4<f64>, f64)> {
    // Normalise so that coordinates are O(1): without it the design matrix mixes entries of
    // 1 and 10^5 and its condition number (hence the error) explodes.
    let t_image = similarity_2d(pixels);
    let t_world = similarity_3d(world);
    let n = world.len();
    let mut a = DMatrix::<f64>::zeros(2 * n, 12);
    for (i, (w, p)) in world.iter().zip(pixels).enumerate() {
        let wn = t_world * nalgebra::Vector4::new(w.x, w.y, w.z, 1.0);
        let pn = t_image * nalgebra::Vector3::new(p.x, p.y, 1.0);
        for c in 0..4 {
            a[(2 * i, c)] = wn[c];
            a[(2 * i, 8 + c)] = -pn.x * wn[c];
            a[(2 * i + 1, 4 + c)] = wn[c];
            a[(2 * i + 1, 8 + c)] = -pn.y * wn[c];
        }
    }
    let svd = a.svd(false, true);
    let v_t = svd.v_t?;
    let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
    order.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
    let smallest = *order.last()?;
    let second_smallest = order[order.len().checked_sub(2)?];
    let condition = svd.singular_values[order[0]] / svd.singular_values[second_smallest];
    let v = v_t.row(smallest);
    let p_n = Matrix3x4::from_fn(|r, c| v[4 * r + c]);
    let t_image_inv = t_image.try_inverse()?;
    let m = t_image_inv * p_n * t_world;
    Some((m, condition))
}

/// Translates the centroid to 0 and scales the mean distance to sqrt(2).
pub(super) fn similarity_2d(points: &[DVec2]) -> Matrix3<f64> {
    let n = points.len() as f64;
    let c: DVec2 = points.iter().copied().sum::<DVec2>() / n;
    let mean_dist = points.iter().map(|p| (*p - c).length()).sum::<f64>() / n;
    let s = if mean_dist > 0.0 {
        std::f64::consts::SQRT_2 / mean_dist
    } else {
        1.0
    };
    Matrix3::new(s, 0.0, -s * c.x, 0.0, s, -s * c.y, 0.0, 0.0, 1.0)
}

/// Translates the centroid to 0 and scales the mean distance to sqrt(3).
fn similarity_3d(points: &[DVec3]) -> Matrix4<f64> {
    let n = points.len() as f64;
    let c: DVec3 = points.iter().copied().sum::<DVec3>() / n;
    let mean_dist = points.iter().map(|p| (*p - c).length()).sum::<f64>() / n;
    let s = if mean_dist > 0.0 {
        3f64.sqrt() / mean_dist
    } else {
        1.0
    };
    Matrix4::new(
        s,
        0.0,
        0.0,
        -s * c.x,
        0.0,
        s,
        0.0,
        -s * c.y,
        0.0,
        0.0,
        s,
        -s * c.z,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}
