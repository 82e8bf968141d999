//! Test 3: the AR fit, the AIC order choice and the stability guard.

use approx::assert_relative_eq;

use super::*;

/// An AR(2) motion measured with white noise: plain least squares fits the noisy series
/// and lands on the population limit `(Gamma_y + sigma_w^2 I)^-1 gamma_y` = (1.28, -0.49),
/// 40 standard errors from `a`; the bias-compensated fit removes `sigma_w^2` from the
/// diagonal and recovers `a`. Its spread is the plain fit's inflated by the noise (the
/// measured residual variance is 1 + 0.25 (1 + 1.5^2 + 0.7^2) = 1.9 instead of 1, and the
/// regressors' own noise adds about as much), so 10 plain SEs are about 5 of its own.
#[test]
fn bias_compensation_recovers_a_noisy_ar2() {
    let a: [f64; 2] = [1.5, -0.7];
    let (sigma_v, sigma_w) = (1.0_f64, 0.5_f64);
    let n = 20_000;
    // Population autocovariances of the AR(2) (Yule-Walker equations solved by hand):
    // g0 = sigma^2 (1 - a2) / ((1 + a2) ((1 - a2)^2 - a1^2)), g1 = a1 g0 / (1 - a2),
    // g2 = a1 g1 + a2 g0.
    let g0 =
        sigma_v * sigma_v * (1.0 - a[1]) / ((1.0 + a[1]) * ((1.0 - a[1]).powi(2) - a[0] * a[0]));
    let g1 = a[0] * g0 / (1.0 - a[1]);
    let g2 = a[0] * g1 + a[1] * g0;
    let d = g0 + sigma_w * sigma_w;
    let det = d * d - g1 * g1;
    let ls_limit = [(d * g1 - g1 * g2) / det, (d * g2 - g1 * g1) / det];
    let se = ((1.0 - a[1] * a[1]) / n as f64).sqrt();
    for seed in 0..3 {
        let motion = ar_series(&a, sigma_v, n, 10 + seed);
        let noise = white_noise(sigma_w, n, 20 + seed);
        let measured: Vec<f64> = motion.iter().zip(&noise).map(|(y, w)| y + w).collect();
        let plain = fit_ar(&measured, 2).unwrap();
        let compensated = fit_ar_with_noise(&measured, 2, sigma_w).unwrap();
        println!(
            "seed {seed}: plain {:?} (limit {ls_limit:?}) compensated {:?} sv2 {}",
            plain.coefficients, compensated.coefficients, compensated.residual_variance
        );
        for i in 0..2 {
            assert!((plain.coefficients[i] - ls_limit[i]).abs() < 10.0 * se);
            assert!((compensated.coefficients[i] - a[i]).abs() < 10.0 * se);
        }
    }
}

/// Asymptotic standard error of the least-squares AR(2) coefficients: the covariance of
/// (a1, a2) is `sigma^2 Gamma^-1 / N`, whose diagonal for AR(2) is `(1 - a2^2) / N`.
#[test]
fn ar2_fit_recovers_the_coefficients() {
    let a = [1.5, -0.7];
    let n = 20_000;
    let se = ((1.0 - a[1] * a[1]) / n as f64).sqrt();
    for seed in 0..3 {
        let series = ar_series(&a, 1.0, n, seed);
        let fit = fit_ar(&series, 2).unwrap();
        for (i, (got, want)) in fit.coefficients.iter().zip(a).enumerate() {
            assert!(
                (got - want).abs() < 4.0 * se,
                "seed {seed}: a{} = {got} vs {want} (4 SE = {})",
                i + 1,
                4.0 * se
            );
        }
        // Var of a sample variance of Gaussian residuals: 2 sigma^4 / N.
        let var_se = (2.0 / n as f64).sqrt();
        assert!((fit.residual_variance - 1.0).abs() < 4.0 * var_se);
        assert_eq!(fit.rows, n - 2);
    }
}

/// AIC overfits with an asymptotic probability of about 0.27 for four spare orders
/// (Shibata 1976: 0.29 with infinitely many) and, with coefficients this far from 0,
/// essentially never underfits at N = 1000. So about 14.6 of 20 seeds pick the true order,
/// with a binomial sd of 2: 11 is about 2 sd below.
#[test]
fn aic_picks_the_true_order_for_most_seeds() {
    const SEEDS: u64 = 20;
    const MIN_HITS: usize = 11;
    for (a, true_order) in [(vec![1.5, -0.7], 2), (vec![0.8], 1)] {
        let mut hits = 0;
        for seed in 0..SEEDS {
            let series = ar_series(&a, 1.0, 1000, 100 + seed);
            let fit = select_order_aic(&series, true_order + 4).unwrap();
            assert!(
                fit.order() >= true_order,
                "AR({true_order}) seed {seed}: underfit to {}",
                fit.order()
            );
            if fit.order() == true_order {
                hits += 1;
            }
        }
        assert!(
            hits >= MIN_HITS,
            "AR({true_order}): AIC picked it for {hits} of {SEEDS} seeds"
        );
    }
}

