//! Criterion benchmarks of the engine's stages (`cargo bench`): calibration, silhouettes,
//! carving, fitting, on a small studio render made at start-up; the pose filter's step and
//! the studio's renderer.

use std::sync::atomic::AtomicBool;

use criterion::{Criterion, criterion_group, criterion_main};

use glam::DVec3;
use voxarm::engine::calib::{self, CalibConfig, Correspondence, Method};
use voxarm::engine::camera::{Camera, RadialDistortion, matrix_to_rows};
use voxarm::engine::filter::{PoseFilter, PoseFilterConfig};
use voxarm::engine::fit;
use voxarm::engine::pipeline::FramePipeline;
use voxarm::engine::pose::BodyPose;
use voxarm::engine::project::Project;
use voxarm::engine::score::FrameScorer;
use voxarm::engine::silhouette::{SilhouetteConfig, SilhouetteCutter, SilhouetteMode};
use voxarm::engine::studio::render::{CameraRenderer, RenderSettings};
use voxarm::engine::studio::rig;
use voxarm::engine::studio::scene::{Lighting, PersonShape, Room, person_primitives};
use voxarm::engine::studio::{self, StudioConfig};
use voxarm::engine::target::Target;
use voxarm::engine::voxel::Grid;

fn calibration(c: &mut Criterion) {
    let target = Target::cube50();
    let camera = &rig::cameras(1, 640, 480, RadialDistortion::default()).unwrap()[0];
    let clicks: Vec<Correspondence> = target
        .points
        .iter()
        .map(|p| Correspondence {
            point: p.name.clone(),
            pixel_px: camera.project(p.in_world_cm).unwrap().to_array(),
            clicked_px: None,
        })
        .collect();
    for method in Method::ALL {
        let config = CalibConfig {
            method,
            ..CalibConfig::default()
        };
        c.bench_function(
            &format!("calibrate_{}_20pts_with_loo", method.name()),
            |b| {
                b.iter(|| {
                    calib::calibrate("front", [640, 480], &target, &clicks, &config).unwrap()
                });
            },
        );
    }
}

/// A calibrated 4-camera demo of a few frames (true matrices: the bench times the stages,
/// not the calibration's accuracy).
fn demo() -> (std::path::PathBuf, FramePipeline) {
    let dir = std::env::temp_dir().join(format!("voxarm-bench-{}", std::process::id()));
    let config = StudioConfig {
        frames: 4,
        ..StudioConfig::default()
    };
    studio::generate(&config, &dir, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    let path = dir.join("project.json");
    let mut project = Project::load(&path).unwrap();
    for (cam, truth) in project
        .cameras
        .iter_mut()
        .zip(studio::cameras(&config).unwrap())
    {
        cam.image_from_world = Some(matrix_to_rows(truth.image_from_world()));
    }
    // The paper's space, whatever the studio grew it to.
    project.grid = Grid::default();
    let pipeline = FramePipeline::new(project, &path).unwrap();
    (dir, pipeline)
}

fn stages(c: &mut Criterion) {
    let (dir, pipeline) = demo();
    let images = pipeline.load_frame(2).unwrap();
    let masks = pipeline.silhouettes(&images).unwrap();
    let hull = pipeline.carve(&masks).unwrap();
    c.bench_function("silhouettes_4x640x480", |b| {
        b.iter(|| pipeline.silhouettes(&images).unwrap());
    });
    // The same images keyed against their border (the studio's blue room as a backdrop):
    // the per-pixel pass with no background image, both masks cut and cleaned.
    let backdrop = SilhouetteConfig {
        mode: SilhouetteMode::Backdrop,
        ..pipeline.project.silhouette
    };
    let cutter = SilhouetteCutter::new(backdrop, None).unwrap();
    c.bench_function("backdrop_masks_4x640x480", |b| {
        b.iter(|| {
            for image in &images {
                cutter.masks(image).unwrap();
            }
        });
    });
    c.bench_function("carve_150x150x100_4cams", |b| {
        b.iter(|| pipeline.carve(&masks).unwrap());
    });
    let project = &pipeline.project;
    let initial = project.initial_pose.unwrap();
    let scorer = FrameScorer::new(&project.model, hull.grid, &hull.set, hull.arm_voxels());
    let start = BodyPose {
        placement: initial.placement,
        params_deg: initial.params_deg,
    };
    c.bench_function("fit_body_from_nearby", |b| {
        b.iter(|| fit::fit(&scorer, &start, &project.fit));
    });
    let _ = std::fs::remove_dir_all(dir);
}

/// The pose filter's step for all 8 parameters (a refit every 5 frames, the default), over a
/// long run with a low-match gap every 50 frames.
fn filter(c: &mut Criterion) {
    let mut filter = PoseFilter::new(&PoseFilterConfig::default()).unwrap();
    let mut t = 0usize;
    c.bench_function("filter_step_8_params", |b| {
        b.iter(|| {
            t += 1;
            let m = (t % 50 >= 5)
                .then(|| std::array::from_fn(|i| 40.0 * (0.1 * t as f64 + i as f64).sin()));
            filter.step(m)
        });
    });
}

/// The studio renderer: one 640 x 480 image of the person (arms out and bent) in the room.
fn render(c: &mut Criterion) {
    let camera = Camera::look_at(
        "front",
        [640, 480],
        800.0,
        DVec3::new(350.0, 0.0, 20.0),
        DVec3::new(0.0, 0.0, 10.0),
        DVec3::Z,
    )
    .unwrap();
    let renderer = CameraRenderer::new(&camera, &Room::default(), &Lighting::default());
    let objects = person_primitives(
        &PersonShape::default(),
        &[20.0, 45.0, 10.0, 40.0, -10.0, 50.0, 0.0, 60.0],
    );
    c.bench_function("studio_render_640x480", |b| {
        b.iter(|| renderer.render(&objects, &RenderSettings::default()));
    });
}

criterion_group!(benches, calibration, stages, filter, render);
criterion_main!(benches);
