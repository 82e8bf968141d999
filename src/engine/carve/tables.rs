//! The carver's precomputed tables: voxels stored block by block, each voxel centre's pixel in
//! every camera, and the rectangle those pixels span per block.

use glam::DVec3;
use rayon::prelude::*;

use super::OUTSIDE;
use crate::engine::camera::Camera;
use crate::engine::voxel::Grid;

/// Edge of a block, in voxels: 512 voxels, a few KiB of table per camera.
pub const BLOCK: usize = 8;
/// Edge of a sub-block: a block holds 2 x 2 x 2 of them, each stored contiguously.
pub const SUB: usize = BLOCK / 2;
/// Sub-blocks of a block.
pub const SUBS: usize = 8;

/// Where a block's voxel centres land in one camera: the exact bounds of their pixels, taken
/// from the table itself, so a decision for the whole block is the one its voxels would give.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BlockRect {
    /// All inside the image, within this pixel rectangle (inclusive).
    Inside {
        x0: usize,
        y0: usize,
        x1: usize,
        y1: usize,
    },
    /// Some outside the image (or behind the camera); those inside lie in this rectangle.
    Partial {
        x0: usize,
        y0: usize,
        x1: usize,
        y1: usize,
    },
    /// All outside the image or behind the camera.
    Outside,
}

pub struct Tables {
    /// Start offset of each block in block-major order (one more entry at the end).
    starts: Vec<usize>,
    /// Linear voxel index of each block-major offset.
    linear: Vec<u32>,
    /// Block-major offset of each linear index.
    offset_of: Vec<u32>,
    /// Per camera, per offset: the pixel index or OUTSIDE.
    pixels: Vec<Vec<u32>>,
    /// Per camera, per block (packed: 20 bytes, half an enum of `usize`s, as the carve reads
    /// every block's of every camera).
    rects: Vec<Vec<PackedRect>>,
    /// Per block: the start of each sub-block relative to the block's start (one more entry
    /// at the end; a sub-block cut off by the grid's edge may be empty).
    sub_starts: Vec<[u16; SUBS + 1]>,
    /// Per camera, per block and sub-block: where its voxels' pixels lie, when all are inside
    /// the image.
    sub_rects: Vec<Vec<SubRect>>,
}

/// A [`BlockRect`] in 20 bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct PackedRect {
    kind: u8,
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
}

impl PackedRect {
    const INSIDE: u8 = 0;
    const PARTIAL: u8 = 1;
    const OUTSIDE: u8 = 2;

    fn pack(rect: BlockRect) -> Self {
        // Pixel coordinates are below the image's u32 size.
        let at = |kind, x0: usize, y0: usize, x1: usize, y1: usize| Self {
            kind,
            x0: x0 as u32,
            y0: y0 as u32,
            x1: x1 as u32,
            y1: y1 as u32,
        };
        match rect {
            BlockRect::Inside { x0, y0, x1, y1 } => at(Self::INSIDE, x0, y0, x1, y1),
            BlockRect::Partial { x0, y0, x1, y1 } => at(Self::PARTIAL, x0, y0, x1, y1),
            BlockRect::Outside => at(Self::OUTSIDE, 0, 0, 0, 0),
        }
    }

    #[inline]
    fn unpack(self) -> BlockRect {
        let [x0, y0, x1, y1] = [self.x0, self.y0, self.x1, self.y1].map(|v| v as usize);
        match self.kind {
            Self::INSIDE => BlockRect::Inside { x0, y0, x1, y1 },
            Self::PARTIAL => BlockRect::Partial { x0, y0, x1, y1 },
            _ => BlockRect::Outside,
        }
    }
}

/// A sub-block's pixel rectangle (inclusive) when every voxel of it is inside the image, in
/// 16 bits (`x0 == u16::MAX`: some voxel is outside, or the image is wider than 16 bits).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SubRect {
    pub x0: u16,
    pub y0: u16,
    pub x1: u16,
    pub y1: u16,
}

impl SubRect {
    const NONE: Self = Self {
        x0: u16::MAX,
        y0: 0,
        x1: 0,
        y1: 0,
    };

    /// The rectangle as `(x0, y0, x1, y1)`, `None` when some voxel is outside the image.
    #[inline]
    pub fn inside(self) -> Option<(usize, usize, usize, usize)> {
        (self.x0 != u16::MAX).then(|| {
            (
                usize::from(self.x0),
                usize::from(self.y0),
                usize::from(self.x1),
                usize::from(self.y1),
            )
        })
    }
}

struct BlockSpan {
    lo: [usize; 3],
    hi: [usize; 3],
}

fn blocks(grid: &Grid) -> Vec<BlockSpan> {
    let n = grid.dims.map(|d| d.div_ceil(BLOCK));
    let mut out = Vec::with_capacity(n[0] * n[1] * n[2]);
    for bk in 0..n[2] {
        for bj in 0..n[1] {
            for bi in 0..n[0] {
                let lo = [bi * BLOCK, bj * BLOCK, bk * BLOCK];
                let hi = [0, 1, 2].map(|a| (lo[a] + BLOCK).min(grid.dims[a]));
                out.push(BlockSpan { lo, hi });
            }
        }
    }
    out
}

fn pixel_index(camera: &Camera, p: DVec3) -> u32 {
    let (px, depth) = camera.project_with_depth(p);
    let [w, h] = camera.image_size_px;
    if !(depth > 0.0) {
        return OUTSIDE;
    }
    let (x, y) = (px.x.floor(), px.y.floor());
    if x >= 0.0 && y >= 0.0 && x < f64::from(w) && y < f64::from(h) {
        // x < w and y < h, both below 2^32 / 2^32: the product fits the u32 of the mask size.
        (y as u32) * w + x as u32
    } else {
        OUTSIDE
    }
}

