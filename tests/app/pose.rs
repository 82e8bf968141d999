//! The Pose panel: Refine raises the match ratio from a perturbed pose; Auto finds the pose
//! of a frame from its volume alone, as one undoable edit; joints clicked in two cameras'
//! images set the pose.

use egui::accesskit::Role;
use egui_kittest::kittest::Queryable;
use glam::DVec3;
use voxarm::app::{Panel, WorkbenchApp, pose};
use voxarm::engine::track::joints_of;

use super::common::{
    STUDIO_FRAMES, click_at, doc, harness, harness_on, project_copy, show_panel, wait_for_edit,
    wait_for_frame, wait_until,
};

fn combined(h: &egui_kittest::Harness<'_, voxarm::app::WorkbenchApp>) -> f64 {
    let app = h.state();
    let d = app.doc.as_ref().expect("open");
    pose::current_match(&d.project, app.frame_data.as_ref())
        .expect("a pose and a volume")
        .combined
}

#[test]
fn refine_raises_the_match_ratio_from_a_perturbed_pose() {
    let path = project_copy("project_pose_test");
    let mut harness = harness(&path);
    show_panel(&mut harness, Panel::Pose);
    wait_for_frame(&mut harness);
    let truth = doc(&harness)
        .project
        .initial_pose
        .expect("the studio writes the true first pose");
    let at_truth = combined(&harness);
    assert!(at_truth > doc(&harness).project.fit.threshold, "{at_truth}");
    // Bend both elbows away from the truth through their sliders.
    for (label, delta) in [("L elbow flexion", 20.0), ("R elbow flexion", 20.0)] {
        let i = if label.starts_with('L') { 3 } else { 7 };
        let value = truth.params_deg[i] + delta;
        harness
            .get_by_role_and_label(Role::Slider, label)
            .set_value_accesskit(value);
        harness.run();
    }
    let perturbed = doc(&harness).project.initial_pose.expect("pose");
    assert!((perturbed.params_deg[3] - truth.params_deg[3] - 20.0).abs() < 0.51);
    let off = combined(&harness);
    assert!(off < at_truth - 0.05, "perturbed {off} vs true {at_truth}");

    harness.get_by_label("Refine").click();
    harness.run();
    let refined = combined(&harness);
    assert!(refined > off + 0.05, "refined {refined} vs perturbed {off}");
    let p = doc(&harness).project.initial_pose.expect("pose");
    // Back to within a few fit steps of the true elbows (1 deg steps; a voxel at the wrist
    // is ~4 deg of elbow).
    for i in [3, 7] {
        assert!(
            (p.params_deg[i] - truth.params_deg[i]).abs() < 6.0,
            "param {i}: {} vs true {}",
            p.params_deg[i],
            truth.params_deg[i]
        );
    }
    // Every part matches again, and the bars say so.
    let app = harness.state();
    let d = app.doc.as_ref().expect("open");
    let result = pose::current_match(&d.project, app.frame_data.as_ref()).expect("match");
    assert!(!result.low_match, "{:?}", result.ratios);
    assert!(harness.query_by_label_contains("below threshold").is_none());
}

/// The target for the automatic pose: every shoulder, elbow and wrist within this of
/// the truth (cm), as the engine's own test of it holds.
const AUTO_TARGET_CM: f64 = 5.0;

#[test]
fn auto_finds_the_pose_of_another_frame_and_undo_restores_the_previous_one() {
    let path = project_copy("project_auto_pose_test");
    let mut harness = harness(&path);
    show_panel(&mut harness, Panel::Pose);
    // The last frame: the right arm has moved ~50 degrees from the first frame's pose, so
    // the pose found cannot be the one the project starts with.
    let frame = STUDIO_FRAMES - 1;
    harness.state_mut().timeline.frame = frame;
    harness.run();
    wait_for_frame(&mut harness);
    let before = doc(&harness)
        .project
        .initial_pose
        .expect("the studio writes the true first pose");
    assert_eq!(before.frame, 0);

    harness.get_by_label("Auto").click();
    // step, not run: the spinner repaints for as long as the job runs.
    harness.step();
    wait_until(&mut harness, "the automatic pose", |app: &WorkbenchApp| {
        app.pose.auto_job.is_none()
    });
    let status = harness.state().status.text.clone();
    let d = doc(&harness);
    let found = d.project.initial_pose.expect("a pose");
    assert_eq!(found.frame, frame, "status: {status}");
    assert!(
        status.contains(&format!("auto pose on frame {frame}")) && status.contains("confidence"),
        "{status}"
    );
    let truth = d.truth.as_ref().expect("the studio writes its truth");
    let t = truth
        .frames
        .iter()
        .find(|t| t.index == frame)
        .expect("the truth has every frame");
    let joints = joints_of(&d.project.model, &found.placement, &found.params_deg);
    let mut worst: f64 = 0.0;
    for (s, side) in ["left", "right"].iter().enumerate() {
        for (j, joint) in ["shoulder", "elbow", "wrist"].iter().enumerate() {
            let want = DVec3::from(t.joints_cm[&format!("{side}_{joint}")]);
            let error = DVec3::from(joints[s][j]).distance(want);
            assert!(error <= AUTO_TARGET_CM, "{side} {joint}: {error:.2} cm");
            worst = worst.max(error);
        }
    }
    println!("{status}; worst joint {worst:.2} cm from the truth");
    // The panel shows each arm's confidence of the pose now set.
    harness.run();
    assert!(harness.query_by_label("arm confidence").is_some());

    harness.get_by_label("Undo").click();
    harness.run();
    assert_eq!(doc(&harness).project.initial_pose, Some(before));
}

