use super::*;
use approx::assert_relative_eq;
use nalgebra::{Matrix3, Vector3};

use crate::engine::io::foreign::{OpenCvDistortion, rotation_from_rodrigues};

const SAMPLE_YAML: &str = include_str!("../../../../assets/examples/calib/two_cameras.yml");
const SAMPLE_JSON: &str = include_str!("../../../../assets/examples/calib/two_cameras.json");

/// The front camera of the samples: R maps world -X to the optical axis.
fn front_rotation() -> Matrix3<f64> {
    Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, -1.0, -1.0, 0.0, 0.0)
}

fn check_samples(cams: &[ForeignCamera]) {
    assert_eq!(cams.len(), 2);
    let (front, side) = (&cams[0], &cams[1]);
    assert_eq!((front.name.as_str(), side.name.as_str()), ("front", "side"));
    assert_eq!(front.image_size_px, Some([640, 480]));
    assert_eq!(side.image_size_px, Some([640, 480]));
    assert_eq!(front.k[(0, 2)], 319.5);
    assert_eq!(front.distortion.radial().k1, -0.1);
    assert_eq!(front.camera_from_world_rotation, front_rotation());
    assert_eq!(
        front.camera_from_world_translation,
        Vector3::new(0.0, 1000.0, 3000.0)
    );
    assert_eq!(side.distortion, OpenCvDistortion::default());
    let side_r = Matrix3::new(-1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, -1.0, 0.0);
    assert_relative_eq!(side.camera_from_world_rotation, side_r, epsilon = 1e-15);
}

#[test]
fn the_yaml_sample_reads_with_matrices_rvec_and_comments() {
    let cams = parse_yaml(SAMPLE_YAML, Path::new("two_cameras.yml")).unwrap();
    check_samples(&cams);
    assert_eq!(cams[0].line, Some(8), "the line of 'front:'");
}

#[test]
fn the_json_sample_reads_with_plain_lists_and_aliases() {
    let cams = parse_json(SAMPLE_JSON, Path::new("two_cameras.json")).unwrap();
    check_samples(&cams);
    assert_eq!(cams[0].line, None);
}

#[test]
fn the_single_camera_layout_of_the_calibration_sample_is_named_after_the_file() {
    let text = "%YAML:1.0\n---\ncalibration_time: \"Mon 1 Jan\"\nimage_width: 640\nimage_height: 480\n\
                flags: 0\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n\
                \x20  data: [ 800., 0., 319.5, 0., 800., 239.5, 0., 0., 1. ]\n\
                distortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n\
                \x20  data: [ -0.2, 0.05, 0., 0., 0. ]\n\
                avg_reprojection_error: 0.31\nrvec: [ 0.1, 0.2, 0.3 ]\ntvec: [ 1., 2., 3. ]\n";
    let cams = parse_yaml(text, Path::new("calib/left_cam.yml")).unwrap();
    assert_eq!(cams.len(), 1);
    assert_eq!(cams[0].name, "left_cam");
    assert_eq!(cams[0].distortion.radial().k2, 0.05);
    assert_relative_eq!(
        cams[0].camera_from_world_rotation,
        rotation_from_rodrigues(&Vector3::new(0.1, 0.2, 0.3)),
        epsilon = 1e-15
    );
}

#[test]
fn written_files_read_back_exactly_in_both_syntaxes() {
    let r = rotation_from_rodrigues(&Vector3::new(0.3, -1.2, 2.9));
    let cams = vec![
        ForeignCamera {
            name: "cam-0".into(),
            line: None,
            image_size_px: Some([1920, 1080]),
            k: Matrix3::new(1400.123, 0.25, 959.5, 0.0, 1401.5, 539.25, 0.0, 0.0, 1.0),
            distortion: OpenCvDistortion::from_coefficients(&[-0.21, 0.043, 0.0, 0.0, 0.0])
                .unwrap(),
            camera_from_world_rotation: r,
            camera_from_world_translation: Vector3::new(-123.456, 1e-7, 3210.0),
        },
        ForeignCamera {
            name: "b".into(),
            line: None,
            image_size_px: Some([64, 48]),
            k: Matrix3::new(50.0, 0.0, 31.5, 0.0, 50.0, 23.5, 0.0, 0.0, 1.0),
            distortion: OpenCvDistortion::default(),
            camera_from_world_rotation: Matrix3::identity(),
            camera_from_world_translation: Vector3::new(0.0, 0.0, 10.0),
        },
    ];
    let strip = |mut v: Vec<ForeignCamera>| {
        for c in &mut v {
            c.line = None;
        }
        v
    };
    let yaml = write_yaml(&cams);
    assert!(yaml.starts_with("%YAML:1.0\n---\n"), "{yaml}");
    assert_eq!(strip(parse_yaml(&yaml, Path::new("x.yml")).unwrap()), cams);
    let json = write_json(&cams);
    assert_eq!(parse_json(&json, Path::new("x.json")).unwrap(), cams);
}

