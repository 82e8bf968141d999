//! The Silhouettes panel: a threshold change reaches the masks (and the volume).

use egui::accesskit::Role;
use egui_kittest::kittest::Queryable;
use voxarm::app::{Panel, WorkbenchApp};
use voxarm::engine::silhouette::{SilhouetteMode, Threshold};

use super::common::{doc, harness, project_copy, show_panel, wait_for_frame};

fn mask_pixels(app: &WorkbenchApp) -> Vec<usize> {
    app.frame_data
        .as_ref()
        .expect("a processed frame")
        .masks
        .iter()
        .map(|m| m.carve.count())
        .collect()
}

fn hull_voxels(app: &WorkbenchApp) -> usize {
    let data = app.frame_data.as_ref().expect("a processed frame");
    data.hull
        .as_ref()
        .map_or(0, voxarm::engine::carve::Hull::count)
}

#[test]
fn moving_the_threshold_slider_changes_the_masks() {
    let path = project_copy("project_silhouette_test");
    let mut harness = harness(&path);
    show_panel(&mut harness, Panel::Silhouettes);
    wait_for_frame(&mut harness);
    assert_eq!(
        doc(&harness).project.silhouette.mode,
        SilhouetteMode::SkinAndForeground
    );
    // Whole-person masks: the background difference alone decides.
    harness.get_by_label("Mode").click();
    harness.run();
    harness.get_by_label("Background difference").click();
    harness.run();
    assert_eq!(
        doc(&harness).project.silhouette.mode,
        SilhouetteMode::Difference
    );
    harness
        .get_by_label("Threshold from the image noise (auto)")
        .click();
    harness.run();
    wait_for_frame(&mut harness);
    let low = mask_pixels(harness.state());
    let low_hull = hull_voxels(harness.state());
    let threshold = harness.get_by_role_and_label(Role::Slider, "Threshold (levels)");
    // Past the contrast of the darker clothes against the blue room: the masks shrink.
    threshold.set_value_accesskit(120.0);
    harness.run();
    assert_eq!(
        doc(&harness).project.silhouette.difference.threshold,
        Threshold::Levels(120.0)
    );
    wait_for_frame(&mut harness);
    let high = mask_pixels(harness.state());
    for (c, (l, h)) in low.iter().zip(&high).enumerate() {
        assert!(h < l, "camera {c}: {h} px at 120 levels vs {l} px at 20");
    }
    // The volume followed: smaller silhouettes carve a smaller hull.
    let high_hull = hull_voxels(harness.state());
    assert!(
        high_hull < low_hull,
        "{high_hull} voxels at 120 levels vs {low_hull} at 20"
    );
    // Undo brings the previous masks back.
    harness.get_by_label("Undo").click();
    harness.run();
    wait_for_frame(&mut harness);
    assert_eq!(mask_pixels(harness.state()), low);
}
