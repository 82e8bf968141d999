//! Image-level tests of the renderer: colours where the truth says, labels consistent with
//! colours, determinism per seed, anti-aliased edges, conservative binning, visible markers.
//! Its speed is the `studio_render_640x480` bench.

use super::*;
use crate::engine::camera::RadialDistortion;
use crate::engine::pose::{self, Side};
use crate::engine::studio::scene::{
    MARKER_RADIUS_CM, PersonShape, Scene, cube_frame_primitives, marker_primitive_id,
    person_primitives,
};
use glam::DMat3;

/// Arms out to the sides and bent, so both wrists are clear of the torso.
const POSE: [f64; 8] = [20.0, 45.0, 10.0, 40.0, -10.0, 50.0, 0.0, 60.0];

fn camera_at(eye: DVec3, target: DVec3) -> Camera {
    Camera::look_at("cam", [640, 480], 800.0, eye, target, DVec3::Z).expect("camera")
}

fn front_camera() -> Camera {
    camera_at(DVec3::new(350.0, 0.0, 20.0), DVec3::new(0.0, 0.0, 10.0))
}

fn renderer(camera: &Camera) -> CameraRenderer {
    CameraRenderer::new(camera, &Room::default(), &Lighting::default())
}

fn pixel(r: &Rendered, x: u32, y: u32) -> ([u8; 3], Label) {
    (
        r.rgb.get_pixel(x, y).0,
        r.labels[(y * r.rgb.width() + x) as usize],
    )
}

/// Skin hue at any brightness (albedo (0.80, 0.58, 0.46)): red > green > blue and red
/// at least 1.3 x blue. Shirt, hair, trousers, markers and backdrop all fail it.
fn is_skin_coloured(c: [u8; 3]) -> bool {
    let [r, g, b] = c.map(f64::from);
    r > g && g > b && r > 1.3 * b
}

/// The backdrop (walls and floor, bright or dim): blue clearly above red and green.
fn is_blue(c: [u8; 3]) -> bool {
    let [r, g, b] = c.map(f64::from);
    b > 1.5 * r && b > r + 30.0 && b > g + 20.0
}

#[test]
fn wrists_are_skin_and_the_empty_room_is_blue() {
    let camera = front_camera();
    let out = renderer(&camera).render(
        &person_primitives(&PersonShape::default(), &POSE),
        &RenderSettings::default(),
    );
    let shape = PersonShape::default();
    for side in Side::BOTH {
        let arm = pose::arm_in_world(&shape.skeleton, &shape.placement, &POSE, side);
        let px = camera.project(arm.wrist_cm).expect("in front");
        let (c, label) = pixel(&out, px.x as u32, px.y as u32);
        assert_eq!(label, Label::Skin, "{side:?} wrist");
        assert!(is_skin_coloured(c), "{side:?} wrist {c:?}");
    }
    for (x, y) in [(10, 10), (630, 200), (40, 300)] {
        let (c, label) = pixel(&out, x, y);
        assert_eq!(label, Label::Background);
        assert!(is_blue(c), "({x}, {y}) {c:?}");
    }
}

#[test]
fn labels_agree_with_colours_away_from_edges() {
    let out = renderer(&front_camera()).render(
        &person_primitives(&PersonShape::default(), &POSE),
        &RenderSettings::default(),
    );
    let (w, h) = (out.rgb.width() as usize, out.rgb.height() as usize);
    let (mut skin, mut blue) = (0, 0);
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let label = out.labels[y * w + x];
            let interior = (y - 1..=y + 1)
                .all(|yy| (x - 1..=x + 1).all(|xx| out.labels[yy * w + xx] == label));
            if !interior {
                continue;
            }
            let c = out.rgb.get_pixel(x as u32, y as u32).0;
            match label {
                Label::Skin => {
                    skin += 1;
                    assert!(is_skin_coloured(c), "skin at ({x}, {y}) is {c:?}");
                }
                Label::Background => {
                    blue += 1;
                    assert!(is_blue(c), "background at ({x}, {y}) is {c:?}");
                }
                _ => assert!(!is_blue(c), "{label:?} at ({x}, {y}) looks blue: {c:?}"),
            }
        }
    }
    // Two bare arms plus face and neck: thousands of skin pixels at this distance.
    assert!(skin > 3_000, "{skin}");
    assert!(blue > w * h / 2, "{blue}");
}

