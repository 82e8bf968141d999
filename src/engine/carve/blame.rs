//! Blame: for each camera, the voxels only its vote removed (the voxels that would be kept
//! were it left out), so a bad silhouette shows as one camera removing much.

use rayon::prelude::*;
use serde::Serialize;

use super::{CameraMasks, CarveConfig, CarveError, Carver, all_present, present};

/// Per camera: how many voxels it removed that the others kept, and which.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Blame {
    pub camera: String,
    pub removed: usize,
    #[serde(skip)]
    pub voxels: Vec<u32>,
}

impl Carver {
    /// For each camera, the voxels it removed that would be kept without its vote.
    pub fn blame(
        &self,
        masks: &[CameraMasks<'_>],
        config: &CarveConfig,
    ) -> Result<Vec<Blame>, CarveError> {
        self.blame_partial(&all_present(masks), config)
    }

    /// [`Carver::blame`] over the cameras present (see [`Carver::carve_partial`]); an absent
    /// camera removed nothing.
    pub fn blame_partial(
        &self,
        masks: &[Option<CameraMasks<'_>>],
        config: &CarveConfig,
    ) -> Result<Vec<Blame>, CarveError> {
        self.check_masks(masks)?;
        let k = config.max_rejections;
        let n = self.cameras.len();
        let per_block: Vec<Vec<(usize, u32)>> = (0..self.tables.block_count())
            .into_par_iter()
            .filter(|&b| {
                self.block_views(b, masks) >= config.min_views
                    && self.block_rejections(b, masks, config.outside) <= k + 1
            })
            .map(|b| {
                let mut out = Vec::new();
                for offset in self.tables.block_range(b) {
                    if self.voxel_rejections(offset, masks, config.outside, k + 2) != k + 1
                        || self.voxel_views(offset, masks) < config.min_views
                    {
                        continue;
                    }
                    for (c, m) in present(masks) {
                        if self.rejects(c, m, offset, config.outside) {
                            out.push((c, self.tables.linear(offset)));
                        }
                    }
                }
                out
            })
            .collect();
        let mut blame: Vec<Blame> = self
            .cameras
            .iter()
            .map(|c| Blame {
                camera: c.name.clone(),
                removed: 0,
                voxels: Vec::new(),
            })
            .collect();
        for (c, v) in per_block.into_iter().flatten() {
            if c < n {
                blame[c].voxels.push(v);
            }
        }
        for b in &mut blame {
            b.removed = b.voxels.len();
        }
        Ok(blame)
    }
}
