//! Test 2: a short series against filterpy 2.0.0 (`pip install filterpy numpy`), and the
//! scalar Riccati recursion for h = 1 written out independently.
//!
//! The numbers below were printed once by this script and pasted here:
//!
//! ```python
//! import numpy as np
//! from filterpy.kalman import KalmanFilter
//! a = [1.6, -0.9, 0.2]
//! q, r = 0.5**2, 1.5**2
//! kf = KalmanFilter(dim_x=3, dim_z=1)
//! kf.x = np.array([[10.0], [9.0], [8.5]])
//! kf.P = np.array([[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]])
//! kf.F = np.array([a, [1.0, 0, 0], [0, 1.0, 0]])
//! kf.H = np.array([[1.0, 0, 0]])
//! kf.R = np.array([[r]])
//! kf.Q = np.diag([q, 0.0, 0.0])
//! zs = [10.8, 11.9, 12.1, 13.4, None, None, 13.0, 12.2, 11.5, 10.1, 9.4, 8.0]
//! pred, xs, ps = [], [], []
//! for z in zs:
//!     kf.predict()
//!     pred.append(kf.x[0, 0])
//!     kf.update(None if z is None else np.array([[z]]))
//!     xs.append(kf.x.copy()); ps.append(kf.P.copy())
//! sx, sp, _, _ = kf.rts_smoother(np.array(xs), np.array(ps))
//! print([x[0, 0] for x in xs], [p[0, 0] for p in ps], xs[-1], ps[-1])
//! print([x[0, 0] for x in sx], [p[0, 0] for p in sp])
//! ```

use approx::assert_relative_eq;
use nalgebra::{DMatrix, DVector};

use super::*;

const A: [f64; 3] = [1.6, -0.9, 0.2];
const SIGMA_V: f64 = 0.5;
const SIGMA_W: f64 = 1.5;
const X0: [f64; 3] = [10.0, 9.0, 8.5];
const P0: [f64; 9] = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
const MEASUREMENTS: [Option<f64>; 12] = [
    Some(10.8),
    Some(11.9),
    Some(12.1),
    Some(13.4),
    None,
    None,
    Some(13.0),
    Some(12.2),
    Some(11.5),
    Some(10.1),
    Some(9.4),
    Some(8.0),
];
const FILTERPY_PREDICTED: [f64; 12] = [
    9.600000000000001,
    9.238155016642892,
    8.8182690041314,
    8.164194485272288,
    8.257852907684285,
    6.433835056181398,
    4.882447707301523,
    7.536523980742427,
    7.854701827587961,
    7.599747944580182,
    6.904713974647296,
    6.306958690678397,
];
const FILTERPY_ESTIMATE: [f64; 12] = [
    10.58601997146933,
    10.714027154973756,
    10.190789251010294,
    10.101896171635705,
    8.257852907684285,
    6.433835056181398,
    8.878269773197697,
    9.344014324461188,
    9.180120904193421,
    8.502467150295956,
    7.805578280164718,
    6.918158644924322,
];
const FILTERPY_P00: [f64; 12] = [
    1.8487874465049927,
    1.2475228016683286,
    0.9410187975081554,
    0.8326949467572846,
    1.2738185952020293,
    1.785800524752704,
    1.1075505674725619,
    0.8720647981405631,
    0.8180930012616805,
    0.8123653807053657,
    0.8123095576298487,
    0.8122660028917842,
];
const FILTERPY_LAST_X: [f64; 3] = [6.918158644924322, 8.21892926771319, 9.316310844682357];
const FILTERPY_LAST_P: [f64; 9] = [
    0.8122660028917842,
    0.5493307912000838,
    0.2720566017602266,
    0.5493307912000838,
    0.6024207195224774,
    0.4453061175885512,
    0.2720566017602266,
    0.4453061175885512,
    0.5510488685103158,
];
const FILTERPY_SMOOTHED: [f64; 12] = [
    12.467112459197493,
    12.609451964424913,
    12.036588253556292,
    11.416098051146461,
    10.95509438287537,
    10.808411920119353,
    10.83856106838917,
    10.67417950446476,
    10.161734908944656,
    9.316310844682357,
    8.21892926771319,
    6.918158644924322,
];
const FILTERPY_SMOOTHED_P00: [f64; 12] = [
    0.9166179258067376,
    0.779874694064797,
    0.6839405489444059,
    0.7457869037612627,
    0.9202761735269727,
    0.9178529942703357,
    0.7249042539102409,
    0.5908513278277465,
    0.5505455125915196,
    0.551048868510316,
    0.6024207195224767,
    0.8122660028917842,
];

