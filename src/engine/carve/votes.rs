//! The carve's votes: what each camera says about a whole block or sub-block (reject all,
//! keep all, or ask voxel by voxel), counted per voxel only for the cameras still undecided,
//! and the skin label the same way. [`Carver::carve_partial`] and [`Carver::blame_partial`]
//! run on these.

use super::tables::{BlockRect, SUBS};
use super::{BLOCK, CameraMasks, CarveConfig, Carver, OUTSIDE, OutsidePolicy, present};
use crate::engine::mask::Mask;

impl Carver {
    /// What present camera `c` says about every voxel of `block` at once, from its
    /// pixels' rectangle and the mask's tile maps, or [`Say::Each`] when it cannot tell.
    fn say(&self, c: usize, mask: &Mask, block: usize, outside: OutsidePolicy) -> Say {
        match self.tables.rect(c, block) {
            BlockRect::Outside => match outside {
                OutsidePolicy::Reject => Say::RejectAll { seen: false },
                OutsidePolicy::Ignore => Say::Blind,
            },
            BlockRect::Inside { x0, y0, x1, y1 } => {
                // The tile maps first (four lookups), the exact pixels when they cannot tell.
                let state = if !mask.any_in_rect(x0, y0, x1, y1) {
                    Some(false)
                } else if mask.all_in_rect(x0, y0, x1, y1) {
                    Some(true)
                } else {
                    mask.rect_state(x0, y0, x1, y1)
                };
                match state {
                    Some(false) => Say::RejectAll { seen: true },
                    Some(true) => Say::KeepAll,
                    None => Say::Each,
                }
            }
            BlockRect::Partial { .. } => Say::Each,
        }
    }

    /// Whether present camera `c`'s skin mask covers every voxel of `block` (`Some(true)`),
    /// none (`Some(false)`), or some (`None`).
    fn skin_say(&self, c: usize, skin: &Mask, block: usize) -> Option<bool> {
        match self.tables.rect(c, block) {
            BlockRect::Outside => Some(false),
            BlockRect::Inside { x0, y0, x1, y1 } => {
                if !skin.any_in_rect(x0, y0, x1, y1) {
                    Some(false)
                } else if skin.all_in_rect(x0, y0, x1, y1) {
                    Some(true)
                } else {
                    skin.rect_state(x0, y0, x1, y1)
                }
            }
            BlockRect::Partial { x0, y0, x1, y1 } => {
                // Some voxels are outside the image: "all" would not make them skin views.
                match skin.rect_state(x0, y0, x1, y1) {
                    Some(false) => Some(false),
                    _ => None,
                }
            }
        }
    }

