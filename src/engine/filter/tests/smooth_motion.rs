//! Test 5: a smooth noisy motion with a gap of missing measurements, filtered online and
//! smoothed offline.
//!
//! Motion: 60 sin(2 pi 0.5 t) deg at 30 fps plus 2 deg white noise; frames 150..160 have no
//! measurement (the gap starts at a zero crossing, where the motion is fastest). The bounds
//! come from the model, not from a run:
//! - raw error: the noise, RMS 2 deg;
//! - hold-last-value through the gap: the truth moves 60 sin(pi (k+1)/30) deg by gap frame k,
//!   RMS over k = 0..9 about 35 deg (computed below from the truth);
//! - the reference: the same Kalman recursion with the true model, `a = (2 cos w, -1)`
//!   (exact for a sinusoid), the same sigma_v and sigma_w. Its own variances are the
//!   expected squared errors of the best filter for this model: the Riccati fixed point
//!   gives a posterior std of 0.71 sigma_w here, and its predicted std over the gap.

use super::*;

const FPS: f64 = 30.0;
const AMPLITUDE_DEG: f64 = 60.0;
const NOISE_DEG: f64 = 2.0;
const FRAMES: usize = 300;
const GAP: std::ops::Range<usize> = 150..160;
/// Frames left out of the error sums: the warm-up, while the filter still learns.
const WARM: usize = 30;
/// A smooth arm motion's innovation at 30 fps: a constant-velocity model misses this
/// sinusoid by at most A w^2 = 60 (pi/30)^2 = 0.66 deg per frame.
const SIGMA_V_DEG: f64 = 0.5;

fn omega() -> f64 {
    2.0 * std::f64::consts::PI * 0.5 / FPS
}

/// sigma_w known (the true noise, "measured beforehand"), AR coefficients fitted after a
/// 1 s warm-up.
fn fitted_config(order: Order, sigma_v: SigmaV) -> ArKalmanConfig {
    ArKalmanConfig {
        coefficients: Coefficients::Fitted(FitConfig {
            order,
            warmup_frames: WARM,
            ..FitConfig::default()
        }),
        sigma_v,
        sigma_w_deg: NOISE_DEG,
        ..ArKalmanConfig::default()
    }
}

struct Run {
    /// The one-step predictions and their variances (P00 of the prior).
    predicted: Vec<f64>,
    predicted_var: Vec<f64>,
    /// The filtered values (the prediction where there was no measurement).
    estimate: Vec<f64>,
    filter: ArKalman,
}

fn run(config: ArKalmanConfig, measured: &[Option<f64>]) -> Run {
    let mut filter = ArKalman::new(config).unwrap();
    let mut out = Run {
        predicted: Vec::new(),
        predicted_var: Vec::new(),
        estimate: Vec::new(),
        filter: filter.clone(),
    };
    for m in measured {
        out.predicted.push(filter.predict());
        out.predicted_var.push(filter.variance());
        match m {
            Some(m) => filter.update(*m).unwrap(),
            None => filter.skip(),
        }
        out.estimate.push(filter.estimate());
    }
    out.filter = filter;
    out
}

struct Scene {
    truth: Vec<f64>,
    measured: Vec<Option<f64>>,
}

fn scene(seed: u64) -> Scene {
    let truth: Vec<f64> = (0..FRAMES)
        .map(|t| AMPLITUDE_DEG * (omega() * t as f64).sin())
        .collect();
    let noise = white_noise(NOISE_DEG, FRAMES, seed);
    let measured = (0..FRAMES)
        .map(|t| (!GAP.contains(&t)).then(|| truth[t] + noise[t]))
        .collect();
    Scene { truth, measured }
}

fn ideal(scene: &Scene) -> Run {
    let a = vec![2.0 * omega().cos(), -1.0];
    run(
        ArKalmanConfig::fixed(a, SIGMA_V_DEG, NOISE_DEG),
        &scene.measured,
    )
}

fn measured_frames() -> impl Iterator<Item = usize> {
    (WARM..FRAMES).filter(|t| !GAP.contains(t))
}

fn mean_std(var: &[f64], frames: std::ops::Range<usize>) -> f64 {
    (frames.clone().map(|t| var[t]).sum::<f64>() / frames.len() as f64).sqrt()
}

/// RMS errors of one run: (raw, filtered) over the measured frames after the warm-up,
/// (hold-last-value, prediction) over the gap.
struct Errors {
    raw: f64,
    filtered: f64,
    hold: f64,
    gap: f64,
}

fn errors(scene: &Scene, fitted: &Run) -> Errors {
    let truth = &scene.truth;
    let last = scene.measured[GAP.start - 1].unwrap();
    let e = Errors {
        raw: rms(measured_frames().map(|t| scene.measured[t].unwrap() - truth[t])),
        filtered: rms(measured_frames().map(|t| fitted.estimate[t] - truth[t])),
        hold: rms(GAP.map(|t| last - truth[t])),
        gap: rms(GAP.map(|t| fitted.predicted[t] - truth[t])),
    };
    let expected_hold =
        rms((0..GAP.len())
            .map(|k| AMPLITUDE_DEG * (std::f64::consts::PI * (k + 1) as f64 / FPS).sin()));
    // Only the last measurement's noise separates the two.
    assert!((e.hold - expected_hold).abs() < 3.0 * NOISE_DEG);
    // Through the gap the filter knows it is guessing: the variance grows every frame.
    assert!(fitted.predicted_var[GAP].windows(2).all(|w| w[1] > w[0]));
    e
}

