//! Test 6: bad input gives typed errors whose messages say what to do.

use nalgebra::{DMatrix, DVector};

use super::*;

fn fitted(fit: FitConfig) -> ArKalmanConfig {
    ArKalmanConfig {
        coefficients: Coefficients::Fitted(fit),
        ..ArKalmanConfig::default()
    }
}

fn err(config: ArKalmanConfig) -> FilterError {
    match ArKalman::new(config) {
        Ok(_) => panic!("the config was accepted"),
        Err(e) => e,
    }
}

#[test]
fn order_zero_is_rejected() {
    let fixed_order = fitted(FitConfig {
        order: Order::Fixed(0),
        ..FitConfig::default()
    });
    assert_eq!(err(fixed_order), FilterError::ZeroOrder);
    let aic = fitted(FitConfig {
        order: Order::Aic { max: 0 },
        ..FitConfig::default()
    });
    assert_eq!(err(aic), FilterError::ZeroOrder);
    let e = err(ArKalmanConfig::fixed(vec![], 1.0, 1.0));
    assert_eq!(e, FilterError::ZeroOrder);
    assert!(e.to_string().contains("at least one lag"));
    assert_eq!(
        err(ArKalmanConfig::fixed(vec![0.1; MAX_ORDER + 1], 1.0, 1.0)),
        FilterError::OrderTooLarge {
            order: MAX_ORDER + 1,
            max: MAX_ORDER
        }
    );
}

#[test]
fn bad_sigmas_are_rejected() {
    for bad in [f64::NAN, f64::INFINITY, -1.0, 0.0] {
        let e = err(ArKalmanConfig::fixed(vec![0.9], 1.0, bad));
        assert!(
            matches!(
                e,
                FilterError::BadSigma {
                    name: "sigma_w_deg",
                    ..
                }
            ),
            "{bad}: {e}"
        );
        let e = err(ArKalmanConfig::fixed(vec![0.9], bad, 1.0));
        assert!(matches!(
            e,
            FilterError::BadSigma {
                name: "sigma_v",
                ..
            }
        ));
        let e = err(ArKalmanConfig {
            sigma_v: SigmaV::FromResiduals {
                warmup_deg: 1.0,
                min_deg: bad,
            },
            ..ArKalmanConfig::default()
        });
        assert!(matches!(e, FilterError::BadSigma { .. }));
    }
    let e = err(ArKalmanConfig::fixed(vec![0.9], -1.0, 1.0));
    assert!(e.to_string().contains("> 0"), "{e}");
    let mut kf = ArKalman::new(ArKalmanConfig::default()).unwrap();
    assert!(kf.set_sigma_v(f64::NAN).is_err());
}

#[test]
fn warmup_shorter_than_the_order_is_rejected() {
    let e = err(fitted(FitConfig {
        order: Order::Fixed(4),
        warmup_frames: 3,
        ..FitConfig::default()
    }));
    assert_eq!(
        e,
        FilterError::WarmupTooShort {
            warmup: 3,
            order: 4,
            need: 9
        }
    );
    assert!(e.to_string().contains("raise warmup_frames"));
    // Just long enough: 2h + 1.
    assert!(
        ArKalman::new(fitted(FitConfig {
            order: Order::Aic { max: 4 },
            warmup_frames: 9,
            ..FitConfig::default()
        }))
        .is_ok()
    );
    let e = err(fitted(FitConfig {
        window_frames: 10,
        ..FitConfig::default()
    }));
    assert!(matches!(e, FilterError::WindowTooShort { .. }));
    let e = err(fitted(FitConfig {
        refit_every: 0,
        ..FitConfig::default()
    }));
    assert_eq!(e, FilterError::ZeroRefitInterval);
    for bad in [0.0, 1.5, f64::NAN] {
        let e = err(fitted(FitConfig {
            max_root_modulus: bad,
            ..FitConfig::default()
        }));
        assert!(matches!(e, FilterError::BadRootLimit { .. }));
    }
    let e = err(fitted(FitConfig {
        max_shrink_modulus: 0.9,
        ..FitConfig::default()
    }));
    assert!(matches!(e, FilterError::BadShrinkLimit { .. }));
    for bad in [0.0, -0.1, f64::NAN] {
        let e = err(fitted(FitConfig {
            prior_std: Some(bad),
            ..FitConfig::default()
        }));
        assert!(matches!(
            e,
            FilterError::BadSigma {
                name: "prior_std",
                ..
            }
        ));
    }
}

