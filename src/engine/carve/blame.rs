//! Blame: for each camera, the voxels only its vote removed (the voxels that would be kept
//! were it left out), so a bad silhouette shows as one camera removing much.

use rayon::prelude::*;
use serde::Serialize;

use super::votes::Scratch;
use super::{CameraMasks, CarveConfig, CarveError, Carver, all_present};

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
        // A voxel is blamed on its rejecting cameras when it has exactly k + 1 rejections
        // (one fewer and it is kept) and enough views.
        let per_block: Vec<Vec<(usize, u32)>> = (0..self.tables.block_count())
            .into_par_iter()
            .map_init(Scratch::default, |scratch, b| {
                let votes = self.block_votes(b, masks, config.outside, k + 1, scratch);
                let mut out = Vec::new();
                if votes.rejections > k + 1 || votes.views + scratch.each.len() < config.min_views {
                    return out;
                }
                for offset in self.tables.block_range(b) {
                    let (r, v) =
                        self.voxel_votes(offset, masks, &scratch.each, &votes, config.outside);
                    if r != k + 1 || v < config.min_views {
                        continue;
                    }
                    let linear = self.tables.linear(offset);
                    out.extend(scratch.rejecting.iter().map(|&c| (c, linear)));
                    for &c in &scratch.each {
                        if self.vote(c, masks, offset, config.outside).0 {
                            out.push((c, linear));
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
