//! A rendered snapshot of each panel of the workbench on the small studio project (wgpu,
//! software adapter; `tests/snapshots/panel_*.png`, refreshed with `UPDATE_SNAPSHOTS=1`).
//!
//! Gated as `../shared/STACK.md` says: without a wgpu adapter these print
//! `SKIPPED: no wgpu adapter` and pass, unless `REQUIRE_GPU_TESTS=1` (CI installs the software
//! Vulkan driver and sets it).

use egui_kittest::{Harness, SnapshotOptions};
use voxarm::app::files::Recent;
use voxarm::app::viewport::Viewport;
use voxarm::app::{Panel, WorkbenchApp};

use super::common::{project_copy, show_panel, wait_for_frame, wait_until};

/// Pixels allowed to differ: the side panels print measured times ("carve 5.1 ms",
/// "12.0 ms/frame"), a line of small glyphs that changes from run to run (~100 px per
/// changed glyph pair); any change of layout, image, mask or 3D view moves far more.
const TIMING_TEXT_SLACK_PX: usize = 2500;

fn gpu_harness(panel: Panel) -> Option<Harness<'static, WorkbenchApp>> {
    let renderer = super::common::gpu_renderer()?;
    // Its own copy, so no other test's edit or autosave shows.
    let path = project_copy(&format!("project_snapshot_{}", panel.name()));
    let mut harness = Harness::builder()
        .with_size([1400.0, 860.0])
        .renderer(renderer)
        .build_eframe(move |cc| {
            let mut app = WorkbenchApp::new(
                Viewport::new(cc.wgpu_render_state.as_ref()),
                Recent::default(),
            );
            app.open_path(&path);
            app
        });
    harness.run();
    Some(harness)
}

fn snapshot_of(panel: Panel) {
    let Some(mut harness) = gpu_harness(panel) else {
        return;
    };
    show_panel(&mut harness, panel);
    wait_for_frame(&mut harness);
    if panel == Panel::Track {
        let app = harness.state_mut();
        if let Some(doc) = &app.doc {
            app.track.start(doc);
        }
        wait_until(&mut harness, "tracking", |app: &WorkbenchApp| {
            app.track.job.is_none() && app.track.result.is_some()
        });
    }
    if panel != Panel::Overview {
        assert!(
            panel == Panel::Calibrate || harness.state().volume.viewport.available(),
            "the snapshot harness has a GPU: the 3D view must be drawn"
        );
    }
    harness.run();
    let options = SnapshotOptions::new().max_failed_pixels(TIMING_TEXT_SLACK_PX);
    harness.snapshot_options(format!("panel_{}", panel.name().to_lowercase()), &options);
}

#[test]
fn snapshot_overview() {
    snapshot_of(Panel::Overview);
}

#[test]
fn snapshot_calibrate() {
    snapshot_of(Panel::Calibrate);
}

#[test]
fn snapshot_silhouettes() {
    snapshot_of(Panel::Silhouettes);
}

#[test]
fn snapshot_volume() {
    snapshot_of(Panel::Volume);
}

#[test]
fn snapshot_pose() {
    snapshot_of(Panel::Pose);
}

#[test]
fn snapshot_track() {
    snapshot_of(Panel::Track);
}
