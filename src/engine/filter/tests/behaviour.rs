//! Test 4 (skipping frames), the pose filter over 8 parameters, sigma_w, the config.

use approx::assert_relative_eq;

use super::*;
use crate::engine::pose::PARAM_COUNT;

const FPS: f64 = 30.0;

/// Test 4. The model of a 0.5 Hz sinusoid at 30 fps (roots on the unit circle), so the
/// covariance has no bounded steady state while skipping.
#[test]
fn skipping_follows_the_ar_prediction_and_grows_the_covariance() {
    let w = 2.0 * std::f64::consts::PI * 0.5 / FPS;
    let a = [2.0 * w.cos(), -1.0];
    let (sigma_v, sigma_w) = (0.2, 2.0);
    let mut kf = ArKalman::new(ArKalmanConfig::fixed(a.to_vec(), sigma_v, sigma_w)).unwrap();
    for t in 0..40 {
        kf.update(60.0 * (w * f64::from(t)).sin()).unwrap();
    }
    let mut last_p00 = kf.variance();
    let mut last_trace = kf.covariance().trace();
    for _ in 0..10 {
        // s_j = F s_{j-1}: the estimate is a1 y_{j-1} + a2 y_{j-2}, the lags shift down.
        let s = kf.state().clone();
        kf.skip();
        assert_relative_eq!(
            kf.estimate(),
            a[0] * s[0] + a[1] * s[1],
            max_relative = 1e-14
        );
        assert_eq!(kf.state()[1], s[0]);
        assert!(kf.variance() > last_p00, "P00 did not grow while skipping");
        assert!(kf.covariance().trace() > last_trace, "trace did not grow");
        last_p00 = kf.variance();
        last_trace = kf.covariance().trace();
    }
    // An update shrinks P00 to p r / (p + r) (H = e1): below the prior and below r.
    let prior = kf.predict();
    let p = kf.variance();
    kf.update(prior + 1.0).unwrap();
    let r = sigma_w * sigma_w;
    assert_relative_eq!(kf.variance(), p * r / (p + r), max_relative = 1e-12);
    assert!(kf.variance() < p && kf.variance() < r);
    assert!(kf.covariance().trace() < last_trace);
}

#[test]
fn pose_filter_steps_every_parameter() {
    // The ramps below are noise-free; small sigma_w keep the bias compensation out of it.
    let mut sigma_w = [0.01; PARAM_COUNT];
    sigma_w[2] = 0.03; // twist: the least observable on a cylinder
    let config = PoseFilterConfig {
        filter: ArKalmanConfig {
            sigma_v: SigmaV::FromResiduals {
                warmup_deg: 1.0,
                min_deg: 0.2,
            },
            ..ArKalmanConfig::default()
        },
        sigma_w_deg: Some(sigma_w),
        ..PoseFilterConfig::default()
    };
    let mut filter = PoseFilter::new(&config).unwrap();
    assert_eq!(filter.filters()[2].sigma_w_deg(), 0.03);
    let pose = |t: usize| -> [f64; PARAM_COUNT] {
        std::array::from_fn(|i| 10.0 * i as f64 + 0.5 * t as f64)
    };
    for t in 0..40 {
        let step = filter.step(Some(pose(t)));
        assert!(!step.used_prediction);
        assert_eq!(step.measured, [true; PARAM_COUNT]);
    }
    let gap = filter.step(None);
    assert!(gap.used_prediction);
    assert_eq!(gap.estimate, gap.predicted);
    // A steady ramp is predicted almost exactly by the fitted model.
    for (i, p) in gap.predicted.iter().enumerate() {
        assert!(
            (p - pose(40)[i]).abs() < 0.5,
            "param {i}: {p} vs {}",
            pose(40)[i]
        );
    }
    let mut partial = pose(42);
    partial[5] = f64::NAN;
    let step = filter.step(Some(partial));
    assert!(!step.used_prediction);
    assert!(!step.measured[5] && step.measured[4]);
    assert_eq!(step.estimate[5], step.predicted[5]);
}

