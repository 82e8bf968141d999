//! What the scorer keeps of a hull ([`HullIndex`]), apart so the workbench keeps it with the
//! frame shown.

use crate::engine::voxel::{Grid, VoxelSet};

/// What scoring needs of a hull beyond its voxels, computed once per hull: a pose edit in the
/// workbench re-scores against the same hull without redoing it
/// ([`FrameScorer::with_index`]).
#[derive(Clone, Debug)]
pub struct HullIndex {
    /// Linear indices of the hull's voxels.
    pub(super) occupied: Vec<u32>,
    /// The hull eroded once and twice (6-neighbourhood).
    pub(super) eroded: [VoxelSet; 2],
}

impl HullIndex {
    pub fn new(grid: &Grid, hull: &VoxelSet) -> Self {
        let occupied: Vec<u32> = hull.indices().map(|i| i as u32).collect();
        let once = hull.eroded(grid.dims);
        let twice = once.eroded(grid.dims);
        Self {
            occupied,
            eroded: [once, twice],
        }
    }
}