#[test]
fn wrong_coefficients_are_rejected() {
    let mut kf = ArKalman::new(ArKalmanConfig::fixed(vec![1.5, -0.6], 0.5, 1.0)).unwrap();
    let e = kf.set_coefficients(&[0.5, 0.2, 0.1]).unwrap_err();
    assert_eq!(e, FilterError::CoefficientCount { got: 3, max: 2 });
    assert!(e.to_string().contains("give 1 to 2 coefficients"));
    assert_eq!(
        kf.set_coefficients(&[]).unwrap_err(),
        FilterError::ZeroOrder
    );
    assert!(matches!(
        kf.set_coefficients(&[f64::NAN]),
        Err(FilterError::NonFiniteCoefficient { index: 1, .. })
    ));
    assert!(matches!(
        err(ArKalmanConfig::fixed(vec![0.5, f64::INFINITY], 0.5, 1.0)),
        FilterError::NonFiniteCoefficient { index: 2, .. }
    ));
    // A shorter vector is an AR(1) in the 2-lag state: allowed.
    kf.set_coefficients(&[0.9]).unwrap();
    assert_eq!(kf.order(), 1);
    assert_eq!(kf.state_dim(), 2);
    // Fixed coefficients need a given sigma_v.
    let config = ArKalmanConfig {
        coefficients: Coefficients::Fixed(vec![0.9]),
        ..ArKalmanConfig::default()
    };
    assert_eq!(err(config), FilterError::SigmaVNeedsFit);
}

#[test]
fn bad_state_and_measurements_are_rejected() {
    let mut kf = ArKalman::new(ArKalmanConfig::fixed(vec![1.5, -0.6], 0.5, 1.0)).unwrap();
    let e = kf
        .set_state(DVector::zeros(3), DMatrix::identity(3, 3))
        .unwrap_err();
    assert_eq!(
        e,
        FilterError::StateDimension {
            got: 3,
            expected: 2
        }
    );
    let asym = DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.0, 1.0]);
    assert!(matches!(
        kf.set_state(DVector::zeros(2), asym),
        Err(FilterError::BadCovariance { .. })
    ));
    let e = kf.update(f64::NAN).unwrap_err();
    assert!(e.to_string().contains("skip()"), "{e}");
    assert!(matches!(
        estimate_sigma_w(&[1.0], &[1.0, 2.0]),
        Err(FilterError::LengthMismatch {
            measured: 1,
            truth: 2
        })
    ));
    assert_eq!(
        estimate_sigma_w(&[f64::NAN], &[1.0]),
        Err(FilterError::NoValidPairs)
    );
    assert!(matches!(
        fit_ar(&[1.0, 2.0, 3.0], 2),
        Err(FilterError::TooFewSamples { need: 5, .. })
    ));
    assert_eq!(
        fit_ar(&[0.0; 20], 2),
        Err(FilterError::SingularFit { order: 2 })
    );
    let model = ArModel {
        coefficients: vec![0.9],
        sigma_v_deg: 1.0,
        sigma_w_deg: 1.0,
    };
    let prior = StatePrior::diffuse(1, 10.0, 1.0);
    assert!(matches!(
        smooth(&model, &prior, &[Some(1.0), Some(f64::NAN)]),
        Err(FilterError::NonFiniteMeasurementAt { frame: 1, .. })
    ));
}

#[test]
fn pose_filter_errors_name_the_parameter() {
    let mut sigma_w = [2.0; crate::engine::pose::PARAM_COUNT];
    sigma_w[3] = -1.0;
    let config = PoseFilterConfig {
        sigma_w_deg: Some(sigma_w),
        ..PoseFilterConfig::default()
    };
    let Err(e) = PoseFilter::new(&config) else {
        panic!("accepted a negative sigma_w");
    };
    assert!(e.to_string().starts_with("left_elbow_flexion: "), "{e}");
}
