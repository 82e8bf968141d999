use super::*;
use glam::DVec3;

use crate::engine::project::{CameraImages, ProjectCamera};
use crate::engine::studio::rig;

/// A scratch folder removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("voxarm-calib-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn samples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/examples/calib")
}

fn project_camera(name: &str, size: [u32; 2], camera: Option<&Camera>) -> ProjectCamera {
    ProjectCamera {
        name: name.into(),
        image_size_px: size,
        image_from_world: camera.map(|c| matrix_to_rows(c.image_from_world())),
        distortion: camera.map(Camera::distortion).unwrap_or_default(),
        correspondences: Vec::new(),
        images: CameraImages::default(),
        intrinsics: None,
        silhouette: Default::default(),
    }
}

/// The paper's rig plus extra ring cameras (6 in all), as a calibrated project.
fn studio(distortion: RadialDistortion) -> (Project, Vec<Camera>) {
    let cams = rig::cameras(6, 640, 480, distortion).unwrap();
    let pcs = cams
        .iter()
        .map(|c| project_camera(&c.name, c.image_size_px, Some(c)))
        .collect();
    (Project::new("studio", pcs), cams)
}

/// The same cameras, not calibrated.
fn blank(project: &Project) -> Project {
    let mut p = project.clone();
    for c in &mut p.cameras {
        c.image_from_world = None;
        c.distortion = RadialDistortion::default();
    }
    p
}

