use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use image::{Rgb, RgbImage};

use super::*;
use crate::engine::pipeline::{CameraImage, load_camera_image};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxarm-footage-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write_png(path: &Path, w: u32, h: u32, value: u8) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    RgbImage::from_pixel(w, h, Rgb([value, value / 2, 255 - value]))
        .save(path)
        .unwrap();
}

#[test]
fn a_folder_of_padded_frames_becomes_a_pattern_and_other_files_are_ignored() {
    let dir = temp_dir("padded");
    for n in 1..=12 {
        write_png(&dir.join(format!("img_{n:04}.png")), 4, 3, n as u8);
    }
    write_png(&dir.join("background.png"), 4, 3, 0);
    write_png(&dir.join("calib_1.png"), 4, 3, 0);
    std::fs::write(dir.join("notes_0001.txt"), "x").unwrap();
    let seq = scan_folder("front", &dir).unwrap();
    assert_eq!(seq.pattern, dir.join("img_%04d.png"));
    assert_eq!(seq.numbers, (1..=12).collect::<Vec<_>>());
    assert_eq!(seq.file(7), dir.join("img_0007.png"));
}

#[test]
fn unpadded_numbers_use_a_plain_pattern_and_mixed_padding_is_refused() {
    let dir = temp_dir("unpadded");
    for n in [8, 9, 10, 11] {
        write_png(&dir.join(format!("f{n}.png")), 2, 2, 1);
    }
    let seq = scan_folder("a", &dir).unwrap();
    assert_eq!(seq.pattern, dir.join("f%d.png"));
    assert_eq!(seq.file(10), dir.join("f10.png"));
    write_png(&dir.join("f012.png"), 2, 2, 1);
    let err = scan_folder("a", &dir).unwrap_err();
    assert!(matches!(err, FootageError::MixedNumbering { .. }), "{err}");
    assert!(err.to_string().contains("f012.png"), "{err}");
}

#[test]
fn a_folder_without_frames_says_what_it_needs() {
    let dir = temp_dir("empty");
    std::fs::write(dir.join("readme.txt"), "no frames").unwrap();
    let err = scan_folder("left", &dir).unwrap_err();
    assert!(matches!(err, FootageError::NoFrames { .. }));
    assert!(err.to_string().contains("left"), "{err}");
    let missing = scan_folder("left", &dir.join("nope")).unwrap_err();
    assert!(matches!(missing, FootageError::ReadDir { .. }), "{missing}");
}

fn seq(dir: &Path, numbers: &[usize]) -> FrameSequence {
    FrameSequence {
        pattern: dir.join("frame_%03d.png"),
        numbers: numbers.to_vec(),
    }
}

