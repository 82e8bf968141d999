//! The carver's precomputed tables: voxels stored block by block, each voxel centre's pixel in
//! every camera, and each block's projected pixel rectangle.

use glam::DVec3;
use rayon::prelude::*;

use super::OUTSIDE;
use crate::engine::camera::Camera;
use crate::engine::voxel::Grid;

/// Edge of a block, in voxels: 512 voxels, a few KiB of table per camera.
pub const BLOCK: usize = 8;

/// Extra pixels around a block's projected rectangle: covers rounding, and the slight
/// non-convexity of a lens-distorted projection over a block of a few cm.
const RECT_MARGIN_PX: f64 = 1.0;
const RECT_MARGIN_DISTORTED_PX: f64 = 3.0;

/// Where a block's voxel centres land in one camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BlockRect {
    /// All inside this pixel rectangle (inclusive), which lies inside the image.
    Inside {
        x0: usize,
        y0: usize,
        x1: usize,
        y1: usize,
    },
    /// Partly outside the image; the part inside lies in this rectangle.
    Partial {
        x0: usize,
        y0: usize,
        x1: usize,
        y1: usize,
    },
    /// All outside the image, in front of the camera.
    Outside,
    /// Some corner behind the camera: no shortcut.
    Unknown,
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
    /// Per camera, per block.
    rects: Vec<Vec<BlockRect>>,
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

fn block_rect(camera: &Camera, grid: &Grid, span: &BlockSpan) -> BlockRect {
    let lo = grid.center_cm(span.lo[0], span.lo[1], span.lo[2]);
    let hi = grid.center_cm(span.hi[0] - 1, span.hi[1] - 1, span.hi[2] - 1);
    let mut min = glam::DVec2::splat(f64::INFINITY);
    let mut max = glam::DVec2::splat(f64::NEG_INFINITY);
    for corner in 0..8 {
        let p = DVec3::new(
            if corner & 1 == 0 { lo.x } else { hi.x },
            if corner & 2 == 0 { lo.y } else { hi.y },
            if corner & 4 == 0 { lo.z } else { hi.z },
        );
        let (px, depth) = camera.project_with_depth(p);
        if !(depth > 0.0) || !px.is_finite() {
            return BlockRect::Unknown;
        }
        min = min.min(px);
        max = max.max(px);
    }
    let margin = if camera.distortion().is_zero() {
        RECT_MARGIN_PX
    } else {
        RECT_MARGIN_DISTORTED_PX
    };
    let (min, max) = (min - margin, max + margin);
    let [w, h] = camera.image_size_px.map(f64::from);
    if max.x < 0.0 || max.y < 0.0 || min.x >= w || min.y >= h {
        return BlockRect::Outside;
    }
    let x0 = min.x.max(0.0).floor() as usize;
    let y0 = min.y.max(0.0).floor() as usize;
    let x1 = max.x.min(w - 1.0).floor() as usize;
    let y1 = max.y.min(h - 1.0).floor() as usize;
    if min.x >= 0.0 && min.y >= 0.0 && max.x < w && max.y < h {
        BlockRect::Inside { x0, y0, x1, y1 }
    } else {
        BlockRect::Partial { x0, y0, x1, y1 }
    }
}

impl Tables {
    pub fn build(grid: &Grid, cameras: &[Camera]) -> Self {
        let spans = blocks(grid);
        let mut starts = Vec::with_capacity(spans.len() + 1);
        let mut linear = Vec::with_capacity(grid.len());
        for s in &spans {
            starts.push(linear.len());
            for k in s.lo[2]..s.hi[2] {
                for j in s.lo[1]..s.hi[1] {
                    for i in s.lo[0]..s.hi[0] {
                        // Grids are capped at MAX_VOXELS (< 2^32).
                        linear.push(grid.index(i, j, k) as u32);
                    }
                }
            }
        }
        starts.push(linear.len());
        let mut offset_of = vec![0u32; grid.len()];
        for (o, &v) in linear.iter().enumerate() {
            offset_of[v as usize] = o as u32;
        }
        let pixels = cameras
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
            .map(|cam| spans.par_iter().map(|s| block_rect(cam, grid, s)).collect())
            .collect();
        Self {
            starts,
            linear,
            offset_of,
            pixels,
            rects,
        }
    }

    pub fn block_count(&self) -> usize {
        self.starts.len() - 1
    }

    pub fn block_range(&self, block: usize) -> std::ops::Range<usize> {
        self.starts[block]..self.starts[block + 1]
    }

    pub fn rect(&self, camera: usize, block: usize) -> BlockRect {
        self.rects[camera][block]
    }

    pub fn linear(&self, offset: usize) -> u32 {
        self.linear[offset]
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
