//! The 3D viewport driven headless with egui_kittest: without a GPU it says so; with one
//! (`.wgpu()`, the software adapter) it draws voxels where `clip_from_world` says and the
//! picture follows an orbit drag.
//!
//! GPU tests print `SKIPPED: no wgpu adapter` and pass when there is none, unless
//! `REQUIRE_GPU_TESTS=1` (CI, after installing mesa-vulkan-drivers).

use std::sync::Arc;

use egui::{Modifiers, PointerButton, Pos2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use image::RgbaImage;
use voxarm::app::viewport::{Line, Scene, UNAVAILABLE_NO_ADAPTER, Viewport, VoxelInstance, rgba};

/// The grid: 50^3 voxels of 2 cm from (-50, -50, 0), i.e. a 1 m box standing on the floor.
const GRID_VOXELS: u32 = 50;
const VOXEL_CM: f32 = 2.0;
const ORIGIN_CM: [f32; 3] = [-50.0, -50.0, 0.0];
/// The red block: voxels 20..30 on each axis, a 20 cm cube around (0, 0, 50).
const BLOCK: std::ops::Range<u32> = 20..30;
const BLOCK_CENTRE_CM: [f32; 3] = [0.0, 0.0, 50.0];
const RED: u32 = rgba(220, 40, 30, 255);
const BLUE: u32 = rgba(60, 110, 230, 255);
/// Steps of the staircase.
const STAIRS: u32 = 8;
/// A faint green ghost voxel row beside the block.
const GHOST: u32 = rgba(40, 220, 60, 90);
/// Pixels this far inside the view's corner are far from everything drawn.
const CORNER_INSET_PT: f32 = 4.0;
/// The darkest face of a red voxel keeps 30 % of its colour (AMBIENT in viewport.wgsl): r is
/// then ~66, still more than twice g and b; the background is a neutral grey below 40.
const MIN_RED: u8 = 60;
const MAX_BACKGROUND: u8 = 40;
/// A 60 Hz frame per harness step (kittest's default of 4 per second is too slow for the
/// two clicks of a double click to come within egui's 0.3 s).
const STEP_SECS: f32 = 1.0 / 60.0;
/// The snapshot is made on lavapipe (Vulkan); llvmpipe (GL) steps ~90 of the ~2,000 pixels
/// of the box's 1-px lines one pixel over. Twice that still catches any change to the voxels.
const SNAPSHOT_LINE_PX_SLACK: usize = 200;
/// Two wheel notches up (egui: 50 points each).
const WHEEL_PT: f32 = 100.0;
/// egui spreads a wheel step over ~0.25 s of frames; a second of them has it all applied.
const WHEEL_SETTLE_STEPS: usize = 60;
/// An orbit of 1.5 rad moves most of the block and grid lines: far more than 1 % of the
/// pixels change (the block alone covers several %).
const MIN_CHANGED_SHARE: f64 = 0.01;

fn scene() -> Arc<Scene> {
    let mut voxels = Vec::new();
    for k in BLOCK {
        for j in BLOCK {
            for i in BLOCK {
                voxels.push(VoxelInstance {
                    ijk: [i, j, k],
                    rgba: RED,
                });
            }
        }
    }
    // A staircase in the grid's +X/+Y corner, stepping down towards the eye: single voxels
    // show as steps.
    for di in 0..STAIRS {
        for dj in 0..STAIRS {
            for k in 0..(STAIRS - di.max(dj)) {
                let first = GRID_VOXELS - STAIRS;
                voxels.push(VoxelInstance {
                    ijk: [first + di, first + dj, k],
                    rgba: BLUE,
                });
            }
        }
    }
    for j in BLOCK {
        voxels.push(VoxelInstance {
            ijk: [BLOCK.end + 2, j, BLOCK.start],
            rgba: GHOST,
        });
    }
    let side_cm = VOXEL_CM * GRID_VOXELS as f32;
    let max_cm = ORIGIN_CM.map(|o| o + side_cm);
    Arc::new(Scene {
        origin_cm: ORIGIN_CM,
        voxel_cm: VOXEL_CM,
        voxels,
        lines: box_lines(ORIGIN_CM, max_cm, rgba(150, 150, 160, 255)),
        labels: vec![(max_cm, "grid corner".to_owned())],
        generation: 1,
    })
}

/// The 12 edges of a box.
fn box_lines(min: [f32; 3], max: [f32; 3], colour: u32) -> Vec<Line> {
    let corner = |n: usize| [0, 1, 2].map(|a| if n & (1 << a) == 0 { min[a] } else { max[a] });
    let mut lines = Vec::new();
    for n in 0..8 {
        for axis in 0..3 {
            if n & (1 << axis) == 0 {
                lines.push(Line {
                    a_cm: corner(n),
                    b_cm: corner(n | (1 << axis)),
                    rgba: colour,
                });
            }
        }
    }
    lines
}

/// A window with nothing but the viewport.
struct ViewApp {
    viewport: Viewport,
    scene: Arc<Scene>,
    rect: egui::Rect,
}

impl ViewApp {
    fn new(cc: &eframe::CreationContext<'_>) -> Self {
        let mut viewport = Viewport::new(cc.wgpu_render_state.as_ref());
        let side_cm = VOXEL_CM * GRID_VOXELS as f32;
        viewport.frame_box(ORIGIN_CM, ORIGIN_CM.map(|o| o + side_cm));
        Self {
            viewport,
            scene: scene(),
            rect: egui::Rect::NOTHING,
        }
    }
}

impl eframe::App for ViewApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.rect = self.viewport.ui(ui, &self.scene).rect;
    }
}

