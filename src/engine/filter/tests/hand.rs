//! Test 1: two frames of an AR(2) filter worked out by hand.

use approx::assert_relative_eq;
use nalgebra::{DMatrix, DVector};

use super::*;

/// a1 = 1.5, a2 = -0.6, sigma_v = 0.5 (q = 0.25), sigma_w = 1 (r = 1),
/// s0 = (10, 8), P0 = I; measurements 11 and 11.5.
///
/// Frame 1, predict: F = [[1.5, -0.6], [1, 0]]
///   s = (1.5*10 - 0.6*8, 10) = (10.2, 10)
///   F P0 F^T = F F^T = [[1.5^2 + 0.6^2, 1.5], [1.5, 1]] = [[2.61, 1.5], [1.5, 1]]
///   P = [[2.61 + 0.25, 1.5], [1.5, 1]] = [[2.86, 1.5], [1.5, 1]]
/// update with 11: innovation e = 11 - 10.2 = 0.8, S = 2.86 + 1 = 3.86
///   K = (2.86, 1.5) / 3.86 = (143/193, 75/193) = (0.740932642487, 0.388601036269)
///   s = (10.2 + 0.8*143/193, 10 + 0.8*75/193) = (2083/193, 1990/193)
///     = (10.792746113990, 10.310880829016)
///   P = P - K K^T S: P00 = 2.86 - 2.86^2/3.86 = 2.86/3.86 = 143/193 = 0.740932642487
///                    P01 = 1.5 - 2.86*1.5/3.86 = 1.5/3.86 = 75/193 = 0.388601036269
///                    P11 = 1 - 1.5^2/3.86 = 1.61/3.86 = 161/386 = 0.417098445596
/// Frame 2, predict:
///   s = (1.5*2083/193 - 0.6*1990/193, 2083/193) = (1930.5/193, 2083/193)
///     = (10.002590673575, 10.792746113990)
///   with P = [[286, 150], [150, 161]] / 386:
///   F P   = [[1.5*286 - 0.6*150, 1.5*150 - 0.6*161], [286, 150]] / 386
///         = [[339, 128.4], [286, 150]] / 386
///   F P F^T: [0][0] = (1.5*339 - 0.6*128.4)/386 = 431.46/386, [0][1] = [1][0] = 339/386,
///            [1][1] = 286/386
///   P = [[431.46 + 0.25*386, 339], [339, 286]] / 386 = [[527.96, 339], [339, 286]] / 386
///     = [[1.367772020725, 0.878238341969], [0.878238341969, 0.740932642487]]
/// update with 11.5: e = 11.5 - 1930.5/193 = 289/193 = 1.497409326425,
///   S = 527.96/386 + 1 = 913.96/386 = 2.367772020725
///   K = (527.96, 339) / 913.96 = (0.577662042102, 0.370913387894)
///   s = (1930.5/193 + 0.577662042102*289/193, 2083/193 + 0.370913387894*289/193)
///     = (10.867587202941, 11.348155280319)
///   P00 = 527.96/913.96 = 0.577662042102, P01 = 339/913.96 = 0.370913387894,
///   P11 = 286/386 - 339^2/(386*913.96) = 146471.56/352788.56 = 0.415182283689
#[test]
fn two_frames_match_the_hand_computation() {
    let config = ArKalmanConfig::fixed(vec![1.5, -0.6], 0.5, 1.0);
    let mut kf = ArKalman::new(config).unwrap();
    kf.set_state(DVector::from_vec(vec![10.0, 8.0]), DMatrix::identity(2, 2))
        .unwrap();

    let y1 = kf.predict();
    assert_relative_eq!(y1, 10.2, epsilon = 1e-12);
    assert_relative_eq!(kf.state()[1], 10.0, epsilon = 1e-12);
    let p1 = DMatrix::from_row_slice(2, 2, &[2.86, 1.5, 1.5, 1.0]);
    assert_relative_eq!(*kf.covariance(), p1, epsilon = 1e-12);

    kf.update(11.0).unwrap();
    assert_relative_eq!(kf.estimate(), 2083.0 / 193.0, epsilon = 1e-12);
    assert_relative_eq!(kf.state()[1], 1990.0 / 193.0, epsilon = 1e-12);
    let post1 = DMatrix::from_row_slice(
        2,
        2,
        &[143.0 / 193.0, 75.0 / 193.0, 75.0 / 193.0, 161.0 / 386.0],
    );
    assert_relative_eq!(*kf.covariance(), post1, epsilon = 1e-12);
    // The gain, read back from the update: K = (s_post - s_prior) / e.
    let gain0 = (kf.estimate() - 10.2) / 0.8;
    assert_relative_eq!(gain0, 143.0 / 193.0, epsilon = 1e-12);

    let y2 = kf.predict();
    assert_relative_eq!(y2, 1930.5 / 193.0, epsilon = 1e-12);
    let p2 = DMatrix::from_row_slice(
        2,
        2,
        &[527.96 / 386.0, 339.0 / 386.0, 339.0 / 386.0, 286.0 / 386.0],
    );
    assert_relative_eq!(*kf.covariance(), p2, epsilon = 1e-12);

    kf.update(11.5).unwrap();
    let e = 289.0 / 193.0;
    let k = [527.96 / 913.96, 339.0 / 913.96];
    assert_relative_eq!(kf.estimate(), 1930.5 / 193.0 + k[0] * e, epsilon = 1e-12);
    assert_relative_eq!(kf.state()[1], 2083.0 / 193.0 + k[1] * e, epsilon = 1e-12);
    assert_relative_eq!(kf.estimate(), 10.867587202941, epsilon = 1e-11);
    assert_relative_eq!(kf.state()[1], 11.348155280319, epsilon = 1e-11);
    let post2 = DMatrix::from_row_slice(2, 2, &[k[0], k[1], k[1], 146471.56 / 352788.56]);
    assert_relative_eq!(*kf.covariance(), post2, epsilon = 1e-12);
}

/// The diffuse prior: before any data the state is 0 with covariance
/// `level^2 1 1^T + lag^2 I`. With the constant-velocity warm-up model (F 1 = 1),
/// the first prior has `P00 = level^2 + lag^2 (2^2 + 1^2) + q`, and the first update moves
/// the estimate to `m P00 / (P00 + r)`: the measurement, up to r / P00.
#[test]
fn the_first_measurement_sets_the_level() {
    let (level, lag, sigma_w) = (180.0_f64, 10.0_f64, 2.0_f64);
    let config = ArKalmanConfig {
        sigma_w_deg: sigma_w,
        initial_level_std_deg: level,
        initial_lag_std_deg: lag,
        ..ArKalmanConfig::default()
    };
    let mut kf = ArKalman::new(config).unwrap();
    assert_eq!(kf.predict(), 0.0);
    let q = kf.sigma_v_deg().powi(2);
    let p00 = level * level + 5.0 * lag * lag + q;
    assert_relative_eq!(kf.variance(), p00, max_relative = 1e-12);
    kf.update(42.0).unwrap();
    let expected = 42.0 * p00 / (p00 + sigma_w * sigma_w);
    assert_relative_eq!(kf.estimate(), expected, max_relative = 1e-12);
    assert!((kf.estimate() - 42.0).abs() < 42.0 * 4.0 / p00 * 1.01);
}