#[test]
fn reals_are_written_as_filestorage_does_and_read_back() {
    for (v, text) in [
        (800.0, "8.0000000000000000e+02"),
        (-1.5625e-2, "-1.5625000000000000e-02"),
        (0.0, "0."),
        (1e300, "1.0000000000000001e+300"),
    ] {
        assert_eq!(opencv_real(v), text);
        assert_eq!(text.parse::<f64>(), Ok(v));
    }
}

#[test]
fn yaml_keys_follow_filestorage() {
    assert!(is_yaml_key("cam_01"));
    assert!(is_yaml_key("left-2"));
    assert!(!is_yaml_key("2cams"));
    assert!(!is_yaml_key("my cam"));
    assert!(!is_yaml_key(""));
}

/// The sample's front camera with one line replaced.
fn front_with(old: &str, new: &str) -> String {
    assert!(SAMPLE_YAML.contains(old), "{old}");
    SAMPLE_YAML.replacen(old, new, 1)
}

fn yaml_err(text: &str) -> ImportError {
    parse_yaml(text, Path::new("c.yml")).unwrap_err()
}

#[test]
fn field_errors_name_the_line_the_camera_and_the_field() {
    let err = yaml_err(&front_with(
        "data: [ 0., 1., 0., 0., 0., -1., -1., 0., 0. ]",
        "data: [ 0., 1., 0., 0., 0., -1., -1., 0., 0.5 ]",
    ));
    assert!(
        matches!(&err, ImportError::BadField { at: At(Some(22)), camera, field, .. } if camera == "front" && field == "R"),
        "{err}"
    );
    assert!(
        err.to_string()
            .starts_with("c.yml:22: camera 'front', R: is not a rotation"),
        "{err}"
    );

    let err = yaml_err(&front_with(
        "      cols: 1\n      dt: d\n      data: [ 0., 1000., 3000. ]",
        "      cols: 1\n      dt: d\n      data: [ 0., 1000. ]",
    ));
    assert!(
        err.to_string()
            .contains("rows x cols is 3x1 but data has 2"),
        "{err}"
    );

    let err = yaml_err(&front_with("0., 1000., 3000.", "0., .Nan, 3000."));
    assert!(err.to_string().contains("'.Nan' is not a number"), "{err}");
    let err = yaml_err(&front_with("0., 1000., 3000.", "0., inf, 3000."));
    assert!(err.to_string().contains("not a finite number"), "{err}");

    let err = yaml_err(&front_with(
        "   camera_matrix: !!opencv-matrix",
        "   K_typo: !!opencv-matrix",
    ));
    assert!(
        matches!(&err, ImportError::MissingField { at: At(Some(8)), camera, .. } if camera == "front"),
        "{err}"
    );
    assert!(
        err.to_string()
            .contains("camera_matrix (or cameraMatrix, K)"),
        "{err}"
    );

    let err = yaml_err(&front_with(
        "   R: !!opencv-matrix",
        "   R: !!opencv-nd-matrix",
    ));
    assert!(err.to_string().contains("tagged opencv-nd-matrix"), "{err}");

    let err = yaml_err(&front_with(
        "   t: !!opencv-matrix",
        "   tvec: [ 1, 2, 3 ]\n   t: !!opencv-matrix",
    ));
    assert!(
        err.to_string()
            .contains("t and tvec: both name the same thing"),
        "{err}"
    );

    let err = yaml_err(&front_with(
        "dt: d\n      data: [ -1.0000000000000001e-01, 0., 0., 0., 0. ]",
        "dt: d\n      data: [ -1.0000000000000001e-01, 0., 0. ]",
    ));
    assert!(err.to_string().contains("rows x cols is 1x5"), "{err}");

    let err = yaml_err(&front_with(
        "   image_height: 480\n   camera_matrix",
        "   camera_matrix",
    ));
    assert!(err.to_string().contains("has no image_height"), "{err}");

    let err = yaml_err(&front_with(
        "   R: !!opencv-matrix",
        "   rvec: [ 0.1, 0., 0. ]\n   R: !!opencv-matrix",
    ));
    assert!(err.to_string().contains("disagree"), "{err}");
}

