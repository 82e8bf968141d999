//! Disturbances that make the paper's "low match" frames, planned before rendering.
//!
//! - Occlusion: a dark box stands between one camera and the person for a stretch of frames,
//!   placed and sized from the truth so that it hides one forearm in that camera.
//! - Dropped frames: a camera delivers a black image.
//! - Lighting change: the light dims for a stretch (background difference then fires).
//! - Noise burst: the sensor noise rises for a stretch.
//!
//! Every choice is seeded, so a studio run is reproducible.

use std::ops::Range;

use glam::{DVec2, DVec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::scene::{Occluder, OccluderShape, PersonShape};
use crate::engine::camera::Camera;
use crate::engine::motion::MotionClip;
use crate::engine::pose::{self, Side};

/// Frames an occlusion lasts at most (the "about 10 frames").
pub const OCCLUSION_FRAMES: usize = 10;
/// The occluder stands at this share of the way from the camera to the forearm: close
/// enough to hide it, far enough not to fill the image.
const OCCLUDER_DEPTH_SHARE: f64 = 0.45;
/// Margin around the forearm's image extent that the occluder also covers (px).
const OCCLUDER_MARGIN_PX: f64 = 25.0;
const OCCLUDER_HALF_THICKNESS_CM: f64 = 3.0;
/// A lighting change dims the light to this share.
pub const DIMMED_GAIN: f64 = 0.65;
/// A noise burst multiplies the sensor noise by this.
pub const NOISE_BURST_FACTOR: f64 = 4.0;
/// Length of a lighting change or a noise burst.
const STRETCH_FRAMES: usize = 8;

/// Which disturbances to plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DisturbanceConfig {
    pub occlusion: bool,
    pub dropped_frames: usize,
    pub lighting_change: bool,
    pub noise_burst: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OcclusionPlan {
    pub camera: usize,
    pub side: Side,
    pub frames: Range<usize>,
    pub occluder: Occluder,
}

/// What happens when, for a whole sequence.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Schedule {
    pub occlusion: Option<OcclusionPlan>,
    /// (camera index, frame index) pairs delivering black images.
    pub dropped: Vec<(usize, usize)>,
    pub dimmed: Option<Range<usize>>,
    pub noise_burst: Option<Range<usize>>,
}

impl Schedule {
    pub fn occluder_at(&self, frame: usize) -> Option<&Occluder> {
        self.occlusion
            .as_ref()
            .filter(|o| o.frames.contains(&frame))
            .map(|o| &o.occluder)
    }

    pub fn is_dropped(&self, camera: usize, frame: usize) -> bool {
        self.dropped.contains(&(camera, frame))
    }

    pub fn gain_at(&self, frame: usize) -> f64 {
        if self.dimmed.as_ref().is_some_and(|r| r.contains(&frame)) {
            DIMMED_GAIN
        } else {
            1.0
        }
    }

    pub fn noise_factor_at(&self, frame: usize) -> f64 {
        if self
            .noise_burst
            .as_ref()
            .is_some_and(|r| r.contains(&frame))
        {
            NOISE_BURST_FACTOR
        } else {
            1.0
        }
    }

    /// Did any disturbance touch this frame (in any camera)?
    pub fn touches(&self, frame: usize) -> bool {
        self.occluder_at(frame).is_some()
            || self.dropped.iter().any(|&(_, f)| f == frame)
            || (self.gain_at(frame) - 1.0).abs() > 0.0
            || (self.noise_factor_at(frame) - 1.0).abs() > 0.0
    }

    /// One line per disturbance, for the truth file and the CLI report.
    pub fn describe(&self, cameras: &[Camera]) -> Vec<serde_json::Value> {
        let mut out = Vec::new();
        if let Some(o) = &self.occlusion {
            out.push(serde_json::json!({
                "kind": "occlusion",
                "camera": cameras[o.camera].name,
                "hides": format!("{}_forearm", o.side.name()),
                "frames": [o.frames.start, o.frames.end - 1],
            }));
        }
        for &(c, f) in &self.dropped {
            out.push(serde_json::json!({"kind": "dropped_frame", "camera": cameras[c].name, "frames": [f, f]}));
        }
        if let Some(r) = &self.dimmed {
            out.push(serde_json::json!({"kind": "lighting_change", "gain": DIMMED_GAIN, "frames": [r.start, r.end - 1]}));
        }
        if let Some(r) = &self.noise_burst {
            out.push(serde_json::json!({"kind": "noise_burst", "factor": NOISE_BURST_FACTOR, "frames": [r.start, r.end - 1]}));
        }
        out
    }
}

