//! Faults never stop a run: the carver with absent cameras against the plain reference, and
//! the fault-tolerant frame pipeline on a studio render whose frames are damaged one by one
//! (a missing, black, unreadable or wrong-size image, a frame equal to the background, too
//! few cameras left).

use super::track::calibrate;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::AtomicBool;

use glam::DVec3;
use image::RgbImage;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use voxarm::engine::camera::Camera;
use voxarm::engine::carve::{CameraMasks, CarveConfig, Carver, OutsidePolicy};
use voxarm::engine::fault::{Fault, FaultKind};
use voxarm::engine::mask::Mask;
use voxarm::engine::pipeline::{self, CameraImage, FrameMasks, FramePipeline};
use voxarm::engine::project::Project;
use voxarm::engine::studio::{self, StudioConfig};
use voxarm::engine::voxel::Grid;

use super::carve::{random_mask, reference};

/// Frames of the shared studio render: one per damage below, and a clean one.
const STUDIO_FRAMES: usize = 8;

#[test]
fn partial_carve_equals_the_reference_over_the_cameras_present() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for trial in 0..10 {
        let grid = Grid {
            origin_cm: [-50.0, -50.0, -30.0],
            voxel_cm: rng.random_range(2.0..4.0),
            dims: [
                rng.random_range(8..30),
                rng.random_range(8..30),
                rng.random_range(8..20),
            ],
        };
        let n = rng.random_range(2..6);
        let (w, h) = (rng.random_range(64..160), rng.random_range(48..120));
        let cameras: Vec<Camera> = (0..n)
            .map(|_| {
                let angle: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                let dist = rng.random_range(90.0..250.0);
                let eye = DVec3::new(dist * angle.cos(), dist * angle.sin(), 60.0);
                let focal = rng.random_range(0.5..1.5) * f64::from(w);
                Camera::look_at("c", [w, h], focal, eye, DVec3::ZERO, DVec3::Z).unwrap()
            })
            .collect();
        let masks: Vec<Mask> = (0..n)
            .map(|_| random_mask(&mut rng, w as usize, h as usize))
            .collect();
        // At least one camera absent, and the one after it present.
        let absent = rng.random_range(0..n);
        let present: Vec<bool> = (0..n)
            .map(|c| c != absent && (c == (absent + 1) % n || rng.random_bool(0.7)))
            .collect();
        let config = CarveConfig {
            outside: if trial % 2 == 0 {
                OutsidePolicy::Ignore
            } else {
                OutsidePolicy::Reject
            },
            max_rejections: trial % 2,
            min_views: 1 + trial % 2,
            ..CarveConfig::default()
        };
        let views: Vec<Option<CameraMasks<'_>>> = masks
            .iter()
            .zip(&present)
            .map(|(m, &p)| {
                p.then_some(CameraMasks {
                    carve: m,
                    skin: None,
                })
            })
            .collect();
        let carver = Carver::new(grid, cameras.clone()).unwrap();
        let mut fast = carver.carve_partial(&views, &config).unwrap().occupied;
        fast.sort_unstable();
        let kept_cameras: Vec<Camera> = (0..n)
            .filter(|&c| present[c])
            .map(|c| cameras[c].clone())
            .collect();
        let kept_masks: Vec<Mask> = (0..n)
            .filter(|&c| present[c])
            .map(|c| masks[c].clone())
            .collect();
        let slow = reference(&grid, &kept_cameras, &kept_masks, &config);
        assert_eq!(
            fast,
            slow,
            "trial {trial} (present {present:?}): {} fast vs {} reference voxels",
            fast.len(),
            slow.len()
        );
        let blame = carver.blame_partial(&views, &config).unwrap();
        for (c, b) in blame.iter().enumerate() {
            assert!(present[c] || b.removed == 0, "absent camera {c} blamed");
        }
    }
}

/// One calibrated studio render shared by the tests below; each damages its own frame.
fn studio_project() -> &'static Path {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("voxarm-test-faults-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let config = StudioConfig {
            frames: STUDIO_FRAMES,
            ..StudioConfig::default()
        };
        studio::generate(&config, &dir, &|_, _| {}, &AtomicBool::new(false)).unwrap();
        let path = dir.join("project.json");
        calibrate(&path);
        path
    })
}

fn pipeline() -> FramePipeline {
    let path = studio_project();
    FramePipeline::new(Project::load(path).unwrap(), path).unwrap()
}

fn frame_file(p: &FramePipeline, camera: usize, frame: usize) -> PathBuf {
    let images = &p.project.cameras[camera].images;
    pipeline::camera_image_path(studio_project(), images, CameraImage::Frame(frame)).unwrap()
}

/// The clean masks of a frame (before it is damaged).
fn clean_masks(p: &FramePipeline, frame: usize) -> Vec<FrameMasks> {
    p.process(frame)
        .unwrap_or_else(|e| panic!("clean frame {frame}: {e}"))
        .0
}

/// The hull of a carver that has only the `kept` cameras: what leaving the others out must
/// give.
fn hull_without(p: &FramePipeline, masks: &[FrameMasks], kept: &[usize]) -> Vec<u32> {
    let cameras: Vec<Camera> = kept
        .iter()
        .map(|&c| p.carver.cameras()[c].clone())
        .collect();
    let carver = Carver::new(*p.carver.grid(), cameras).unwrap();
    let views: Vec<CameraMasks<'_>> = kept
        .iter()
        .map(|&c| CameraMasks {
            carve: &masks[c].carve,
            skin: masks[c].skin.as_ref(),
        })
        .collect();
    let mut voxels = carver.carve(&views, &p.project.carve).unwrap().occupied;
    voxels.sort_unstable();
    voxels
}