#[test]
fn matrix_shapes_are_checked() {
    let cam = |k: &str| {
        format!("c:\n   K: {k}\n   R: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n   t: [0, 0, 1]\n")
    };
    assert!(
        parse_yaml(
            &cam("[ 800, 0, 320, 0, 800, 240, 0, 0, 1 ]"),
            Path::new("c")
        )
        .is_ok()
    );
    assert!(
        parse_yaml(
            &cam("[[800, 0, 320], [0, 800, 240], [0, 0, 1]]"),
            Path::new("c")
        )
        .is_ok()
    );
    let err = yaml_err(&cam("[[800, 0, 320, 0], [800, 240, 0, 0], [1]]"));
    assert!(
        err.to_string()
            .contains("rows must be lists of numbers of one length"),
        "{err}"
    );
    let err = yaml_err(&cam("[ 800, 0, 320, 0, 800, 240 ]"));
    assert!(
        err.to_string().contains("needs 9 numbers (3x3), found 6"),
        "{err}"
    );
    let err = yaml_err(&cam("800"));
    assert!(err.to_string().contains("single value"), "{err}");
    let err = yaml_err(&cam("[[800, 0, 0], [0, 800, 0], [320, 240, 1]]"));
    assert!(err.to_string().contains("transposed"), "{err}");
}

#[test]
fn yaml_syntax_errors_name_the_line() {
    let cases = [
        ("a:\n\tb: 1\n", 2, "tab"),
        ("a: { x: 1 }\n", 1, "flow mappings"),
        ("a: [ 1, 2,\nb: 3\n", 1, "never closed"),
        ("a: 1\na: 2\n", 2, "appears twice"),
        ("a:\n   b: 1\n  c: 2\n", 3, "indentation"),
        (
            "%YAML:1.0\n---\na: 1\n---\nb: 2\n",
            4,
            "second YAML document",
        ),
        ("a: [ 1,, 2 ]\n", 1, "empty item"),
        ("a: &x 1\n", 1, "anchors"),
        ("just text\n", 1, "expected 'key: value'"),
    ];
    for (text, line, what) in cases {
        let err = yaml_err(text);
        assert!(
            matches!(&err, ImportError::Syntax { at: At(Some(l)), .. } if *l == line),
            "{text:?}: {err}"
        );
        assert!(err.to_string().contains(what), "{text:?}: {err}");
    }
    let deep = format!("a: {}1{}\n", "[".repeat(200), "]".repeat(200));
    assert!(yaml_err(&deep).to_string().contains("nested too deeply"));
    let mut deep_map = String::new();
    for i in 0..200 {
        deep_map.push_str(&format!("{}k:\n", " ".repeat(i)));
    }
    assert!(
        yaml_err(&deep_map)
            .to_string()
            .contains("nested too deeply")
    );
    assert!(matches!(
        yaml_err("# nothing\n"),
        ImportError::NoCamerasIn { .. }
    ));
    assert!(matches!(
        yaml_err("a: 1\n"),
        ImportError::NoCamerasIn { .. }
    ));
}

#[test]
fn yaml_block_sequences_and_quotes_read() {
    let text = "list:\n   - 1\n   - [2, 3]\n   - name: \"a # b\"  # comment\n     v: 'it''s'\nsame_indent:\n- x\n- y\n";
    let root = yaml::parse(text, Path::new("s.yml")).unwrap();
    let Value::Map(entries) = &root.value else {
        panic!("{root:?}")
    };
    let Value::Seq(items) = &entries[0].1.value else {
        panic!("{root:?}")
    };
    assert_eq!(items.len(), 3);
    let Value::Map(m) = &items[2].value else {
        panic!("{items:?}")
    };
    assert_eq!(m[0].1.value, Value::Scalar("a # b".into()));
    assert_eq!(m[1].1.value, Value::Scalar("it's".into()));
    let Value::Seq(same) = &entries[1].1.value else {
        panic!("{root:?}")
    };
    assert_eq!(same.len(), 2);
}

#[test]
fn json_errors_name_camera_and_field() {
    let err = parse_json("{\"a\": ", Path::new("c.json")).unwrap_err();
    assert!(
        matches!(
            err,
            ImportError::Syntax {
                at: At(Some(1)),
                ..
            }
        ),
        "{err}"
    );
    let err = parse_json(
        &SAMPLE_JSON.replace("\"tvec\"", "\"tv\""),
        Path::new("c.json"),
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "c.json: camera 'side' has no t (or tvec, T, translation); add it"
    );
    let err = parse_json("{\"a\": {\"K\": 1},\n \"a\": 2}", Path::new("c.json")).unwrap_err();
    assert!(
        matches!(
            err,
            ImportError::Syntax {
                at: At(Some(2)),
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("key 'a' appears twice"), "{err}");
    let err = parse_json("[1, 2]", Path::new("c.json")).unwrap_err();
    assert!(
        err.to_string().contains("top level must be a mapping"),
        "{err}"
    );
    let err = parse_json(
        &SAMPLE_JSON.replace("[640, 480]", "[640, 0]"),
        Path::new("c.json"),
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("not a positive whole number"),
        "{err}"
    );
    let err = parse_json(
        &SAMPLE_JSON.replace("-0.1, 0.0, 0.0, 0.0, 0.0", "-0.1, 0.0, 0.0"),
        Path::new("c.json"),
    )
    .unwrap_err();
    assert!(
        err.to_string()
            .contains("rows x cols is 1x5 but data has 3"),
        "{err}"
    );
}