/// A stretch of `len` frames starting at `share` of the sequence, clipped to it.
fn stretch(frames: usize, share: f64, len: usize) -> Option<Range<usize>> {
    if frames < 3 {
        return None;
    }
    let len = len.min(frames / 3).max(1);
    let start = ((frames as f64 * share) as usize).clamp(1, frames - len);
    Some(start..start + len)
}

/// Plans the disturbances for a sequence.
pub fn plan(
    config: &DisturbanceConfig,
    cameras: &[Camera],
    clip: &MotionClip,
    shape: &PersonShape,
    seed: u64,
) -> Schedule {
    let frames = clip.frames.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xD157_0B5E);
    let mut schedule = Schedule::default();
    if config.occlusion {
        schedule.occlusion = stretch(frames, 0.45, OCCLUSION_FRAMES)
            .and_then(|range| plan_occlusion(cameras, clip, shape, range));
    }
    if frames > 1 && !cameras.is_empty() {
        for _ in 0..config.dropped_frames.min(frames - 1) {
            let pick = (
                rng.random_range(0..cameras.len()),
                rng.random_range(1..frames),
            );
            if !schedule.dropped.contains(&pick) {
                schedule.dropped.push(pick);
            }
        }
        schedule.dropped.sort_unstable();
    }
    if config.lighting_change {
        schedule.dimmed = stretch(frames, 0.75, STRETCH_FRAMES);
    }
    if config.noise_burst {
        schedule.noise_burst = stretch(frames, 0.2, STRETCH_FRAMES);
    }
    schedule
}

/// Puts a box in front of the camera that sees the left forearm best (the left-front camera
/// in the paper's rig), covering the forearm over the whole stretch.
fn plan_occlusion(
    cameras: &[Camera],
    clip: &MotionClip,
    shape: &PersonShape,
    frames: Range<usize>,
) -> Option<OcclusionPlan> {
    let side = Side::Left;
    let camera = cameras
        .iter()
        .position(|c| c.name == "left_front")
        .unwrap_or(cameras.len().checked_sub(1)?);
    let cam = &cameras[camera];
    let mut pixels = Vec::new();
    let mut depth_sum = 0.0;
    for f in frames.clone() {
        let frame = &clip.frames[f];
        let arm = pose::arm_in_world(&shape.skeleton, &frame.placement, &frame.params_deg, side);
        for k in 0..=4 {
            let p = arm.elbow_cm.lerp(arm.wrist_cm, f64::from(k) / 4.0);
            let (px, depth) = cam.project_with_depth(p);
            if depth > 0.0 {
                pixels.push(px);
                depth_sum += depth;
            }
        }
    }
    if pixels.is_empty() {
        return None;
    }
    let min = pixels
        .iter()
        .copied()
        .fold(DVec2::splat(f64::INFINITY), DVec2::min);
    let max = pixels
        .iter()
        .copied()
        .fold(DVec2::splat(f64::NEG_INFINITY), DVec2::max);
    let depth = OCCLUDER_DEPTH_SHARE * depth_sum / pixels.len() as f64;
    let k = &cam.decomposition().k;
    let half_width = ((max.x - min.x) / 2.0 + OCCLUDER_MARGIN_PX) * depth / k[(0, 0)];
    let half_height = ((max.y - min.y) / 2.0 + OCCLUDER_MARGIN_PX) * depth / k[(1, 1)];
    let ray = cam.ray_through((min + max) / 2.0);
    let r = cam.decomposition().camera_from_world_rotation;
    let right = DVec3::new(r[(0, 0)], r[(0, 1)], r[(0, 2)]);
    let view = DVec3::new(r[(2, 0)], r[(2, 1)], r[(2, 2)]);
    let along = ray.dir_in_world.dot(view).max(1e-6);
    let center = ray.at(depth / along);
    let yaw = right.y.atan2(right.x);
    let tilt = view.z.atan2(view.truncate().length());
    Some(OcclusionPlan {
        camera,
        side,
        frames,
        occluder: Occluder {
            center_in_world: center.to_array(),
            yaw_deg: yaw.to_degrees(),
            tilt_deg: tilt.to_degrees(),
            shape: OccluderShape::Box {
                half_extents_cm: [half_width, OCCLUDER_HALF_THICKNESS_CM, half_height],
            },
        },
    })
}