#[test]
fn auto_on_a_frame_without_a_hull_says_why_in_the_status_bar() {
    let path = project_copy("project_auto_no_hull_test");
    let mut harness = harness(&path);
    show_panel(&mut harness, Panel::Pose);
    wait_for_frame(&mut harness);
    let before = doc(&harness).project.initial_pose;
    // The frame as the worker reports one carved from too few cameras.
    if let Some(data) = harness.state_mut().frame_data.as_mut() {
        data.hull = Err("only 1 camera left".into());
    }
    // Lay the panel out without the ratios before clicking (the button moves up).
    harness.run();
    harness.get_by_label("Auto").click();
    harness.run();
    let app = harness.state();
    assert!(app.pose.auto_job.is_none(), "no job starts without a hull");
    assert!(
        app.status.text.contains("has no hull: only 1 camera left"),
        "{}",
        app.status.text
    );
    assert_eq!(doc(&harness).project.initial_pose, before);
}

/// Joints clicked at the truth's pixels (two cameras, each joint in its order) set the pose:
/// every joint back within this of the truth (cm). A click lands on a screen point, a
/// fraction of an image pixel at the fitted zoom: well under a centimetre; the model's fixed
/// bones and the studio's moving clavicles add about one.
const MARKED_TARGET_CM: f64 = 2.0;

#[test]
fn joints_clicked_in_two_cameras_set_the_pose_and_stay_in_the_project() {
    let path = project_copy("project_marks_test");
    // Tall enough that the side column shows the marking section without scrolling.
    let mut harness = harness_on(&path, [1400.0, 1300.0]);
    show_panel(&mut harness, Panel::Pose);
    wait_for_frame(&mut harness);
    // Start from a wrong pose, so the marks have something to correct.
    harness
        .get_by_role_and_label(Role::Slider, "L elbow flexion")
        .set_value_accesskit(90.0);
    harness.run();
    wait_for_edit(&mut harness);
    harness.get_by_label("Mark joints in the images").click();
    harness.run();
    let (truth, cameras) = {
        let d = doc(&harness);
        let t = d
            .truth
            .as_ref()
            .expect("the studio writes its truth")
            .frames[0]
            .clone();
        (t, d.project.solved_cameras().expect("calibrated"))
    };
    assert!(
        harness
            .query_by_label_contains("Pose from the marks")
            .is_some()
    );
    for (c, cam) in cameras.iter().enumerate().take(2) {
        harness.get_by_label(cam.name.as_str()).click();
        harness.run();
        assert_eq!(harness.state().pose.mark_camera, c);
        for (i, (side, joint)) in pose::MARK_ORDER.iter().enumerate() {
            // The panel moves on to the next joint after each click.
            assert_eq!(harness.state().pose.mark_joint, i);
            let point = DVec3::from(truth.joints_cm[&format!("{}_{}", side.name(), joint.name())]);
            let px = cam.project(point).expect("in front of the camera");
            let screen = harness.state().pose.image_from_screen.inverse()
                * egui::pos2(px.x as f32, px.y as f32);
            click_at(&mut harness, screen);
        }
    }
    let marks = doc(&harness)
        .project
        .pose_marks
        .clone()
        .expect("the marks are kept");
    assert!(marks.complete(), "{marks:?}");
    assert_eq!(marks.frame, Some(0));
    harness.get_by_label("Pose from the marks").click();
    harness.run();
    let status = harness.state().status.text.clone();
    assert!(
        status.contains("pose from the marks on frame 0"),
        "{status}"
    );
    let d = doc(&harness);
    let found = d.project.initial_pose.expect("a pose");
    let joints = joints_of(&d.project.model, &found.placement, &found.params_deg);
    for (s, side) in ["left", "right"].iter().enumerate() {
        for (j, joint) in ["shoulder", "elbow", "wrist"].iter().enumerate() {
            let want = DVec3::from(truth.joints_cm[&format!("{side}_{joint}")]);
            let error = DVec3::from(joints[s][j]).distance(want);
            assert!(
                error <= MARKED_TARGET_CM,
                "{side} {joint}: {error:.2} cm ({status})"
            );
        }
    }
    // Clear marks removes them; Undo brings them back.
    wait_for_edit(&mut harness);
    harness.get_by_label("Clear marks").click();
    harness.run();
    assert!(doc(&harness).project.pose_marks.is_none());
    harness.get_by_label("Undo").click();
    harness.run();
    assert_eq!(doc(&harness).project.pose_marks.as_ref(), Some(&marks));
    // Each mark is its own undo step: past the pose, one more Undo takes back only the last
    // click (the right wrist in the second camera).
    for _ in 0..2 {
        harness.get_by_label("Undo").click();
        harness.run();
    }
    let fewer = doc(&harness).project.pose_marks.clone().expect("marks");
    assert_eq!(fewer.joints.right.wrist.len(), 1, "{fewer:?}");
    assert_eq!(fewer.joints.right.elbow.len(), 2, "{fewer:?}");
}
