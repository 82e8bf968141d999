//! Frame time of the 3D viewport (`cargo bench --bench viewport`): an egui_kittest wgpu
//! harness (the software adapter here: lavapipe) draws a person-sized voxel blob with a grid
//! box and axes, orbiting a little every frame so each frame is a new picture.
//!
//! One iteration = `harness.run()` + `harness.render()` (egui pass, scene render, blit, and the
//! read-back of the window image that kittest does). The target is < 33 ms (30 fps).
//!
//! - `viewport_frame_blob_40k`: a solid blob (torso, head, two arms) of ~40,000 voxels, as a
//!   carved hull is: only its surface voxels reach the GPU.
//! - `viewport_frame_scattered_40k`: 40,000 voxels none of which touch, every one drawn: the
//!   worst case for the same voxel count.
//! - `viewport_upload_blob_40k`: as the first, with a new scene generation every frame
//!   (playback of a carved sequence): adds face culling and the buffer upload.

use std::collections::HashSet;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use egui::{Modifiers, PointerButton, Pos2};
use egui_kittest::Harness;
use voxarm::app::viewport::{Line, Scene, Viewport, VoxelInstance, rgba};

/// The project's grid: 1 cm voxels, 150 x 150 x 100 from (-75, -75, -20).
const ORIGIN_CM: [f32; 3] = [-75.0, -75.0, -20.0];
const DIMS: [u32; 3] = [150, 150, 100];
const VOXELS: usize = 40_000;
/// The top of the demo's range of carved volumes.
const VOXELS_LARGE: usize = 60_000;
/// Lines drawn, the most the demo shows (grid box, floor grid, axes, frustums, model).
const LINES: usize = 4_000;
/// Floor grid spacing.
const FLOOR_STEP_CM: f32 = 10.0;
/// The window size the task names.
const WINDOW_PT: [f32; 2] = [1024.0, 700.0];
/// A small orbit step per frame: a new view each frame without leaving the blob.
const DRAG_PT_PER_FRAME: f32 = 3.0;

struct ViewApp {
    viewport: Viewport,
    scene: Arc<Scene>,
    /// Bump the generation every frame (forces a re-upload).
    regenerate: bool,
}

impl eframe::App for ViewApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        if self.regenerate {
            let scene = Arc::make_mut(&mut self.scene);
            scene.generation += 1;
        }
        self.viewport.ui(ui, &self.scene);
    }
}

/// A standing person from the waist up in grid voxels: an ellipsoid torso, a head, two arms
/// held out sideways; grown until it holds `count` voxels.
fn blob(count: usize) -> Vec<VoxelInstance> {
    let inside = |p: [f32; 3], scale: f32| {
        let [x, y, z] = p;
        let torso = (x / (11.0 * scale)).powi(2)
            + (y / (17.0 * scale)).powi(2)
            + ((z - 25.0) / (30.0 * scale)).powi(2)
            <= 1.0;
        let head = x * x + y * y + (z - 68.0).powi(2) <= (10.0 * scale).powi(2);
        let arm =
            (17.0..62.0).contains(&y.abs()) && x * x + (z - 46.0).powi(2) <= (5.0 * scale).powi(2);
        torso || head || arm
    };
    let mut scale = 1.0;
    loop {
        let voxels = voxels_where(|p| inside(p, scale), rgba(210, 170, 140, 255));
        if voxels.len() >= count {
            return voxels.into_iter().take(count).collect();
        }
        scale *= 1.02;
    }
}

fn voxels_where(inside: impl Fn([f32; 3]) -> bool, colour: u32) -> Vec<VoxelInstance> {
    let mut voxels = Vec::new();
    for k in 0..DIMS[2] {
        for j in 0..DIMS[1] {
            for i in 0..DIMS[0] {
                let centre = [i, j, k].map(|n| n as f32 + 0.5);
                let p = [0, 1, 2].map(|a| ORIGIN_CM[a] + centre[a]);
                if inside(p) {
                    voxels.push(VoxelInstance {
                        ijk: [i, j, k],
                        rgba: colour,
                    });
                }
            }
        }
    }
    voxels
}

/// Every other voxel on every axis inside the grid, 40,000 of them: no two touch.
fn scattered() -> Vec<VoxelInstance> {
    (0..VOXELS)
        .map(|n| {
            let n = u32::try_from(n).unwrap_or(0);
            let (per_row, per_layer) = (DIMS[0] / 2, (DIMS[0] / 2) * (DIMS[1] / 2));
            let ijk = [
                2 * (n % per_row),
                2 * ((n / per_row) % (DIMS[1] / 2)),
                2 * (n / per_layer),
            ];
            VoxelInstance {
                ijk,
                rgba: rgba(120, 180, 230, 255),
            }
        })
        .collect()
}

