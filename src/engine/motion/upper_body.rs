//! The retargeted torso, clavicles and head: where the studio's torso stands and how it
//! leans, how far each shoulder moves from its mean, and where the head tips.
//!
//! The studio's world in the BVH's: +Z is the BVH's +Y (the BVH standard), +X the first
//! frame's heading (its front projected on the floor), +Y = Z x X (the person's left).
//! Every BVH torso frame, turned into that world, gives a [`TorsoPlacement`] by
//! [`TorsoPlacement::from_rotation`] (yaw unwrapped frame to frame); the arm angles are in
//! the same torso frame, so with the torso leaning the arms land where the BVH has them.

use glam::{DMat3, DQuat, DVec3};

use super::retarget::TorsoView;
use super::{HEAD_UPRIGHT, MAX_HEAD_TILT_DEG, RootMode, SHOULDER_OFFSET_LIMIT_CM};
use crate::engine::pose::{ArmSkeleton, TorsoPlacement};

/// Per frame, the torso placements and the head directions of a clip.
pub(super) struct UpperBody {
    pub(super) placements: Vec<TorsoPlacement>,
    pub(super) head_dirs: Vec<[f64; 3]>,
}

impl UpperBody {
    /// [`RootMode::Fixed`]: upright at the origin, shoulders at rest, head rigid (the
    /// paper's person). Otherwise the torso turns and leans as the BVH's does,
    /// [`RootMode::Full`] adding the hips' displacement (`cm_per_unit`) with the clip's
    /// horizontal path centred on the origin. Shoulder offsets are the BVH's shoulder joints
    /// relative to their mean over the clip, scaled by the studio's upper arm over the BVH's
    /// (`upper_arm_length`, file units) and clamped to [`SHOULDER_OFFSET_LIMIT_CM`]. The
    /// head's direction is the BVH's neck-to-head direction turned by the rotation that makes
    /// the rig's rest pose (`rest`, all channels 0) upright, so a rig whose neutral neck
    /// leans keeps an upright studio head at rest; tilts beyond [`MAX_HEAD_TILT_DEG`] are
    /// clamped. `None` if there are no views or the first one's heading is undefined.
    pub(super) fn new(
        views: &[TorsoView],
        rest: Option<&TorsoView>,
        root: RootMode,
        cm_per_unit: f64,
        upper_arm_length: f64,
    ) -> Option<Self> {
        let n = views.len();
        let first = views.first()?;
        if root == RootMode::Fixed {
            return Some(Self {
                placements: vec![TorsoPlacement::default(); n],
                head_dirs: vec![HEAD_UPRIGHT; n],
            });
        }
        let world_from_bvh = world_from_bvh(first)?;
        let scale = ArmSkeleton::default().upper_arm_cm / upper_arm_length;
        let mean = |i: usize| views.iter().map(|v| v.shoulders[i]).sum::<DVec3>() / n as f64;
        let means = [mean(0), mean(1)];
        let mut yaw_deg = 0.0;
        let mut placements: Vec<TorsoPlacement> = views
            .iter()
            .map(|v| {
                let position = match root {
                    RootMode::Full => world_from_bvh * (v.hips - first.hips) * cm_per_unit,
                    RootMode::Fixed | RootMode::Yaw => DVec3::ZERO,
                };
                let mut placement = TorsoPlacement::from_rotation(
                    position.to_array(),
                    world_from_bvh * v.bvh_from_torso,
                    yaw_deg,
                );
                yaw_deg = placement.yaw_deg;
                placement.shoulder_offset_cm = std::array::from_fn(|i| {
                    let offset = (v.shoulders[i] - means[i]) * scale;
                    offset
                        .clamp(
                            DVec3::splat(-SHOULDER_OFFSET_LIMIT_CM),
                            DVec3::splat(SHOULDER_OFFSET_LIMIT_CM),
                        )
                        .to_array()
                });
                placement
            })
            .collect();
        if root == RootMode::Full {
            centre_path(&mut placements);
        }
        let upright_from_rest = rest
            .and_then(|r| r.head_dir)
            .map_or(DQuat::IDENTITY, |d| DQuat::from_rotation_arc(d, DVec3::Z));
        let head_dirs = views
            .iter()
            .map(|v| {
                v.head_dir.map_or(HEAD_UPRIGHT, |d| {
                    clamped_tilt(upright_from_rest * d).to_array()
                })
            })
            .collect();
        Some(Self {
            placements,
            head_dirs,
        })
    }
}

/// Rotation from the BVH's world axes to the studio's (see the module docs). The heading is
/// the first frame's front on the floor, or, for a torso bent flat (front straight down or
/// up), its up axis on the floor.
fn world_from_bvh(first: &TorsoView) -> Option<DMat3> {
    let on_floor = |v: DVec3| DVec3::new(v.x, 0.0, v.z).try_normalize();
    let m = first.bvh_from_torso;
    let x = on_floor(m.x_axis).or_else(|| on_floor(-m.z_axis * m.x_axis.y.signum()))?;
    let y = DVec3::Y.cross(x);
    Some(DMat3::from_cols(x, y, DVec3::Y).transpose())
}

/// Moves the clip horizontally so that the middle of its path's range (X and Y) is at the
/// origin; heights stay relative to the first frame.
fn centre_path(placements: &mut [TorsoPlacement]) {
    for axis in 0..2 {
        let values = placements.iter().map(|p| p.position_cm[axis]);
        let lo = values.clone().fold(f64::INFINITY, f64::min);
        let hi = values.fold(f64::NEG_INFINITY, f64::max);
        let mid = (lo + hi) / 2.0;
        if mid.is_finite() {
            for p in placements.iter_mut() {
                p.position_cm[axis] -= mid;
            }
        }
    }
}

/// `dir` (unit) tipped back towards upright to at most [`MAX_HEAD_TILT_DEG`] from it.
fn clamped_tilt(dir: DVec3) -> DVec3 {
    let max = MAX_HEAD_TILT_DEG.to_radians();
    let tilt = dir.angle_between(DVec3::Z);
    if tilt <= max {
        return dir;
    }
    let (axis, _) = DQuat::from_rotation_arc(DVec3::Z, dir).to_axis_angle();
    DQuat::from_axis_angle(axis, max) * DVec3::Z
}
