//! Binary image masks (silhouettes), one byte per pixel, plus a coarse tile map.
//!
//! Pixels are row-major, `index = y * width + x`, origin top-left, y down; a byte is 0 (off)
//! or 1 (on). Two tile maps, each with a summed-area table, answer for every [`TILE_PX`] x
//! [`TILE_PX`] tile whether any of its pixels is on and whether all are: "is any pixel of this
//! rectangle on?" and "are all on?" are four lookups each, conservative (a rectangle the tiles
//! cannot decide is "maybe"). The carver uses them to drop empty space and to keep a block
//! whole without looking at its voxels.

/// Side of a tile of the coarse map, in pixels.
pub const TILE_PX: usize = 8;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mask {
    width: usize,
    height: usize,
    data: Vec<u8>,
    tiles_x: usize,
    tiles_y: usize,
    /// Summed-area table of the tiles with any pixel on, `(tiles_y + 1) x (tiles_x + 1)`,
    /// zero first row and column.
    tile_sums: Vec<u32>,
    /// The same for the tiles whose pixels are all on (a tile cut by the image's edge: all
    /// of its pixels inside the image).
    full_sums: Vec<u32>,
    /// The pixels again, one bit each (pixel `i` is bit `i % 64` of word `i / 64`): 1/8 of
    /// the bytes, so four 640 x 480 masks fit a core's L2 cache for the carver's lookups.
    bits: Vec<u64>,
}