/// A noise-free sinusoid is exactly AR(2) with `a = (2 cos w, -1)`:
/// `sin(w(t+1)) + sin(w(t-1)) = 2 cos w sin(wt)`. Higher orders fit it exactly too; the
/// round-off floor on RSS makes AIC keep the smallest exact order.
#[test]
fn a_pure_sinusoid_fits_ar2_exactly() {
    let w = 0.2_f64;
    let series: Vec<f64> = (0..200).map(|t| 30.0 * (w * f64::from(t)).sin()).collect();
    let fit = select_order_aic(&series, 4).unwrap();
    assert_eq!(fit.order(), 2);
    assert_relative_eq!(fit.coefficients[0], 2.0 * w.cos(), epsilon = 1e-6);
    assert_relative_eq!(fit.coefficients[1], -1.0, epsilon = 1e-6);
}

#[test]
fn max_root_modulus_of_known_polynomials() {
    // AR(1): the root is a1.
    assert_relative_eq!(max_root_modulus(&[-0.7]).unwrap(), 0.7, epsilon = 1e-15);
    // Complex pair r e^{+-i theta}: z^2 - 2 r cos(theta) z + r^2, so a = (2 r cos, -r^2).
    let (r, theta) = (0.9_f64, 0.4_f64);
    let a = [2.0 * r * theta.cos(), -r * r];
    assert_relative_eq!(max_root_modulus(&a).unwrap(), r, epsilon = 1e-12);
    // (z - 0.5)(z + 0.4)(z - 0.9) = z^3 - z^2 - 0.11 z + 0.18, so a = (1, 0.11, -0.18).
    assert_relative_eq!(
        max_root_modulus(&[1.0, 0.11, -0.18]).unwrap(),
        0.9,
        epsilon = 1e-12
    );
    assert_eq!(max_root_modulus(&[]), None);
    assert_eq!(max_root_modulus(&[f64::NAN, 0.1]), None);
}

/// Roots 1.2 e^{+-0.5 i}: shrinking onto the unit circle scales them by 1/1.2, so
/// `a = (2.4 cos 0.5, -1.44)` becomes `(2 cos 0.5, -1)`.
#[test]
fn shrink_moves_the_roots_onto_the_limit() {
    let a = [2.4 * 0.5_f64.cos(), -1.44];
    let shrunk = shrink_roots(&a, 1.0).unwrap();
    assert_relative_eq!(shrunk[0], 2.0 * 0.5_f64.cos(), epsilon = 1e-12);
    assert_relative_eq!(shrunk[1], -1.0, epsilon = 1e-12);
    assert_relative_eq!(max_root_modulus(&shrunk).unwrap(), 1.0, epsilon = 1e-9);
    // Already inside: unchanged.
    assert_eq!(shrink_roots(&[0.5, 0.2], 1.0).unwrap(), vec![0.5, 0.2]);
}

fn explosive_config(unstable: UnstablePolicy) -> ArKalmanConfig {
    ArKalmanConfig {
        coefficients: Coefficients::Fitted(FitConfig {
            order: Order::Fixed(2),
            warmup_frames: 20,
            unstable,
            // The data alone, so the fit's roots are the track's.
            prior_std: None,
            ..FitConfig::default()
        }),
        // The track below is noise-free: a small sigma_w keeps the bias compensation out.
        sigma_w_deg: 1e-3,
        ..ArKalmanConfig::default()
    }
}

/// A growing oscillation `r^t cos(0.3 t)` is exactly AR(2) with roots `r e^{+-0.3 i}`.
fn explosive_track(r: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|t| 5.0 * r.powi(t as i32) * (0.3 * t as f64).cos())
        .collect()
}

fn run_track(config: ArKalmanConfig, track: &[f64]) -> ArKalman {
    let mut kf = ArKalman::new(config).unwrap();
    for &y in track {
        kf.update(y).unwrap();
    }
    kf
}

