//! What the UI tests share: one small studio render, harness builders, waiting for the
//! frame worker.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use egui::{Modifiers, PointerButton};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use voxarm::app::{Document, Panel, WorkbenchApp};
use voxarm::engine::studio::{self, StudioConfig};

/// Frames of the shared studio render: enough for the filter to warm up over a gesture's
/// start, few enough to render in about a second.
pub const STUDIO_FRAMES: usize = 12;
/// The frame worker and tracking jobs finish in well under a second here; this only bounds
/// a hang.
const WAIT_LIMIT: Duration = Duration::from_secs(120);

/// One studio render (4 cameras) shared by the tests of this binary.
pub fn studio_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("voxarm-app-tests-{}", std::process::id()));
        let config = StudioConfig {
            frames: STUDIO_FRAMES,
            ..Default::default()
        };
        studio::generate(&config, &dir, &|_, _| {}, &AtomicBool::new(false))
            .expect("the studio renders a small project");
        dir
    })
}

/// A copy of the studio project under a new name beside it (image paths still resolve), so
/// a test can edit and save without touching the others' project.
pub fn project_copy(name: &str) -> PathBuf {
    let path = studio_dir().join(format!("{name}.json"));
    std::fs::copy(studio_dir().join("project.json"), &path).expect("copy the project");
    let _ = std::fs::remove_file(voxarm::app::document::autosave_path(&path));
    path
}

pub fn harness_on(project: &Path, size: [f32; 2]) -> Harness<'static, WorkbenchApp> {
    let path = project.to_path_buf();
    let mut harness = Harness::builder()
        .with_size(size)
        .build_eframe(move |_cc| WorkbenchApp::open(&path));
    harness.run();
    harness
}

pub fn harness(project: &Path) -> Harness<'static, WorkbenchApp> {
    harness_on(project, [1400.0, 860.0])
}

pub fn show_panel(harness: &mut Harness<'_, WorkbenchApp>, panel: Panel) {
    harness.get_by_label(panel.name()).click();
    harness.run();
    assert_eq!(harness.state().panel, panel);
}

pub fn doc<'a>(harness: &'a Harness<'_, WorkbenchApp>) -> &'a Document {
    let app = harness.state();
    app.doc
        .as_ref()
        .unwrap_or_else(|| panic!("no project open: {}", app.status.text))
}

/// Steps the UI until `done` holds (the worker threads run meanwhile).
pub fn wait_until(
    harness: &mut Harness<'_, WorkbenchApp>,
    what: &str,
    done: impl Fn(&WorkbenchApp) -> bool,
) {
    let start = Instant::now();
    while !done(harness.state()) {
        assert!(
            start.elapsed() < WAIT_LIMIT,
            "timed out waiting for {what}; status: {}",
            harness.state().status.text
        );
        std::thread::sleep(Duration::from_millis(10));
        harness.step();
    }
    harness.run();
}

/// Steps the UI until an edit's work has landed: no calibration solve running and the frame
/// worker current. On a loaded machine that outlasts `Harness::run`'s few steps, whose
/// spinner would then fail it.
pub fn wait_for_edit(harness: &mut Harness<'_, WorkbenchApp>) {
    wait_until(harness, "the edit's solve and frame", |app| {
        app.frame_is_current()
            && app
                .doc
                .as_ref()
                .is_some_and(|d| (0..d.project.cameras.len()).all(|c| !d.is_solving(c)))
    });
}

/// Waits until the frame worker has processed the current frame of the current project.
pub fn wait_for_frame(harness: &mut Harness<'_, WorkbenchApp>) {
    wait_until(harness, "the frame worker", WorkbenchApp::frame_is_current);
}

pub fn click_at(harness: &mut Harness<'_, WorkbenchApp>, pos: egui::Pos2) {
    harness.hover_at(pos);
    for pressed in [true, false] {
        harness.event(egui::Event::PointerButton {
            pos,
            button: PointerButton::Primary,
            pressed,
            modifiers: Modifiers::default(),
        });
    }
    harness.run();
}

/// kittest's wgpu renderer, or `None` (after printing why) when there is no adapter and the
/// run does not require one (`REQUIRE_GPU_TESTS=1` makes a missing adapter a failure).
pub fn gpu_renderer() -> Option<egui_kittest::wgpu::WgpuTestRenderer> {
    // kittest panics when it finds no adapter; that panic is the "no GPU" answer.
    let Ok(renderer) = std::panic::catch_unwind(egui_kittest::wgpu::WgpuTestRenderer::new) else {
        assert!(
            std::env::var("REQUIRE_GPU_TESTS").as_deref() != Ok("1"),
            "REQUIRE_GPU_TESTS=1 but there is no wgpu adapter"
        );
        println!("SKIPPED: no wgpu adapter");
        return None;
    };
    Some(renderer)
}
