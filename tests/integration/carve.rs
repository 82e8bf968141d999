//! Voxel carving: the fast carver against a plain reference, the hull's invariants, the
//! occlusion-aware mode on the studio person, and bad input.

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use voxarm::engine::camera::{Camera, RadialDistortion, Ray};
use voxarm::engine::carve::{CameraMasks, CarveConfig, CarveError, Carver, OutsidePolicy};
use voxarm::engine::mask::Mask;
use voxarm::engine::pose::Side;
use voxarm::engine::studio::render::{CameraRenderer, RenderSettings};
use voxarm::engine::studio::rig;
use voxarm::engine::studio::room::{Lighting, Room};
use voxarm::engine::studio::scene::{self, PersonPart, PersonShape};
use voxarm::engine::studio::shapes::{Label, Primitive};
use voxarm::engine::studio::{self, StudioConfig, disturb};
use voxarm::engine::voxel::{Grid, GridError};

/// The pixel a voxel centre falls in, `None` outside the image or behind the camera.
fn pixel_of(cam: &Camera, centre: DVec3) -> Option<(usize, usize)> {
    let (px, depth) = cam.project_with_depth(centre);
    let (x, y) = (px.x.floor(), px.y.floor());
    (depth > 0.0
        && x >= 0.0
        && y >= 0.0
        && x < f64::from(cam.image_size_px[0])
        && y < f64::from(cam.image_size_px[1]))
    .then_some((x as usize, y as usize))
}

/// The plain definition: project every voxel centre, count rejecting cameras.
pub fn reference(
    grid: &Grid,
    cameras: &[Camera],
    masks: &[Mask],
    config: &CarveConfig,
) -> Vec<u32> {
    let mut out = Vec::new();
    for v in 0..grid.len() {
        let centre = grid.center_of_index(v);
        let (mut rejections, mut views) = (0, 0);
        for (cam, mask) in cameras.iter().zip(masks) {
            let pixel = pixel_of(cam, centre);
            let inside = pixel.is_some();
            let rejected = if let Some((x, y)) = pixel {
                !mask.get(x, y)
            } else {
                config.outside == OutsidePolicy::Reject
            };
            rejections += usize::from(rejected);
            views += usize::from(inside);
        }
        if rejections <= config.max_rejections && views >= config.min_views {
            out.push(v as u32);
        }
    }
    out
}

/// The plain definition of the skin label and of blame, for the voxels `kept`: per voxel,
/// the cameras whose image holds its centre and whether each sees skin there or rejects it.
fn reference_skin_and_blame(
    grid: &Grid,
    cameras: &[Camera],
    masks: &[Mask],
    skins: &[Mask],
    config: &CarveConfig,
) -> (Vec<u32>, Vec<Vec<u32>>) {
    let kept: std::collections::HashSet<u32> = reference(grid, cameras, masks, config)
        .into_iter()
        .collect();
    let mut skin = Vec::new();
    let mut blame = vec![Vec::new(); cameras.len()];
    for v in 0..grid.len() {
        let centre = grid.center_of_index(v);
        let (mut skin_views, mut views, mut rejecting) = (0, 0, Vec::new());
        for (c, cam) in cameras.iter().enumerate() {
            let pixel = pixel_of(cam, centre);
            views += usize::from(pixel.is_some());
            if let Some((x, y)) = pixel {
                skin_views += usize::from(skins[c].get(x, y));
                if !masks[c].get(x, y) {
                    rejecting.push(c);
                }
            } else if config.outside == OutsidePolicy::Reject {
                rejecting.push(c);
            }
        }
        if kept.contains(&(v as u32)) && skin_views >= config.min_skin_views {
            skin.push(v as u32);
        }
        if rejecting.len() == config.max_rejections + 1 && views >= config.min_views {
            for c in rejecting {
                blame[c].push(v as u32);
            }
        }
    }
    (skin, blame)
}

