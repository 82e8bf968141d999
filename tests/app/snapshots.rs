//! A rendered snapshot of each panel of the workbench on the small studio project (wgpu,
//! software adapter; `tests/snapshots/panel_*.png`, refreshed with `UPDATE_SNAPSHOTS=1`).
//!
//! Gated as `../shared/STACK.md` says: without a wgpu adapter these print
//! `SKIPPED: no wgpu adapter` and pass, unless `REQUIRE_GPU_TESTS=1` (CI installs the software
//! Vulkan driver and sets it).

use egui_kittest::kittest::Queryable;
use egui_kittest::{Harness, SnapshotOptions};
use voxarm::app::files::Recent;
use voxarm::app::viewport::Viewport;
use voxarm::app::{Panel, WorkbenchApp};

use super::common::{project_copy, show_panel, wait_for_frame, wait_until};

/// Pixels allowed to differ. The measured times the panels print ("carve 5.1 ms",
/// "12.0 ms per frame") are frozen before the snapshot ([`freeze_clock`]), so a run draws
/// the same pixels as the last; the slack only covers the software rasteriser's rounding.
/// One changed glyph moves about 50 px: two may differ.
const SLACK_PX: usize = 100;

/// Sets every measured time the panels print to a fixed value, so the snapshot does not
/// change with the machine's speed, and the test folder's process id in the status line to
/// a fixed one.
fn freeze_clock(app: &mut WorkbenchApp) {
    let pid = std::process::id().to_string();
    app.status.text = app.status.text.replace(&pid, "4242");
    if let Some(data) = &mut app.frame_data {
        data.silhouette_ms = 1.0;
        data.carve_ms = 2.0;
    }
    if let Some(result) = &mut app.track.result {
        for run in &mut result.runs {
            run.fit_ms = 3.0;
            run.filter_ms = 0.01;
            run.pipeline_ms = 4.0;
        }
    }
}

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
    if panel == Panel::Calibrate {
        // The board editor and the lens solve, open.
        harness.get_by_label("Lens from board pictures").click();
        harness.run();
    }
    if panel != Panel::Overview {
        assert!(
            panel == Panel::Calibrate || harness.state().volume.viewport.available(),
            "the snapshot harness has a GPU: the 3D view must be drawn"
        );
    }
    freeze_clock(harness.state_mut());
    harness.run();
    let options = SnapshotOptions::new().max_failed_pixels(SLACK_PX);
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
