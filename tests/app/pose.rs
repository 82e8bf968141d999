//! The Pose panel: Refine raises the match ratio from a perturbed pose.

use egui::accesskit::Role;
use egui_kittest::kittest::Queryable;
use voxarm::app::{Panel, pose};

use super::common::{doc, harness, project_copy, show_panel, wait_for_frame};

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
