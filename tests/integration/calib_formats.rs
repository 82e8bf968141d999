//! `voxarm calib import|export` through the binary: every format round-trips a synthetic rig
//! through files on disk, the committed samples import, and failures print one JSON error.

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::DVec3;
use voxarm::engine::camera::{Camera, RadialDistortion, matrix_to_rows};
use voxarm::engine::fsutil::backup_path;
use voxarm::engine::project::{CameraImages, Project, ProjectCamera};
use voxarm::engine::studio::rig;

/// Same matrices after normalisation (Camera::new fixes scale and sign): relative error.
const MATRIX_TOLERANCE: f64 = 1e-9;

fn scratch(tag: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("calib-formats-{tag}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn camera(name: &str, cam: Option<&Camera>) -> ProjectCamera {
    ProjectCamera {
        name: name.into(),
        image_size_px: [640, 480],
        image_from_world: cam.map(|c| matrix_to_rows(c.image_from_world())),
        distortion: cam.map(Camera::distortion).unwrap_or_default(),
        correspondences: Vec::new(),
        images: CameraImages::default(),
        intrinsics: None,
        silhouette: Default::default(),
    }
}

/// Runs the binary with `--json`: exit code and the one JSON object it printed.
pub(crate) fn voxarm(args: &[&str]) -> (Option<i32>, serde_json::Value) {
    let output = Command::new(env!("CARGO_BIN_EXE_voxarm"))
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    let stdout = String::from_utf8(output.stdout).unwrap();
    let json = serde_json::from_str(stdout.trim())
        .unwrap_or_else(|e| panic!("{e}: {stdout} {}", String::from_utf8_lossy(&output.stderr)));
    (output.status.code(), json)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn calib_export_then_import_round_trips_every_format() {
    let dir = scratch("round-trip");
    let distortion = RadialDistortion {
        k1: -0.06,
        k2: 0.01,
    };
    let cams = rig::cameras(4, 640, 480, distortion).unwrap();
    let project = Project::new(
        "rig",
        cams.iter().map(|c| camera(&c.name, Some(c))).collect(),
    );
    let full = dir.join("rig.json");
    project.save(&full).unwrap();
    let blank = Project::new("rig", cams.iter().map(|c| camera(&c.name, None)).collect());
    for (format, out, exact_distortion) in [
        ("opencv-yaml", "rig.yml", true),
        ("opencv-json", "rig_calib.json", true),
        ("anipose", "rig.toml", true),
        ("middlebury", "rig_par.txt", false),
        ("pmatrix", "matrices", false),
    ] {
        let out = dir.join(out);
        let (code, json) = voxarm(&[
            "calib",
            "export",
            s(&full),
            "--format",
            format,
            "--out",
            s(&out),
            "--lossy",
        ]);
        assert_eq!(code, Some(0), "{format}: {json}");
        assert_eq!(json["cameras"].as_array().map(Vec::len), Some(4), "{json}");
        assert_eq!(
            json["warnings"].as_array().map(Vec::len),
            Some(if exact_distortion { 0 } else { 4 }),
            "{format}: distortion is dropped (with --lossy) only where the format has none: {json}"
        );
        let target = dir.join(format!("blank_{format}.json"));
        blank.save(&target).unwrap();
        let (code, json) = voxarm(&["calib", "import", s(&target), "--format", format, s(&out)]);
        assert_eq!(code, Some(0), "{format}: {json}");
        assert_eq!(json["updated"].as_array().map(Vec::len), Some(4), "{json}");
        assert!(
            backup_path(&target).exists(),
            "the previous project is kept as .bak"
        );
        let back = Project::load(&target).unwrap();
        for (pc, truth) in back.cameras.iter().zip(&cams) {
            let cam = pc.camera().unwrap();
            let err = (cam.image_from_world() - truth.image_from_world()).norm()
                / truth.image_from_world().norm();
            assert!(err < MATRIX_TOLERANCE, "{format} {}: {err:e}", pc.name);
            if exact_distortion {
                assert_eq!(cam.distortion(), distortion, "{format}");
            } else {
                assert!(cam.distortion().is_zero(), "{format}");
            }
        }
    }
}

#[test]
fn calib_import_of_the_samples_and_its_failures() {
    let dir = scratch("samples");
    let samples = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/examples/calib");
    let target = dir.join("two.json");
    let fresh = |extra: Option<&str>| {
        let mut cams = vec![camera("front", None), camera("side", None)];
        if let Some(name) = extra {
            cams.push(camera(name, None));
        }
        Project::new("two", cams).save(&target).unwrap();
    };
    fresh(None);
    let yml = samples.join("two_cameras.yml");
    let (code, json) = voxarm(&[
        "calib",
        "import",
        s(&target),
        "--format",
        "opencv-yaml",
        s(&yml),
    ]);
    assert_eq!(code, Some(0), "{json}");
    assert_eq!(json["unit"], "mm");
    let front = Project::load(&target).unwrap().cameras[0].camera().unwrap();
    let px = front.project(DVec3::new(0.0, 30.0, 175.0)).unwrap();
    // (0.1, -0.25) normalised, scaled by 1 - 0.1 r^2 (k1 = -0.1), 800 px, centre (320, 240).
    assert!(
        (px - glam::DVec2::new(399.42, 41.45)).length() < 1e-9,
        "{px}"
    );

    // A camera the file does not have: imported all the same, exit code 2, named.
    fresh(Some("top"));
    let toml = samples.join("two_cameras.toml");
    let (code, json) = voxarm(&[
        "calib",
        "import",
        s(&target),
        "--format",
        "anipose",
        s(&toml),
    ]);
    assert_eq!(code, Some(2), "{json}");
    assert_eq!(json["not_in_file"][0], "top", "{json}");

    // The wrong unit is not detectable, the wrong format is.
    let (code, json) = voxarm(&[
        "calib",
        "import",
        s(&target),
        "--format",
        "opencv-json",
        s(&yml),
    ]);
    assert_eq!(code, Some(1));
    assert!(
        json["error"].as_str().unwrap().contains("not valid JSON"),
        "{json}"
    );

    // An image size that differs from the project's: refused, the project untouched.
    let mut small = Project::load(&target).unwrap();
    small.cameras[1].image_size_px = [320, 240];
    small.save(&target).unwrap();
    let before = std::fs::read_to_string(&target).unwrap();
    let (code, json) = voxarm(&[
        "calib",
        "import",
        s(&target),
        "--format",
        "anipose",
        s(&toml),
    ]);
    assert_eq!(code, Some(1));
    let message = json["error"].as_str().unwrap();
    assert!(
        message.contains("camera 'side' is [640, 480] px in the file but [320, 240]"),
        "{json}"
    );
    assert_eq!(std::fs::read_to_string(&target).unwrap(), before);

    // Export of a project without a calibration.
    fresh(None);
    let (code, json) = voxarm(&[
        "calib",
        "export",
        s(&target),
        "--format",
        "anipose",
        "--out",
        s(&dir.join("x.toml")),
    ]);
    assert_eq!(code, Some(1));
    assert!(
        json["error"]
            .as_str()
            .unwrap()
            .contains("no camera of the project is calibrated"),
        "{json}"
    );
}

/// The real rig's Qualisys calibration (`../shared/data/real`): every camera imports, its
/// centre is the file's `x, y, z` (mm -> cm), the two cameras whose footage decodes 8 px
/// narrower import with a warning, and the lab origin (on the force plate) and a point 1 m
/// above it project into every image with the vertical pointing up in it.
#[test]
fn calib_import_of_the_real_qualisys_rig() {
    let Some(data) = crate::identifiability::shared_data() else {
        return;
    };
    let file = data.join("real/pose2sim_multiperson/calibration/Calib.qca.txt");
    let dir = scratch("qualisys");
    let mut cams: Vec<ProjectCamera> = ["cam01", "cam02", "cam03", "cam04"]
        .iter()
        .map(|n| {
            let mut c = camera(n, None);
            c.image_size_px = [1088, 1920];
            c
        })
        .collect();
    cams[0].image_size_px = [1080, 1920];
    let path = dir.join("project.json");
    Project::new("real", cams).save(&path).unwrap();
    let (code, out) = voxarm(&[
        "calib",
        "import",
        s(&path),
        "--format",
        "qualisys",
        s(&file),
    ]);
    assert_eq!(code, Some(0), "{out}");
    let warnings = out["warnings"].to_string();
    assert!(
        warnings.contains("cam01") && warnings.contains("1080x1920"),
        "{warnings}"
    );
    let project = Project::load(&path).unwrap();
    // From the file: cam01 x, y, z in mm.
    let expected_cam01 = DVec3::new(
        146.023_237_092_120_9,
        -190.915_904_824_546,
        189.650_585_240_920_6,
    );
    let cam01 = project.cameras[0].camera().unwrap();
    assert!(cam01.center_in_world().distance(expected_cam01) < 1e-6);
    for pc in &project.cameras {
        let cam = pc.camera().unwrap();
        let floor = cam.project(DVec3::ZERO).unwrap();
        let up = cam.project(DVec3::new(0.0, 0.0, 100.0)).unwrap();
        assert!(
            cam.in_image(floor) && cam.in_image(up),
            "{}: {floor} {up}",
            pc.name
        );
        assert!(
            up.y < floor.y - 100.0,
            "{}: the lab's Z must point up in the image",
            pc.name
        );
    }
    let (code, out) = voxarm(&[
        "calib",
        "export",
        s(&path),
        "--format",
        "qualisys",
        "--out",
        s(&dir),
    ]);
    assert_eq!(code, Some(1));
    assert!(
        out["error"].as_str().unwrap().contains("does not write"),
        "{out}"
    );
}
