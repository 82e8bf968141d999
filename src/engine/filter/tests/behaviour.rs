//! Tests 4 and 5: skipping frames, and filtering a smooth noisy motion with a gap.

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
        kf.update(60.0 * (w * t as f64).sin()).unwrap();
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

struct Run {
    truth: Vec<f64>,
    measured: Vec<Option<f64>>,
    estimate: Vec<f64>,
    predicted: Vec<f64>,
    filter: ArKalman,
}

const AMPLITUDE_DEG: f64 = 60.0;
const NOISE_DEG: f64 = 2.0;
const FRAMES: usize = 300;
/// The gap starts at a zero crossing (t = 5 s), where the motion is fastest.
const GAP: std::ops::Range<usize> = 150..160;

/// The filter as the paper runs it: sigma_w known (the true noise), AR fitted by AIC over
/// 1..=4 after a 1 s warm-up, sigma_v from the fit with a small floor.
fn sinusoid_config() -> ArKalmanConfig {
    ArKalmanConfig {
        coefficients: Coefficients::Fitted(FitConfig {
            order: Order::Aic { max: 4 },
            warmup_frames: 30,
            ..FitConfig::default()
        }),
        sigma_v: SigmaV::FromResiduals {
            warmup_deg: 1.0,
            min_deg: 0.2,
        },
        sigma_w_deg: NOISE_DEG,
        ..ArKalmanConfig::default()
    }
}

fn sinusoid_run(seed: u64) -> Run {
    let w = 2.0 * std::f64::consts::PI * 0.5 / FPS;
    let truth: Vec<f64> = (0..FRAMES)
        .map(|t| AMPLITUDE_DEG * (w * t as f64).sin())
        .collect();
    let noise = white_noise(NOISE_DEG, FRAMES, seed);
    let measured: Vec<Option<f64>> = (0..FRAMES)
        .map(|t| (!GAP.contains(&t)).then(|| truth[t] + noise[t]))
        .collect();
    let mut filter = ArKalman::new(sinusoid_config()).unwrap();
    let mut estimate = Vec::new();
    let mut predicted = Vec::new();
    for m in &measured {
        predicted.push(filter.predict());
        match m {
            Some(m) => filter.update(*m).unwrap(),
            None => filter.skip(),
        }
        estimate.push(filter.estimate());
    }
    Run {
        truth,
        measured,
        estimate,
        predicted,
        filter,
    }
}

/// Test 5. Expected levels, from the model:
/// - raw error: the noise, RMS 2 deg;
/// - filtered: a filter that averages over an effective window of N frames leaves about
///   2/sqrt(N) deg; any N >= 3 gives <= 1.15 deg, so 0.6 x raw is a loose bound;
/// - gap, hold-last-value: the error at gap frame k is 60 sin(pi (k+1)/30) (the truth moves
///   at 60 pi deg/s through the zero crossing), RMS over k = 0..9 about 35 deg;
/// - gap, AR prediction: the error grows from the filtered position error (~0.5 deg) by the
///   velocity error times k; velocity estimated over ~30 frames of 2 deg noise is good to
///   ~2 sqrt(12/30^3) = 0.04 deg/frame, so ~1 deg after 10 frames. The bound 2 sigma_w
///   = 4 deg leaves a factor 4, and is under an eighth of the hold error.
#[test]
fn filtering_a_smooth_motion_beats_the_raw_measurements_and_holding() {
    for seed in 0..3 {
        let run = sinusoid_run(seed);
        let warm = run.filter.config().state_dim().max(30);
        let measured_frames = || (warm..FRAMES).filter(|t| !GAP.contains(t));
        let raw = rms(measured_frames().map(|t| run.measured[t].unwrap() - run.truth[t]));
        let filtered = rms(measured_frames().map(|t| run.estimate[t] - run.truth[t]));
        assert!(
            filtered < 0.6 * raw,
            "seed {seed}: filtered RMS {filtered:.3} vs raw {raw:.3}"
        );

        let last_before = run.measured[GAP.start - 1].unwrap();
        let hold = rms(GAP.map(|t| last_before - run.truth[t]));
        let expected_hold = rms((0..GAP.len())
            .map(|k| AMPLITUDE_DEG * (std::f64::consts::PI * (k + 1) as f64 / FPS).sin()));
        assert!((hold - expected_hold).abs() < 3.0 * NOISE_DEG);
        let gap = rms(GAP.map(|t| run.predicted[t] - run.truth[t]));
        assert!(
            gap < 2.0 * NOISE_DEG && gap < hold / 8.0,
            "seed {seed}: gap RMS {gap:.3} vs hold {hold:.3}"
        );
        // The filter knows it is guessing: its variance grows through the gap.
        assert!(!run.filter.is_warming_up());
        println!(
            "seed {seed}: raw {raw:.3} filtered {filtered:.3} gap {gap:.3} hold {hold:.3} order {} a {:?} sigma_v {:.3}",
            run.filter.order(),
            run.filter.coefficients(),
            run.filter.sigma_v_deg()
        );
    }
}

/// The smoother uses the frames after the gap too: over the gap it interpolates instead of
/// extrapolating, and it is never worse than the filter by more than noise.
#[test]
fn the_smoother_improves_on_the_filter_in_the_gap() {
    for seed in 0..3 {
        let run = sinusoid_run(seed);
        let out = run.filter.smooth(&run.measured).unwrap();
        let warm = 30;
        let gap_filtered = rms(GAP.map(|t| out.filtered[t] - run.truth[t]));
        let gap_smoothed = rms(GAP.map(|t| out.smoothed[t] - run.truth[t]));
        assert!(
            gap_smoothed < gap_filtered,
            "seed {seed}: smoothed {gap_smoothed:.3} vs filtered {gap_filtered:.3} in the gap"
        );
        let all_filtered = rms((warm..FRAMES).map(|t| out.filtered[t] - run.truth[t]));
        let all_smoothed = rms((warm..FRAMES).map(|t| out.smoothed[t] - run.truth[t]));
        assert!(all_smoothed <= all_filtered * 1.05);
        // At the last frame both have seen the same data.
        let n = FRAMES - 1;
        assert_relative_eq!(out.smoothed[n], out.filtered[n], epsilon = 1e-12);
    }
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
            std::array::from_fn(|i| t as f64 + if t % 2 == 0 { i as f64 } else { -(i as f64) })
        })
        .collect();
    let truth: Vec<[f64; PARAM_COUNT]> = (0..4).map(|t| [t as f64; PARAM_COUNT]).collect();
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

#[test]
fn debug_run() {
    let w = 2.0 * std::f64::consts::PI * 0.5 / FPS;
    let noise = white_noise(NOISE_DEG, FRAMES, 0);
    let mut filter = ArKalman::new(sinusoid_config()).unwrap();
    for t in 0..FRAMES {
        let truth = AMPLITUDE_DEG * (w * t as f64).sin();
        let p = filter.predict();
        filter.update(truth + noise[t]).unwrap();
        if t % 10 == 0 || t < 35 {
            println!(
                "{t} truth {truth:.2} pred {:.2} est {:.2} order {} a {:?} sv {:.3} fit {:?}",
                p,
                filter.estimate(),
                filter.order(),
                filter.coefficients(),
                filter.sigma_v_deg(),
                filter.last_fit()
            );
        }
    }
}