#[test]
fn sigma_w_is_the_rms_error_against_truth() {
    // A constant 3 deg bias: RMS 3. Alternating +-2: RMS 2. NaN pairs do not count.
    let truth = [1.0, 2.0, 3.0, 4.0];
    let biased: Vec<f64> = truth.iter().map(|t| t + 3.0).collect();
    assert_relative_eq!(
        estimate_sigma_w(&biased, &truth).unwrap(),
        3.0,
        epsilon = 1e-12
    );
    let noisy = [3.0, 0.0, f64::NAN, 2.0];
    assert_relative_eq!(
        estimate_sigma_w(&noisy, &truth).unwrap(),
        2.0,
        epsilon = 1e-12
    );

    let measured: Vec<[f64; PARAM_COUNT]> = (0..4)
        .map(|t| {
            std::array::from_fn(|i| f64::from(t) + if t % 2 == 0 { i as f64 } else { -(i as f64) })
        })
        .collect();
    let truth: Vec<[f64; PARAM_COUNT]> = (0..4).map(|t| [f64::from(t); PARAM_COUNT]).collect();
    let per_param = estimate_sigma_w_pose(&measured, &truth).unwrap();
    for (i, s) in per_param.iter().enumerate() {
        assert_relative_eq!(*s, i as f64, epsilon = 1e-12);
    }
}

#[test]
fn config_round_trips_through_json() {
    let config = PoseFilterConfig::default();
    let json = serde_json::to_string(&config).unwrap();
    let back: PoseFilterConfig = serde_json::from_str(&json).unwrap();
    assert_eq!(back, config);
    let empty: ArKalmanConfig = serde_json::from_str("{}").unwrap();
    assert_eq!(empty, ArKalmanConfig::default());
    let fixed: ArKalmanConfig = serde_json::from_str(
        r#"{"coefficients": {"fixed": [1.5, -0.6]}, "sigma_v": {"fixed": 0.5}}"#,
    )
    .unwrap();
    assert_eq!(fixed.coefficients, Coefficients::Fixed(vec![1.5, -0.6]));
    assert!(serde_json::from_str::<ArKalmanConfig>(r#"{"sigma_vv": 1}"#).is_err());
    assert!(
        serde_json::from_str::<FitConfig>(r#"{"warmup": 10}"#).is_err(),
        "unknown fields must be rejected"
    );
}

/// The sigma_v floor follows the frame rate: the same acceleration is a quarter of the
/// degrees a frame at twice the rate; a fixed sigma_v and a cleared acceleration are kept.
#[test]
fn the_sigma_v_floor_is_an_acceleration_times_the_frame_time_squared() {
    let floor = |config: &PoseFilterConfig| match config.filter.sigma_v {
        SigmaV::FromResiduals { min_deg, .. } => Some(min_deg),
        SigmaV::Fixed(_) => None,
    };
    let config = PoseFilterConfig::default();
    let at_30 = floor(&config.at_frame_rate(30.0)).unwrap();
    let at_60 = floor(&config.at_frame_rate(60.0)).unwrap();
    assert!(
        (at_30 - DEFAULT_ARM_ACCEL_DEG_S2 / 900.0).abs() < 1e-12,
        "{at_30}"
    );
    assert!((at_60 - at_30 / 4.0).abs() < 1e-12, "{at_60} vs {at_30}");
    let cleared = PoseFilterConfig {
        arm_accel_deg_s2: None,
        ..PoseFilterConfig::default()
    };
    assert_eq!(floor(&cleared.at_frame_rate(60.0)), floor(&cleared));
    let mut fixed = PoseFilterConfig::default();
    fixed.filter.sigma_v = SigmaV::Fixed(2.0);
    assert_eq!(fixed.at_frame_rate(60.0).filter.sigma_v, SigmaV::Fixed(2.0));
    // A frame rate that is not one leaves the configured floor.
    assert_eq!(floor(&config.at_frame_rate(0.0)), floor(&config));
}
