//! The Calibrate panel: clicks through the view transform, delete, save, missing images.

use std::path::PathBuf;

use egui::pos2;
use egui_kittest::kittest::Queryable;
use voxarm::app::Panel;
use voxarm::engine::project::Project;

use super::common::{
    click_at, harness, project_copy, show_panel, studio_dir, wait_for_edit, wait_until,
};

/// Screen positions are f32 points: a round trip image px -> screen -> image px at a few
/// hundred px loses ~1e-4 px; a hundred times that is still far below a pixel.
const PIXEL_TOL_PX: f64 = 1e-2;

fn calibrate_harness(
    path: &std::path::Path,
) -> egui_kittest::Harness<'static, voxarm::app::WorkbenchApp> {
    let mut h = harness(path);
    show_panel(&mut h, Panel::Calibrate);
    h
}

#[test]
fn clicking_the_image_places_the_selected_point() {
    let mut harness = calibrate_harness(&studio_dir().join("project.json"));
    assert!(
        harness.state().doc.is_some(),
        "{}",
        harness.state().status.text
    );
    assert!(
        harness
            .query_by_label_contains("Cannot read the calibration image")
            .is_none(),
        "the studio's calibration image loads"
    );
    harness.get_by_label("corner_000").click();
    harness.run();
    assert_eq!(
        harness.state().calibrate.selected_point.as_deref(),
        Some("corner_000")
    );

    // Aim at where the current solve puts the corner, through the panel's view transform.
    let (wanted_px, screen, projected_px) = {
        let app = harness.state();
        let loaded = app.doc.as_ref().expect("project loaded");
        let report = loaded.calibration[0]
            .as_ref()
            .expect("the studio's clicks solve camera 0");
        let corner = loaded.target.point("corner_000").expect("cube corner");
        // A few px off the solve's projection, so the old click cannot pass for the new one
        // (and the snap has somewhere to go).
        let projected = report
            .camera
            .project(corner.in_world_cm)
            .expect("the corner is in front of the camera");
        let px = projected + glam::DVec2::new(2.25, -1.75);
        let screen = app.calibrate.screen_from_image() * pos2(px.x as f32, px.y as f32);
        // The view starts fitted into the window.
        assert!(
            (0.0..1200.0).contains(&screen.x) && (0.0..800.0).contains(&screen.y),
            "{screen:?}"
        );
        // What the panel will compute from that screen position (f32 rounding included).
        let back = app.calibrate.image_from_screen * screen;
        assert!((f64::from(back.x) - px.x).abs() < PIXEL_TOL_PX);
        assert!((f64::from(back.y) - px.y).abs() < PIXEL_TOL_PX);
        (px, screen, projected)
    };
    click_at(&mut harness, screen);
    // The solve runs off the UI thread: wait for it to land.
    wait_until(&mut harness, "the solve of the new click", |app| {
        app.doc.as_ref().is_some_and(|d| !d.is_solving(0))
    });

    let app = harness.state();
    let loaded = app.doc.as_ref().expect("project loaded");
    let cam = &loaded.project.cameras[0];
    let click = cam
        .correspondences
        .iter()
        .find(|c| c.point == "corner_000")
        .expect("corner_000 has a click");
    // Kept as made, and snapped onto the marker: near where the solve projects it.
    let made = click.clicked_px.expect("the click as made is kept");
    assert!((made[0] - wanted_px.x).abs() < PIXEL_TOL_PX, "{click:?}");
    assert!((made[1] - wanted_px.y).abs() < PIXEL_TOL_PX, "{click:?}");
    let snapped_off = (glam::DVec2::from(click.pixel_px) - projected_px).length();
    assert!(
        snapped_off < 1.5,
        "snapped {snapped_off} px from the marker: {click:?}"
    );
    assert_eq!(
        cam.correspondences
            .iter()
            .filter(|c| c.point == "corner_000")
            .count(),
        1,
        "a point has one click per camera"
    );
    // The camera was solved again from the new click.
    let report = loaded.calibration[0].as_ref().expect("still solvable");
    let p = report
        .points
        .iter()
        .find(|p| p.point == "corner_000")
        .expect("corner_000 in the report");
    assert_eq!(p.clicked_px, click.pixel_px);

    // Unsnap puts it back where it was clicked (one undoable edit).
    harness.get_by_label("Unsnap").click();
    wait_for_edit(&mut harness);
    let app = harness.state();
    let cam = &app.doc.as_ref().expect("loaded").project.cameras[0];
    let click = cam
        .correspondences
        .iter()
        .find(|c| c.point == "corner_000")
        .expect("still clicked");
    assert_eq!(Some(click.pixel_px), click.clicked_px, "{click:?}");
}

#[test]
fn delete_removes_a_click() {
    let mut harness = calibrate_harness(&studio_dir().join("project.json"));
    let before = harness
        .state()
        .doc
        .as_ref()
        .expect("loaded")
        .project
        .cameras[0]
        .correspondences
        .clone();
    harness
        .get_all_by_label("Delete")
        .next()
        .expect("a placed point has a Delete button")
        .click();
    wait_for_edit(&mut harness);
    let after = &harness
        .state()
        .doc
        .as_ref()
        .expect("loaded")
        .project
        .cameras[0]
        .correspondences;
    assert_eq!(after.len() + 1, before.len());
}