pub fn random_mask(rng: &mut ChaCha8Rng, w: usize, h: usize) -> Mask {
    let discs: Vec<(f64, f64, f64)> = (0..rng.random_range(1..6))
        .map(|_| {
            (
                rng.random_range(0.0..w as f64),
                rng.random_range(0.0..h as f64),
                rng.random_range(5.0..w as f64 / 3.0),
            )
        })
        .collect();
    Mask::from_fn(w, h, |x, y| {
        discs.iter().any(|&(cx, cy, r)| {
            (x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2) < r * r
        })
    })
}

fn masks_of(masks: &[Mask]) -> Vec<CameraMasks<'_>> {
    masks
        .iter()
        .map(|m| CameraMasks {
            carve: m,
            skin: None,
        })
        .collect()
}

#[test]
fn fast_carve_equals_the_reference_voxel_for_voxel() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    for trial in 0..12 {
        let grid = Grid {
            origin_cm: [
                rng.random_range(-60.0..-20.0),
                rng.random_range(-60.0..-20.0),
                rng.random_range(-40.0..0.0),
            ],
            voxel_cm: rng.random_range(1.5..4.0),
            dims: [
                rng.random_range(5..40),
                rng.random_range(5..40),
                rng.random_range(5..30),
            ],
        };
        let n = rng.random_range(1..6);
        let (w, h) = (rng.random_range(64..200), rng.random_range(48..160));
        let distortion = RadialDistortion {
            k1: if trial % 3 == 0 { -0.1 } else { 0.0 },
            k2: 0.0,
        };
        let cameras: Vec<Camera> = (0..n)
            .map(|_| {
                let angle: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                let dist = rng.random_range(90.0..300.0);
                let eye = DVec3::new(
                    dist * angle.cos(),
                    dist * angle.sin(),
                    rng.random_range(-50.0..150.0),
                );
                let focal = rng.random_range(0.5..1.5) * f64::from(w);
                Camera::look_at("c", [w, h], focal, eye, DVec3::ZERO, DVec3::Z)
                    .unwrap()
                    .with_distortion(distortion)
            })
            .collect();
        let masks: Vec<Mask> = (0..n)
            .map(|_| random_mask(&mut rng, w as usize, h as usize))
            .collect();
        let config = CarveConfig {
            outside: if trial % 2 == 0 {
                OutsidePolicy::Ignore
            } else {
                OutsidePolicy::Reject
            },
            max_rejections: trial % 3 % n,
            min_views: trial % 4 % (n + 1),
            ..CarveConfig::default()
        };
        // Skin inside the silhouettes (as the silhouette cut makes it), sometimes the whole
        // silhouette, so the whole-block shortcuts of both labels are taken.
        let skins: Vec<Mask> = masks
            .iter()
            .map(|m| {
                let extra = random_mask(&mut rng, w as usize, h as usize);
                let all = rng.random_bool(0.3);
                Mask::from_fn(w as usize, h as usize, |x, y| {
                    m.get(x, y) && (all || extra.get(x, y))
                })
            })
            .collect();
        let config = CarveConfig {
            min_skin_views: trial % 3 + 1,
            ..config
        };
        let carver = Carver::new(grid, cameras.clone()).unwrap();
        let views: Vec<CameraMasks<'_>> = masks
            .iter()
            .zip(&skins)
            .map(|(m, s)| CameraMasks {
                carve: m,
                skin: Some(s),
            })
            .collect();
        let hull = carver.carve(&views, &config).unwrap();
        let mut fast = hull.occupied.clone();
        fast.sort_unstable();
        let slow = reference(&grid, &cameras, &masks, &config);
        assert_eq!(
            fast,
            slow,
            "trial {trial}: {} fast vs {} reference voxels",
            fast.len(),
            slow.len()
        );
        let (skin, blame) = reference_skin_and_blame(&grid, &cameras, &masks, &skins, &config);
        let labelled = hull.skin.as_ref().expect("skin masks given: skin labelled");
        let fast_skin: Vec<u32> = (0..grid.len() as u32)
            .filter(|&v| labelled.contains(v as usize))
            .collect();
        assert!(
            fast_skin == skin,
            "trial {trial}: skin labels differ ({} fast, {} reference)",
            fast_skin.len(),
            skin.len()
        );
        let fast_blame = carver.blame(&views, &config).unwrap();
        for (c, b) in fast_blame.iter().enumerate() {
            let mut got = b.voxels.clone();
            got.sort_unstable();
            assert!(
                got == blame[c],
                "trial {trial}: camera {c}'s blame differs ({} fast, {} reference)",
                got.len(),
                blame[c].len()
            );
        }
    }
}