#[test]
fn same_seed_same_bytes_other_seed_other_noise() {
    let r = renderer(&front_camera());
    let objects = person_primitives(&PersonShape::default(), &POSE);
    let settings = RenderSettings {
        seed: 5,
        stream: 1_000_003,
        ..RenderSettings::default()
    };
    let a = r.render(&objects, &settings);
    assert_eq!(a, r.render(&objects, &settings));
    let b = r.render(
        &objects,
        &RenderSettings {
            seed: 6,
            ..settings
        },
    );
    let c = r.render(
        &objects,
        &RenderSettings {
            stream: 1_000_004,
            ..settings
        },
    );
    assert_ne!(a.rgb, b.rgb);
    assert_ne!(a.rgb, c.rgb);
    assert_eq!(a.labels, b.labels);
    // The noise itself: against the noise-free image, the spread is the set sigma (both
    // images are rounded, adding 2 x 1/12 level^2; clipping is rare at these levels).
    let clean = r.render(
        &objects,
        &RenderSettings {
            noise_sigma: 0.0,
            ..settings
        },
    );
    let diffs: Vec<f64> = a
        .rgb
        .as_raw()
        .iter()
        .zip(clean.rgb.as_raw())
        .map(|(&x, &y)| f64::from(x) - f64::from(y))
        .collect();
    let var = diffs.iter().map(|d| d * d).sum::<f64>() / diffs.len() as f64;
    let expected = settings.noise_sigma.powi(2) + 1.0 / 6.0;
    assert!(
        (var - expected).abs() < 0.15 * expected,
        "{var} vs {expected}"
    );
}

#[test]
fn the_gain_scales_every_level() {
    let r = renderer(&front_camera());
    let objects = person_primitives(&PersonShape::default(), &POSE);
    let clean = RenderSettings {
        noise_sigma: 0.0,
        ..RenderSettings::default()
    };
    let full = r.render(&objects, &clean);
    let dim = r.render(&objects, &RenderSettings { gain: 0.5, ..clean });
    for (&a, &b) in full.rgb.as_raw().iter().zip(dim.rgb.as_raw()) {
        // Radiance is linear in the light; each image rounds once (1/2 level each).
        assert!((f64::from(a) / 2.0 - f64::from(b)).abs() <= 0.75, "{a} {b}");
    }
    assert_eq!(full.labels, dim.labels);
}

#[test]
fn anti_aliasing_gives_intermediate_colours_on_edges() {
    // A grey board facing the camera, turned 10 deg in the image so its edges cross
    // pixels at every sub-pixel phase; no noise.
    let board = Primitive::cuboid(
        1,
        super::super::scene::OCCLUDER,
        DVec3::new(0.0, 0.0, 10.0),
        DMat3::from_rotation_x(10f64.to_radians()),
        DVec3::new(1.0, 40.0, 40.0),
    );
    let out = renderer(&front_camera()).render(
        &[board],
        &RenderSettings {
            noise_sigma: 0.0,
            ..RenderSettings::default()
        },
    );
    let w = out.rgb.width();
    let y = 240;
    let row: Vec<[u8; 3]> = (0..w).map(|x| out.rgb.get_pixel(x, y).0).collect();
    let inside = row[320];
    let outside = row[100];
    // Along the row, the blue channel drops from the wall's to the board's; the pixels
    // the edge crosses take values in between.
    let (lo, hi) = (inside[2].min(outside[2]), inside[2].max(outside[2]));
    assert!(hi - lo > 60, "{inside:?} {outside:?}");
    let margin = (hi - lo) / 10;
    let mut mixed = 0;
    for ty in 180..300 {
        for x in 0..w {
            let b = out.rgb.get_pixel(x, ty).0[2];
            if b > lo + margin && b < hi - margin {
                mixed += 1;
            }
        }
    }
    // 120 rows with two edges each: an edge pixel is mixed unless its coverage is within
    // 1/10 of empty or full, so about 80 % of the 240 crossings are; ask for half.
    assert!(mixed > 120, "{mixed}");
}

