use super::*;
use approx::assert_relative_eq;
use glam::DVec3;

use crate::engine::camera::Camera;
use crate::engine::project::frame_path;

/// A scratch folder removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("voxarm-mb-{tag}-{}", std::process::id()));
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

/// A camera 0.6 m from the origin on +Z looking down, as a par line (world in metres).
fn par_line(image: &str, tx_m: f64) -> String {
    // R turns the world upside down about X so the camera looks along -Z.
    format!("{image} 600 0 32 0 600 24 0 0 1  1 0 0 0 -1 0 0 0 -1  {tx_m} 0 0.6",)
}

fn write_png(path: &Path, w: u32, h: u32) {
    RgbImage::from_pixel(w, h, image::Rgb([0, 0, 0]))
        .save(path)
        .unwrap();
}

#[test]
fn a_data_set_folder_becomes_a_calibrated_project_in_centimetres() {
    let s = Scratch::new("import");
    write_png(&s.0.join("toy0001.png"), 64, 48);
    write_png(&s.0.join("toy0002.png"), 64, 48);
    let par = format!(
        "2\n{}\n{}\n",
        par_line("toy0001.png", 0.0),
        par_line("toy0002.png", 0.05)
    );
    std::fs::write(s.0.join("toy_par.txt"), par).unwrap();
    let project_path = s.0.join("project.json");
    let project = import_dir(&s.0, &project_path).unwrap();
    assert_eq!(project.name, "toy");
    assert_eq!(project.cameras.len(), 2);
    let pc = &project.cameras[1];
    assert_eq!(pc.name, "toy0002");
    assert_eq!(pc.image_size_px, [64, 48]);
    assert!(pc.correspondences.is_empty());
    let frames = pc.images.frames.as_deref().unwrap();
    assert_eq!(frames, "toy0002.png", "inside the project folder: relative");
    assert_eq!(frame_path(frames, 0), frames);

    // A point 2 cm right of and 3 cm above the origin, projected through the published
    // metre matrix and through the imported camera.
    let parsed = parse_par(
        &std::fs::read_to_string(s.0.join("toy_par.txt")).unwrap(),
        Path::new("p"),
    )
    .unwrap();
    let p_m = parsed[1].image_from_world_m();
    let h = p_m * nalgebra::Vector4::new(0.02, 0.0, 0.03, 1.0);
    let cam: Camera = pc.camera().unwrap();
    let px = cam.project(DVec3::new(2.0, 0.0, 3.0)).unwrap();
    assert_relative_eq!(px.x, h.x / h.z, epsilon = 1e-9);
    assert_relative_eq!(px.y, h.y / h.z, epsilon = 1e-9);
    assert_relative_eq!(
        cam.center_in_world(),
        DVec3::new(-5.0, 0.0, 60.0),
        epsilon = 1e-9
    );
}