#[test]
fn a_slightly_explosive_fit_is_shrunk_onto_the_unit_circle() {
    let r = 1.05;
    let mut kf = run_track(
        explosive_config(UnstablePolicy::Shrink),
        &explosive_track(r, 20),
    );
    let Some(FitOutcome::Shrunk { order, modulus }) = kf.last_fit() else {
        panic!("expected a shrunk fit, got {:?}", kf.last_fit());
    };
    assert_eq!(order, 2);
    assert_relative_eq!(modulus, r, epsilon = 1e-6);
    assert!(max_root_modulus(kf.coefficients()).unwrap() <= 1.0 + 1e-9);
    // Shrinking by 1/r gives the undamped oscillation a = (2 cos 0.3, -1).
    assert_relative_eq!(kf.coefficients()[0], 2.0 * 0.3_f64.cos(), epsilon = 1e-6);
    assert_relative_eq!(kf.coefficients()[1], -1.0, epsilon = 1e-6);
    // Predictions through a long gap stay bounded (an undamped oscillation).
    let bound = kf.state().amax() * 10.0;
    for _ in 0..200 {
        kf.skip();
        assert!(kf.estimate().abs() < bound);
    }
}

/// Beyond `max_shrink_modulus` (1.1) a fit is wrong in shape: it is discarded even under
/// `Shrink`, and with `KeepPrevious` any unstable fit is.
#[test]
fn a_strongly_explosive_fit_is_rejected() {
    for (policy, r) in [
        (UnstablePolicy::Shrink, 1.2),
        (UnstablePolicy::KeepPrevious, 1.05),
    ] {
        let kf = run_track(explosive_config(policy), &explosive_track(r, 20));
        let Some(FitOutcome::Rejected { order: 2, modulus }) = kf.last_fit() else {
            panic!(
                "{policy:?}: expected a rejected fit, got {:?}",
                kf.last_fit()
            );
        };
        assert_relative_eq!(modulus, r, epsilon = 1e-6);
        assert!(kf.is_warming_up());
        assert_eq!(
            kf.coefficients(),
            WarmupModel::ConstantVelocity.coefficients()
        );
    }
}

/// The refit's prior (towards the constant-velocity model) must yield to a motion that
/// measures its own curvature. A 2 Hz sinusoid, 60 deg, 2 deg noise: the curvature
/// direction `(1, -1)/sqrt 2` of the lag Gram has `N (A^2/2)(1 - cos w)` = 270 * 156 = 42000
/// against the prior's weight `(sigma_v^2 + 6 sigma_w^2) / 0.05^2` = 9700, so the prior pulls
/// 19% of the way to CV, and the data's SE there, sqrt(24 / 52000) = 0.02, is 3 SE = 26% of
/// the CV-to-truth distance 0.17: the fit closes at least half of it.
#[test]
fn the_prior_yields_to_a_fast_motion() {
    let w = 2.0 * std::f64::consts::PI * 2.0 / 30.0;
    for seed in 0..3 {
        let noise = white_noise(2.0, 300, seed);
        let config = ArKalmanConfig {
            coefficients: Coefficients::Fitted(FitConfig {
                order: Order::Fixed(2),
                ..FitConfig::default()
            }),
            sigma_v: SigmaV::Fixed(0.5),
            sigma_w_deg: 2.0,
            ..ArKalmanConfig::default()
        };
        let track: Vec<f64> = (0..300)
            .map(|t| 60.0 * (w * t as f64).sin() + noise[t])
            .collect();
        let kf = run_track(config, &track);
        let truth = 2.0 * w.cos();
        let a1 = kf.coefficients()[0];
        assert!(
            (a1 - truth).abs() < 0.5 * (2.0 - truth),
            "seed {seed}: a1 = {a1}, truth {truth}, CV 2"
        );
    }
}

/// A parameter that never moves makes the normal equations singular: the warm-up model stays.
#[test]
fn a_constant_track_keeps_the_warmup_model() {
    let mut kf = ArKalman::new(ArKalmanConfig::default()).unwrap();
    for _ in 0..40 {
        kf.update(0.0).unwrap();
    }
    assert_eq!(kf.last_fit(), Some(FitOutcome::Failed));
    assert!(kf.is_warming_up());
    assert!(kf.estimate().abs() < 1e-9);
}

/// The window's running lag sums must equal a fresh pass over the same frames.
#[test]
fn window_sums_match_a_fresh_fit() {
    let series = ar_series(&[1.2, -0.5], 1.0, 1000, 7);
    let mut window = super::super::window::TrackWindow::new(100, 3);
    for &y in &series {
        window.push(y, true);
    }
    let tail = &series[series.len() - 100..];
    let fresh = fit_ar(tail, 3).unwrap();
    let Some(kept) = window.moments().fit(3, 0.0, None) else {
        panic!("window fit failed");
    };
    for (x, y) in kept.coefficients.iter().zip(&fresh.coefficients) {
        assert_relative_eq!(x, y, epsilon = 1e-9);
    }
    assert_eq!(kept.rows, fresh.rows);
}
