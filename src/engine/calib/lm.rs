//! Levenberg-Marquardt for the calibration's small least-squares problems (a camera's
//! 6 to 13 parameters, a board solve's 6 + 6 per image).
//!
//! The caller gives the residuals and their Jacobian; Marquardt's diagonal scaling copes with
//! the parameters' mixed units (pixels, radians, centimetres).

use nalgebra::{DMatrix, DVector};

const MAX_ITERATIONS: usize = 200;
/// Stop when a step lowers the cost by less than this share.
const RELATIVE_DECREASE_STOP: f64 = 1e-14;
const LAMBDA_START: f64 = 1e-3;
const LAMBDA_MAX: f64 = 1e12;

/// Minimises `|residuals(p)|^2` from `start`. `residuals` returns `None` where the model is
/// undefined (a point behind a camera); such steps are refused. Returns the best parameters
/// found, or `None` when the start itself is undefined.
pub fn minimise(
    start: DVector<f64>,
    residuals: impl Fn(&DVector<f64>) -> Option<DVector<f64>>,
    jacobian: impl Fn(&DVector<f64>) -> Option<DMatrix<f64>>,
) -> Option<DVector<f64>> {
    let mut p = start;
    let mut r = residuals(&p)?;
    let mut cost = r.norm_squared();
    let mut lambda = LAMBDA_START;
    for _ in 0..MAX_ITERATIONS {
        let Some(j) = jacobian(&p) else {
            break;
        };
        let jtj = j.transpose() * &j;
        let g = j.transpose() * &r;
        let mut improved = false;
        while lambda < LAMBDA_MAX {
            let mut a = jtj.clone();
            for i in 0..a.nrows() {
                a[(i, i)] += lambda * jtj[(i, i)].max(1e-12);
            }
            let Some(step) = a.lu().solve(&(-&g)) else {
                lambda *= 10.0;
                continue;
            };
            let candidate = &p + &step;
            if let Some(r_new) = residuals(&candidate) {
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
    Some(p)
}

/// The Jacobian of `f` by central differences, a step relative to each parameter's size.
pub fn numeric_jacobian(
    p: &DVector<f64>,
    rows: usize,
    f: impl Fn(&DVector<f64>) -> Option<DVector<f64>>,
) -> Option<DMatrix<f64>> {
    let mut j = DMatrix::zeros(rows, p.len());
    for c in 0..p.len() {
        let h = step(p[c]);
        let mut plus = p.clone();
        plus[c] += h;
        let mut minus = p.clone();
        minus[c] -= h;
        let d = (f(&plus)? - f(&minus)?) / (2.0 * h);
        j.set_column(c, &d);
    }
    Some(j)
}

/// The central-difference step for a parameter of this value.
pub fn step(value: f64) -> f64 {
    1e-6 * value.abs().max(1e-2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_an_exponential_and_refuses_undefined_steps() {
        // y = a exp(b x), with the model undefined for b > 1.
        let xs: Vec<f64> = (0..20).map(|i| f64::from(i) * 0.1).collect();
        let ys: Vec<f64> = xs.iter().map(|x| 3.0 * (0.7 * x).exp()).collect();
        let residuals = |p: &DVector<f64>| {
            (p[1] <= 1.0).then(|| {
                DVector::from_iterator(
                    xs.len(),
                    xs.iter().zip(&ys).map(|(x, y)| p[0] * (p[1] * x).exp() - y),
                )
            })
        };
        let jac = |p: &DVector<f64>| numeric_jacobian(p, xs.len(), residuals);
        let p = minimise(DVector::from_vec(vec![1.0, 0.0]), residuals, jac).unwrap();
        assert!(
            (p[0] - 3.0).abs() < 1e-6 && (p[1] - 0.7).abs() < 1e-6,
            "{p}"
        );
        assert!(minimise(DVector::from_vec(vec![1.0, 2.0]), residuals, jac).is_none());
    }
}
