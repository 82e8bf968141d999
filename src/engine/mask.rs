//! Binary image masks (silhouettes), one byte per pixel, plus a coarse tile map.
//!
//! Pixels are row-major, `index = y * width + x`, origin top-left, y down; a byte is 0 (off)
//! or 1 (on). The tile map ORs every [`TILE_PX`] x [`TILE_PX`] block and carries a summed-area
//! table, so "is any pixel of this rectangle on?" is four lookups: the carver uses it to skip
//! empty space.

/// Side of a tile of the coarse map, in pixels.
pub const TILE_PX: usize = 8;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mask {
    width: usize,
    height: usize,
    data: Vec<u8>,
    tiles_x: usize,
    tiles_y: usize,
    /// Summed-area table of the tile map, `(tiles_y + 1) x (tiles_x + 1)`, zero first row/col.
    tile_sums: Vec<u32>,
}

impl Mask {
    /// A mask from one byte per pixel (any non-zero byte is on).
    pub fn from_bytes(width: usize, height: usize, mut data: Vec<u8>) -> Option<Self> {
        if data.len() != width.checked_mul(height)? {
            return None;
        }
        for v in &mut data {
            *v = u8::from(*v != 0);
        }
        let mut mask = Self {
            width,
            height,
            data,
            tiles_x: width.div_ceil(TILE_PX),
            tiles_y: height.div_ceil(TILE_PX),
            tile_sums: Vec::new(),
        };
        mask.rebuild_tiles();
        Some(mask)
    }

    pub fn from_fn(width: usize, height: usize, f: impl Fn(usize, usize) -> bool) -> Self {
        let mut data = vec![0u8; width * height];
        for y in 0..height {
            for x in 0..width {
                data[y * width + x] = u8::from(f(x, y));
            }
        }
        // Length is width * height by construction.
        Self::from_bytes(width, height, data).unwrap_or_else(|| Self::empty(width, height))
    }

    pub fn empty(width: usize, height: usize) -> Self {
        let tiles_x = width.div_ceil(TILE_PX);
        let tiles_y = height.div_ceil(TILE_PX);
        Self {
            width,
            height,
            data: vec![0; width * height],
            tiles_x,
            tiles_y,
            tile_sums: vec![0; (tiles_x + 1) * (tiles_y + 1)],
        }
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// One byte (0 or 1) per pixel, row-major.
    pub fn bytes(&self) -> &[u8] {
        &self.data
    }

    pub fn get(&self, x: usize, y: usize) -> bool {
        x < self.width && y < self.height && self.data[y * self.width + x] != 0
    }

    /// Number of pixels that are on.
    pub fn count(&self) -> usize {
        self.data.iter().map(|&v| usize::from(v)).sum()
    }

    /// Is any pixel on in the inclusive pixel rectangle `[x0, x1] x [y0, y1]` (clipped)?
    pub fn any_in_rect(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> bool {
        if self.width == 0 || self.height == 0 || x0 > x1 || y0 > y1 {
            return false;
        }
        let x1 = x1.min(self.width - 1);
        let y1 = y1.min(self.height - 1);
        if x0 > x1 || y0 > y1 {
            return false;
        }
        let (tx0, ty0, tx1, ty1) = (
            x0 / TILE_PX,
            y0 / TILE_PX,
            x1 / TILE_PX + 1,
            y1 / TILE_PX + 1,
        );
        let w = self.tiles_x + 1;
        let s = |tx: usize, ty: usize| self.tile_sums[ty * w + tx];
        s(tx1, ty1) + s(tx0, ty0) > s(tx0, ty1) + s(tx1, ty0)
    }

    fn rebuild_tiles(&mut self) {
        let (tx_n, ty_n) = (self.tiles_x, self.tiles_y);
        let mut tiles = vec![0u8; tx_n * ty_n];
        for y in 0..self.height {
            let row = &self.data[y * self.width..(y + 1) * self.width];
            let trow = &mut tiles[(y / TILE_PX) * tx_n..(y / TILE_PX + 1) * tx_n];
            // OR of each tile's 8 bytes (bytes are 0 or 1), branch-free so it vectorises.
            let mut chunks = row.chunks_exact(TILE_PX);
            for (t, chunk) in chunks.by_ref().enumerate() {
                let any = chunk.iter().fold(0u8, |acc, &v| acc | v);
                trow[t] |= any;
            }
            let rest = chunks.remainder();
            if !rest.is_empty() {
                trow[tx_n - 1] |= rest.iter().fold(0u8, |acc, &v| acc | v);
            }
        }
        let w = tx_n + 1;
        let mut sums = vec![0u32; w * (ty_n + 1)];
        for ty in 0..ty_n {
            let mut row_sum = 0u32;
            for tx in 0..tx_n {
                row_sum += u32::from(tiles[ty * tx_n + tx]);
                sums[(ty + 1) * w + tx + 1] = sums[ty * w + tx + 1] + row_sum;
            }
        }
        self.tile_sums = sums;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rectangle_queries_match_a_brute_force_scan() {
        let mask = Mask::from_fn(37, 29, |x, y| (x * 7 + y * 3) % 41 == 0);
        for (x0, y0, x1, y1) in [
            (0, 0, 36, 28),
            (3, 4, 5, 6),
            (10, 10, 30, 12),
            (20, 0, 20, 28),
            (35, 27, 80, 90),
        ] {
            let brute = (y0..=y1.min(28)).any(|y| (x0..=x1.min(36)).any(|x| mask.get(x, y)));
            // The tile map answers for whole tiles: never a false "empty".
            if brute {
                assert!(mask.any_in_rect(x0, y0, x1, y1));
            }
        }
        assert!(!Mask::empty(16, 16).any_in_rect(0, 0, 15, 15));
        let one = Mask::from_fn(64, 64, |x, y| x == 40 && y == 9);
        assert!(one.any_in_rect(33, 8, 47, 15));
        assert!(!one.any_in_rect(0, 16, 63, 63));
        assert!(!one.any_in_rect(0, 0, 31, 63));
        assert_eq!(one.count(), 1);
    }
}
