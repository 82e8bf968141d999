//! The voxels that a pose already accounts for, which an arm must not claim: the torso's
//! (kept for the last placements asked) and the other arm's.

use glam::DVec3;

use super::{EXPLAINED_MARGIN_CM, FrameScorer, TORSO_SETS_KEPT, arm_parts};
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

    /// [`Self::torso_explained`] computed: every hull voxel tested against the body grown
    /// by the margin.
    fn rasterise_torso(&self, placement: &TorsoPlacement) -> VoxelSet {
        let r_inv = placement.world_from_torso_rotation().transpose();
        let head = placement.head_rotation();
        let o = DVec3::from(placement.position_cm);
        let mut set = VoxelSet::new(self.hull.len());
        // Below the trunk (the legs, most of a standing person's hull) nothing is the
        // torso's: one dot product rejects it.
        let up = placement.world_from_torso_rotation() * DVec3::Z;
        let lowest = self.model.body.trunk.z_cm[0] - EXPLAINED_MARGIN_CM;
        for (&v, &c) in self.index.occupied.iter().zip(&self.index.centres) {
            let d = c - o;
            if d.dot(up) < lowest {
                continue;
            }
            if self
                .model
                .body
                .contains(r_inv * d, EXPLAINED_MARGIN_CM, &head)
            {
                set.insert(v as usize);
            }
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
        let parts = arm_parts(side);
        // Each part's bounding box first: most of the hull is far from an arm.
        let boxes = parts.map(|p| {
            let pose = &poses[p as usize];
            let r = self.model.radii_cm(p)[0].max(self.model.radii_cm(p)[1]);
            let a = pose.origin_cm;
            let b = pose.origin_cm + pose.rotation * DVec3::new(0.0, 0.0, -self.model.length_cm(p));
            (a.min(b) - DVec3::splat(r), a.max(b) + DVec3::splat(r))
        });
        for (&v, &c) in self.index.occupied.iter().zip(&self.index.centres) {
            let hit = parts.iter().zip(&boxes).any(|(&p, (lo, hi))| {
                c.cmpge(*lo).all()
                    && c.cmple(*hi).all()
                    && self.model.part_contains(p, &poses[p as usize], c)
            });
            if hit {
                set.insert(v as usize);
            }
        }
    }
}