/// Damages camera 0's image of `frame` with `damage`, and checks that the frame is carved
/// from the other cameras and reports `kind` for camera 0; the strict `process` refuses it.
fn carved_without_camera_0(frame: usize, damage: impl FnOnce(&Path), kind: FaultKind) {
    let p = pipeline();
    let masks = clean_masks(&p, frame);
    damage(&frame_file(&p, 0, frame));
    let outcome = p.process_tolerant(frame).unwrap();
    let name = p.project.cameras[0].name.clone();
    assert_eq!(outcome.faults, vec![Fault::new(name, kind)]);
    let n = p.project.cameras.len();
    assert_eq!(outcome.carved, (0..n).map(|c| c != 0).collect::<Vec<_>>());
    let Some(hull) = &outcome.hull else {
        panic!("frame {frame}: no hull from {} cameras", n - 1);
    };
    let mut voxels = hull.occupied.clone();
    voxels.sort_unstable();
    assert!(!voxels.is_empty());
    assert_eq!(
        voxels,
        hull_without(&p, &masks, &(1..n).collect::<Vec<_>>())
    );
    assert!(
        p.process(frame).is_err(),
        "the strict call still refuses it"
    );
}

#[test]
fn a_missing_image_is_a_fault_and_the_frame_is_carved_from_the_others() {
    let remove = |path: &Path| std::fs::remove_file(path).unwrap();
    carved_without_camera_0(1, remove, FaultKind::Missing);
}

#[test]
fn a_black_image_is_a_fault_and_the_frame_is_carved_from_the_others() {
    let black = |path: &Path| {
        let (w, h) = image::image_dimensions(path).unwrap();
        // A dropped frame: black plus a little sensor noise and one hot pixel.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut image = RgbImage::from_fn(w, h, |_, _| image::Rgb([rng.random_range(0..6); 3]));
        image.put_pixel(w / 2, h / 2, image::Rgb([255; 3]));
        image.save(path).unwrap();
    };
    carved_without_camera_0(2, black, FaultKind::Black);
}

#[test]
fn an_unreadable_image_is_a_fault_and_the_frame_is_carved_from_the_others() {
    let garbage = |path: &Path| std::fs::write(path, b"\x89PNG\r\n\x1a\n not really").unwrap();
    carved_without_camera_0(3, garbage, FaultKind::Unreadable);
}

#[test]
fn a_wrong_size_image_is_unreadable() {
    let small = |path: &Path| {
        RgbImage::from_pixel(32, 24, image::Rgb([128; 3]))
            .save(path)
            .unwrap();
    };
    carved_without_camera_0(4, small, FaultKind::Unreadable);
}

#[test]
fn a_frame_equal_to_the_background_is_an_empty_silhouette() {
    let p = pipeline();
    let background = pipeline::camera_image_path(
        studio_project(),
        &p.project.cameras[0].images,
        CameraImage::Background,
    )
    .unwrap();
    let copy = move |path: &Path| {
        std::fs::copy(&background, path).unwrap();
    };
    carved_without_camera_0(5, copy, FaultKind::EmptySilhouette);
}

#[test]
fn too_few_cameras_left_give_no_hull() {
    let p = pipeline();
    let frame = 6;
    let n = p.project.cameras.len();
    // Leave one camera: fewer than `min_views` (2).
    for c in 0..n - 1 {
        std::fs::remove_file(frame_file(&p, c, frame)).unwrap();
    }
    let outcome = p.process_tolerant(frame).unwrap();
    assert!(outcome.hull.is_none());
    let mut want: Vec<Fault> = (0..n - 1)
        .map(|c| Fault::new(p.project.cameras[c].name.clone(), FaultKind::Missing))
        .collect();
    want.push(Fault::too_few_views());
    assert_eq!(outcome.faults, want);
    assert!(
        outcome.masks[n - 1].is_some(),
        "the last camera is still cut"
    );
    // A frame past the end is not a fault of one frame: it stays an error.
    assert!(p.process_tolerant(STUDIO_FRAMES).is_err());
}

#[test]
fn a_clean_frame_has_no_fault_and_the_strict_hull() {
    let p = pipeline();
    let frame = 7;
    let (_, strict) = p.process(frame).unwrap();
    let outcome = p.process_tolerant(frame).unwrap();
    assert!(outcome.faults.is_empty(), "{:?}", outcome.faults);
    assert_eq!(outcome.hull, Some(strict));
}

#[test]
fn a_median_background_leaves_out_unusable_frames_while_most_are_usable() {
    let dir = std::env::temp_dir().join(format!("voxarm-test-faults-bg-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = StudioConfig {
        frames: 6,
        cameras: 2,
        width: 160,
        height: 120,
        ..StudioConfig::default()
    };
    studio::generate(&config, &dir, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    let path = dir.join("project.json");
    let mut project = calibrate(&path);
    // No background images: every camera's background is the median of its frames.
    for cam in &mut project.cameras {
        cam.images.background = None;
    }
    let file = |frame| {
        let images = &project.cameras[0].images;
        pipeline::camera_image_path(&path, images, CameraImage::Frame(frame)).unwrap()
    };
    std::fs::remove_file(file(2)).unwrap();
    assert!(FramePipeline::new(project.clone(), &path).is_ok());
    // Two of six frames left: the sequence is broken, and the first missing frame is named.
    for frame in [0, 1, 3] {
        std::fs::remove_file(file(frame)).unwrap();
    }
    let err = FramePipeline::new(project.clone(), &path).err().unwrap();
    let message = err.to_string();
    let name = file(0);
    let name = name.file_name().unwrap().to_string_lossy();
    assert!(message.contains(name.as_ref()), "{message}");
    std::fs::remove_dir_all(&dir).unwrap();
}
