//! Keeping a moving person in view: the body's extreme points per frame, whether a camera
//! sees all of them, the rig moved back until every camera does, and the voxel grid grown
//! to the whole motion.
//!
//! The paper's rig films a person standing at the origin; a retargeted clip that leans,
//! reaches overhead or walks ([`RootMode::Full`]) can leave it. For [`RootMode::Yaw`] and
//! [`RootMode::Full`] clips each camera is moved back along its line of sight
//! ([`rig::cameras_moved_back`]) in steps of [`DISTANCE_SCALE_STEP`] until every frame's
//! head top, shoulders, elbows and hand tips project at least [`VIEW_MARGIN_PX`] inside
//! its image; a camera that would need more than [`MAX_DISTANCE_SCALE`] is an error
//! ([`StudioError::OutOfView`]) naming the camera, frame and body point. Procedural and
//! [`RootMode::Fixed`] clips keep the paper's rig untouched.

use glam::DVec3;

use super::scene::{PersonPart, PersonShape, person_primitives};
use super::{StudioConfig, StudioError, person_at};
use crate::engine::camera::{Camera, RadialDistortion};
use crate::engine::motion::{MotionClip, RootMode};
use crate::engine::pose::{self, Side};
use crate::engine::studio::rig;
use crate::engine::voxel::Grid;

/// How far inside the image border a body point must project: the radius of a limb (the
/// 5.5 cm upper arm) or of the head seen from the paper's 3.5 m through its 800 px lens is
/// about 12 px, so the outline around the point stays in the image too.
pub const VIEW_MARGIN_PX: f64 = 12.0;
/// Farthest a camera is moved back (times its distance in the paper's rig): at 3 times,
/// a forearm 6 cm thick is about 4 px wide in a 640 px image, about the least the carving
/// and fitting can still work with.
pub const MAX_DISTANCE_SCALE: f64 = 3.0;
/// Each step moves a camera back by this factor (5 %: at most 23 steps up to the maximum,
/// and the person ends no more than 5 % smaller than the tightest framing).
pub const DISTANCE_SCALE_STEP: f64 = 1.05;

/// The points of one frame's body that must stay in view, with their names.
pub fn extreme_points(shape: &PersonShape, params_deg: &[f64; 8]) -> Vec<(&'static str, DVec3)> {
    let mut out = vec![("head top", shape.head_top_in_world())];
    for side in Side::BOTH {
        let arm = pose::arm_in_world(&shape.skeleton, &shape.placement, params_deg, side);
        let hand_dir = arm.forearm_rotation * pose::SEGMENT_REST_DIR;
        let names = match side {
            Side::Left => ["left shoulder", "left elbow", "left hand tip"],
            Side::Right => ["right shoulder", "right elbow", "right hand tip"],
        };
        out.extend(names.into_iter().zip([
            arm.shoulder_cm,
            arm.elbow_cm,
            arm.wrist_cm + hand_dir * shape.hand_length_cm,
        ]));
    }
    out
}

/// Is the point in front of the camera and at least [`VIEW_MARGIN_PX`] inside its image?
pub fn sees(camera: &Camera, point_in_world: DVec3) -> bool {
    let Some(px) = camera.project(point_in_world) else {
        return false;
    };
    let [w, h] = camera.image_size_px.map(f64::from);
    let m = VIEW_MARGIN_PX;
    px.x >= m && px.y >= m && px.x <= w - m && px.y <= h - m
}

/// Every frame's [`extreme_points`].
pub fn clip_extreme_points(clip: &MotionClip) -> Vec<Vec<(&'static str, DVec3)>> {
    (0..clip.frames.len())
        .map(|f| {
            let (shape, params) = person_at(clip, f);
            extreme_points(&shape, &params)
        })
        .collect()
}