#[test]
fn cameras_are_matched_by_frame_number_and_a_gap_names_the_missing_file() {
    let d = Path::new("/footage");
    let cams = vec![
        ("a".to_string(), seq(&d.join("a"), &[0, 1, 2, 3, 4, 5])),
        ("b".to_string(), seq(&d.join("b"), &[1, 2, 3, 4, 5, 6, 7])),
    ];
    let common = common_frames(&cams).unwrap();
    assert_eq!((common.first, common.count), (1, 5));
    assert_eq!(common.extra[0], vec![d.join("a/frame_000.png")]);
    assert_eq!(common.extra[1].len(), 2);

    let gap = vec![
        ("a".to_string(), seq(&d.join("a"), &[0, 1, 2, 3])),
        ("b".to_string(), seq(&d.join("b"), &[0, 1, 3])),
    ];
    let err = common_frames(&gap).unwrap_err();
    assert!(
        matches!(err, FootageError::MissingFrames { count: 1, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("b/frame_002.png"), "{err}");

    let apart = vec![
        ("a".to_string(), seq(&d.join("a"), &[0, 1])),
        ("b".to_string(), seq(&d.join("b"), &[5, 6])),
    ];
    assert!(matches!(
        common_frames(&apart),
        Err(FootageError::NoCommonFrames { .. })
    ));
}

#[test]
fn a_frame_of_another_size_or_an_unreadable_frame_is_named() {
    let dir = temp_dir("sizes");
    for n in 0..4 {
        write_png(&dir.join(format!("frame_{n:03}.png")), 6, 4, 9);
    }
    let s = seq(&dir, &[0, 1, 2, 3]);
    assert_eq!(frame_size("a", &s, 0, 4).unwrap(), [6, 4]);
    write_png(&dir.join("frame_002.png"), 5, 4, 9);
    let err = frame_size("a", &s, 0, 4).unwrap_err();
    assert!(
        matches!(err, FootageError::MixedSizes { count: 1, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("frame_002.png (5x4)"), "{err}");
    std::fs::write(dir.join("frame_003.png"), b"\x89PNG\r\n\x1a\n broken").unwrap();
    let err = frame_size("a", &s, 0, 4).unwrap_err();
    assert!(matches!(err, FootageError::Unreadable { .. }), "{err}");
    assert!(err.to_string().contains("frame_003.png"), "{err}");
}

#[test]
fn quadrants_tile_the_frame_less_the_border() {
    assert_eq!(create::quadrant([640, 480], 0, 0), Some([0, 0, 320, 240]));
    assert_eq!(
        create::quadrant([640, 480], 3, 0),
        Some([320, 240, 320, 240])
    );
    assert_eq!(create::quadrant([641, 481], 1, 4), Some([324, 4, 312, 232]));
    assert_eq!(create::quadrant([20, 20], 0, 5), None);
}

/// A quad frame whose quadrant q is filled with value 40 * (q + 1) + n.
fn quad_frame(w: u32, h: u32, n: u8) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        let q = u8::from(x >= w / 2) + 2 * u8::from(y >= h / 2);
        let v = 40 * (q + 1) + n;
        Rgb([v, v, v])
    })
}

#[test]
fn quad_footage_is_split_on_load_into_one_camera_per_quadrant() {
    let dir = temp_dir("quad");
    let footage = dir.join("quad");
    std::fs::create_dir_all(&footage).unwrap();
    for n in 1..=3u8 {
        quad_frame(40, 30, n)
            .save(footage.join(format!("q{n:02}.png")))
            .unwrap();
    }
    quad_frame(40, 30, 0).save(dir.join("empty.png")).unwrap();
    let spec = NewProject {
        project_path: dir.join("project.json"),
        quad: Some(QuadLayout {
            source: footage.clone(),
            cameras: [Some("a".into()), Some("b".into()), None, Some("d".into())],
            border_px: 2,
            background: Some(dir.join("empty.png")),
            calibration: None,
        }),
        ..NewProject::default()
    };
    let report = create(&spec, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    let project = &report.project;
    assert_eq!(project.frame_count, 3);
    assert_eq!(report.first_number, 1);
    let names: Vec<&str> = project.cameras.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["a", "b", "d"]);
    for (cam, q) in project.cameras.iter().zip([0u8, 1, 3]) {
        assert_eq!(cam.image_size_px, [16, 11]);
        for index in 0..3 {
            let image = load_camera_image(&spec.project_path, cam, CameraImage::Frame(index))
                .unwrap()
                .unwrap();
            assert_eq!(image.dimensions(), (16, 11));
            let want = 40 * (q + 1) + index as u8 + 1;
            assert!(
                image.pixels().all(|p| p.0 == [want; 3]),
                "camera {}",
                cam.name
            );
        }
        let bg = load_camera_image(&spec.project_path, cam, CameraImage::Background)
            .unwrap()
            .unwrap();
        assert!(bg.pixels().all(|p| p.0 == [40 * (q + 1); 3]));
    }
    // Stored relative to the project folder, and the saved project loads back.
    let pattern = project.cameras[0].images.frames.as_deref().unwrap();
    assert_eq!(pattern, "quad/q%02d.png");
    project.save(&spec.project_path).unwrap();
    let back = crate::engine::project::Project::load(&spec.project_path).unwrap();
    assert_eq!(&back, project);
}

#[test]
fn bad_specs_are_refused_with_the_reason() {
    let dir = temp_dir("specs");
    let cam = |name: &str, path: PathBuf| CameraSource {
        name: name.into(),
        path,
        background: None,
        calibration: None,
        board: None,
    };
    let run = |cameras: Vec<CameraSource>| {
        let spec = NewProject {
            project_path: dir.join("p/project.json"),
            cameras,
            ..NewProject::default()
        };
        create(&spec, &|_, _| {}, &AtomicBool::new(false)).unwrap_err()
    };
    let err = run(Vec::new());
    assert!(err.to_string().contains("--camera"), "{err}");
    let err = run(vec![cam("a", dir.join("x")), cam("a", dir.join("y"))]);
    assert!(err.to_string().contains("appears twice"), "{err}");
    let err = run(vec![cam("a", dir.join("nowhere"))]);
    assert!(matches!(err, FootageError::NotFound { .. }), "{err}");
    std::fs::write(dir.join("clip.xyz"), "?").unwrap();
    let err = run(vec![cam("a", dir.join("clip.xyz"))]);
    assert!(matches!(err, FootageError::UnknownSource { .. }), "{err}");
    // A background of another size than the frames.
    write_png(&dir.join("a/frame_0.png"), 8, 6, 1);
    write_png(&dir.join("bg.png"), 6, 8, 1);
    let mut with_bg = cam("a", dir.join("a"));
    with_bg.background = Some(dir.join("bg.png"));
    let err = run(vec![with_bg]);
    assert!(matches!(err, FootageError::ImageSize { .. }), "{err}");
    assert!(err.to_string().contains("bg.png"), "{err}");
}
