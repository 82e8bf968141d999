//! The Silhouettes panel: a threshold change reaches the masks (and the volume); boxes
//! dragged on skin and background learn a skin model; the skin-over-skin checkbox is undoable.

use egui::Pos2;
use egui::accesskit::Role;
use egui_kittest::kittest::Queryable;
use voxarm::app::{Panel, WorkbenchApp};
use voxarm::engine::mask::Mask;
use voxarm::engine::silhouette::{
    BACKGROUND_REJECTED_TARGET, MIN_SKIN_KEPT, SilhouetteMode, SkinModel, Threshold,
};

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

/// The largest square (side up to `max_px`, image px) of `mask` pixels, as its top-left
/// corner and side, or `None` when no 6 px square fits.
fn square_in(mask: &Mask, max_px: usize) -> Option<([usize; 2], usize)> {
    for side in (6..=max_px).rev().step_by(2) {
        for y in 0..mask.height().saturating_sub(side) {
            for x in 0..mask.width().saturating_sub(side) {
                if (y..y + side).all(|v| (x..x + side).all(|u| mask.get(u, v))) {
                    return Some(([x, y], side));
                }
            }
        }
    }
    None
}

/// A left drag over the images from `from` to `to` (screen points), a few moves long.
fn drag(harness: &mut egui_kittest::Harness<'_, WorkbenchApp>, from: Pos2, to: Pos2) {
    const STEPS: u16 = 5;
    harness.hover_at(from);
    harness.run();
    harness.drag_at(from);
    harness.run();
    for step in 1..=STEPS {
        harness.hover_at(from + (to - from) * (f32::from(step) / f32::from(STEPS)));
        harness.run();
    }
    harness.drop_at(to);
    harness.run();
}

#[test]
fn boxes_dragged_on_skin_and_background_learn_a_skin_model_that_undo_takes_back() {
    let path = project_copy("project_skin_learn_test");
    let mut harness = harness(&path);
    show_panel(&mut harness, Panel::Silhouettes);
    wait_for_frame(&mut harness);
    assert_eq!(
        doc(&harness).project.silhouette.skin_model,
        SkinModel::Box {}
    );
    let (skin_at, skin_px, size_px) = {
        let data = harness
            .state()
            .frame_data
            .as_ref()
            .expect("a processed frame");
        let m = &data.masks[0];
        let skin = m.skin.as_ref().unwrap_or(&m.carve);
        let Some(square) = square_in(skin, 20) else {
            panic!("camera 0 shows no patch of skin")
        };
        (square.0, square.1, [skin.width(), skin.height()])
    };
    let cell = harness.state().silhouettes.skin.cells[0];
    let screen = |p: [usize; 2]| {
        let scale = cell.width() / size_px[0] as f32;
        cell.min + egui::vec2(p[0] as f32, p[1] as f32) * scale
    };
    harness.get_by_label("skin").click();
    harness.run();
    drag(
        &mut harness,
        screen(skin_at),
        screen([skin_at[0] + skin_px, skin_at[1] + skin_px]),
    );
    // The studio's blue wall: the top-left corner of the image is never the person.
    harness.get_by_label("background").click();
    harness.run();
    drag(&mut harness, screen([4, 4]), screen([60, 40]));
    let boxes = harness.state().silhouettes.skin.boxes.clone();
    assert_eq!(boxes.len(), 2, "{boxes:?}");
    assert!(boxes[0].camera == 0 && !boxes[0].background && boxes[1].background);
    // The drawn box is where the skin is, within the rounding of one screen point to px.
    let slack = (size_px[0] as f32 / cell.width()).ceil() as u32 + 1;
    assert!(
        boxes[0].rect.x.abs_diff(skin_at[0] as u32) <= slack,
        "{boxes:?}"
    );

    harness.get_by_label("Learn skin model").click();
    harness.run();
    let SkinModel::Gaussian(model) = doc(&harness).project.silhouette.skin_model else {
        panic!(
            "no model learned: {:?}",
            harness.state().silhouettes.skin.learned
        )
    };
    // Skin is red-yellow: Cr above and Cb below neutral (128).
    assert!(model.mean[1] > 128.0 && model.mean[0] < 128.0, "{model:?}");
    let Some(Ok(learned)) = &harness.state().silhouettes.skin.learned else {
        panic!("no rates shown")
    };
    // A patch of the key's own skin against a blue wall: the targets are met.
    assert!(learned.rates.skin_kept >= MIN_SKIN_KEPT, "{learned:?}");
    assert!(learned.rates.background_rejected >= Some(BACKGROUND_REJECTED_TARGET));
    assert!(harness.query_by_label_contains("learned: keeps").is_some());
    wait_for_frame(&mut harness);
    assert!(mask_pixels(harness.state()).iter().any(|&n| n > 0));

    harness.get_by_label("Undo").click();
    harness.run();
    assert_eq!(
        doc(&harness).project.silhouette.skin_model,
        SkinModel::Box {}
    );
}

#[test]
fn the_skin_over_skin_checkbox_sets_the_project_and_undo_takes_it_back() {
    let path = project_copy("project_skin_on_skin_test");
    let mut harness = harness(&path);
    show_panel(&mut harness, Panel::Silhouettes);
    wait_for_frame(&mut harness);
    let on = |h: &egui_kittest::Harness<'_, WorkbenchApp>| {
        doc(h).project.silhouette.difference.skin_on_skin
    };
    assert!(
        !on(&harness),
        "off unless the background came from the take"
    );
    harness
        .get_by_label("Skin over skin-coloured background is foreground")
        .click();
    harness.run();
    assert!(on(&harness));
    // The studio's blue room has no skin-coloured pixel: the masks stay as they were.
    wait_for_frame(&mut harness);
    let with = mask_pixels(harness.state());
    harness.get_by_label("Undo").click();
    harness.run();
    assert!(!on(&harness));
    wait_for_frame(&mut harness);
    assert_eq!(mask_pixels(harness.state()), with);
}