/// A wgpu harness, or None (after printing why) when there is no adapter and the run does
/// not require one.
fn gpu_harness() -> Option<Harness<'static, ViewApp>> {
    let renderer = super::common::gpu_renderer()?;
    let mut harness = Harness::builder()
        .with_size([640.0, 480.0])
        .with_step_dt(STEP_SECS)
        .renderer(renderer)
        .build_eframe(|cc| ViewApp::new(cc));
    harness.run();
    assert!(
        harness.state().viewport.available(),
        "the viewport has a GPU"
    );
    Some(harness)
}

fn pixel(image: &RgbaImage, harness: &Harness<'_, ViewApp>, pos: Pos2) -> [u8; 4] {
    let ppp = harness.ctx.pixels_per_point();
    // Rounding to the pixel whose centre is nearest: in range for points inside the view.
    #[expect(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let (x, y) = ((pos.x * ppp) as u32, (pos.y * ppp) as u32);
    image.get_pixel(x, y).0
}

fn is_red([r, g, b, _]: [u8; 4]) -> bool {
    r >= MIN_RED && r / 2 > g && r / 2 > b
}

fn is_background([r, g, b, _]: [u8; 4]) -> bool {
    r.max(g).max(b) < MAX_BACKGROUND && r.abs_diff(g) < 8 && g.abs_diff(b) < 8
}

#[test]
fn without_a_gpu_the_view_says_it_is_unavailable() {
    let mut viewport = Viewport::new(None);
    assert!(!viewport.available());
    let scene = scene();
    let mut harness = Harness::builder()
        .with_size([400.0, 300.0])
        .build_ui(move |ui| {
            viewport.ui(ui, &scene);
        });
    harness.run();
    harness.get_by_label(UNAVAILABLE_NO_ADAPTER);
}

#[test]
fn the_block_is_drawn_where_it_projects_and_follows_an_orbit() {
    let Some(mut harness) = gpu_harness() else {
        return;
    };
    let rect = harness.state().rect;
    let centre = harness
        .state()
        .viewport
        .screen_from_world(rect, BLOCK_CENTRE_CM);
    let clip = harness
        .state()
        .viewport
        .clip_from_world(rect.aspect_ratio())
        * glam::Vec3::from_array(BLOCK_CENTRE_CM).extend(1.0);
    assert!(clip.w > 0.0, "the block is in front of the eye");
    let Some(centre) = centre else {
        panic!("the block projects into the view");
    };
    let corner = rect.min + egui::vec2(CORNER_INSET_PT, CORNER_INSET_PT);

    let before = harness.render().expect("the harness renders");
    let at_centre = pixel(&before, &harness, centre);
    assert!(
        is_red(at_centre),
        "block centre {centre:?} is {at_centre:?}"
    );
    let at_corner = pixel(&before, &harness, corner);
    assert!(is_background(at_corner), "corner is {at_corner:?}");

    let yaw_before = harness.state().viewport.camera().1;
    drag(&mut harness, centre, centre + egui::vec2(150.0, 0.0));
    let yaw_after = harness.state().viewport.camera().1;
    assert!(
        yaw_after < yaw_before,
        "a drag to the right turns the eye clockwise"
    );

    let after = harness.render().expect("the harness renders");
    let changed = before
        .pixels()
        .zip(after.pixels())
        .filter(|(a, b)| a != b)
        .count();
    let share = changed as f64 / f64::from(before.width() * before.height());
    assert!(
        share > MIN_CHANGED_SHARE,
        "only {share:.4} of the pixels changed"
    );
    // The orbit turns about the target, which is the block's centre: it stays there.
    assert!(is_red(pixel(&after, &harness, centre)));
}

#[test]
fn snapshot_of_shaded_voxels() {
    let Some(mut harness) = gpu_harness() else {
        return;
    };
    let options = egui_kittest::SnapshotOptions::new().max_failed_pixels(SNAPSHOT_LINE_PX_SLACK);
    harness.snapshot_options("viewport_voxels", &options);
}

/// A left-button drag from `from` to `to` in a few moves, one frame each.
fn drag(harness: &mut Harness<'_, ViewApp>, from: Pos2, to: Pos2) {
    const STEPS: u16 = 5;
    harness.hover_at(from);
    harness.event(egui::Event::PointerButton {
        pos: from,
        button: PointerButton::Primary,
        pressed: true,
        modifiers: Modifiers::NONE,
    });
    for step in 1..=STEPS {
        let t = f32::from(step) / f32::from(STEPS);
        harness.hover_at(from + (to - from) * t);
    }
    harness.drop_at(to);
    harness.run();
}

#[test]
fn the_wheel_zooms_in_and_a_double_click_frames_the_grid_again() {
    let Some(mut harness) = gpu_harness() else {
        return;
    };
    let framed_cm = harness.state().viewport.camera().3;
    let centre = harness.state().rect.center();
    harness.hover_at(centre);
    harness.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: egui::vec2(0.0, WHEEL_PT),
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Unknown,
        modifiers: Modifiers::NONE,
    });
    harness.run_steps(WHEEL_SETTLE_STEPS);
    let zoomed_cm = harness.state().viewport.camera().3;
    assert!(
        zoomed_cm < framed_cm,
        "{zoomed_cm} cm after zooming in from {framed_cm}"
    );

    for _ in 0..2 {
        for pressed in [true, false] {
            harness.event(egui::Event::PointerButton {
                pos: centre,
                button: PointerButton::Primary,
                pressed,
                modifiers: Modifiers::NONE,
            });
        }
    }
    harness.run();
    let reframed_cm = harness.state().viewport.camera().3;
    assert!(
        (reframed_cm - framed_cm).abs() <= framed_cm * f32::EPSILON * 4.0,
        "{reframed_cm} cm after a double click, framed at {framed_cm}"
    );
}