#[test]
fn a_kept_voxel_is_seen_by_at_least_min_views_cameras() {
    let cameras = rig::cameras(4, 160, 120, RadialDistortion::default()).unwrap();
    // Full masks: every camera that sees a voxel keeps it, so only the view count decides.
    let masks: Vec<Mask> = (0..4)
        .map(|_| Mask::from_fn(160, 120, |_, _| true))
        .collect();
    let grid = Grid {
        origin_cm: [-300.0, -300.0, -100.0],
        voxel_cm: 10.0,
        dims: [60, 60, 40],
    };
    let carver = Carver::new(grid, cameras).unwrap();
    let mut counts = Vec::new();
    for min_views in 1..=4 {
        let config = CarveConfig {
            min_views,
            ..CarveConfig::default()
        };
        let hull = carver.carve(&masks_of(&masks), &config).unwrap();
        for &v in &hull.occupied {
            let views = (0..4)
                .filter(|&c| carver.pixel_of(c, v as usize) != voxarm::engine::carve::OUTSIDE)
                .count();
            assert!(views >= min_views, "voxel {v}: {views} views < {min_views}");
        }
        counts.push(hull.count());
    }
    // This grid reaches past every camera's field of view: each step drops voxels.
    assert!(counts.windows(2).all(|w| w[1] < w[0]), "{counts:?}");
}

#[test]
fn more_cameras_never_add_voxels_and_kept_voxels_lie_in_every_silhouette() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let cameras = rig::cameras(6, 160, 120, RadialDistortion::default()).unwrap();
    let masks: Vec<Mask> = (0..6).map(|_| random_mask(&mut rng, 160, 120)).collect();
    let grid = Grid {
        origin_cm: [-75.0, -75.0, -30.0],
        voxel_cm: 3.0,
        dims: [50, 50, 34],
    };
    // The visual hull proper: every camera that sees a voxel must agree, and one view is
    // enough to keep it. (The default `min_views = 2` drops voxels only one camera sees; a
    // new camera can then add the voxels it is the second view of.)
    let config = CarveConfig {
        min_views: 1,
        ..CarveConfig::default()
    };
    let mut previous: Option<Vec<u32>> = None;
    for n in 1..=6 {
        let carver = Carver::new(grid, cameras[..n].to_vec()).unwrap();
        let hull = carver.carve(&masks_of(&masks[..n]), &config).unwrap();
        if let Some(prev) = &previous {
            let set: std::collections::HashSet<_> = prev.iter().collect();
            assert!(
                hull.occupied.iter().all(|v| set.contains(v)),
                "camera {n} added voxels"
            );
        }
        for &v in &hull.occupied {
            for (c, mask) in masks.iter().enumerate().take(n) {
                let px = carver.pixel_of(c, v as usize);
                if px != voxarm::engine::carve::OUTSIDE {
                    assert_eq!(mask.bytes()[px as usize], 1);
                }
            }
        }
        previous = Some(hull.occupied);
    }
}

/// Inside a convex primitive: rays both ways from the point leave through its surface.
fn inside(p: &Primitive, point: DVec3) -> bool {
    [DVec3::X, -DVec3::X].iter().all(|&d| {
        p.intersect(&Ray {
            origin_in_world: point,
            dir_in_world: d,
        })
        .is_some()
    })
}

/// Perfect silhouettes: every pixel the body touches (centre labels, grown by one pixel so
/// that a body point anywhere in a pixel counts).
fn perfect_masks(
    renderers: &[CameraRenderer],
    objects: &[Primitive],
    keep: impl Fn(Label) -> bool,
) -> Vec<Mask> {
    renderers
        .iter()
        .map(|r| {
            let img = r.render(
                objects,
                &RenderSettings {
                    noise_sigma: 0.0,
                    ..RenderSettings::default()
                },
            );
            let [w, h] = r.image_size_px().map(|v| v as usize);
            let on = |x: usize, y: usize| keep(img.labels[y * w + x]);
            Mask::from_fn(w, h, |x, y| {
                (y.saturating_sub(1)..=(y + 1).min(h - 1))
                    .any(|yy| (x.saturating_sub(1)..=(x + 1).min(w - 1)).any(|xx| on(xx, yy)))
            })
        })
        .collect()
}

