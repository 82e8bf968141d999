//! The synthetic studio: its truth agrees with its images, its clicks calibrate, it is
//! deterministic, and its occlusion hides what it says it hides.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use glam::DVec3;

use voxarm::engine::calib::{self, CalibConfig};
use voxarm::engine::camera::Camera;
use voxarm::engine::pose::Side;
use voxarm::engine::project::{Project, frame_path};
use voxarm::engine::studio::disturb;
use voxarm::engine::studio::render::CameraRenderer;
use voxarm::engine::studio::room::{Lighting, Room};
use voxarm::engine::studio::scene::PersonShape;
use voxarm::engine::studio::shapes::Label;
use voxarm::engine::studio::truth::Truth;
use voxarm::engine::studio::{self, StudioConfig};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxarm-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(config: &StudioConfig, dir: &Path) -> studio::StudioSummary {
    studio::generate(config, dir, &|_, _| {}, &AtomicBool::new(false)).unwrap()
}

fn truth_cameras(truth: &Truth) -> Vec<Camera> {
    truth.cameras.iter().map(|c| c.camera().unwrap()).collect()
}

/// Skin under the studio's light: clearly more red than blue and than green; the blue room
/// and the shirt fail this.
fn is_skin(rgb: [u8; 3]) -> bool {
    let [r, g, b] = rgb.map(i32::from);
    r > b + 30 && r > g + 10
}

