//! Issue 15: lenses from board pictures, cameras placed by PnP from snapped clicks, the
//! checks, and the board pictures' bad inputs. Measured against the studio's truth.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use glam::DVec2;
use serde_json::Value;
use voxarm::engine::calib::board::{self, BoardSpec};
use voxarm::engine::project::Project;
use voxarm::engine::studio::truth::Truth;

use super::calib_formats::voxarm;
use voxarm::engine::studio::{self, StudioConfig};

fn render(name: &str, seed: u64) -> PathBuf {
    render_with(name, seed, 0.0)
}

fn render_with(name: &str, seed: u64, k1: f64) -> PathBuf {
    render_board(name, seed, k1, BoardSpec::default())
}

fn render_board(name: &str, seed: u64, k1: f64, board: BoardSpec) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxarm-test-lens-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = StudioConfig {
        frames: 1,
        seed,
        k1,
        board,
        ..StudioConfig::default()
    };
    studio::generate(&config, &dir, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn cameras(json: &Value) -> &Vec<Value> {
    json["cameras"].as_array().unwrap()
}

/// `voxarm intrinsics` then `voxarm calibrate`; returns the largest camera-centre error (cm).
fn board_then_pnp(dir: &Path) -> f64 {
    board_then_pnp_with(dir, 16)
}

/// The same, with at least `min_images` of each camera's 16 board pictures used.
fn board_then_pnp_with(dir: &Path, min_images: u64) -> f64 {
    let project = dir.join("project.json");
    let (code, lens) = voxarm(&["intrinsics", s(&project)]);
    assert_eq!(code, Some(0), "{lens}");
    for cam in cameras(&lens) {
        let images = cam["images"].as_u64().unwrap();
        assert!((min_images..=16).contains(&images), "{cam}");
        let rms = cam["rms_px"].as_f64().unwrap();
        let focal_err = cam["focal_err_px"].as_f64().unwrap();
        println!(
            "{}: board RMS {rms:.3} px, focal length {focal_err:.2} px off",
            cam["name"]
        );
        // Corners refined to a few hundredths of a pixel under 2 levels of noise.
        assert!(rms < 0.15, "{cam}");
        assert!(focal_err < 4.0, "{cam}");
    }
    let (code, solved) = voxarm(&["calibrate", s(&project)]);
    assert_eq!(code, Some(0), "{solved}");
    let mut worst: f64 = 0.0;
    for cam in cameras(&solved) {
        assert_eq!(cam["method"], "pnp", "{cam}");
        assert!(cam["snap"]["snapped"].as_u64().unwrap() >= 12, "{cam}");
        let rms = cam["rms_px"].as_f64().unwrap();
        let err = cam["center_err_cm"].as_f64().unwrap();
        println!(
            "{}: PnP RMS {rms:.3} px, centre {err:.2} cm off",
            cam["name"]
        );
        assert!(rms <= 1.0, "{cam}");
        worst = worst.max(err);
    }
    for check in solved["checks"].as_array().unwrap() {
        assert_eq!(check["ok"], true, "{check}");
    }
    // The snapped clicks against the true marker centres.
    let project = Project::load(&project).unwrap();
    let truth = Truth::load(&dir.join("truth.json")).unwrap();
    let target = project.load_target(&dir.join("project.json")).unwrap();
    for cam in &project.cameras {
        let t = truth.camera(&cam.name).unwrap().camera().unwrap();
        let (mut made, mut snapped, mut n) = (0.0, 0.0, 0.0);
        for c in &cam.correspondences {
            let want = t
                .project(target.point(&c.point).unwrap().in_world_cm)
                .unwrap();
            made += (DVec2::from(c.clicked_px.unwrap()) - want).length_squared();
            snapped += (DVec2::from(c.pixel_px) - want).length_squared();
            n += 1.0;
        }
        let (made, snapped) = ((made / n).sqrt(), (snapped / n).sqrt());
        println!(
            "{}: clicks {made:.2} px RMS from the true marker centres as made, {snapped:.2} px snapped",
            cam.name
        );
        assert!(snapped < made, "{}: {snapped} >= {made}", cam.name);
    }
    worst
}

#[test]
fn board_lenses_and_snapped_clicks_place_the_demo_cameras_within_a_centimetre() {
    let dir = render("demo", 1);
    let worst = board_then_pnp(&dir);
    println!("demo: the worst camera centre is {worst:.2} cm off (target 1 cm)");
    assert!(worst <= 1.0, "{worst}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn seed_7_through_the_board_route_and_the_dlt_route_stays_within_its_reported_uncertainty() {
    let dir = render("seed7", 7);
    let project = dir.join("project.json");
    // The DLT route first (no lens), clicks as made: the centre errors against the
    // reported uncertainty.
    let (code, dlt) = voxarm(&["calibrate", s(&project), "--no-snap"]);
    assert_eq!(code, Some(0), "{dlt}");
    for cam in cameras(&dlt) {
        let err = cam["center_err_cm"].as_f64().unwrap();
        let sigma = cam["center_sigma_cm"].as_f64().unwrap();
        println!(
            "{}: DLT centre {err:.2} cm off, reported +- {sigma:.2} cm",
            cam["name"]
        );
        assert_eq!(cam["method"], "dlt");
        assert!(err <= 3.0 * sigma, "{cam}");
    }
    let worst = board_then_pnp(&dir);
    println!("seed 7: the worst camera centre is {worst:.2} cm off (target 1 cm)");
    assert!(worst <= 1.0, "{worst}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_distorting_lens_is_measured_from_the_boards_and_the_cameras_still_land_within_a_centimetre() {
    let dir = render_with("k1", 1, -0.1);
    let (code, lens) = voxarm(&["intrinsics", s(&dir.join("project.json"))]);
    assert_eq!(code, Some(0), "{lens}");
    for cam in cameras(&lens) {
        let k1 = cam["k1"].as_f64().unwrap();
        println!("{}: k1 {k1:.4} (true -0.1)", cam["name"]);
        assert!((k1 + 0.1).abs() < 0.01, "{cam}");
    }
    // The whole route (solving the lenses again is harmless).
    let worst = board_then_pnp(&dir);
    println!("k1 -0.1: the worst camera centre is {worst:.2} cm off (target 1 cm)");
    assert!(worst <= 1.0, "{worst}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_charuco_board_with_a_distorting_lens_places_the_cameras_within_a_centimetre() {
    let dir = render_board("charuco", 1, -0.1, BoardSpec::charuco());
    let project = Project::load(&dir.join("project.json")).unwrap();
    assert_eq!(
        project.calibration.board,
        BoardSpec::charuco(),
        "the project names its board"
    );
    let (code, lens) = voxarm(&["intrinsics", s(&dir.join("project.json"))]);
    assert_eq!(code, Some(0), "{lens}");
    for cam in cameras(&lens) {
        let k1 = cam["k1"].as_f64().unwrap();
        println!("{}: ChArUco k1 {k1:.4} (true -0.1)", cam["name"]);
        assert!((k1 + 0.1).abs() < 0.01, "{cam}");
    }
    // A marker too small to read loses a board now and then; most are found.
    let worst = board_then_pnp_with(&dir, 12);
    println!("ChArUco, k1 -0.1: the worst camera centre is {worst:.2} cm off (target 1 cm)");
    assert!(worst <= 1.0, "{worst}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Where the studio held its board for each picture of camera `index`, and that camera.
fn board_truth(
    dir: &Path,
    spec: &BoardSpec,
    index: usize,
) -> (
    voxarm::engine::camera::Camera,
    Vec<studio::render::PlacedBoard>,
) {
    let project = Project::load(&dir.join("project.json")).unwrap();
    let truth = Truth::load(&dir.join("truth.json")).unwrap();
    let camera = truth
        .camera(&project.cameras[index].name)
        .unwrap()
        .camera()
        .unwrap();
    let poses = studio::boards::board_poses(&camera, spec, 16, 4, index);
    (camera, poses)
}

#[test]
fn charuco_corners_carry_the_boards_own_labels_even_with_half_the_board_hidden() {
    let spec = BoardSpec::charuco();
    let dir = render_board("charuco-labels", 4, 0.0, spec);
    let (camera, poses) = board_truth(&dir, &spec, 0);
    let (mut sum, mut n, mut found, mut half_found) = (0.0, 0usize, 0, 0);
    for (k, pose) in poses.iter().enumerate() {
        let path = dir.join(format!("images/front/boards/board_{k:03}.png"));
        let mut gray = image::open(&path).unwrap().to_luma8();
        let error_px = |c: &board::BoardCorner| {
            let [i, j] = c.grid;
            assert!(
                (0..9).contains(&i) && (0..6).contains(&j),
                "{path:?}: label {i},{j}"
            );
            let want = camera
                .project(pose.corner_in_world(i as u32, j as u32))
                .unwrap();
            (c.pixel_px - want).length()
        };
        let Ok(corners) = board::find_board(&gray, &spec) else {
            continue;
        };
        found += 1;
        for c in &corners {
            let e = error_px(c);
            assert!(
                e < 0.4,
                "{path:?}: corner {:?} {e:.3} px from the truth",
                c.grid
            );
            sum += e * e;
            n += 1;
        }
        // Paint over the board's left half: what is still found keeps its true labels
        // (a plain chessboard would be labelled from the first corner it sees).
        let middle = corners.iter().map(|c| c.pixel_px.x).sum::<f64>() / corners.len() as f64;
        for (x, _, p) in gray.enumerate_pixels_mut() {
            if f64::from(x) < middle {
                p.0 = [128];
            }
        }
        if let Ok(half) = board::find_board(&gray, &spec) {
            half_found += 1;
            assert!(half.len() < corners.len(), "{path:?}");
            for c in &half {
                // A wrong label is a square (15 px or more) off; the corners next to the
                // painted edge are pulled by it, the others are as precise as before.
                let e = error_px(c);
                let limit = if c.pixel_px.x > middle + 8.0 {
                    0.4
                } else {
                    3.0
                };
                assert!(
                    e < limit,
                    "{path:?}, half hidden: corner {:?} {e:.3} px off",
                    c.grid
                );
            }
        }
    }
    let rms = (sum / n as f64).sqrt();
    println!(
        "ChArUco: {found} of 16 boards found, corners {rms:.3} px RMS from the truth; {half_found} found again with half the board hidden"
    );
    assert!(found >= 12 && half_found >= 8, "{found} {half_found}");
    assert!(rms < 0.1, "{rms}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn board_pictures_without_a_board_or_of_another_size_are_named_and_too_few_is_an_error() {
    let dir = render("bad", 3);
    let project = dir.join("project.json");
    let boards = dir.join("front_boards");
    std::fs::create_dir_all(&boards).unwrap();
    let front = dir.join("images/front/boards");
    // Two real boards, the empty room (no board) and a picture of another size.
    for k in 0..2 {
        std::fs::copy(
            front.join(format!("board_{k:03}.png")),
            boards.join(format!("board_{k:03}.png")),
        )
        .unwrap();
    }
    std::fs::copy(
        dir.join("images/front/background.png"),
        boards.join("empty_room.png"),
    )
    .unwrap();
    image::RgbImage::new(320, 240)
        .save(boards.join("small.png"))
        .unwrap();
    let mut p: Value = serde_json::from_str(&std::fs::read_to_string(&project).unwrap()).unwrap();
    p["cameras"][0]["images"]["board"] = Value::from("front_boards");
    std::fs::write(&project, p.to_string()).unwrap();

    let (code, out) = voxarm(&["intrinsics", s(&project), "--camera", "front"]);
    assert_eq!(code, Some(2), "{out}");
    let cam = &cameras(&out)[0];
    let error = cam["error"].as_str().unwrap();
    assert!(error.contains("2 usable board images, 3 needed"), "{error}");
    let skipped = cam["skipped"].as_array().unwrap();
    let reason = |name: &str| {
        skipped
            .iter()
            .find(|s| s["image"] == name)
            .unwrap_or_else(|| panic!("{name} not skipped: {out}"))["reason"]
            .as_str()
            .unwrap()
            .to_string()
    };
    assert!(reason("empty_room.png").contains("no chessboard"), "{out}");
    assert!(reason("small.png").contains("320x240"), "{out}");
    // Nothing solved: the project keeps no lens for the camera.
    let after: Value = serde_json::from_str(&std::fs::read_to_string(&project).unwrap()).unwrap();
    assert!(after["cameras"][0].get("intrinsics").is_none());

    // A camera without board pictures says how to give them.
    let mut p = after;
    p["cameras"][1]["images"]
        .as_object_mut()
        .unwrap()
        .remove("board");
    std::fs::write(&project, p.to_string()).unwrap();
    let (code, out) = voxarm(&["intrinsics", s(&project), "--camera", "above"]);
    assert_eq!(code, Some(2), "{out}");
    assert!(
        cameras(&out)[0]["error"]
            .as_str()
            .unwrap()
            .contains("set images.board"),
        "{out}"
    );
    let (code, out) = voxarm(&["intrinsics", s(&project), "--camera", "nobody"]);
    assert_eq!(code, Some(1), "{out}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_workbench_demo_step_solves_every_lens_snaps_every_click_and_places_by_pnp() {
    let dir = render("demo-step", 2);
    let path = dir.join("project.json");
    let mut project = voxarm::engine::lens::solve_lenses_and_snap(&path).unwrap();
    assert_eq!(Project::load(&path).unwrap(), project, "saved as returned");
    for cam in &project.cameras {
        let lens = cam.intrinsics.expect("a lens from the board pictures");
        assert!(
            lens.images == 16 && lens.rms_px < 0.15,
            "{}: {lens:?}",
            cam.name
        );
        assert!(
            cam.correspondences.iter().all(|c| c.clicked_px.is_some()),
            "{}: every click looked at",
            cam.name
        );
        assert!(
            cam.correspondences
                .iter()
                .filter(|c| voxarm::engine::snap::is_snapped(c))
                .count()
                >= 12,
            "{}",
            cam.name
        );
    }
    let target = project.load_target(&path).unwrap();
    let config = project.calibration;
    for report in project.solve_cameras(&target, &config) {
        assert_eq!(report.unwrap().method, voxarm::engine::calib::Method::Pnp);
    }
    // Run again: nothing is snapped twice.
    let again = voxarm::engine::lens::solve_lenses_and_snap(&path).unwrap();
    for (a, b) in again.cameras.iter().zip(&project.cameras) {
        assert_eq!(a.correspondences, b.correspondences);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