    /// Every present camera's say on `block`: the whole-block rejections and views, the
    /// cameras that reject it whole (`scratch.rejecting`) and those to ask voxel by voxel
    /// (`scratch.each`). Stops early once more than `max_rejections` cameras reject it whole
    /// (most of the grid is empty space that the first camera asked rejects).
    pub(super) fn block_votes(
        &self,
        block: usize,
        masks: &[Option<CameraMasks<'_>>],
        outside: OutsidePolicy,
        max_rejections: usize,
        scratch: &mut Scratch,
    ) -> Votes {
        let mut votes = Votes::default();
        scratch.each.clear();
        scratch.rejecting.clear();
        for (c, m) in present(masks) {
            match self.say(c, m.carve, block, outside) {
                Say::RejectAll { seen } => {
                    votes.rejections += 1;
                    votes.views += usize::from(seen);
                    scratch.rejecting.push(c);
                    if votes.rejections > max_rejections {
                        break;
                    }
                }
                Say::KeepAll => votes.views += 1,
                Say::Blind => {}
                Say::Each => scratch.each.push(c),
            }
        }
        votes
    }

    /// Whether present camera `c` rejects the voxel at `offset`, and whether it sees it.
    #[inline]
    pub(super) fn vote(
        &self,
        c: usize,
        masks: &[Option<CameraMasks<'_>>],
        offset: usize,
        outside: OutsidePolicy,
    ) -> (bool, bool) {
        let px = self.tables.pixel_of_offset(c, offset);
        if px == OUTSIDE {
            return (outside == OutsidePolicy::Reject, false);
        }
        let on = masks[c]
            .as_ref()
            .is_some_and(|m| m.carve.is_on(px as usize));
        (!on, true)
    }

    /// Rejections and views of the voxel at `offset`: the block's, plus those of the
    /// cameras `each` asked for this voxel.
    #[inline]
    pub(super) fn voxel_votes(
        &self,
        offset: usize,
        masks: &[Option<CameraMasks<'_>>],
        each: &[usize],
        block: &Votes,
        outside: OutsidePolicy,
    ) -> (usize, usize) {
        let (mut r, mut v) = (block.rejections, block.views);
        for &c in each {
            let (rejects, sees) = self.vote(c, masks, offset, outside);
            r += usize::from(rejects);
            v += usize::from(sees);
        }
        (r, v)
    }

    /// Appends to `kept` the voxels of `range` (offsets within one block) that survive the
    /// votes `block` already counted plus those of the cameras `each`, asked voxel by voxel:
    /// camera by camera over the voxels, independent lookups the processor overlaps, counted
    /// in bytes ([`MAX_CAMERAS`]; [`Carver::new`] refuses more).
    #[allow(clippy::too_many_arguments)]
    fn count_votes(
        &self,
        range: std::ops::Range<usize>,
        masks: &[Option<CameraMasks<'_>>],
        each: &[usize],
        block: &Votes,
        config: &CarveConfig,
        counts: &mut ([u8; BLOCK_VOXELS], [u8; BLOCK_VOXELS]),
        kept: &mut Vec<u32>,
    ) {
        let n = range.len();
        let (rejected, seen) = (&mut counts.0[..n], &mut counts.1[..n]);
        // Below 256 cameras, so the counts fit.
        rejected.fill(block.rejections as u8);
        seen.fill(block.views as u8);
        let reject_outside = u8::from(config.outside == OutsidePolicy::Reject);
        for &c in each {
            let Some(m) = masks[c].as_ref() else { continue };
            let pixels = &self.tables.pixels(c)[range.clone()];
            for ((&px, r), v) in pixels.iter().zip(rejected.iter_mut()).zip(seen.iter_mut()) {
                if px == OUTSIDE {
                    *r += reject_outside;
                } else {
                    *v += 1;
                    *r += u8::from(!m.carve.is_on(px as usize));
                }
            }
        }
        let (k, min_views) = (config.max_rejections, config.min_views);
        for (i, (&r, &v)) in rejected.iter().zip(seen.iter()).enumerate() {
            if usize::from(r) <= k && usize::from(v) >= min_views {
                kept.push((range.start + i) as u32);
            }
        }
    }

    /// Carves one block into `out`: the cameras that decide the whole block are asked once,
    /// the others voxel by voxel.
    pub(super) fn carve_block(
        &self,
        block: usize,
        masks: &[Option<CameraMasks<'_>>],
        config: &CarveConfig,
        scratch: &mut Scratch,
        out: &mut Carved,
    ) {
        let votes = self.block_votes(block, masks, config.outside, config.max_rejections, scratch);
        let Scratch {
            each,
            kept,
            rejecting: _,
            sub_each,
            counts,
        } = scratch;
        kept.clear();
        if votes.rejections > config.max_rejections || votes.views + each.len() < config.min_views {
            return;
        }
        let range = self.tables.block_range(block);
        if each.is_empty() {
            // Offsets are below the grid's voxel count, which fits u32.
            kept.extend(range.map(|offset| offset as u32));
        } else {
            for sub in 0..SUBS {
                let range = self.tables.sub_range(block, sub);
                if range.is_empty() {
                    continue;
                }
                // The undecided cameras asked again for the sub-block (a quarter of the
                // block's pixels), exactly.
                let (mut rejections, mut views) = (votes.rejections, votes.views);
                sub_each.clear();
                for &c in each.iter() {
                    let state = self.tables.sub_rect(c, block, sub).inside().and_then(
                        |(x0, y0, x1, y1)| {
                            masks[c]
                                .as_ref()
                                .and_then(|m| m.carve.rect_state(x0, y0, x1, y1))
                        },
                    );
                    match state {
                        Some(false) => {
                            rejections += 1;
                            views += 1;
                        }
                        Some(true) => views += 1,
                        None => sub_each.push(c),
                    }
                }
                if rejections > config.max_rejections || views + sub_each.len() < config.min_views {
                    continue;
                }
                if sub_each.is_empty() {
                    kept.extend(range.map(|offset| offset as u32));
                    continue;
                }
                let sub_votes = Votes { rejections, views };
                self.count_votes(range, masks, sub_each, &sub_votes, config, counts, kept);
            }
        }
        out.occupied
            .extend(kept.iter().map(|&o| self.tables.linear(o as usize)));
        if !kept.is_empty() {
            self.label_skin(block, masks, config, each, kept, out);
        }
    }

    /// Labels the kept voxels of `block` (by block-major offset) skin where at least
    /// `min_skin_views` present cameras see skin at their centre.
    fn label_skin(
        &self,
        block: usize,
        masks: &[Option<CameraMasks<'_>>],
        config: &CarveConfig,
        each: &mut Vec<usize>,
        kept: &[u32],
        out: &mut Carved,
    ) {
        let mut always = 0;
        each.clear();
        for (c, m) in present(masks) {
            let Some(skin) = m.skin else { continue };
            match self.skin_say(c, skin, block) {
                Some(true) => always += 1,
                Some(false) => {}
                None => each.push(c),
            }
        }
        let need = config.min_skin_views;
        if always + each.len() < need {
            return;
        }
        if always >= need {
            out.skin
                .extend(kept.iter().map(|&o| self.tables.linear(o as usize)));
            return;
        }
        for &o in kept {
            let offset = o as usize;
            let seen = each
                .iter()
                .filter(|&&c| {
                    let px = self.tables.pixel_of_offset(c, offset);
                    px != OUTSIDE
                        && masks[c]
                            .as_ref()
                            .and_then(|m| m.skin)
                            .is_some_and(|s| s.is_on(px as usize))
                })
                .count();
            if always + seen >= need {
                out.skin.push(self.tables.linear(offset));
            }
        }
    }
}

/// Blocks a parallel task carves in a row, with one set of buffers: the paper's grid is
/// ~140 tasks, enough to balance the cores, each far longer than its ~1 us overhead.
pub(super) const BLOCKS_PER_TASK: usize = 32;

/// What one camera says about a whole block.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Say {
    /// Rejects every voxel; `seen`: every voxel's centre is in its image (a view).
    RejectAll { seen: bool },
    /// Keeps every voxel, each of which it sees.
    KeepAll,
    /// Sees no voxel, and the outside policy gives it no say.
    Blind,
    /// Must be asked voxel by voxel.
    Each,
}

/// Kept voxels (linear indices, block order) and those labelled skin, of a run of blocks.
#[derive(Default)]
pub(super) struct Carved {
    pub(super) occupied: Vec<u32>,
    pub(super) skin: Vec<u32>,
}

/// A task's buffers, reused from block to block: the cameras to ask voxel by voxel, the
/// block's kept voxels by block-major offset, and the cameras that reject the block whole.
pub(super) struct Scratch {
    pub(super) each: Vec<usize>,
    kept: Vec<u32>,
    pub(super) rejecting: Vec<usize>,
    /// The cameras a sub-block leaves undecided.
    sub_each: Vec<usize>,
    /// Per voxel of the block: rejections and views.
    counts: Box<([u8; BLOCK_VOXELS], [u8; BLOCK_VOXELS])>,
}

impl Default for Scratch {
    fn default() -> Self {
        Self {
            each: Vec::new(),
            kept: Vec::new(),
            rejecting: Vec::new(),
            sub_each: Vec::new(),
            counts: Box::new(([0; BLOCK_VOXELS], [0; BLOCK_VOXELS])),
        }
    }
}

/// Voxels of a whole block.
const BLOCK_VOXELS: usize = BLOCK * BLOCK * BLOCK;

/// A block's whole-block votes: cameras that reject every voxel, and that see every voxel.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Votes {
    pub(super) rejections: usize,
    pub(super) views: usize,
}