/// `|a - b| / |b|` of two normalised matrices (Camera::new fixes scale and sign).
fn relative_error(a: &Matrix3x4<f64>, b: &Matrix3x4<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

fn round_trip(format: CalibFormat, unit: WorldUnit, distortion: RadialDistortion) {
    let s = Scratch::new(&format!("rt-{}-{}", format.name(), unit.symbol()));
    let (project, cams) = studio(distortion);
    let path = match format {
        CalibFormat::Pmatrix => s.0.join("matrices"),
        CalibFormat::Middlebury => s.0.join("studio_par.txt"),
        _ => s.0.join("calib.out"),
    };
    let options = CalibOptions { unit, lossy: false };
    let exported = export(&project, &path, format, &options).unwrap();
    assert_eq!(exported.cameras.len(), cams.len());
    assert!(exported.warnings.is_empty(), "{:?}", exported.warnings);
    let mut back = blank(&project);
    let report = import_into(&mut back, &path, format, &options).unwrap();
    assert_eq!(report.updated.len(), cams.len(), "{report:?}");
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    for (pc, truth) in back.cameras.iter().zip(&cams) {
        let cam = pc.camera().unwrap();
        let err = relative_error(cam.image_from_world(), truth.image_from_world());
        assert!(
            err < 1e-9,
            "{} {}: relative error {err:e}",
            format.name(),
            pc.name
        );
        assert_eq!(cam.distortion(), truth.distortion(), "{}", format.name());
    }
}

#[test]
fn every_format_round_trips_a_studio_rig() {
    let distorted = RadialDistortion {
        k1: -0.08,
        k2: 0.015,
    };
    for unit in WorldUnit::ALL {
        round_trip(CalibFormat::OpencvYaml, unit, distorted);
        round_trip(CalibFormat::OpencvJson, unit, distorted);
        round_trip(CalibFormat::Anipose, unit, distorted);
        round_trip(CalibFormat::Middlebury, unit, RadialDistortion::default());
        round_trip(CalibFormat::Pmatrix, unit, RadialDistortion::default());
    }
}

/// The samples' cameras (see assets/examples/calib): `front` sees (0, 30, 175) cm and
/// `side` sees (-30, 0, 175) cm at voxarm pixel (400, 40) without distortion.
fn two_cameras() -> Project {
    Project::new(
        "two",
        vec![
            project_camera("front", [640, 480], None),
            project_camera("side", [640, 480], None),
        ],
    )
}

#[test]
fn each_sample_puts_the_known_points_on_the_known_pixels() {
    let cases = [
        (CalibFormat::OpencvYaml, "two_cameras.yml", true),
        (CalibFormat::OpencvJson, "two_cameras.json", true),
        (CalibFormat::Anipose, "two_cameras.toml", true),
        (CalibFormat::Middlebury, "two_cameras_par.txt", false),
        (CalibFormat::Pmatrix, "pmatrix", false),
    ];
    for (format, file, distorted) in cases {
        let mut project = two_cameras();
        let options = CalibOptions::for_format(format);
        let report = import_into(&mut project, &samples().join(file), format, &options).unwrap();
        assert_eq!(report.updated, ["front", "side"], "{file}");
        let front = project.cameras[0].camera().unwrap();
        let side = project.cameras[1].camera().unwrap();
        // Without distortion: (0.1, -0.25) normalised, 800 px focal, centre (320, 240).
        let side_px = side.project(DVec3::new(-30.0, 0.0, 175.0)).unwrap();
        assert!(
            (side_px - glam::DVec2::new(400.0, 40.0)).length() < 1e-9,
            "{file}: {side_px}"
        );
        let front_px = front.project(DVec3::new(0.0, 30.0, 175.0)).unwrap();
        // k1 = -0.1 scales by 1 - 0.1 r^2 = 0.99275: (399.42, 41.45).
        let expected = if distorted {
            glam::DVec2::new(399.42, 41.45)
        } else {
            glam::DVec2::new(400.0, 40.0)
        };
        assert!((front_px - expected).length() < 1e-9, "{file}: {front_px}");
        assert!((front.center_in_world() - DVec3::new(300.0, 0.0, 100.0)).length() < 1e-9);
    }
}

#[test]
fn import_reports_unmatched_names_and_refuses_a_size_mismatch() {
    let yml = samples().join("two_cameras.yml");
    let options = CalibOptions::for_format(CalibFormat::OpencvYaml);
    let mut project = two_cameras();
    project.cameras[1].name = "top".into();
    project.cameras[1].distortion = RadialDistortion { k1: 0.1, k2: 0.0 };
    let report = import_into(&mut project, &yml, CalibFormat::OpencvYaml, &options).unwrap();
    assert_eq!(report.updated, ["front"]);
    assert_eq!(report.not_in_project, ["side"]);
    assert_eq!(report.not_in_file, ["top"]);
    assert_eq!(report.warnings.len(), 2, "{:?}", report.warnings);
    assert!(
        report
            .warnings
            .iter()
            .any(|w| w.contains("'side' is in the file but not in the project"))
    );
    assert!(project.cameras[1].image_from_world.is_none());

    let mut none = two_cameras();
    for c in &mut none.cameras {
        c.name = format!("x{}", c.name);
    }
    let before = none.clone();
    let err = import_into(&mut none, &yml, CalibFormat::OpencvYaml, &options).unwrap_err();
    assert!(
        err.to_string()
            .contains("(file: front, side; project: xfront, xside)"),
        "{err}"
    );
    assert_eq!(none, before);

    let mut small = two_cameras();
    small.cameras[1].image_size_px = [320, 240];
    let before = small.clone();
    let err = import_into(&mut small, &yml, CalibFormat::OpencvYaml, &options).unwrap_err();
    assert!(
        matches!(&err, ImportError::ImageSizeMismatch { camera, file_px: [640, 480], .. } if camera == "side"),
        "{err}"
    );
    assert_eq!(small, before, "nothing changes when one camera fails");
}

#[test]
fn unmodelled_distortion_is_refused_unless_lossy_and_a_negligible_one_passes() {
    let s = Scratch::new("tangential");
    let text = std::fs::read_to_string(samples().join("two_cameras.yml")).unwrap();
    let write = |p1: &str| {
        let path = s.0.join(format!("p1_{p1}.yml"));
        let t = text.replacen(
            "-1.0000000000000001e-01, 0., 0.,",
            &format!("-1.0000000000000001e-01, 0., {p1},"),
            1,
        );
        std::fs::write(&path, t).unwrap();
        path
    };
    let strong = write("1e-3");
    let mut options = CalibOptions::for_format(CalibFormat::OpencvYaml);
    let mut project = two_cameras();
    let err = import_into(&mut project, &strong, CalibFormat::OpencvYaml, &options).unwrap_err();
    assert!(
        matches!(&err, ImportError::UnmodelledDistortion { camera, terms, shift_px, .. } if camera == "front" && terms == "p1" && *shift_px > 0.3),
        "{err}"
    );
    assert!(err.to_string().contains("--lossy"), "{err}");
    options.lossy = true;
    let report = import_into(&mut project, &strong, CalibFormat::OpencvYaml, &options).unwrap();
    assert!(
        report.warnings[0].contains("dropped the distortion terms p1"),
        "{:?}",
        report.warnings
    );
    assert_eq!(project.cameras[0].distortion.k1, -0.1);

    options.lossy = false;
    let faint = write("1e-6");
    let report = import_into(
        &mut two_cameras(),
        &faint,
        CalibFormat::OpencvYaml,
        &options,
    )
    .unwrap();
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
}

#[test]
fn a_rig_of_implausible_size_warns_about_the_unit() {
    // Pose2Sim writes metres; read as the default mm the rig is 4 mm wide.
    let s = Scratch::new("unit");
    let text = std::fs::read_to_string(samples().join("two_cameras.toml")).unwrap();
    let metres = s.0.join("pose2sim.toml");
    std::fs::write(&metres, text.replace("1000.0, 3000.0", "1.0, 3.0")).unwrap();
    let mut options = CalibOptions::for_format(CalibFormat::Anipose);
    let mut project = two_cameras();
    let report = import_into(&mut project, &metres, CalibFormat::Anipose, &options).unwrap();
    assert!(
        report.warnings[0].contains("--unit"),
        "{:?}",
        report.warnings
    );
    options.unit = WorldUnit::Metre;
    let report = import_into(&mut project, &metres, CalibFormat::Anipose, &options).unwrap();
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
}

#[test]
fn importing_a_format_without_distortion_resets_it_with_a_warning() {
    let mut project = two_cameras();
    project.cameras[0].distortion = RadialDistortion { k1: -0.2, k2: 0.0 };
    let options = CalibOptions::for_format(CalibFormat::Pmatrix);
    let report = import_into(
        &mut project,
        &samples().join("pmatrix"),
        CalibFormat::Pmatrix,
        &options,
    )
    .unwrap();
    assert!(project.cameras[0].distortion.is_zero());
    assert!(
        report.warnings[0].contains("reset to 0"),
        "{:?}",
        report.warnings
    );
}

#[test]
fn export_refuses_what_the_format_cannot_hold_unless_lossy() {
    let s = Scratch::new("lossy");
    let (project, _) = studio(RadialDistortion { k1: -0.1, k2: 0.0 });
    let mut options = CalibOptions::for_format(CalibFormat::Middlebury);
    let par = s.0.join("studio_par.txt");
    let err = export(&project, &par, CalibFormat::Middlebury, &options).unwrap_err();
    assert!(
        matches!(
            &err,
            ExportError::Lossy {
                what: "radial distortion",
                ..
            }
        ),
        "{err}"
    );
    assert!(!par.exists(), "nothing is written when a camera is refused");
    options.lossy = true;
    let report = export(&project, &par, CalibFormat::Middlebury, &options).unwrap();
    assert_eq!(report.warnings.len(), project.cameras.len());
    assert_eq!(report.files, std::slice::from_ref(&par));

    // A skewed camera: OpenCV's functions use fx, fy, cx, cy only.
    let k = nalgebra::Matrix3::new(800.0, 5.0, 320.0, 0.0, 800.0, 240.0, 0.0, 0.0, 1.0);
    let skewed = Camera::from_krt(
        "front",
        [640, 480],
        &k,
        &nalgebra::Matrix3::identity(),
        &nalgebra::Vector3::new(0.0, 0.0, 300.0),
    )
    .unwrap();
    let mut p = two_cameras();
    p.cameras[0] = project_camera("front", [640, 480], Some(&skewed));
    let options = CalibOptions::for_format(CalibFormat::OpencvJson);
    let err = export(&p, &s.0.join("c.json"), CalibFormat::OpencvJson, &options).unwrap_err();
    assert!(err.to_string().contains("skew"), "{err}");
    let lossy = CalibOptions {
        lossy: true,
        ..options
    };
    let report = export(&p, &s.0.join("c.json"), CalibFormat::OpencvJson, &lossy).unwrap();
    assert_eq!(report.skipped, ["side"]);
    assert_eq!(report.warnings.len(), 2, "{:?}", report.warnings);
}

#[test]
fn export_checks_names_folders_and_calibration() {
    let s = Scratch::new("names");
    let cam = rig::cameras(1, 640, 480, RadialDistortion::default())
        .unwrap()
        .remove(0);
    let mut p = two_cameras();
    p.cameras[0] = project_camera("my cam", [640, 480], Some(&cam));
    let yaml = CalibOptions::for_format(CalibFormat::OpencvYaml);
    let err = export(&p, &s.0.join("c.yml"), CalibFormat::OpencvYaml, &yaml).unwrap_err();
    assert!(
        matches!(&err, ExportError::BadName { camera, .. } if camera == "my cam"),
        "{err}"
    );
    let json = CalibOptions::for_format(CalibFormat::OpencvJson);
    export(&p, &s.0.join("c.json"), CalibFormat::OpencvJson, &json).unwrap();
    let mut back = two_cameras();
    back.cameras[0].name = "my cam".into();
    import_into(
        &mut back,
        &s.0.join("c.json"),
        CalibFormat::OpencvJson,
        &json,
    )
    .unwrap();

    let pm = CalibOptions::for_format(CalibFormat::Pmatrix);
    let err = export(&p, &s.0.join("c.json"), CalibFormat::Pmatrix, &pm).unwrap_err();
    assert!(matches!(err, ExportError::NotAFolder { .. }), "{err}");
    p.cameras[0].name = "../up".into();
    let err = export(&p, &s.0.join("m"), CalibFormat::Pmatrix, &pm).unwrap_err();
    assert!(matches!(err, ExportError::BadName { .. }), "{err}");
    assert!(matches!(
        export(&two_cameras(), &s.0.join("m"), CalibFormat::Pmatrix, &pm),
        Err(ExportError::NothingCalibrated)
    ));

    // Middlebury into a folder: <project>_par.txt, image names from the camera names.
    p.cameras[0].name = "front".into();
    let mb = CalibOptions::for_format(CalibFormat::Middlebury);
    let report = export(&p, &s.0, CalibFormat::Middlebury, &mb).unwrap();
    assert_eq!(report.files, [s.0.join("two_par.txt")]);
    let text = std::fs::read_to_string(&report.files[0]).unwrap();
    assert!(text.starts_with("1\nfront.png "), "{text}");
}