#[test]
fn filter_matches_filterpy() {
    let mut kf = ArKalman::new(ArKalmanConfig::fixed(A.to_vec(), SIGMA_V, SIGMA_W)).unwrap();
    kf.set_state(
        DVector::from_row_slice(&X0),
        DMatrix::from_row_slice(3, 3, &P0),
    )
    .unwrap();
    for (j, m) in MEASUREMENTS.iter().enumerate() {
        let y = kf.predict();
        assert_relative_eq!(y, FILTERPY_PREDICTED[j], max_relative = 1e-12);
        match m {
            Some(m) => kf.update(*m).unwrap(),
            None => kf.skip(),
        }
        assert_relative_eq!(kf.estimate(), FILTERPY_ESTIMATE[j], max_relative = 1e-12);
        assert_relative_eq!(kf.variance(), FILTERPY_P00[j], max_relative = 1e-12);
    }
    assert_relative_eq!(
        *kf.state(),
        DVector::from_row_slice(&FILTERPY_LAST_X),
        max_relative = 1e-12
    );
    assert_relative_eq!(
        *kf.covariance(),
        DMatrix::from_row_slice(3, 3, &FILTERPY_LAST_P),
        max_relative = 1e-12
    );
}

#[test]
fn smoother_matches_filterpy_rts() {
    let model = ArModel {
        coefficients: A.to_vec(),
        sigma_v_deg: SIGMA_V,
        sigma_w_deg: SIGMA_W,
    };
    // filterpy starts from (x, P) as the posterior before frame 0, as StatePrior does.
    let prior = StatePrior {
        mean: DVector::from_row_slice(&X0),
        covariance: DMatrix::from_row_slice(3, 3, &P0),
    };
    let out = smooth(&model, &prior, &MEASUREMENTS).unwrap();
    for j in 0..MEASUREMENTS.len() {
        assert_relative_eq!(out.filtered[j], FILTERPY_ESTIMATE[j], max_relative = 1e-12);
        assert_relative_eq!(out.smoothed[j], FILTERPY_SMOOTHED[j], max_relative = 1e-12);
        assert_relative_eq!(
            out.variances[j],
            FILTERPY_SMOOTHED_P00[j],
            max_relative = 1e-11
        );
    }
}

/// h = 1: `p- = a^2 p + q`, `k = p- / (p- + r)`, `x = a x + k (m - a x)`, `p = (1 - k) p-`,
/// the textbook scalar Riccati recursion, next to the filter on the same numbers.
#[test]
fn ar1_matches_the_scalar_riccati_recursion() {
    let (a, q, r) = (0.95, 0.3_f64.powi(2), 0.8_f64.powi(2));
    let mut kf = ArKalman::new(ArKalmanConfig::fixed(vec![a], 0.3, 0.8)).unwrap();
    let (mut x, mut p) = (5.0, 2.0);
    kf.set_state(DVector::from_element(1, x), DMatrix::from_element(1, 1, p))
        .unwrap();
    let series = [5.3, 4.9, 5.6, 4.1, f64::NAN, 3.2, 3.9, 2.8];
    for &m in &series {
        let x_pred = a * x;
        let p_pred = a * a * p + q;
        assert_relative_eq!(kf.predict(), x_pred, max_relative = 1e-14);
        assert_relative_eq!(kf.variance(), p_pred, max_relative = 1e-14);
        if m.is_nan() {
            (x, p) = (x_pred, p_pred);
            kf.skip();
        } else {
            let k = p_pred / (p_pred + r);
            (x, p) = (x_pred + k * (m - x_pred), (1.0 - k) * p_pred);
            kf.update(m).unwrap();
        }
        assert_relative_eq!(kf.estimate(), x, max_relative = 1e-14);
        assert_relative_eq!(kf.variance(), p, max_relative = 1e-13);
    }
}
