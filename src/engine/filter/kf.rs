//! The Kalman recursion for the AR state space, written for the companion structure of `F`
//! (O(h^2) per step instead of the O(h^3) of dense products).

use nalgebra::{DMatrix, DVector};

/// Time update `s = F s`, `P = F P F^T + G q G^T` with `F` the companion matrix of `a`
/// (`a.len() == s.len()`) and `q = sigma_v^2`. Returns the predicted measurement `H s`.
pub(super) fn predict(a: &[f64], q: f64, s: &mut DVector<f64>, p: &mut DMatrix<f64>) -> f64 {
    let d = s.len();
    debug_assert_eq!(a.len(), d);
    let y: f64 = a.iter().zip(s.iter()).map(|(ai, si)| ai * si).sum();
    for i in (1..d).rev() {
        s[i] = s[i - 1];
    }
    s[0] = y;

    // u = P a; then (F P F^T)[0][0] = a.u, [0][k] = [k][0] = u[k-1], [j][k] = P[j-1][k-1].
    let mut u = [0.0; super::MAX_ORDER];
    for (j, uj) in u.iter_mut().enumerate().take(d) {
        *uj = (0..d).map(|k| p[(j, k)] * a[k]).sum();
    }
    let p00: f64 = a.iter().zip(&u).map(|(ai, ui)| ai * ui).sum::<f64>() + q;
    for j in (1..d).rev() {
        for k in (1..d).rev() {
            p[(j, k)] = p[(j - 1, k - 1)];
        }
    }
    p[(0, 0)] = p00;
    for k in 1..d {
        p[(0, k)] = u[k - 1];
        p[(k, 0)] = u[k - 1];
    }
    y
}

/// Measurement update with `m` of variance `r = sigma_w^2`, `H = (1, 0, .., 0)`, covariance
/// in Joseph form. Returns the innovation `m - H s`.
pub(super) fn update(m: f64, r: f64, s: &mut DVector<f64>, p: &mut DMatrix<f64>) -> f64 {
    let d = s.len();
    let innovation = m - s[0];
    let innovation_var = p[(0, 0)] + r;
    let gain: DVector<f64> = p.column(0) / innovation_var;
    s.axpy(innovation, &gain, 1.0);

    // A = (I - K H) P = P - K P[0,:]; then A (I - K H)^T = A - A[:,0] K^T; plus K r K^T.
    let row0: Vec<f64> = (0..d).map(|k| p[(0, k)]).collect();
    for j in 0..d {
        for k in 0..d {
            p[(j, k)] -= gain[j] * row0[k];
        }
    }
    let col0: Vec<f64> = (0..d).map(|j| p[(j, 0)]).collect();
    for j in 0..d {
        for k in 0..d {
            p[(j, k)] += -col0[j] * gain[k] + r * gain[j] * gain[k];
        }
    }
    symmetrize(p);
    innovation
}

pub(super) fn symmetrize(p: &mut DMatrix<f64>) {
    let d = p.nrows();
    for j in 0..d {
        for k in j + 1..d {
            let v = 0.5 * (p[(j, k)] + p[(k, j)]);
            p[(j, k)] = v;
            p[(k, j)] = v;
        }
    }
}
