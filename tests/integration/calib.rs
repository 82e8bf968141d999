//! Calibration on synthetic cameras with exact truth.

use glam::{DVec2, DVec3};
use nalgebra::Matrix3x4;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use voxarm::engine::calib::{self, CalibConfig, CalibError, Correspondence, Method};
use voxarm::engine::camera::{Camera, RadialDistortion};
use voxarm::engine::studio::rig;
use voxarm::engine::target::Target;

/// The paper's four cameras at 640x480.
fn paper_cameras() -> Vec<Camera> {
    rig::cameras(4, 640, 480, RadialDistortion::default()).unwrap()
}

fn clicks(camera: &Camera, target: &Target, noise_px: f64, seed: u64) -> Vec<Correspondence> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, noise_px.max(1e-300)).unwrap();
    target
        .points
        .iter()
        .map(|p| {
            let px = camera.project(p.in_world_cm).unwrap();
            let noise = if noise_px > 0.0 {
                DVec2::new(normal.sample(&mut rng), normal.sample(&mut rng))
            } else {
                DVec2::ZERO
            };
            Correspondence {
                point: p.name.clone(),
                pixel_px: (px + noise).to_array(),
                clicked_px: None,
            }
        })
        .collect()
}

fn config(method: Method) -> CalibConfig {
    CalibConfig {
        method,
        ..CalibConfig::default()
    }
}

fn relative_matrix_error(a: &Matrix3x4<f64>, b: &Matrix3x4<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

#[test]
fn noise_free_clicks_recover_every_camera_with_every_solver() {
    let target = Target::cube50();
    for truth in paper_cameras() {
        let c = clicks(&truth, &target, 0.0, 0);
        for method in Method::ALL {
            let r = calib::calibrate(
                &truth.name,
                truth.image_size_px,
                &target,
                &c,
                &config(method),
            )
            .unwrap();
            let rel = relative_matrix_error(r.camera.image_from_world(), truth.image_from_world());
            let centre_err = (r.camera.center_in_world() - truth.center_in_world()).length();
            assert!(
                rel < 1e-6,
                "{} {}: relative matrix error {rel:e}",
                truth.name,
                method.name()
            );
            assert!(
                centre_err < 1e-6,
                "{} {}: centre error {centre_err:e} cm",
                truth.name,
                method.name()
            );
            assert!(
                r.rms_px < 1e-6,
                "{} {}: rms {}",
                truth.name,
                method.name(),
                r.rms_px
            );
        }
    }
}

#[test]
fn half_pixel_click_noise_stays_at_the_noise_floor_and_centres_match_their_predicted_error() {
    let target = Target::cube50();
    let sigma = 0.5;
    // 2D residuals of a least-squares fit with 11 of 2n degrees of freedom absorbed:
    // E[rms^2] = 2 sigma^2 (1 - 11 / 2n); rms^2 is chi-square with 2n - 11 degrees of
    // freedom, so rms has a relative spread of 1 / sqrt(2 dof): allow 4 of those.
    let n = target.points.len() as f64;
    let dof = 2.0 * n - 11.0;
    let floor = (2.0 * sigma * sigma * dof / (2.0 * n)).sqrt();
    let spread = 4.0 / (2.0 * dof).sqrt();
    for method in Method::ALL {
        let mut normalised_sq = Vec::new();
        let mut errors = Vec::new();
        for (i, truth) in paper_cameras().into_iter().enumerate() {
            for seed in 0..5 {
                let c = clicks(&truth, &target, sigma, 100 * i as u64 + seed);
                let r = calib::calibrate(
                    &truth.name,
                    truth.image_size_px,
                    &target,
                    &c,
                    &config(method),
                )
                .unwrap();
                let err = (r.camera.center_in_world() - truth.center_in_world()).length();
                let predicted = r.center_sigma_cm.unwrap();
                let name = format!("{} {} seed {seed}", truth.name, method.name());
                errors.push(err);
                if method == Method::Paper {
                    // Eq. 5 minimises an algebraic error, not pixels: measured, not held to
                    // the pixel-error floor.
                    continue;
                }
                assert!(
                    r.rms_px < (1.0 + spread) * floor,
                    "{name}: rms {} over floor {floor}",
                    r.rms_px
                );
                assert!(
                    r.rms_px > (1.0 - spread) * floor,
                    "{name}: rms {} suspiciously low",
                    r.rms_px
                );
                // |e|^2 / trace(cov) has mean 1; 4 sigma is far out in its tail.
                assert!(
                    err < 4.0 * predicted,
                    "{name}: centre error {err} cm, predicted {predicted}"
                );
                normalised_sq.push((err / predicted).powi(2));
            }
        }
        if method != Method::Paper {
            let mean_sq = normalised_sq.iter().sum::<f64>() / normalised_sq.len() as f64;
            // 20 draws of a quantity with mean 1: the prediction is calibrated, not just loose.
            assert!(
                (0.3..3.0).contains(&mean_sq),
                "{}: mean normalised squared error {mean_sq}",
                method.name()
            );
        }
        errors.sort_by(f64::total_cmp);
        println!(
            "centre error at {sigma} px click noise, {}: median {:.2} cm, max {:.2} cm (20 solves)",
            method.name(),
            errors[errors.len() / 2],
            errors[errors.len() - 1]
        );
    }
}

#[test]
fn refined_solver_recovers_radial_distortion() {
    let target = Target::cube50();
    let distortion = RadialDistortion {
        k1: -0.15,
        k2: 0.02,
    };
    for truth in rig::cameras(4, 640, 480, distortion).unwrap() {
        let c = clicks(&truth, &target, 0.0, 0);
        let cfg = CalibConfig {
            method: Method::Refined,
            distortion: true,
            ..CalibConfig::default()
        };
        let r = calib::calibrate(&truth.name, truth.image_size_px, &target, &c, &cfg).unwrap();
        assert!(r.rms_px < 1e-4, "{}: rms {}", truth.name, r.rms_px);
        assert!(
            (r.camera.distortion().k1 - distortion.k1).abs() < 1e-3,
            "{}: {:?}",
            truth.name,
            r.camera.distortion()
        );
        let plain = calib::calibrate(
            &truth.name,
            truth.image_size_px,
            &target,
            &c,
            &config(Method::Dlt),
        )
        .unwrap();
        assert!(
            plain.rms_px > 100.0 * r.rms_px,
            "a pinhole cannot fit a distorted lens"
        );
    }
}

#[test]
fn normalisation_tames_the_condition_number() {
    // A 4000x3000 sensor: pixel coordinates in the thousands make the raw system of eq. 5
    // mix entries of 1 and 10^5; its normal equations square that.
    let target = Target::cube50();
    let truth = Camera::look_at(
        "big",
        [4000, 3000],
        5000.0,
        DVec3::new(350.0, 80.0, 40.0),
        DVec3::new(0.0, 0.0, 15.0),
        DVec3::Z,
    )
    .unwrap();
    let c = clicks(&truth, &target, 0.5, 7);
    let paper = calib::calibrate("big", [4000, 3000], &target, &c, &config(Method::Paper)).unwrap();
    let dlt = calib::calibrate("big", [4000, 3000], &target, &c, &config(Method::Dlt)).unwrap();
    println!(
        "condition: paper {:e}, dlt {:e}",
        paper.condition, dlt.condition
    );
    // Entries from 1 to ~|X| * u = 50 * 4000 give cond(A) >= 1e5 and cond(A^T A) >= 1e10;
    // normalised coordinates are O(1), leaving the geometry's own conditioning (tens).
    assert!(
        paper.condition > 1e9,
        "paper condition {:e}",
        paper.condition
    );
    assert!(dlt.condition < 1e3, "dlt condition {:e}", dlt.condition);
    assert!(paper.condition > 1e6 * dlt.condition);
    // The normalised solve is at least as good in pixels.
    assert!(
        dlt.rms_px <= paper.rms_px * 1.0001,
        "dlt {} paper {}",
        dlt.rms_px,
        paper.rms_px
    );
}

#[test]
fn leave_one_out_exposes_a_misclicked_point() {
    let target = Target::cube50();
    let truth = &paper_cameras()[0];
    let mut c = clicks(truth, &target, 0.3, 3);
    c[5].pixel_px[0] += 15.0;
    let r = calib::calibrate(
        &truth.name,
        truth.image_size_px,
        &target,
        &c,
        &config(Method::Dlt),
    )
    .unwrap();
    let worst = r
        .points
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.loo_px.unwrap().total_cmp(&b.1.loo_px.unwrap()))
        .unwrap()
        .0;
    assert_eq!(worst, 5);
    assert!(r.points[5].loo_px.unwrap() > 10.0);
}