/// The grid box, a floor grid, the axes, and a spiral around the body standing in for camera
/// frustums and a model outline: `LINES` in all, the most the demo draws.
fn lines() -> Vec<Line> {
    let max = [0, 1, 2].map(|a| ORIGIN_CM[a] + DIMS[a] as f32);
    let grey = rgba(90, 90, 100, 255);
    let mut lines = Vec::new();
    for n in 0..8_usize {
        for axis in 0..3 {
            if n & (1 << axis) == 0 {
                let corner = |n: usize| {
                    [0, 1, 2].map(|a| {
                        if n & (1 << a) == 0 {
                            ORIGIN_CM[a]
                        } else {
                            max[a]
                        }
                    })
                };
                lines.push(Line {
                    a_cm: corner(n),
                    b_cm: corner(n | (1 << axis)),
                    rgba: grey,
                });
            }
        }
    }
    let floor = ORIGIN_CM[2];
    let mut t = 0.0;
    while t <= max[0] - ORIGIN_CM[0] {
        let (x, y) = (ORIGIN_CM[0] + t, ORIGIN_CM[1] + t);
        lines.push(Line {
            a_cm: [x, ORIGIN_CM[1], floor],
            b_cm: [x, max[1], floor],
            rgba: grey,
        });
        lines.push(Line {
            a_cm: [ORIGIN_CM[0], y, floor],
            b_cm: [max[0], y, floor],
            rgba: grey,
        });
        t += FLOOR_STEP_CM;
    }
    let axes = [
        rgba(230, 60, 60, 255),
        rgba(60, 200, 60, 255),
        rgba(70, 110, 240, 255),
    ];
    for (axis, colour) in axes.into_iter().enumerate() {
        let mut b_cm = [0.0; 3];
        b_cm[axis] = 50.0;
        lines.push(Line {
            a_cm: [0.0; 3],
            b_cm,
            rgba: colour,
        });
    }
    let spiral = |n: usize| {
        let turn = n as f32 * 0.05;
        [
            70.0 * turn.cos(),
            70.0 * turn.sin(),
            ORIGIN_CM[2] + n as f32 * 0.025,
        ]
    };
    let mut n = 0;
    while lines.len() < LINES {
        lines.push(Line {
            a_cm: spiral(n),
            b_cm: spiral(n + 1),
            rgba: rgba(240, 200, 60, 255),
        });
        n += 1;
    }
    lines
}

fn harness(voxels: Vec<VoxelInstance>, regenerate: bool) -> Harness<'static, ViewApp> {
    let scene = Arc::new(Scene {
        origin_cm: ORIGIN_CM,
        voxel_cm: 1.0,
        voxels,
        lines: lines(),
        labels: vec![([0.0, 0.0, 100.0], "head".to_owned())],
        generation: 1,
    });
    let mut harness = Harness::builder()
        .with_size(WINDOW_PT)
        .wgpu()
        .build_eframe(move |cc| {
            let mut viewport = Viewport::new(cc.wgpu_render_state.as_ref());
            let max = [0, 1, 2].map(|a| ORIGIN_CM[a] + DIMS[a] as f32);
            viewport.frame_box(ORIGIN_CM, max);
            ViewApp {
                viewport,
                scene,
                regenerate,
            }
        });
    harness.run();
    assert!(
        harness.state().viewport.available(),
        "the bench needs a wgpu adapter"
    );
    // Hold the left button down at the centre: each frame then moves it a little (an orbit).
    let centre = Pos2::new(WINDOW_PT[0] / 2.0, WINDOW_PT[1] / 2.0);
    harness.hover_at(centre);
    harness.event(egui::Event::PointerButton {
        pos: centre,
        button: PointerButton::Primary,
        pressed: true,
        modifiers: Modifiers::NONE,
    });
    harness.run();
    harness
}

/// How many voxels have a face no other voxel covers (what the viewport sends to the GPU).
fn surface_count(voxels: &[VoxelInstance]) -> usize {
    let occupied: HashSet<[u32; 3]> = voxels.iter().map(|v| v.ijk).collect();
    voxels
        .iter()
        .filter(|v| {
            (0..3).any(|axis| {
                [-1_i64, 1].into_iter().any(|step| {
                    let mut n = v.ijk.map(i64::from);
                    n[axis] += step;
                    let n = n.map(|c| u32::try_from(c).unwrap_or(u32::MAX));
                    !occupied.contains(&n)
                })
            })
        })
        .count()
}

fn frame(harness: &mut Harness<'_, ViewApp>, x_pt: &mut f32) {
    *x_pt = (*x_pt + DRAG_PT_PER_FRAME) % WINDOW_PT[0];
    harness.hover_at(Pos2::new(*x_pt, WINDOW_PT[1] / 2.0));
    harness.run();
    let image = harness.render().expect("the harness renders");
    std::hint::black_box(image);
}

fn viewport_frames(c: &mut Criterion) {
    let mut group = c.benchmark_group("viewport");
    group.sample_size(20);
    for (name, voxels, regenerate) in [
        ("viewport_frame_empty", Vec::new(), false),
        ("viewport_frame_blob_40k", blob(VOXELS), false),
        ("viewport_frame_blob_60k", blob(VOXELS_LARGE), false),
        ("viewport_frame_scattered_40k", scattered(), false),
        ("viewport_upload_blob_40k", blob(VOXELS), true),
    ] {
        eprintln!(
            "{name}: {} voxels, {} of them with an uncovered face",
            voxels.len(),
            surface_count(&voxels)
        );
        let mut harness = harness(voxels, regenerate);
        let mut x_pt = WINDOW_PT[0] / 2.0;
        group.bench_function(name, |b| b.iter(|| frame(&mut harness, &mut x_pt)));
    }
    group.finish();
}

criterion_group!(benches, viewport_frames);
criterion_main!(benches);