#[test]
fn parse_errors_name_the_line_and_the_fault() {
    let p = Path::new("x_par.txt");
    let ok = par_line("a.png", 0.0);
    let err = parse_par(&format!("2\n{ok}\n"), p).unwrap_err();
    assert!(
        matches!(
            err,
            ImportError::CountMismatch {
                declared: 2,
                found: 1,
                ..
            }
        ),
        "{err}"
    );
    let short = ok.rsplit_once(' ').unwrap().0.to_string();
    let err = parse_par(&format!("2\n{ok}\n{short}\n"), p).unwrap_err();
    assert!(
        matches!(
            err,
            ImportError::ValueCount {
                line: 3,
                expected: 22,
                found: 21,
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("x_par.txt:3"), "{err}");
    let err = parse_par(&format!("1\n{}\n", ok.replace(" 600 ", " 6o0 ")), p).unwrap_err();
    assert!(
        matches!(&err, ImportError::NotANumber { line: 2, token, .. } if token == "6o0"),
        "{err}"
    );
    let err = parse_par(&format!("1\n\n{}\n", ok.replace("0.6", "NaN")), p).unwrap_err();
    assert!(
        matches!(err, ImportError::NonFinite { line: 3, .. }),
        "{err}"
    );
    let err = parse_par(&format!("two\n{ok}\n"), p).unwrap_err();
    assert!(
        matches!(err, ImportError::BadCountLine { line: 1, .. }),
        "{err}"
    );
    assert!(matches!(
        parse_par("", p),
        Err(ImportError::BadCountLine { .. })
    ));
}

#[test]
fn a_singular_camera_or_a_missing_image_is_refused() {
    let s = Scratch::new("bad");
    write_png(&s.0.join("a.png"), 8, 8);
    let singular = "a.png 600 0 32 0 600 24 0 0 0  1 0 0 0 1 0 0 0 1  0 0 0.6";
    std::fs::write(s.0.join("s_par.txt"), format!("# comment\n1\n{singular}\n")).unwrap();
    let err = import_dir(&s.0, &s.0.join("p.json")).unwrap_err();
    assert!(
        matches!(&err, ImportError::Singular { line: 3, camera, .. } if camera == "a"),
        "{err}"
    );
    std::fs::write(
        s.0.join("s_par.txt"),
        format!("1\n{}\n", par_line("gone.png", 0.0)),
    )
    .unwrap();
    let err = import_dir(&s.0, &s.0.join("p.json")).unwrap_err();
    assert!(
        matches!(&err, ImportError::MissingImage { camera, .. } if camera == "gone"),
        "{err}"
    );
    std::fs::write(s.0.join("t_par.txt"), "0\n").unwrap();
    assert!(matches!(
        import_dir(&s.0, &s.0.join("p.json")),
        Err(ImportError::SeveralParFiles { .. })
    ));
    let empty = Scratch::new("empty");
    assert!(matches!(
        import_dir(&empty.0, &empty.0.join("p.json")),
        Err(ImportError::NoParFile { .. })
    ));
}

#[test]
fn the_good_silhouette_list_gives_camera_names() {
    let s = Scratch::new("good");
    assert_eq!(good_silhouettes(&s.0).unwrap(), None);
    std::fs::write(
        s.0.join("toy_good_silhouette_images.txt"),
        "toy0001.png\ntoy0003.png\n",
    )
    .unwrap();
    assert_eq!(
        good_silhouettes(&s.0).unwrap(),
        Some(vec!["toy0001".to_string(), "toy0003".to_string()])
    );
}

#[test]
fn the_recipe_thresholds_then_closes_with_a_net_growth() {
    // A bright 40 x 40 square with a 4 px dark crack down its middle, on black.
    let image = RgbImage::from_fn(100, 100, |x, y| {
        let inside = (30..70).contains(&x) && (30..70).contains(&y);
        let crack = (48..52).contains(&x);
        if inside && !crack {
            image::Rgb([200, 200, 190])
        } else if inside {
            image::Rgb([20, 20, 20])
        } else {
            image::Rgb([10, 10, 10])
        }
    });
    let recipe = SilhouetteRecipe::default();
    let mask = silhouette(&image, &recipe);
    // Dilating by 10 then eroding by 7 closes the crack and grows the square by 3 px a side.
    assert!(mask.get(50, 50), "the crack is closed");
    let grow = usize::from(recipe.dilate_px - recipe.erode_px);
    assert!(mask.get(30 - grow, 50) && !mask.get(30 - grow - 1, 50));
    assert!(mask.get(69 + grow, 50) && !mask.get(69 + grow + 1, 50));
    // Just under the threshold everything is background.
    let dark = RgbImage::from_pixel(20, 20, image::Rgb([48, 48, 48]));
    assert_eq!(silhouette(&dark, &recipe).count(), 0);
    let max_channel = SilhouetteRecipe {
        brightness: Brightness::MaxChannel,
        ..recipe
    };
    let red = RgbImage::from_pixel(20, 20, image::Rgb([120, 0, 0]));
    assert_eq!(silhouette(&red, &recipe).count(), 0, "luminance 0.14");
    assert_eq!(
        silhouette(&red, &max_channel).count(),
        400,
        "max channel 0.47"
    );
}

#[test]
fn written_par_files_read_back_exactly() {
    let text = format!(
        "2\n{}\n{}\n",
        par_line("a.png", 0.0),
        par_line("b.png", 0.05)
    );
    let cams = parse_par(&text, Path::new("x_par.txt")).unwrap();
    let mut odd = cams.clone();
    odd[1].k[(0, 1)] = 1.0 / 3.0; // a value that needs all 17 digits
    odd[1].camera_from_world_translation_m.x = -1e-12;
    let back = parse_par(&write_par(&odd), Path::new("y_par.txt")).unwrap();
    assert_eq!(back, odd);
}