#[test]
fn bad_input_gives_typed_errors() {
    let target = Target::cube50();
    let truth = &paper_cameras()[0];
    let all = clicks(truth, &target, 0.0, 0);
    let cfg = config(Method::Dlt);
    let solve = |c: &[Correspondence]| calib::calibrate("front", [640, 480], &target, c, &cfg);

    assert!(matches!(
        solve(&all[..5]),
        Err(CalibError::TooFewPoints {
            got: 5,
            need: 6,
            ..
        })
    ));

    // The 4 corners and 4 edge midpoints of the x = 0 face, plus its... all on one plane.
    let face: Vec<_> = all
        .iter()
        .filter(|c| c.point.as_bytes()[c.point.len() - 3] == b'0')
        .cloned()
        .collect();
    assert!(face.len() >= 6);
    assert!(matches!(solve(&face), Err(CalibError::Coplanar { .. })));

    let mut dup = all.clone();
    dup.push(all[0].clone());
    assert!(matches!(
        solve(&dup),
        Err(CalibError::DuplicatePoint { .. })
    ));

    let mut nan = all.clone();
    nan[2].pixel_px[1] = f64::NAN;
    assert!(matches!(
        solve(&nan),
        Err(CalibError::NonFinitePixel { .. })
    ));
    let mut inf = all.clone();
    inf[2].pixel_px[0] = f64::INFINITY;
    assert!(matches!(
        solve(&inf),
        Err(CalibError::NonFinitePixel { .. })
    ));

    let mut unknown = all.clone();
    unknown[0].point = "corner_999".into();
    assert!(matches!(
        solve(&unknown),
        Err(CalibError::UnknownPoint { .. })
    ));

    // Clicks mirrored left-right: the only matrix that fits puts the points behind it.
    let mirrored: Vec<_> = all
        .iter()
        .map(|c| Correspondence {
            point: c.point.clone(),
            pixel_px: [640.0 - c.pixel_px[0], c.pixel_px[1]],
            clicked_px: None,
        })
        .collect();
    assert!(matches!(
        solve(&mirrored),
        Err(CalibError::PointBehindCamera { .. })
    ));
}