/// The binned, supersampled renderer sees exactly what brute-force ray casting sees.
#[test]
fn binning_loses_nothing_even_with_distortion() {
    let shape = PersonShape::default();
    let cube_points: Vec<DVec3> = (0..8)
        .map(|i| {
            let s = |bit: usize| if i & bit == 0 { -25.0 } else { 25.0 };
            DVec3::new(s(1) + 60.0, s(2), s(4) + 15.0)
        })
        .collect();
    let edges = [
        (0, 1),
        (2, 3),
        (4, 5),
        (6, 7),
        (0, 2),
        (1, 3),
        (4, 6),
        (5, 7),
        (0, 4),
        (1, 5),
        (2, 6),
        (3, 7),
    ];
    let mut objects = person_primitives(&shape, &[120.0, 80.0, -30.0, 100.0, 0.0, 10.0, 0.0, 0.0]);
    objects.extend(cube_frame_primitives(&cube_points, &edges));
    for camera in [
        front_camera().with_distortion(RadialDistortion {
            k1: -0.25,
            k2: 0.08,
        }),
        camera_at(DVec3::new(200.0, 250.0, 120.0), DVec3::new(0.0, 0.0, 0.0)),
    ] {
        let r = renderer(&camera);
        let out = r.render(&objects, &RenderSettings::default());
        for y in (0..480).step_by(2) {
            for x in (0..640).step_by(2) {
                let id = r
                    .first_hit_at_pixel(&objects, [x, y])
                    .map(|h| h.primitive_id);
                assert_eq!(
                    Some(out.primitive_ids[(y * 640 + x) as usize]),
                    id,
                    "({x}, {y})"
                );
            }
        }
    }
}

#[test]
fn cube_markers_show_where_they_project() {
    // The paper's 50 cm cube (corners and edge midpoints) where the built-in target
    // stands, filmed from the front camera aimed at its centre.
    let corners: Vec<DVec3> = (0..8usize)
        .map(|i| {
            let s = |bit: usize| if i & bit == 0 { -25.0 } else { 25.0 };
            DVec3::new(s(1), s(2), s(4) + 15.0)
        })
        .collect();
    let edges: Vec<(usize, usize)> = (0..8usize)
        .flat_map(|i| {
            [1, 2, 4]
                .into_iter()
                .filter(move |b| i & b == 0)
                .map(move |b| (i, i | b))
        })
        .collect();
    let mut points = corners.clone();
    points.extend(edges.iter().map(|&(i, j)| (corners[i] + corners[j]) / 2.0));
    let eye = DVec3::new(350.0, 0.0, 20.0);
    let camera = camera_at(eye, DVec3::new(0.0, 0.0, 15.0));
    let objects = cube_frame_primitives(&points, &edges);
    let out = renderer(&camera).render(&objects, &RenderSettings::default());
    let scene = Scene {
        objects,
        ..Scene::default()
    };
    let mut shown = 0;
    for (i, &p) in points.iter().enumerate() {
        let id = marker_primitive_id(i);
        assert!(
            scene.visible_fraction(eye, p, MARKER_RADIUS_CM, id) >= 0.5,
            "marker {i}"
        );
        if !scene.sees_primitive(eye, p, id) {
            continue;
        }
        let px = camera.project(p).expect("in front");
        let (x, y) = (px.x as u32, px.y as u32);
        let index = (y * 640 + x) as usize;
        assert_eq!(
            (out.labels[index], out.primitive_ids[index]),
            (Label::Marker, id),
            "marker {i}"
        );
        let [r, g, b] = out.rgb.get_pixel(x, y).0.map(i32::from);
        assert!(
            r > b + 80 && g > b + 60,
            "marker {i} is yellow: {:?}",
            [r, g, b]
        );
        shown += 1;
    }
    assert!(shown >= 12, "{shown}");
}