#[test]
fn a_missing_image_is_reported_in_words() {
    let dir = studio_dir();
    let mut project = Project::load(&dir.join("project.json")).expect("studio project");
    project.cameras[0].images.calibration = Some(PathBuf::from("images/no_such_file.png"));
    let path = dir.join("project_missing_image.json");
    project.save(&path).expect("save the edited project");
    let harness = calibrate_harness(&path);
    assert!(
        harness
            .query_by_label_contains("Cannot read the calibration image")
            .is_some()
    );
}

#[test]
fn save_writes_the_edited_clicks_and_keeps_a_backup() {
    // A copy beside the original, so the image paths still resolve and the other tests keep
    // their project.
    let path = project_copy("project_save_test");
    let before = Project::load(&path).unwrap().cameras[0]
        .correspondences
        .len();
    let mut harness = calibrate_harness(&path);
    harness
        .get_all_by_label("Delete")
        .next()
        .expect("a placed point has a Delete button")
        .click();
    wait_for_edit(&mut harness);
    harness.get_by_label("Save").click();
    wait_for_edit(&mut harness);
    let saved = Project::load(&path).unwrap();
    assert_eq!(saved.cameras[0].correspondences.len() + 1, before);
    let backup = Project::load(&voxarm::engine::fsutil::backup_path(&path)).unwrap();
    assert_eq!(backup.cameras[0].correspondences.len(), before);
    assert!(
        harness.state().status.text.starts_with("saved"),
        "{}",
        harness.state().status.text
    );
}

/// A refined solve with distortion and leave-one-out residuals (~60 ms a camera) runs off
/// the UI thread: the edit returns before it lands, a result made stale by a later click is
/// dropped, and what lands is the solve of the clicks as they are.
#[test]
fn a_slow_solve_runs_off_the_ui_thread_and_lands_for_the_last_clicks() {
    use voxarm::app::Document;
    use voxarm::engine::calib::Method;
    let path = project_copy("slow_solve");
    let mut doc = Document::load(&path).expect("the studio project opens");
    let mut config = doc.project.calibration;
    config.method = Method::Refined;
    config.distortion = true;
    config.leave_one_out = true;
    doc.edit("solver", |p| p.calibration = config);
    doc.finish_solves();
    let moved_px = |doc: &mut Document, dx: f64| {
        doc.edit("click", |p| {
            p.cameras[1].correspondences[0].pixel_px[0] += dx;
        });
    };
    let generation = doc.frame_generation;
    moved_px(&mut doc, 0.7);
    assert!(
        doc.is_solving(1),
        "a refined solve lands within the edit's wait: it should take far longer"
    );
    moved_px(&mut doc, -1.9);
    doc.finish_solves();
    assert!(!doc.is_solving(1));
    assert!(
        doc.frame_generation > generation,
        "the new matrix moves the volume"
    );

    let mut expected = doc.project.clone();
    let report = expected
        .solve_camera(1, &doc.target, &config)
        .expect("the moved clicks still solve");
    assert_eq!(
        doc.project.cameras[1].image_from_world, expected.cameras[1].image_from_world,
        "the matrix is the solve of the last clicks"
    );
    let shown = doc.calibration[1].as_ref().expect("camera 1 solved");
    assert_eq!(shown.rms_px, report.rms_px);
}

/// A project with board pictures but no lens: the panel's lens solve runs as a job, lands
/// as one undoable edit, and the cameras are then placed by PnP.
#[test]
fn the_lens_solve_from_board_pictures_lands_as_one_undoable_edit() {
    use voxarm::engine::calib::Method;
    let path = project_copy("lens_solve");
    let mut harness = calibrate_harness(&path);
    assert!(
        super::common::doc(&harness)
            .project
            .cameras
            .iter()
            .all(|c| c.intrinsics.is_none() && c.images.board.is_some()),
        "the studio writes board pictures, no lens"
    );
    harness.get_by_label("Lens from board pictures").click();
    harness.run();
    // The board editor shows the studio's board.
    harness.get_by_label("ChArUco");
    harness
        .get_by_label("Solve 4 lenses from their board pictures")
        .click();
    harness.run();
    wait_until(&mut harness, "the lens solve", |app| {
        app.doc
            .as_ref()
            .is_some_and(|d| d.project.cameras.iter().all(|c| c.intrinsics.is_some()))
    });
    let d = super::common::doc(&harness);
    for cam in &d.project.cameras {
        let lens = cam.intrinsics.unwrap();
        assert!(
            lens.images >= 12 && lens.rms_px < 0.15,
            "{}: {lens:?}",
            cam.name
        );
    }
    assert!(
        harness
            .query_by_label_contains("above: 16 of 16 pictures, RMS")
            .is_some(),
        "the report says how each camera went"
    );
    let mut project = d.project.clone();
    let (target, config) = (d.target.clone(), d.project.calibration);
    for report in project.solve_cameras(&target, &config) {
        assert_eq!(report.unwrap().method, Method::Pnp, "placed from the lens");
    }
    harness.get_by_label("Undo").click();
    harness.run();
    assert!(
        super::common::doc(&harness)
            .project
            .cameras
            .iter()
            .all(|c| c.intrinsics.is_none()),
        "one undo takes every lens back"
    );
}
