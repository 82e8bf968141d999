//! The shell: undo/redo of edits, the autosave and its restore offer, Save As, a frame with a
//! bad camera image.

use std::path::Path;

use egui_kittest::kittest::Queryable;
use image::RgbImage;
use voxarm::app::document::autosave_path;
use voxarm::app::{Panel, WorkbenchApp};
use voxarm::engine::fault::{Fault, FaultKind};
use voxarm::engine::pipeline::{CameraImage, camera_image_path};
use voxarm::engine::project::Project;

use super::common::{
    click_at, doc, harness, project_copy, show_panel, studio_dir, wait_for_frame, wait_until,
};

fn click_of(app: &WorkbenchApp, point: &str) -> Option<[f64; 2]> {
    app.doc.as_ref()?.project.cameras[0]
        .correspondences
        .iter()
        .find(|c| c.point == point)
        .map(|c| c.pixel_px)
}

#[test]
fn undo_restores_the_previous_click_and_redo_brings_the_new_one_back() {
    let path = project_copy("project_undo_test");
    let mut harness = harness(&path);
    show_panel(&mut harness, Panel::Calibrate);
    let point = "corner_000";
    let before = click_of(harness.state(), point).expect("the studio clicked corner_000");
    harness.get_by_label(point).click();
    harness.run();
    // Click 6 px right of the old click, through the view transform.
    let screen = {
        let app = harness.state();
        app.calibrate.screen_from_image() * egui::pos2(before[0] as f32 + 6.0, before[1] as f32)
    };
    click_at(&mut harness, screen);
    let moved = click_of(harness.state(), point).expect("still clicked");
    assert!(
        (moved[0] - before[0] - 6.0).abs() < 0.01,
        "{moved:?} vs {before:?}"
    );
    assert!(doc(&harness).can_undo());

    harness.get_by_label("Undo").click();
    harness.run();
    assert_eq!(click_of(harness.state(), point), Some(before));
    // The solve follows the undone click, once it lands (it runs off the UI thread).
    wait_until(&mut harness, "the solve of the undone click", |app| {
        app.doc.as_ref().is_some_and(|d| !d.is_solving(0))
    });
    let report = doc(&harness).calibration[0].as_ref().expect("solvable");
    let p = report
        .points
        .iter()
        .find(|p| p.point == point)
        .expect("in the report");
    assert_eq!(p.clicked_px, before);

    harness.get_by_label("Redo").click();
    harness.run();
    assert_eq!(click_of(harness.state(), point), Some(moved));
}

#[test]
fn a_threshold_drag_is_one_undo_step() {
    let path = project_copy("project_undo_merge_test");
    let mut harness = harness(&path);
    let app = harness.state_mut();
    let doc = app.doc.as_mut().expect("open");
    for t in [10.0, 11.0, 12.0, 13.0] {
        doc.edit("silhouette Linked threshold", |p| {
            p.silhouette.difference.threshold = voxarm::engine::silhouette::Threshold::Levels(t);
        });
    }
    assert!(doc.undo());
    assert!(
        !doc.can_undo(),
        "the four edits of one drag merge into one step"
    );
    assert_eq!(
        doc.project,
        Project::load(&path)
            .map(|mut p| {
                // The loaded document holds the matrices solved from the clicks.
                for (a, b) in p.cameras.iter_mut().zip(&doc.project.cameras) {
                    a.image_from_world = b.image_from_world;
                }
                p
            })
            .expect("reload")
    );
}

#[test]
fn an_unsaved_edit_survives_a_crash_through_the_autosave() {
    let path = project_copy("project_autosave_test");
    {
        let mut harness = harness(&path);
        show_panel(&mut harness, Panel::Calibrate);
        harness
            .get_all_by_label("Delete")
            .next()
            .expect("a placed point has a Delete button")
            .click();
        harness.run();
        let app = harness.state_mut();
        let doc = app.doc.as_mut().expect("open");
        assert!(doc.is_dirty());
        doc.autosave().expect("autosave writes");
        // The harness is dropped without saving: the crash.
    }
    assert!(autosave_path(&path).exists());
    let on_disk = Project::load(&path).expect("the project file is untouched");
    let mut harness = harness(&path);
    assert!(doc(&harness).restore_offer.is_some());
    harness.get_by_label("Restore them").click();
    harness.run();
    let restored = &doc(&harness).project;
    assert_eq!(
        restored.cameras[0].correspondences.len() + 1,
        on_disk.cameras[0].correspondences.len(),
        "the deleted click is deleted again"
    );
    // Saving makes the autosave obsolete.
    harness.get_by_label("Save").click();
    harness.run();
    assert!(!autosave_path(&path).exists());
    assert!(harness.query_by_label("Restore them").is_none());
}

