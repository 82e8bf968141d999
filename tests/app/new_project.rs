//! File > New project from footage: folders of frames become a project that opens.

use egui_kittest::kittest::Queryable;
use voxarm::app::WorkbenchApp;
use voxarm::engine::project::Project;

use super::common::{
    STUDIO_FRAMES, doc, harness, project_copy, studio_dir, wait_for_frame, wait_until,
};

fn open_window(harness: &mut egui_kittest::Harness<'_, WorkbenchApp>) {
    harness.get_by_label("File").click();
    harness.run();
    harness.get_by_label("New project from footage...").click();
    harness.run();
    assert!(harness.state().new_project.open);
}

#[test]
fn image_folders_become_a_new_project_that_opens() {
    let path = project_copy("project_new_from_footage");
    let mut harness = harness(&path);
    wait_for_frame(&mut harness);
    open_window(&mut harness);
    let studio = Project::load(&studio_dir().join("project.json")).unwrap();
    let out = studio_dir().join("from_footage");
    let _ = std::fs::remove_dir_all(&out);
    {
        let window = &mut harness.state_mut().new_project;
        for (row, cam) in window.rows.iter_mut().zip(&studio.cameras) {
            let folder = studio_dir().join("images").join(&cam.name);
            row.name = cam.name.clone();
            row.source = folder.display().to_string();
            row.background = folder.join("background.png").display().to_string();
            row.calibration = folder.join("calibration.png").display().to_string();
        }
        window.out = out.display().to_string();
        window.target = studio_dir().join("target.json").display().to_string();
    }
    // Each camera's first frame is previewed.
    wait_until(&mut harness, "the previews", |app| {
        let w = &app.new_project;
        w.rows
            .iter()
            .all(|r| w.preview_state(&r.source).as_deref() == Some("ready"))
    });
    harness.get_by_label("Create").click();
    // One step, not `run`: when the new project opens within it, its frame worker repaints
    // and `run` would fail for not settling (it did on a loaded machine).
    harness.step();
    let made = out.join("project.json");
    // Stepped by hand: the project opening starts the frame worker, which repaints until
    // its first frame is in.
    let start = std::time::Instant::now();
    while harness.state().doc.as_ref().is_none_or(|d| d.path != made) {
        assert!(
            start.elapsed().as_secs() < 120,
            "{}",
            harness.state().status.text
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
        harness.step();
    }
    // Not calibrated yet: the frame worker says so in words instead of carving.
    wait_until(&mut harness, "the frame worker's answer", |app| {
        app.frame_error.is_some()
    });
    let error = harness.state().frame_error.clone().unwrap_or_default();
    assert!(error.contains("voxarm calibrate"), "{error}");
    let project = &doc(&harness).project;
    assert_eq!(project.frame_count, STUDIO_FRAMES);
    assert_eq!(project.cameras.len(), studio.cameras.len());
    assert!(project.cameras.iter().all(|c| c.image_from_world.is_none()));
    assert!(project.target.is_some(), "the studio's cube target");
    assert!(!harness.state().new_project.open, "the window closes");
    assert_eq!(Project::load(&made).unwrap(), *project);
}

#[test]
fn a_folder_without_frames_is_reported_in_the_window() {
    let path = project_copy("project_new_bad_footage");
    let mut harness = harness(&path);
    wait_for_frame(&mut harness);
    open_window(&mut harness);
    let empty = studio_dir().join("no_frames_here");
    std::fs::create_dir_all(&empty).unwrap();
    {
        let window = &mut harness.state_mut().new_project;
        window.rows[0].source = empty.display().to_string();
        window.out = studio_dir().join("bad_footage").display().to_string();
    }
    harness.get_by_label("Create").click();
    harness.step();
    assert!(
        harness.state().new_project.job.is_some(),
        "Create starts the job"
    );
    wait_until(&mut harness, "the job", |app| app.new_project.job.is_none());
    let error = harness.state().new_project.error.clone().expect("an error");
    assert!(
        error.contains("no_frames_here") && error.contains("numbered"),
        "{error}"
    );
    assert!(
        harness
            .query_all_by_label_contains("holds no numbered image files")
            .count()
            >= 1,
        "the error is shown"
    );
    assert_eq!(doc(&harness).path, path, "the open project stays");
}