/// The exact [`BlockRect`] of the pixels of one block's voxels in an image `width` px wide.
fn block_rect(pixels: &[u32], width: u32) -> BlockRect {
    let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0, 0);
    let mut outside = 0;
    for &px in pixels {
        if px == OUTSIDE {
            outside += 1;
            continue;
        }
        let (x, y) = (px % width, px / width);
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let [x0, y0, x1, y1] = [x0, y0, x1, y1].map(|v| v as usize);
    if outside == pixels.len() {
        BlockRect::Outside
    } else if outside == 0 {
        BlockRect::Inside { x0, y0, x1, y1 }
    } else {
        BlockRect::Partial { x0, y0, x1, y1 }
    }
}

impl Tables {
    pub fn build(grid: &Grid, cameras: &[Camera]) -> Self {
        let spans = blocks(grid);
        let mut starts = Vec::with_capacity(spans.len() + 1);
        let mut sub_starts = Vec::with_capacity(spans.len());
        let mut linear = Vec::with_capacity(grid.len());
        for s in &spans {
            let start = linear.len();
            starts.push(start);
            let mut subs = [0u16; SUBS + 1];
            // Sub-block by sub-block (x fastest), each in raster order.
            for (sub, first) in subs.iter_mut().take(SUBS).enumerate() {
                // At most 512 voxels a block: fits u16.
                *first = (linear.len() - start) as u16;
                let lo = [0, 1, 2].map(|a| (s.lo[a] + SUB * ((sub >> a) & 1)).min(s.hi[a]));
                let hi = [0, 1, 2].map(|a| (lo[a] + SUB).min(s.hi[a]));
                for k in lo[2]..hi[2] {
                    for j in lo[1]..hi[1] {
                        for i in lo[0]..hi[0] {
                            // Grids are capped at MAX_VOXELS (< 2^32).
                            linear.push(grid.index(i, j, k) as u32);
                        }
                    }
                }
            }
            subs[SUBS] = (linear.len() - start) as u16;
            sub_starts.push(subs);
        }
        starts.push(linear.len());
        let mut offset_of = vec![0u32; grid.len()];
        for (o, &v) in linear.iter().enumerate() {
            offset_of[v as usize] = o as u32;
        }
        let pixels: Vec<Vec<u32>> = cameras
            .iter()
            .map(|cam| {
                linear
                    .par_iter()
                    .map(|&v| pixel_index(cam, grid.center_of_index(v as usize)))
                    .collect()
            })
            .collect();
        let rects = cameras
            .iter()
            .zip(&pixels)
            .map(|(cam, px)| {
                (0..spans.len())
                    .into_par_iter()
                    .map(|b| {
                        PackedRect::pack(block_rect(
                            &px[starts[b]..starts[b + 1]],
                            cam.image_size_px[0],
                        ))
                    })
                    .collect()
            })
            .collect();
        let sub_rects = cameras
            .iter()
            .zip(&pixels)
            .map(|(cam, px)| {
                let narrow = cam.image_size_px.iter().all(|&d| d < u32::from(u16::MAX));
                (0..spans.len())
                    .into_par_iter()
                    .flat_map_iter(|b| {
                        let subs = sub_starts[b];
                        let block = &px[starts[b]..starts[b + 1]];
                        (0..SUBS).map(move |s| {
                            let range = usize::from(subs[s])..usize::from(subs[s + 1]);
                            match block_rect(&block[range], cam.image_size_px[0]) {
                                // Width and height below u16::MAX: the casts are exact.
                                BlockRect::Inside { x0, y0, x1, y1 } if narrow => SubRect {
                                    x0: x0 as u16,
                                    y0: y0 as u16,
                                    x1: x1 as u16,
                                    y1: y1 as u16,
                                },
                                _ => SubRect::NONE,
                            }
                        })
                    })
                    .collect()
            })
            .collect();
        Self {
            starts,
            linear,
            offset_of,
            pixels,
            rects,
            sub_starts,
            sub_rects,
        }
    }

    pub fn block_count(&self) -> usize {
        self.starts.len() - 1
    }

    pub fn block_range(&self, block: usize) -> std::ops::Range<usize> {
        self.starts[block]..self.starts[block + 1]
    }

    #[inline]
    pub fn rect(&self, camera: usize, block: usize) -> BlockRect {
        self.rects[camera][block].unpack()
    }

    /// Sub-block `sub` of `block`: its offsets.
    #[inline]
    pub fn sub_range(&self, block: usize, sub: usize) -> std::ops::Range<usize> {
        let start = self.starts[block];
        let subs = &self.sub_starts[block];
        start + usize::from(subs[sub])..start + usize::from(subs[sub + 1])
    }

    #[inline]
    pub fn sub_rect(&self, camera: usize, block: usize, sub: usize) -> SubRect {
        self.sub_rects[camera][block * SUBS + sub]
    }

    pub fn linear(&self, offset: usize) -> u32 {
        self.linear[offset]
    }

    /// Camera `camera`'s pixel of every voxel, by block-major offset.
    pub fn pixels(&self, camera: usize) -> &[u32] {
        &self.pixels[camera]
    }

    pub fn pixel_of_offset(&self, camera: usize, offset: usize) -> u32 {
        self.pixels[camera][offset]
    }

    pub fn pixel_of_linear(&self, camera: usize, linear: usize) -> u32 {
        self.offset_of
            .get(linear)
            .map_or(OUTSIDE, |&o| self.pixels[camera][o as usize])
    }
}
