use super::*;
use approx::assert_relative_eq;
use glam::DVec3;

#[test]
fn rodrigues_round_trips_at_small_medium_and_half_turn_angles() {
    for v in [
        Vector3::new(1e-9, -2e-9, 3e-9),
        Vector3::new(0.3, -0.2, 0.1),
        Vector3::new(0.0, std::f64::consts::PI - 1e-7, 0.0),
        Vector3::new(2.0, 1.0, -1.5),
    ] {
        let r = rotation_from_rodrigues(&v);
        check_rotation(&r).unwrap();
        let back = rodrigues_from_rotation(&r);
        assert_relative_eq!(rotation_from_rodrigues(&back), r, epsilon = 1e-14);
    }
    // A quarter turn about z maps x to y.
    let r = rotation_from_rodrigues(&Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
    assert_relative_eq!(r * Vector3::x(), Vector3::y(), epsilon = 1e-15);
}

#[test]
fn bad_k_and_bad_rotations_are_refused_with_a_reason() {
    let k = [800.0, 0.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 1.0];
    assert_eq!(check_k(&k).unwrap()[(0, 2)], 320.0);
    let scaled = k.map(|v| v * 2.0);
    assert_eq!(check_k(&scaled).unwrap(), check_k(&k).unwrap());
    let transposed = [800.0, 0.0, 0.0, 0.0, 800.0, 0.0, 320.0, 240.0, 1.0];
    assert!(check_k(&transposed).unwrap_err().contains("transposed"));
    let negative = [-800.0, 0.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 1.0];
    assert!(check_k(&negative).unwrap_err().contains("positive"));
    let mut nan = k;
    nan[4] = f64::NAN;
    assert!(check_k(&nan).is_err());
    let flat = [800.0, 0.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 0.0];
    assert!(check_k(&flat).unwrap_err().contains("0 0 1"));

    assert!(check_rotation(&(Matrix3::identity() * 1.01)).is_err());
    let reflection = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
    assert!(
        check_rotation(&reflection)
            .unwrap_err()
            .contains("reflection")
    );
    let rounded = rotation_from_rodrigues(&Vector3::new(0.3, -0.2, 0.1)).map(|v| {
        (v * 1e6).round() / 1e6 // six decimals, as many files write
    });
    check_rotation(&rounded).unwrap();
}

#[test]
fn opencv_distortion_lengths_and_terms() {
    let d = OpenCvDistortion::from_coefficients(&[-0.2, 0.05, 0.0, 0.001]).unwrap();
    assert_eq!(d.radial(), RadialDistortion { k1: -0.2, k2: 0.05 });
    assert_eq!(d.unmodelled(), ["p2"]);
    assert!(OpenCvDistortion::from_coefficients(&[0.1, 0.2, 0.3]).is_err());
    let mut tilted = [0.0; 14];
    tilted[13] = 0.01;
    assert!(
        OpenCvDistortion::from_coefficients(&tilted)
            .unwrap_err()
            .contains("tilted")
    );
    // With only k1, k2 the model is voxarm's.
    let radial = RadialDistortion { k1: -0.2, k2: 0.05 };
    let n = DVec2::new(0.3, -0.2);
    let full = OpenCvDistortion::from_radial(radial).apply(n);
    assert_relative_eq!(full, radial.apply(n), epsilon = 1e-15);
}

#[test]
fn conversion_shifts_the_principal_point_by_half_a_pixel_and_rescales_the_world() {
    let cam = Camera::look_at(
        "c",
        [640, 480],
        800.0,
        DVec3::new(300.0, 0.0, 20.0),
        DVec3::ZERO,
        DVec3::Z,
    )
    .unwrap();
    let f = ForeignCamera::from_camera(&cam, WorldUnit::Millimetre, PixelOrigin::FirstPixelCentre);
    assert_relative_eq!(f.k[(0, 2)], 319.5, epsilon = 1e-9);
    assert_relative_eq!(
        f.camera_from_world_translation.norm(),
        10.0 * (300.0f64.powi(2) + 20.0f64.powi(2)).sqrt(),
        epsilon = 1e-9
    );
    let back = Camera::new(
        "c",
        [640, 480],
        f.image_from_world_cm(WorldUnit::Millimetre, PixelOrigin::FirstPixelCentre),
    )
    .unwrap();
    assert_relative_eq!(
        back.image_from_world(),
        cam.image_from_world(),
        epsilon = 1e-9
    );
}

#[test]
fn shift_of_a_tangential_term_grows_towards_the_corners() {
    let k = Matrix3::new(800.0, 0.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 1.0);
    let mut d = OpenCvDistortion::default();
    d.coeffs[3] = 1e-3; // p2
    let shift = max_shift_px(&k, [640, 480], |n| pixel(&k, d.apply(n)), |n| pixel(&k, n));
    // At the corner (0.4, 0.3): p2 (r^2 + 2 x^2) = 1e-3 * 0.57, times 800 px.
    assert_relative_eq!(
        shift,
        800.0 * 1e-3 * ((0.57f64).powi(2) + 0.24f64.powi(2)).sqrt(),
        epsilon = 1e-9
    );
}