/// The first (frame, body point) the camera does not see.
pub fn first_unseen(
    camera: &Camera,
    points: &[Vec<(&'static str, DVec3)>],
) -> Option<(usize, &'static str)> {
    points.iter().enumerate().find_map(|(f, frame)| {
        frame
            .iter()
            .find(|(_, p)| !sees(camera, *p))
            .map(|(name, _)| (f, *name))
    })
}

/// The studio's cameras for this clip, and how far each was moved back (see the module
/// docs; all 1 for the paper's rig).
pub fn framed_cameras(
    config: &StudioConfig,
    clip: &MotionClip,
) -> Result<(Vec<Camera>, Vec<f64>), StudioError> {
    let distortion = RadialDistortion {
        k1: config.k1,
        k2: 0.0,
    };
    let build = |scales: &[f64]| {
        rig::cameras_moved_back(
            config.cameras,
            config.width,
            config.height,
            distortion,
            scales,
        )
    };
    let mut scales = vec![1.0; config.cameras];
    let moving = config.bvh.is_some() && config.bvh_root != RootMode::Fixed;
    if !moving {
        return Ok((build(&scales)?, scales));
    }
    let points = clip_extreme_points(clip);
    for i in 0..config.cameras {
        loop {
            let cameras = build(&scales)?;
            let camera = &cameras[i];
            let Some((frame, part)) = first_unseen(camera, &points) else {
                break;
            };
            let next = scales[i] * DISTANCE_SCALE_STEP;
            if next > MAX_DISTANCE_SCALE {
                return Err(StudioError::OutOfView {
                    camera: camera.name.clone(),
                    frame,
                    part,
                    max_scale: MAX_DISTANCE_SCALE,
                });
            }
            scales[i] = next;
        }
    }
    Ok((build(&scales)?, scales))
}

/// Parts of the person the voxel grid must hold besides the arms: torso, neck and head.
const UPPER_BODY_PARTS: [PersonPart; 7] = [
    PersonPart::Pelvis,
    PersonPart::Abdomen,
    PersonPart::Chest,
    PersonPart::ShoulderGirdle,
    PersonPart::Neck,
    PersonPart::Head,
    PersonPart::Hair,
];

/// `grid` grown (never shrunk, same lattice) to hold every frame's torso, neck and head
/// with one voxel around them.
pub fn grid_covering_upper_body(grid: &Grid, clip: &MotionClip) -> Grid {
    let ids: Vec<u32> = UPPER_BODY_PARTS.iter().map(|p| p.id()).collect();
    let mut corners = Vec::new();
    for f in 0..clip.frames.len() {
        let (shape, params) = person_at(clip, f);
        for prim in person_primitives(&shape, &params) {
            if ids.contains(&prim.id) {
                let b = prim.aabb();
                corners.extend([b.min_cm, b.max_cm]);
            }
        }
    }
    grid.grown_to_cover(&corners, grid.voxel_cm)
}

#[cfg(test)]
mod tests {
    use approx::assert_relative_eq;

    use super::*;
    use crate::engine::motion::upper_body_tests::bar_clips;
    use crate::engine::motion::{self, DEFAULT_FPS, DEFAULT_FRAMES};

    fn bvh_config(frames: usize) -> StudioConfig {
        StudioConfig {
            frames,
            bvh: Some("clip.bvh".into()),
            bvh_root: RootMode::Full,
            ..StudioConfig::default()
        }
    }

    #[test]
    fn the_paper_rig_is_kept_for_the_paper_person() {
        let config = StudioConfig::default();
        let clip = motion::procedural(DEFAULT_FRAMES, DEFAULT_FPS, 1);
        let (cameras, scales) = framed_cameras(&config, &clip).unwrap();
        assert_eq!(scales, vec![1.0; config.cameras]);
        assert_eq!(cameras, super::super::cameras(&config).unwrap());
        // Its torso and head fit the paper's space but for the pelvis, 8 + 14 cm below the
        // waist (plus a voxel), which the studio's grid reaches anyway for the hands of
        // hanging arms: the demo's grid is the same as when only the arms grew it.
        let paper = Grid::default();
        let grown = grid_covering_upper_body(&paper, &clip);
        assert_eq!(grown.max_cm(), paper.max_cm());
        assert_eq!(grown.origin_cm[..2], paper.origin_cm[..2]);
        assert_relative_eq!(grown.origin_cm[2], -23.0);
    }

    #[test]
    fn cameras_move_back_for_a_person_beyond_their_view() {
        // A person standing 2 m in front of the origin, 1.5 m from the front camera: the
        // head top leaves its image (it sees +-0.3 of the distance vertically, +-45 cm).
        let mut clip = motion::procedural(10, DEFAULT_FPS, 1);
        for f in &mut clip.frames {
            f.placement.position_cm = [200.0, 0.0, 0.0];
        }
        let config = bvh_config(clip.frames.len());
        let paper = super::super::cameras(&config).unwrap();
        let points = clip_extreme_points(&clip);
        assert!(first_unseen(&paper[0], &points).is_some());
        let (cameras, scales) = framed_cameras(&config, &clip).unwrap();
        assert!(scales[0] > 1.0, "{scales:?}");
        for camera in &cameras {
            assert_eq!(first_unseen(camera, &points), None, "{}", camera.name);
        }
        // Too far to fit (the camera above would have to rise past 3 x 2.3 m to see 3.3 m
        // forward): reported, naming the camera.
        for f in &mut clip.frames {
            f.placement.position_cm = [330.0, 0.0, 0.0];
        }
        let err = framed_cameras(&config, &clip).unwrap_err();
        assert!(
            matches!(&err, StudioError::OutOfView { camera, .. } if camera == "above"),
            "{err}"
        );
        assert!(err.to_string().contains("camera above"), "{err}");
    }

    /// The measurements the README and the issue quote, per BAR clip at 30 fps with
    /// `--bvh-root full`: frames, torso tilt and leans, shoulder offsets, horizontal travel,
    /// camera distance scales and the grown grid.
    #[test]
    fn bar_clips_stay_in_view_of_every_camera() {
        let Some(clips) = bar_clips() else { return };
        for (name, bvh) in &clips {
            let clip = motion::retarget_bvh(bvh, DEFAULT_FPS, None, RootMode::Full).unwrap();
            let config = bvh_config(clip.frames.len());
            let (cameras, scales) =
                framed_cameras(&config, &clip).unwrap_or_else(|e| panic!("{name}: {e}"));
            let points = clip_extreme_points(&clip);
            for camera in &cameras {
                for (f, frame) in points.iter().enumerate() {
                    for (part, p) in frame {
                        let px = camera.project(*p);
                        assert!(
                            px.is_some_and(|px| camera.in_image(px)),
                            "{name}: {part} of frame {f} outside {}",
                            camera.name
                        );
                    }
                }
            }
            let grid = grid_covering_upper_body(&Grid::default(), &clip);
            for f in 0..clip.frames.len() {
                let (shape, _) = person_at(&clip, f);
                for p in [
                    shape.head_top_in_world(),
                    shape.placement.point_in_world(DVec3::ZERO),
                ] {
                    assert!(
                        grid.voxel_at(p).is_some(),
                        "{name} frame {f}: {p} off the grid"
                    );
                }
            }
            let placements = clip.frames.iter().map(|f| f.placement);
            let tilt = placements
                .clone()
                .map(|p| (p.world_from_torso_rotation() * DVec3::Z).angle_between(DVec3::Z))
                .fold(0.0, f64::max)
                .to_degrees();
            let max = |f: &dyn Fn(&pose::TorsoPlacement) -> f64| {
                placements.clone().map(|p| f(&p)).fold(0.0, f64::max)
            };
            let forward = max(&|p| p.lean_forward_deg.abs());
            let side = max(&|p| p.lean_side_deg.abs());
            let offset = max(&|p| {
                p.shoulder_offset_cm
                    .iter()
                    .flatten()
                    .fold(0.0, |m: f64, v| m.max(v.abs()))
            });
            let reach = max(&|p| p.position_cm[0].hypot(p.position_cm[1]));
            let range = |axis: usize| {
                let v = placements.clone().map(|p| p.position_cm[axis]);
                v.clone().fold(f64::MIN, f64::max) - v.fold(f64::MAX, f64::min)
            };
            println!(
                "{name}: {} frames, torso tilt <= {tilt:.0} deg (forward {forward:.0}, side \
                 {side:.0}), shoulder offsets <= {offset:.1} cm, path {:.0} x {:.0} cm (<= \
                 {reach:.0} cm from the origin), camera scales {scales:.2?}, grid {:?}",
                clip.frames.len(),
                range(0),
                range(1),
                grid.dims
            );
        }
    }
}