#[test]
fn true_joints_project_onto_skin_in_undisturbed_frames() {
    let dir = temp_dir("joints");
    let config = StudioConfig {
        frames: 40,
        ..StudioConfig::default()
    };
    run(&config, &dir);
    let truth = Truth::load(&dir.join("truth.json")).unwrap();
    let project = Project::load(&dir.join("project.json")).unwrap();
    let cameras = truth_cameras(&truth);
    let clip = studio::motion_clip(&config).unwrap();
    let schedule = disturb::Schedule::default();
    let renderers: Vec<_> = cameras
        .iter()
        .map(|c| CameraRenderer::new(c, &Room::default(), &Lighting::default()))
        .collect();
    let (mut checked, mut visible) = (0, 0);
    for frame in truth.frames.iter().filter(|f| !f.disturbed) {
        let objects = studio::frame_objects(&clip, &schedule, frame.index);
        for (c, cam) in cameras.iter().enumerate() {
            let pattern = project.cameras[c].images.frames.as_ref().unwrap();
            let image = image::open(dir.join(frame_path(pattern, frame.index)))
                .unwrap()
                .to_rgb8();
            for joint in ["left_elbow", "left_wrist", "right_elbow", "right_wrist"] {
                let p = DVec3::from(frame.joints_cm[joint]);
                let Some(px) = cam.project(p) else { continue };
                if !cam.in_image(px) {
                    continue;
                }
                checked += 1;
                let pixel = [px.x as u32, px.y as u32];
                let hit = renderers[c].first_hit_at_pixel(&objects, pixel).unwrap();
                let joint_distance = (p - cam.center_in_world()).length();
                // The joint lies inside its arm: the ray meets a surface before it.
                assert!(
                    hit.distance_cm < joint_distance,
                    "{joint} frame {} {}: hit behind the joint",
                    frame.index,
                    cam.name
                );
                if hit.label != Label::Skin {
                    continue; // hidden behind the torso or the other arm in this view
                }
                visible += 1;
                let rgb = image.get_pixel(pixel[0], pixel[1]).0;
                assert!(
                    is_skin(rgb),
                    "{joint} frame {} {}: pixel {rgb:?} is not skin",
                    frame.index,
                    cam.name
                );
            }
        }
    }
    assert!(checked > 300, "only {checked} joint projections checked");
    assert!(
        visible * 10 > checked * 7,
        "only {visible} of {checked} joints visible"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn studio_clicks_calibrate_to_the_true_centres() {
    let dir = temp_dir("clicks");
    let noisy = StudioConfig {
        frames: 1,
        ..StudioConfig::default()
    };
    let exact = StudioConfig {
        click_noise_px: 0.0,
        ..noisy.clone()
    };
    for config in [exact, noisy] {
        run(&config, &dir);
        let truth = Truth::load(&dir.join("truth.json")).unwrap();
        let project = Project::load(&dir.join("project.json")).unwrap();
        let target = project.load_target(&dir.join("project.json")).unwrap();
        for cam in &project.cameras {
            assert!(
                cam.correspondences.len() >= 12,
                "{}: {} clicks",
                cam.name,
                cam.correspondences.len()
            );
            let r = calib::calibrate(
                &cam.name,
                cam.image_size_px,
                &target,
                &cam.correspondences,
                &CalibConfig::default(),
            )
            .unwrap();
            let t = truth.camera(&cam.name).unwrap();
            let err = (r.camera.center_in_world() - DVec3::from(t.center_cm)).length();
            if config.click_noise_px == 0.0 {
                assert!(
                    err < 1e-6,
                    "{}: exact clicks, centre error {err} cm",
                    cam.name
                );
            } else {
                // The report's prediction uses the noise estimated from few residuals; here the
                // click noise is known, so rescale the prediction to it.
                let n = r.points.len() as f64;
                let noise_estimate = (n * r.rms_px.powi(2) / (2.0 * n - 11.0)).sqrt();
                let sigma = r.center_sigma_cm.unwrap() * config.click_noise_px / noise_estimate;
                println!(
                    "studio clicks, {}: {} points, rms {:.2} px, centre error {err:.2} cm (predicted {sigma:.2} cm)",
                    cam.name,
                    r.points.len(),
                    r.rms_px
                );
                assert!(
                    err < 4.0 * sigma,
                    "{}: centre error {err} cm, predicted {sigma} cm",
                    cam.name
                );
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn same_seed_same_bytes_different_seed_different_noise() {
    let config = StudioConfig {
        frames: 2,
        cameras: 2,
        width: 160,
        height: 120,
        ..StudioConfig::default()
    };
    let dirs = [temp_dir("seed-a"), temp_dir("seed-b"), temp_dir("seed-c")];
    run(&config, &dirs[0]);
    run(&config, &dirs[1]);
    run(&StudioConfig { seed: 2, ..config }, &dirs[2]);
    let read = |d: &Path, f: &str| std::fs::read(d.join("images/front").join(f)).unwrap();
    for f in ["background.png", "calibration.png", "frame_000001.png"] {
        assert_eq!(
            read(&dirs[0], f),
            read(&dirs[1], f),
            "{f} differs between identical runs"
        );
        assert_ne!(
            read(&dirs[0], f),
            read(&dirs[2], f),
            "{f} identical across seeds"
        );
    }
    for d in dirs {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn the_default_occlusion_hides_the_left_forearm_from_one_camera() {
    let config = StudioConfig::default();
    let cameras = studio::cameras(&config).unwrap();
    let clip = studio::motion_clip(&config).unwrap();
    let shape = PersonShape::default();
    let schedule = disturb::plan(&config.disturbances, &cameras, &clip, &shape, config.seed);
    let plan = schedule
        .occlusion
        .as_ref()
        .expect("the demo has an occlusion");
    assert_eq!(plan.side, Side::Left);
    assert!((8..=10).contains(&plan.frames.len()));
    let cam = &cameras[plan.camera];
    let renderer = CameraRenderer::new(cam, &Room::default(), &Lighting::default());
    for f in plan.frames.clone() {
        let objects = studio::frame_objects(&clip, &schedule, f);
        let arm = voxarm::engine::pose::arm_in_world(
            &shape.skeleton,
            &clip.frames[f].placement,
            &clip.frames[f].params_deg,
            Side::Left,
        );
        let mut hidden = 0;
        for k in 0..=10 {
            let p = arm.elbow_cm.lerp(arm.wrist_cm, f64::from(k) / 10.0);
            let px = cam.project(p).unwrap();
            let hit = renderer
                .first_hit_at_pixel(&objects, [px.x as u32, px.y as u32])
                .unwrap();
            hidden += usize::from(hit.label == Label::Occluder);
        }
        assert_eq!(
            hidden, 11,
            "frame {f}: only {hidden} of 11 forearm points hidden"
        );
    }
    // Outside the stretch the occluder is gone.
    let before = plan.frames.start - 1;
    assert!(
        studio::frame_objects(&clip, &schedule, before)
            .iter()
            .all(|p| p.material.label != Label::Occluder)
    );
}