#[test]
fn perfect_silhouettes_keep_every_voxel_inside_the_body() {
    let config = StudioConfig::default();
    let cameras = studio::cameras(&config).unwrap();
    let clip = studio::motion_clip(&config).unwrap();
    let renderers: Vec<_> = cameras
        .iter()
        .map(|c| CameraRenderer::new(c, &Room::default(), &Lighting::default()))
        .collect();
    let grid = Grid::default();
    let carver = Carver::new(grid, cameras.clone()).unwrap();
    let schedule = disturb::Schedule::default();
    for frame in [0, 30, 60, 100] {
        let objects = studio::frame_objects(&clip, &schedule, frame);
        let masks = perfect_masks(&renderers, &objects, Label::is_person);
        let hull = carver
            .carve(&masks_of(&masks), &CarveConfig::default())
            .unwrap();
        let mut inside_count = 0;
        for v in 0..grid.len() {
            let c = grid.center_of_index(v);
            if objects.iter().any(|p| p.aabb().contains(c) && inside(p, c)) {
                inside_count += 1;
                assert!(
                    hull.set.contains(v),
                    "frame {frame}: voxel at {c} inside the body was carved away"
                );
            }
        }
        assert!(
            inside_count > 5000,
            "frame {frame}: only {inside_count} body voxels in the grid"
        );
        // The hull is a visual hull: bigger than the body, but not the whole box.
        assert!(hull.count() >= inside_count && hull.count() < grid.len() / 10);
    }
}

#[test]
fn occlusion_aware_carve_keeps_a_forearm_the_skin_only_carve_loses() {
    let config = StudioConfig::default();
    let cameras = studio::cameras(&config).unwrap();
    let clip = studio::motion_clip(&config).unwrap();
    let shape = PersonShape::default();
    let renderers: Vec<_> = cameras
        .iter()
        .map(|c| CameraRenderer::new(c, &Room::default(), &Lighting::default()))
        .collect();
    // A pose with a forearm behind the back: search a few for the one a camera sees least.
    let mut best = (0.0, [0.0; 8], Side::Left);
    for side in Side::BOTH {
        for flexion in [-40.0, -25.0, -10.0] {
            for abduction in [0.0, 10.0] {
                for elbow in [30.0, 60.0, 90.0] {
                    let mut params = clip.frames[0].params_deg;
                    let o = side.offset();
                    params[o] = flexion;
                    params[o + 1] = abduction;
                    params[o + 2] = 0.0;
                    params[o + 3] = elbow;
                    let objects = scene::person_primitives(&shape, &params);
                    let arm = voxarm::engine::pose::arm_in_world(
                        &shape.skeleton,
                        &shape.placement,
                        &params,
                        side,
                    );
                    for (c, cam) in cameras.iter().enumerate() {
                        let hidden = (0..=10)
                            .filter(|k| {
                                let p = arm.elbow_cm.lerp(arm.wrist_cm, f64::from(*k) / 10.0);
                                cam.project(p).is_some_and(|px| {
                                    renderers[c]
                                        .first_hit_at_pixel(&objects, [px.x as u32, px.y as u32])
                                        .is_some_and(|h| h.label == Label::Shirt)
                                })
                            })
                            .count() as f64
                            / 11.0;
                        if hidden > best.0 {
                            best = (hidden, params, side);
                        }
                    }
                }
            }
        }
    }
    let (hidden, params, side) = best;
    assert!(
        hidden >= 0.5,
        "no pose hides a forearm behind the torso ({hidden})"
    );
    let objects = scene::person_primitives(&shape, &params);
    let foreground = perfect_masks(&renderers, &objects, Label::is_person);
    let skin = perfect_masks(&renderers, &objects, |l| l == Label::Skin);
    let grid = Grid::default();
    let carver = Carver::new(grid, cameras).unwrap();
    let skin_only = carver
        .carve(&masks_of(&skin), &CarveConfig::default())
        .unwrap();
    let aware_masks: Vec<CameraMasks> = foreground
        .iter()
        .zip(&skin)
        .map(|(f, s)| CameraMasks {
            carve: f,
            skin: Some(s),
        })
        .collect();
    let aware = carver.carve(&aware_masks, &CarveConfig::default()).unwrap();
    let aware_skin = aware.skin.as_ref().unwrap();
    let forearm_id = PersonPart::arm(side)[1].id();
    let forearm = objects.iter().find(|p| p.id == forearm_id).unwrap();
    let (mut total, mut by_skin_only, mut by_aware) = (0usize, 0usize, 0usize);
    for v in 0..grid.len() {
        let c = grid.center_of_index(v);
        if forearm.aabb().contains(c) && inside(forearm, c) {
            total += 1;
            by_skin_only += usize::from(skin_only.set.contains(v));
            by_aware += usize::from(aware_skin.contains(v));
        }
    }
    let (a, s) = (
        by_aware as f64 / total as f64,
        by_skin_only as f64 / total as f64,
    );
    println!(
        "pose {params:?} {side:?} forearm ({hidden:.2} hidden): skin-only keeps {s:.2}, occlusion-aware {a:.2}"
    );
    assert!(a > 0.9, "occlusion-aware keeps only {a} of the forearm");
    assert!(
        s < 0.6,
        "skin-only keeps {s} of the forearm although it is hidden in one view"
    );
}