impl Mask {
    /// A mask from one byte per pixel (any non-zero byte is on).
    pub fn from_bytes(width: usize, height: usize, mut data: Vec<u8>) -> Option<Self> {
        if data.len() != width.checked_mul(height)? {
            return None;
        }
        let bits = normalise_and_pack(&mut data);
        let mut mask = Self {
            width,
            height,
            data,
            tiles_x: width.div_ceil(TILE_PX),
            tiles_y: height.div_ceil(TILE_PX),
            tile_sums: Vec::new(),
            full_sums: Vec::new(),
            bits,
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
            full_sums: vec![0; (tiles_x + 1) * (tiles_y + 1)],
            bits: vec![0; (width * height).div_ceil(64)],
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

    /// Whether pixel `index` (`y * width + x`) is on; `false` past the end.
    #[inline]
    pub fn is_on(&self, index: usize) -> bool {
        self.bits
            .get(index / 64)
            .is_some_and(|w| (w >> (index % 64)) & 1 != 0)
    }

    /// Every pixel of the inclusive rectangle `[x0, x1] x [y0, y1]` (inside the image) is on
    /// (`Some(true)`), none is (`Some(false)`), or some are (`None`): exact, one or two words
    /// a row for a rectangle up to 64 px wide.
    pub fn rect_state(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> Option<bool> {
        let (mut any, mut all) = (false, true);
        for y in y0..=y1.min(self.height.saturating_sub(1)) {
            let (start, end) = (y * self.width + x0, y * self.width + x1.min(self.width - 1));
            let (w0, w1) = (start / 64, end / 64);
            for w in w0..=w1 {
                let lo = if w == w0 { start % 64 } else { 0 };
                let hi = if w == w1 { end % 64 } else { 63 };
                let span = (u64::MAX >> (63 - hi)) & (u64::MAX << lo);
                let word = self.bits[w] & span;
                any |= word != 0;
                all &= word == span;
            }
            if any && !all {
                return None;
            }
        }
        match (any, all) {
            (true, true) => Some(true),
            (false, _) => Some(false),
            (true, false) => None,
        }
    }

    /// Number of pixels that are on.
    pub fn count(&self) -> usize {
        self.data.iter().map(|&v| usize::from(v)).sum()
    }

    /// No pixel is on (from the tile map: no pass over the pixels).
    pub fn is_empty(&self) -> bool {
        self.tile_sums.last().is_none_or(|&n| n == 0)
    }

    /// Every pixel is on (and there is at least one).
    pub fn is_full(&self) -> bool {
        let tiles = self.tiles_x * self.tiles_y;
        tiles > 0 && self.full_sums.last().is_some_and(|&n| n as usize == tiles)
    }

    /// The tile rectangle `[tx0, tx1) x [ty0, ty1)` covering the inclusive pixel rectangle
    /// `[x0, x1] x [y0, y1]` clipped to the image, or `None` when nothing is left of it.
    fn tiles_of(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> Option<[usize; 4]> {
        if self.width == 0 || self.height == 0 || x0 > x1 || y0 > y1 {
            return None;
        }
        let x1 = x1.min(self.width - 1);
        let y1 = y1.min(self.height - 1);
        if x0 > x1 || y0 > y1 {
            return None;
        }
        Some([
            x0 / TILE_PX,
            y0 / TILE_PX,
            x1 / TILE_PX + 1,
            y1 / TILE_PX + 1,
        ])
    }

    fn tile_count(sums: &[u32], stride: usize, [tx0, ty0, tx1, ty1]: [usize; 4]) -> u32 {
        let s = |tx: usize, ty: usize| sums[ty * stride + tx];
        (s(tx1, ty1) + s(tx0, ty0)) - (s(tx0, ty1) + s(tx1, ty0))
    }

    /// Is any pixel on in the inclusive pixel rectangle `[x0, x1] x [y0, y1]` (clipped)?
    /// Conservative: `false` means none is; `true` may be a tile's other pixels.
    pub fn any_in_rect(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> bool {
        self.tiles_of(x0, y0, x1, y1)
            .is_some_and(|t| Self::tile_count(&self.tile_sums, self.tiles_x + 1, t) > 0)
    }

    /// Are all pixels on in the inclusive pixel rectangle `[x0, x1] x [y0, y1]` (clipped)?
    /// Conservative: `true` means all are; `false` may be a tile's other pixels.
    pub fn all_in_rect(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> bool {
        self.tiles_of(x0, y0, x1, y1).is_some_and(|t| {
            let [tx0, ty0, tx1, ty1] = t;
            let tiles = ((tx1 - tx0) * (ty1 - ty0)) as u32;
            Self::tile_count(&self.full_sums, self.tiles_x + 1, t) == tiles
        })
    }

    fn rebuild_tiles(&mut self) {
        let (tx_n, ty_n) = (self.tiles_x, self.tiles_y);
        let mut any = vec![0u8; tx_n * ty_n];
        let mut all = vec![1u8; tx_n * ty_n];
        for y in 0..self.height {
            let row = &self.data[y * self.width..(y + 1) * self.width];
            let t0 = (y / TILE_PX) * tx_n;
            let (any_row, all_row) = (&mut any[t0..t0 + tx_n], &mut all[t0..t0 + tx_n]);
            // A tile row's 8 bytes (0 or 1 each) as one word.
            let mut chunks = row.chunks_exact(TILE_PX);
            for (t, chunk) in chunks.by_ref().enumerate() {
                let word = u64::from_le_bytes(chunk.try_into().unwrap_or([0; TILE_PX]));
                any_row[t] |= u8::from(word != 0);
                all_row[t] &= u8::from(word == ONES);
            }
            let rest = chunks.remainder();
            if !rest.is_empty() {
                any_row[tx_n - 1] |= rest.iter().fold(0u8, |acc, &v| acc | v);
                all_row[tx_n - 1] &= rest.iter().fold(1u8, |acc, &v| acc & v);
            }
        }
        self.tile_sums = summed_area(&any, tx_n, ty_n);
        self.full_sums = summed_area(&all, tx_n, ty_n);
    }
}

/// A byte of 1 in each of a word's 8 lanes.
const ONES: u64 = 0x0101_0101_0101_0101;

/// Sets every non-zero byte of `data` to 1 and returns the bytes as bits (pixel `i` is bit
/// `i % 64` of word `i / 64`), eight bytes at a time.
fn normalise_and_pack(data: &mut [u8]) -> Vec<u64> {
    let mut bits = vec![0u64; data.len().div_ceil(64)];
    for (chunk, word) in data.chunks_mut(64).zip(&mut bits) {
        let mut packed = 0u64;
        let base = 8 * (chunk.len() / 8);
        let mut lanes = chunk.chunks_exact_mut(8);
        for (k, lane) in lanes.by_ref().enumerate() {
            let v = u64::from_le_bytes((&*lane).try_into().unwrap_or([0; 8]));
            // The high bit of each non-zero byte, then moved down to 0/1 per byte.
            let high =
                (((v & 0x7f7f_7f7f_7f7f_7f7f) + 0x7f7f_7f7f_7f7f_7f7f) | v) & 0x8080_8080_8080_8080;
            let ones = high >> 7;
            lane.copy_from_slice(&ones.to_le_bytes());
            // Gathers the 8 lane bits (bit 0 of each byte) into one byte: the products land
            // in distinct bits of the top byte, no carries.
            packed |= (ones.wrapping_mul(0x0102_0408_1020_4080) >> 56) << (8 * k);
        }
        for (i, v) in lanes.into_remainder().iter_mut().enumerate() {
            *v = u8::from(*v != 0);
            packed |= u64::from(*v) << (base + i);
        }
        *word = packed;
    }
    bits
}

/// The summed-area table of a `w x h` map of 0/1 bytes, `(h + 1) x (w + 1)`, zero first row
/// and column.
fn summed_area(map: &[u8], w: usize, h: usize) -> Vec<u32> {
    let stride = w + 1;
    let mut sums = vec![0u32; stride * (h + 1)];
    for ty in 0..h {
        let mut row_sum = 0u32;
        for tx in 0..w {
            row_sum += u32::from(map[ty * w + tx]);
            sums[(ty + 1) * stride + tx + 1] = sums[ty * stride + tx + 1] + row_sum;
        }
    }
    sums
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

    #[test]
    fn all_and_any_never_claim_what_a_scan_denies_and_emptiness_needs_no_scan() {
        let mask = Mask::from_fn(61, 45, |x, y| {
            (x as i64 - 30).pow(2) + (y as i64 - 22).pow(2) < 400
        });
        let mut decided = [0usize; 2];
        for y0 in (0..45).step_by(3) {
            for x0 in (0..61).step_by(4) {
                for (dx, dy) in [(0, 0), (5, 3), (12, 9), (30, 30)] {
                    let (x1, y1) = (x0 + dx, y0 + dy);
                    let pixels =
                        || (y0..=y1.min(44)).flat_map(|y| (x0..=x1.min(60)).map(move |x| (x, y)));
                    if mask.all_in_rect(x0, y0, x1, y1) {
                        assert!(
                            pixels().all(|(x, y)| mask.get(x, y)),
                            "{x0},{y0}..{x1},{y1}"
                        );
                        decided[0] += 1;
                    }
                    if !mask.any_in_rect(x0, y0, x1, y1) {
                        assert!(
                            !pixels().any(|(x, y)| mask.get(x, y)),
                            "{x0},{y0}..{x1},{y1}"
                        );
                        decided[1] += 1;
                    }
                }
            }
        }
        // Both answers are given often enough to be worth asking.
        assert!(decided[0] > 10 && decided[1] > 10, "{decided:?}");
        let full = Mask::from_fn(13, 9, |_, _| true);
        assert!(full.is_full() && !full.is_empty() && full.all_in_rect(0, 0, 12, 8));
        let edge = Mask::from_fn(13, 9, |x, _| x < 12);
        assert!(!edge.is_full() && !edge.all_in_rect(0, 0, 12, 8) && edge.all_in_rect(0, 0, 7, 8));
        assert!(Mask::empty(13, 9).is_empty() && !Mask::empty(13, 9).is_full());
        assert!(Mask::empty(0, 0).is_empty() && !Mask::empty(0, 0).is_full());
    }

    #[test]
    fn any_byte_value_is_normalised_and_packed_in_pixel_order() {
        let bytes: Vec<u8> = (0..203u32).map(|i| ((i * 37) % 5) as u8 * 60).collect();
        let mask = Mask::from_bytes(29, 7, bytes.clone()).expect("29 x 7 bytes");
        for (i, &b) in bytes.iter().enumerate() {
            assert_eq!(mask.bytes()[i], u8::from(b != 0), "byte {i}");
            assert_eq!(mask.is_on(i), b != 0, "bit {i}");
        }
        assert_eq!(mask.count(), bytes.iter().filter(|&&b| b != 0).count());
    }

    #[test]
    fn bits_and_exact_rectangles_agree_with_the_bytes() {
        let mask = Mask::from_fn(150, 37, |x, y| {
            (x * 5 + y * 11) % 23 < 15 || (40..110).contains(&x)
        });
        for i in 0..150 * 37 {
            assert_eq!(mask.is_on(i), mask.bytes()[i] != 0, "pixel {i}");
        }
        assert!(!mask.is_on(150 * 37));
        for (x0, y0, x1, y1) in [
            (0, 0, 149, 36),
            (41, 2, 109, 30),
            (60, 5, 70, 9),
            (0, 0, 0, 0),
            (3, 1, 20, 1),
            (62, 0, 66, 36),
        ] {
            let pixels: Vec<bool> = (y0..=y1)
                .flat_map(|y| (x0..=x1).map(move |x| (x, y)))
                .map(|(x, y)| mask.get(x, y))
                .collect();
            let expected = if pixels.iter().all(|&p| p) {
                Some(true)
            } else if !pixels.iter().any(|&p| p) {
                Some(false)
            } else {
                None
            };
            assert_eq!(
                mask.rect_state(x0, y0, x1, y1),
                expected,
                "{x0},{y0}..{x1},{y1}"
            );
        }
    }
}