/// The paper's setting: the order (2, a smooth motion), sigma_v and sigma_w given, the AR
/// coefficients fitted on the track. The ideal filter's posterior std is 0.71 sigma_w
/// (Riccati fixed point for this model); 0.85 allows for the fitted coefficients. Through
/// the gap the prediction stays within 2 of the ideal filter's predicted std, and under a
/// third of holding the last value (in a sweep of 40 seeds the worst was a fifth).
#[test]
fn filtering_a_smooth_motion_beats_the_raw_measurements_and_holding() {
    for seed in 0..6 {
        let scene = scene(seed);
        let config = fitted_config(Order::Fixed(2), SigmaV::Fixed(SIGMA_V_DEG));
        let fitted = run(config, &scene.measured);
        assert!(!fitted.filter.is_warming_up());
        let e = errors(&scene, &fitted);
        assert!(
            e.filtered < 0.85 * e.raw,
            "seed {seed}: filtered RMS {:.3} vs raw {:.3}",
            e.filtered,
            e.raw
        );
        let ideal_std = mean_std(&ideal(&scene).predicted_var, GAP);
        assert!(
            e.gap < 2.0 * ideal_std && e.gap < e.hold / 3.0,
            "seed {seed}: gap RMS {:.3}, ideal std {ideal_std:.3}, hold {:.3}",
            e.gap,
            e.hold
        );
    }
}

/// Everything estimated: the order by AIC over 1..=4 and sigma_v from the residuals. At this
/// motion-to-noise ratio sigma_v is poorly determined: the estimate's standard error is about
/// sqrt(2 / N) sigma_w^2 (1 + sum a_i^2) = 2 deg^2 for N = 270 rows (a measured residual
/// carries 6 sigma_w^2 of noise), so sigma_v comes out anywhere in 0.2-2 deg and the filter
/// smooths less: the Riccati fixed point gives 0.88 sigma_w at sigma_v = sigma_w, hence 0.9.
/// Through the gap the filter's own predicted std (from its estimated sigma_v) must cover
/// the error within 2, and the prediction must beat holding by half (a sweep of 40 seeds:
/// error/std at most 0.95, hold/error at least 2.5).
#[test]
fn filtering_with_everything_estimated_still_beats_raw_and_holding() {
    for seed in 0..6 {
        let scene = scene(seed);
        let sigma_v = SigmaV::FromResiduals {
            warmup_deg: 1.0,
            min_deg: 0.2,
        };
        let fitted = run(
            fitted_config(Order::Aic { max: 4 }, sigma_v),
            &scene.measured,
        );
        let e = errors(&scene, &fitted);
        assert!(
            e.filtered < 0.9 * e.raw,
            "seed {seed}: filtered RMS {:.3} vs raw {:.3}",
            e.filtered,
            e.raw
        );
        let own_std = mean_std(&fitted.predicted_var, GAP);
        assert!(
            e.gap < 2.0 * own_std && e.gap < e.hold / 2.0,
            "seed {seed}: gap RMS {:.3}, own std {own_std:.3}, hold {:.3}",
            e.gap,
            e.hold
        );
    }
}

/// The smoother also uses the frames after the gap, so it interpolates the gap instead of
/// extrapolating: its error there stays within 3 of its own std, far below the filter's
/// predicted std, and over the whole run it beats the filter (it sees both sides of every
/// frame).
#[test]
fn the_smoother_beats_the_filter() {
    for seed in 0..6 {
        let scene = scene(seed);
        let config = fitted_config(Order::Fixed(2), SigmaV::Fixed(SIGMA_V_DEG));
        let fitted = run(config, &scene.measured);
        let out = fitted.filter.smooth(&scene.measured).unwrap();
        let truth = &scene.truth;
        let gap = rms(GAP.map(|t| out.smoothed[t] - truth[t]));
        let smoothed_std = mean_std(&out.variances, GAP);
        let predicted_std = mean_std(&fitted.predicted_var, GAP);
        assert!(
            gap < 3.0 * smoothed_std && smoothed_std < predicted_std / 2.0,
            "seed {seed}: smoothed gap RMS {gap:.3}, std {smoothed_std:.3}, filter std {predicted_std:.3}"
        );
        let filtered = rms((WARM..FRAMES).map(|t| out.filtered[t] - truth[t]));
        let smoothed = rms((WARM..FRAMES).map(|t| out.smoothed[t] - truth[t]));
        assert!(
            smoothed < filtered,
            "seed {seed}: smoothed {smoothed:.3} vs filtered {filtered:.3}"
        );
        // The last frame has no future: smoothed = filtered there.
        assert!((out.smoothed[FRAMES - 1] - out.filtered[FRAMES - 1]).abs() < 1e-12);
    }
}