#[test]
fn bad_carve_input_gives_typed_errors() {
    let cameras = rig::cameras(2, 160, 120, RadialDistortion::default()).unwrap();
    let carver = Carver::new(Grid::default(), cameras.clone()).unwrap();
    let good = Mask::from_fn(160, 120, |x, y| {
        (60..100).contains(&x) && (30..90).contains(&y)
    });
    let small = Mask::from_fn(80, 60, |_, _| true);
    let empty = Mask::empty(160, 120);
    let masks = |a: &'static str| -> Vec<CameraMasks<'_>> {
        let second = match a {
            "small" => &small,
            "empty" => &empty,
            _ => &good,
        };
        vec![
            CameraMasks {
                carve: &good,
                skin: None,
            },
            CameraMasks {
                carve: second,
                skin: None,
            },
        ]
    };
    let cfg = CarveConfig::default();
    assert!(matches!(
        carver.carve(&masks("small"), &cfg),
        Err(CarveError::MaskSize { .. })
    ));
    assert!(matches!(
        carver.carve(&masks("empty"), &cfg),
        Err(CarveError::EmptySilhouette { .. })
    ));
    assert!(matches!(
        carver.carve(&masks("good")[..1], &cfg),
        Err(CarveError::MaskCount { .. })
    ));
    let huge = Grid {
        dims: [5000, 5000, 5000],
        ..Grid::default()
    };
    assert!(matches!(
        Carver::new(huge, cameras.clone()),
        Err(CarveError::Grid(GridError::TooLarge { .. }))
    ));
    assert!(matches!(
        Carver::new(Grid::default(), Vec::new()),
        Err(CarveError::NoCameras)
    ));
    let _ = scene::MARKER_RADIUS_CM;
}

#[test]
fn a_camera_without_a_matrix_cannot_carve() {
    use voxarm::engine::pipeline::{FramePipeline, PipelineError};
    use voxarm::engine::project::{Project, ProjectCamera, ProjectError};
    let project = Project::new(
        "uncalibrated",
        vec![ProjectCamera {
            name: "front".into(),
            image_size_px: [640, 480],
            image_from_world: None,
            distortion: RadialDistortion::default(),
            correspondences: Vec::new(),
            images: Default::default(),
            intrinsics: None,
            silhouette: Default::default(),
        }],
    );
    let Err(err) = FramePipeline::new(project, std::path::Path::new("p.json")) else {
        panic!("an uncalibrated camera was accepted");
    };
    assert!(
        matches!(
            err,
            PipelineError::Project(ProjectError::NotCalibrated { .. })
        ),
        "{err}"
    );
    assert!(err.to_string().contains("voxarm calibrate"), "{err}");
}