#[test]
fn save_as_elsewhere_keeps_the_images_reachable() {
    let path = project_copy("project_save_as_test");
    let mut harness = harness(&path);
    let other = std::env::temp_dir().join(format!("voxarm-save-as-{}", std::process::id()));
    std::fs::create_dir_all(&other).expect("temp folder");
    let target = other.join("moved.json");
    harness.state_mut().save_as(&target);
    harness.run();
    assert_eq!(
        doc(&harness).path,
        target,
        "{}",
        harness.state().status.text
    );
    // The moved project still finds its frames: the worker carves frame 0 from it.
    wait_for_frame(&mut harness);
    let data = harness.state().frame_data.as_ref().expect("processed");
    assert!(data.hull.as_ref().is_ok_and(|h| h.count() > 0));
    let reopened = Project::load(&target).expect("saved");
    assert!(
        reopened.cameras[0]
            .images
            .frames
            .as_deref()
            .is_some_and(|f| std::path::Path::new(f).is_absolute())
    );
}

#[test]
fn looking_at_every_panel_edits_nothing() {
    let mut harness = harness(&super::common::studio_dir().join("project.json"));
    for panel in Panel::ALL {
        show_panel(&mut harness, panel);
        wait_for_frame(&mut harness);
        harness.run();
        let d = doc(&harness);
        let on_disk = Project::load(&d.path).expect("reload");
        assert!(
            !d.is_dirty(),
            "showing {panel:?} changed the project: {:?} vs {:?}",
            d.project.initial_pose,
            on_disk.initial_pose
        );
        assert!(!d.can_undo(), "showing {panel:?} recorded an edit");
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("make the folder");
    for entry in std::fs::read_dir(from).expect("read the folder").flatten() {
        let target = to.join(entry.file_name());
        if entry.path().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).expect("copy a file");
        }
    }
}

#[test]
fn a_black_frame_is_carved_from_the_other_cameras_and_said_in_the_status_bar() {
    // A copy of the studio where camera 0 dropped frame 0: a black image.
    let dir = std::env::temp_dir().join(format!("voxarm-app-fault-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    copy_dir(studio_dir(), &dir);
    let path = dir.join("project.json");
    let _ = std::fs::remove_file(autosave_path(&path));
    let project = Project::load(&path).expect("the studio project");
    let name = project.cameras[0].name.clone();
    let file = camera_image_path(&path, &project.cameras[0].images, CameraImage::Frame(0))
        .expect("camera 0 has frames");
    let [w, h] = project.cameras[0].image_size_px;
    RgbImage::new(w, h)
        .save(&file)
        .expect("write the black frame");
    let mut harness = harness(&path);
    wait_for_frame(&mut harness);
    let app = harness.state();
    let data = app.frame_data.as_ref().expect("processed");
    assert_eq!(
        data.faults,
        vec![Fault::new(name.clone(), FaultKind::Black)]
    );
    assert!(
        data.hull.as_ref().is_ok_and(|h| h.count() > 0),
        "{:?}",
        data.hull.as_ref().err()
    );
    let note = app.frame_error.clone().unwrap_or_default();
    assert!(
        note.contains(&format!("carved without {name}: black")),
        "{note}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_overview_says_what_to_do_next_and_opens_that_panel() {
    let path = project_copy("project_overview_test");
    let mut harness = harness(&path);
    wait_for_frame(&mut harness);
    harness.run();
    assert_eq!(
        harness.state().panel,
        Panel::Overview,
        "a newcomer lands here"
    );
    // The studio project is calibrated, carved and posed: tracking is what is left.
    assert!(
        harness
            .query_by_label_contains("Next: track the sequence")
            .is_some(),
        "the next step is named"
    );
    assert_eq!(
        harness.query_all_by_label("done").count(),
        3,
        "calibrated, carved, posed"
    );
    assert_eq!(harness.query_all_by_label("to do").count(), 1);
    harness.get_by_label("Open Track").click();
    harness.run();
    assert_eq!(harness.state().panel, Panel::Track);
}
