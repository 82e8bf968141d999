//! The voxels that a pose already accounts for, which an arm must not claim: the torso's
//! (kept for the last placements asked) and the other arm's.

use glam::DVec3;

use super::{EXPLAINED_MARGIN_CM, FrameScorer, TORSO_SETS_KEPT, arm_parts, rows};
use crate::engine::model::PartPose;
use crate::engine::pose::{PARAM_COUNT, Side, TorsoPlacement};
use crate::engine::voxel::VoxelSet;

impl FrameScorer<'_> {
    /// The hull voxels the torso at `placement` accounts for (its parts grown by
    /// [`EXPLAINED_MARGIN_CM`]). The scorer keeps the last [`TORSO_SETS_KEPT`] placements'
    /// sets (first in, first out) and answers those from them.
    pub fn torso_explained(&self, placement: &TorsoPlacement) -> VoxelSet {
        // A poisoned lock only means another thread panicked mid-update: rasterise again.
        if let Ok(cache) = self.explained_cache.lock()
            && let Some((_, set)) = cache.iter().find(|(p, _)| p == placement)
        {
            return set.clone();
        }
        let set = self.rasterise_torso(placement);
        if let Ok(mut cache) = self.explained_cache.lock() {
            if cache.len() >= TORSO_SETS_KEPT {
                cache.remove(0);
            }
            cache.push((*placement, set.clone()));
        }
        set
    }

    /// [`Self::torso_explained`] computed: the hull voxels whose centres lie in the body
    /// grown by the margin, part by part along the grid's rows ([`rows::insert_inside`]).
    fn rasterise_torso(&self, placement: &TorsoPlacement) -> VoxelSet {
        let r = placement.world_from_torso_rotation();
        let r_inv = r.transpose();
        let head_inv = placement.head_rotation().transpose();
        let o = DVec3::from(placement.position_cm);
        let mut set = VoxelSet::new(self.hull.len());
        // Below the trunk (the legs, most of a standing person's hull) nothing is the
        // torso's.
        let up = r * DVec3::Z;
        let body = &self.model.body;
        let lowest = body.trunk.z_cm[0] - EXPLAINED_MARGIN_CM;
        let (oh, rh) = self.head_frame(placement);
        let m = EXPLAINED_MARGIN_CM;
        let pivot = body.head_pivot();
        for (c, on_head) in [
            (&body.trunk, false),
            (&body.shoulders, false),
            (&body.neck, true),
            (&body.head, true),
        ] {
            let cyl = if on_head {
                rows::Cylinder::body(c, oh, rh, m)
            } else {
                rows::Cylinder::body(c, o, r, m)
            };
            let contains = |world: DVec3| {
                let d = world - o;
                if d.dot(up) < lowest {
                    return false;
                }
                let p = r_inv * d;
                if on_head {
                    c.contains(pivot + head_inv * (p - pivot), m)
                } else {
                    c.contains(p, m)
                }
            };
            rows::insert_inside(&self.grid, self.hull, &cyl, contains, &mut set);
        }
        set
    }

    /// What the `side` arm of a pose must not claim: `torso` (the torso's voxels,
    /// [`Self::torso_explained`]) and the other arm's voxels.
    pub fn explained_for_arm(
        &self,
        torso: &VoxelSet,
        side: Side,
        placement: &TorsoPlacement,
        params_deg: &[f64; PARAM_COUNT],
    ) -> VoxelSet {
        let mut set = torso.clone();
        let poses = self.model.part_poses(placement, params_deg);
        self.add_arm_explained(&mut set, side.other(), &poses);
        set
    }

    /// Adds the hull voxels inside one arm's parts (at their poses) to `set`.
    pub fn add_arm_explained(&self, set: &mut VoxelSet, side: Side, poses: &[PartPose; 4]) {
        for p in arm_parts(side) {
            let pose = &poses[p as usize];
            let cyl = rows::Cylinder::arm(self.model, p, pose);
            let contains = |c: DVec3| self.model.part_contains(p, pose, c);
            rows::insert_inside(&self.grid, self.hull, &cyl, contains, set);
        }
    }
}
