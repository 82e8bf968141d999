use super::*;
use approx::assert_relative_eq;

const SAMPLE: &str = include_str!("../../../../assets/examples/calib/two_cameras.toml");

fn err(text: &str) -> ImportError {
    parse(text, Path::new("calib.toml")).unwrap_err()
}

#[test]
fn the_sample_reads_in_file_order_with_integer_or_float_sizes() {
    let cams = parse(SAMPLE, Path::new("calib.toml")).unwrap();
    assert_eq!(cams.len(), 2);
    let (front, side) = (&cams[0], &cams[1]);
    assert_eq!(front.name, "front");
    assert_eq!(front.line, Some(4), "the line of [cam_0]");
    assert_eq!(front.image_size_px, Some([640, 480]));
    assert_eq!(side.image_size_px, Some([640, 480]));
    assert_eq!(front.k[(1, 2)], 239.5);
    assert_eq!(front.distortion.radial().k1, -0.1);
    let front_r = Matrix3::new(0.0, 1.0, 0.0, 0.0, 0.0, -1.0, -1.0, 0.0, 0.0);
    assert_relative_eq!(front.camera_from_world_rotation, front_r, epsilon = 1e-15);
    let side_r = Matrix3::new(-1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, -1.0, 0.0);
    assert_relative_eq!(side.camera_from_world_rotation, side_r, epsilon = 1e-15);
    assert_eq!(
        side.camera_from_world_translation,
        Vector3::new(0.0, 1000.0, 3000.0)
    );
}

#[test]
fn tables_sort_by_position_not_by_name_and_name_defaults_to_the_key() {
    let cam = |key: &str| {
        format!(
            "[{key}]\nsize = [64, 48]\nmatrix = [[50, 0, 31.5], [0, 50, 23.5], [0, 0, 1]]\n\
             distortions = [0, 0, 0, 0]\nrotation = [0, 0, 0]\ntranslation = [0, 0, 10]\n"
        )
    };
    let text = format!("{}{}{}", cam("cam_10"), cam("cam_2"), cam("cam_1"));
    let names: Vec<String> = parse(&text, Path::new("c.toml"))
        .unwrap()
        .into_iter()
        .map(|c| c.name)
        .collect();
    assert_eq!(names, ["cam_10", "cam_2", "cam_1"]);
}

#[test]
fn written_files_read_back_exactly() {
    let cams = parse(SAMPLE, Path::new("calib.toml")).unwrap();
    let mut cams: Vec<ForeignCamera> = cams
        .into_iter()
        .map(|mut c| {
            // What voxarm writes: a proper rotation from its Rodrigues vector.
            let v = foreign::rodrigues_from_rotation(&c.camera_from_world_rotation);
            c.camera_from_world_rotation = foreign::rotation_from_rodrigues(&v);
            c.distortion = OpenCvDistortion::from_radial(c.distortion.radial());
            c
        })
        .collect();
    cams[1].name = "side \"B\" \\ \u{7f}".into();
    let text = write(&cams, WorldUnit::Metre);
    assert!(text.starts_with("# Camera calibration"), "{text}");
    assert!(text.contains("translation in m"), "{text}");
    let back = parse(&text, Path::new("back.toml")).unwrap();
    assert_eq!(back.len(), 2);
    for (a, b) in back.iter().zip(&cams) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.image_size_px, b.image_size_px);
        assert_eq!(a.k, b.k);
        assert_eq!(a.distortion, b.distortion);
        assert_eq!(
            a.camera_from_world_translation,
            b.camera_from_world_translation
        );
        assert_relative_eq!(
            a.camera_from_world_rotation,
            b.camera_from_world_rotation,
            epsilon = 1e-15
        );
    }
}

#[test]
fn bad_tables_are_refused_with_line_camera_and_field() {
    let e = err(&SAMPLE.replace("fisheye = false", "fisheye = true"));
    assert!(
        matches!(&e, ImportError::BadField { at: At(Some(19)), camera, field, .. } if camera == "cam_1" && field == "fisheye"),
        "{e}"
    );
    let e = err(&SAMPLE.replacen("size = [ 640, 480,]\n", "", 1));
    assert_eq!(
        e.to_string(),
        "calib.toml:4: camera 'cam_0' has no size; add it"
    );
    let e = err(&SAMPLE.replacen("[ 0.0, 0.0, 1.0,],]", "[ 0.0, 0.0, 1.0, 2.0],]", 1));
    assert!(
        e.to_string()
            .contains("calib.toml:7: camera 'cam_0', matrix: needs 3 numbers, found 4"),
        "{e}"
    );
    let e = err(&SAMPLE.replacen("[ 0.0, 1000.0, 3000.0,]", "[ 0.0, nan, 3000.0,]", 1));
    assert!(
        e.to_string()
            .contains("translation: is not a finite number"),
        "{e}"
    );
    let e = err(&SAMPLE.replacen("rotation = [ 1.2091995761561454,", "rotation = [ \"x\",", 1));
    assert!(
        e.to_string().contains("expected a number, found a string"),
        "{e}"
    );
    let e = err(&SAMPLE.replacen(
        "rotation = [ 1.2091995761561454, 1.2091995761561454, -1.2091995761561454,]",
        "rotation = [[1, 0, 0], [0, 1, 0], [0, 0, 2]]",
        1,
    ));
    assert!(e.to_string().contains("rotation: is not a rotation"), "{e}");
    let e = err(&SAMPLE.replacen(
        "distortions = [ -0.1, 0.0, 0.0, 0.0, 0.0,]",
        "distortions = [ -0.1, 0.0, 0.0]",
        1,
    ));
    assert!(
        e.to_string()
            .contains("needs 4 or 5 or 8 or 12 or 14 numbers, found 3"),
        "{e}"
    );
    let e = err(&SAMPLE.replacen("size = [ 640, 480,]", "size = [ 640.5, 480,]", 1));
    assert!(
        e.to_string()
            .contains("not a positive whole number of pixels"),
        "{e}"
    );
    let e = err(&format!("version = 2\n{SAMPLE}"));
    assert!(
        e.to_string()
            .contains("calib.toml:1: top-level key 'version' is not a camera table"),
        "{e}"
    );
    let e = err("[cam_0\nname = 1\n");
    assert!(
        matches!(
            e,
            ImportError::Syntax {
                at: At(Some(1)),
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("not valid TOML"), "{e}");
    assert!(matches!(
        err("[metadata]\nerror = 0.1\n"),
        ImportError::NoCamerasIn { .. }
    ));
    let deep = format!("a = {}1{}\n", "[".repeat(500), "]".repeat(500));
    assert!(matches!(err(&deep), ImportError::Syntax { .. }));
}
