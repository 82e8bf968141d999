//! Voxel grids and occupancy.
//!
//! A grid is an axis-aligned box in the world (cm, X the person's front, Y the person's left,
//! Z up): its minimum corner, the voxel edge length, and the number of voxels per axis. Voxel
//! `(i, j, k)` has its centre at `origin + (i + 0.5, j + 0.5, k + 0.5) * voxel_cm` and the
//! linear index `i + nx * (j + ny * k)` (x fastest). The paper's space is 1 cm voxels,
//! 150 x 150 x 100, around the person's waist.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Largest grid accepted: the carver keeps a 4-byte pixel index per voxel and camera, so
/// 64 M voxels with 4 cameras is 1 GiB of tables; beyond that a laptop runs out of memory.
pub const MAX_VOXELS: usize = 64 * 1024 * 1024;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GridError {
    #[error("voxel size {voxel_cm} cm is not a positive number; use e.g. 1 cm")]
    BadVoxelSize { voxel_cm: f64 },
    #[error("grid dimensions {dims:?} contain a zero; give every axis at least one voxel")]
    EmptyDims { dims: [usize; 3] },
    #[error(
        "grid of {dims:?} voxels ({voxels} in all) exceeds the limit of {max} voxels (memory); use bigger voxels or a smaller box"
    )]
    TooLarge {
        dims: [usize; 3],
        voxels: u128,
        max: usize,
    },
    #[error("grid origin {origin_cm:?} is not finite")]
    BadOrigin { origin_cm: [f64; 3] },
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    /// Minimum corner of the box, world cm.
    pub origin_cm: [f64; 3],
    pub voxel_cm: f64,
    pub dims: [usize; 3],
}

impl Default for Grid {
    /// The paper's space: 1 cm voxels, 150 (X) x 150 (Y) x 100 (Z), centred on the person in
    /// X and Y and spanning 20 cm below the waist (wrists of hanging arms) to 80 cm above it
    /// (elbows of raised arms; the shoulders are 46 cm above the waist).
    fn default() -> Self {
        Self {
            origin_cm: [-75.0, -75.0, -20.0],
            voxel_cm: 1.0,
            dims: [150, 150, 100],
        }
    }
}

impl Grid {
    pub fn validate(&self) -> Result<(), GridError> {
        if !(self.voxel_cm.is_finite() && self.voxel_cm > 0.0) {
            return Err(GridError::BadVoxelSize {
                voxel_cm: self.voxel_cm,
            });
        }
        if self.dims.contains(&0) {
            return Err(GridError::EmptyDims { dims: self.dims });
        }
        if !self.origin_cm.iter().all(|v| v.is_finite()) {
            return Err(GridError::BadOrigin {
                origin_cm: self.origin_cm,
            });
        }
        // Three axes of up to 2^64 voxels overflow even u128: saturate (then it is refused).
        let voxels = self
            .dims
            .iter()
            .fold(1u128, |n, &d| n.saturating_mul(d as u128));
        if voxels > MAX_VOXELS as u128 {
            return Err(GridError::TooLarge {
                dims: self.dims,
                voxels,
                max: MAX_VOXELS,
            });
        }
        Ok(())
    }

    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    pub fn coords(&self, index: usize) -> [usize; 3] {
        let i = index % self.dims[0];
        let j = (index / self.dims[0]) % self.dims[1];
        let k = index / (self.dims[0] * self.dims[1]);
        [i, j, k]
    }

    pub fn center_cm(&self, i: usize, j: usize, k: usize) -> DVec3 {
        DVec3::from(self.origin_cm)
            + DVec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * self.voxel_cm
    }

    pub fn center_of_index(&self, index: usize) -> DVec3 {
        let [i, j, k] = self.coords(index);
        self.center_cm(i, j, k)
    }

    /// Calls `f(index, [i, j, k])` for each of `indices` in turn: one division per grid row
    /// (fastest when the indices ascend, right in any order), not three per voxel.
    pub fn walk_coords(&self, indices: &[u32], mut f: impl FnMut(usize, [usize; 3])) {
        let nx = self.dims[0].max(1);
        // The current row's first index and its j, k.
        let (mut row_start, mut row_end, mut jk) = (usize::MAX, 0, [0, 0]);
        for &v in indices {
            let v = v as usize;
            if v < row_start || v >= row_end {
                let [_, j, k] = self.coords(v);
                row_start = v - v % nx;
                row_end = row_start + nx;
                jk = [j, k];
            }
            f(v, [v - row_start, jk[0], jk[1]]);
        }
    }

    /// The centres of voxel indices ([`Self::walk_coords`]).
    pub fn centers_of(&self, indices: &[u32]) -> Vec<DVec3> {
        let mut out = Vec::with_capacity(indices.len());
        self.walk_coords(indices, |_, [i, j, k]| out.push(self.center_cm(i, j, k)));
        out
    }

    /// The voxel containing a world point, if inside the grid.
    pub fn voxel_at(&self, p: DVec3) -> Option<[usize; 3]> {
        let rel = (p - DVec3::from(self.origin_cm)) / self.voxel_cm;
        let mut out = [0; 3];
        for a in 0..3 {
            if !(rel[a] >= 0.0) {
                return None;
            }
            let v = rel[a].floor() as usize;
            if v >= self.dims[a] {
                return None;
            }
            out[a] = v;
        }
        Some(out)
    }

    /// This grid grown (never shrunk) to hold every point with `margin_cm` around it, on the
    /// same voxel lattice.
    #[must_use]
    pub fn grown_to_cover(&self, points: &[DVec3], margin_cm: f64) -> Self {
        let mut lo = DVec3::from(self.origin_cm);
        let mut hi = self.max_cm();
        for p in points.iter().filter(|p| p.is_finite()) {
            lo = lo.min(*p - margin_cm);
            hi = hi.max(*p + margin_cm);
        }
        let old = DVec3::from(self.origin_cm);
        // Whole voxels below the old origin keep the lattice aligned.
        let shift = ((old - lo) / self.voxel_cm).ceil().max(DVec3::ZERO);
        let origin = old - shift * self.voxel_cm;
        let dims = ((hi - origin) / self.voxel_cm).ceil();
        Self {
            origin_cm: origin.to_array(),
            voxel_cm: self.voxel_cm,
            dims: [dims.x as usize, dims.y as usize, dims.z as usize],
        }
    }

    /// Maximum corner of the box, world cm.
    pub fn max_cm(&self) -> DVec3 {
        DVec3::from(self.origin_cm)
            + DVec3::new(
                self.dims[0] as f64,
                self.dims[1] as f64,
                self.dims[2] as f64,
            ) * self.voxel_cm
    }
}

/// A bit set over a grid's voxels.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VoxelSet {
    len: usize,
    words: Vec<u64>,
}

impl VoxelSet {
    pub fn new(len: usize) -> Self {
        Self {
            len,
            words: vec![0; len.div_ceil(64)],
        }
    }

    pub fn from_indices(len: usize, indices: &[u32]) -> Self {
        let mut set = Self::new(len);
        for &i in indices {
            set.insert(i as usize);
        }
        set
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn insert(&mut self, i: usize) {
        if i < self.len {
            self.words[i / 64] |= 1 << (i % 64);
        }
    }

    pub fn contains(&self, i: usize) -> bool {
        i < self.len && (self.words[i / 64] >> (i % 64)) & 1 == 1
    }

    /// Adds the members of `other` among `first..=last`.
    pub fn insert_from_range(&mut self, other: &VoxelSet, first: usize, last: usize) {
        let last = last.min(self.len.min(other.len).saturating_sub(1));
        if first > last {
            return;
        }
        let (w0, w1) = (first / 64, last / 64);
        for w in w0..=w1 {
            let mut mask = !0u64;
            if w == w0 {
                mask &= !0u64 << (first % 64);
            }
            if w == w1 {
                mask &= !0u64 >> (63 - last % 64);
            }
            self.words[w] |= other.words[w] & mask;
        }
    }

    /// The set's 64-bit words, voxel `i` at bit `i % 64` of word `i / 64`.
    pub fn words(&self) -> &[u64] {
        &self.words
    }

    pub fn count(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// The members whose 6 neighbours in a grid of `dims` are all members too (voxels on the
    /// grid's border never are): one erosion, a word at a time (the set shifted by one voxel
    /// along x, one row along y and one slice along z, and-ed together).
    pub fn eroded(&self, dims: [usize; 3]) -> VoxelSet {
        let [nx, ny, nz] = dims;
        let mut out = VoxelSet::new(self.len);
        if nx < 3 || ny < 3 || nz < 3 || self.len != nx * ny * nz {
            return out;
        }
        for d in [1, nx, nx * ny] {
            // Members whose neighbours at -d and +d are members.
            let (q, r) = (d / 64, d % 64);
            let word = |w: isize| -> u64 {
                usize::try_from(w)
                    .ok()
                    .and_then(|w| self.words.get(w).copied())
                    .unwrap_or(0)
            };
            for (w, o) in out.words.iter_mut().enumerate() {
                let own = self.words[w];
                if own == 0 {
                    *o = 0;
                    continue;
                }
                let w = w as isize;
                let (q, r) = (q as isize, r as u32);
                // Bit b of `ahead` is member v + d, of `behind` member v - d.
                let ahead = if r == 0 {
                    word(w + q)
                } else {
                    (word(w + q) >> r) | (word(w + q + 1) << (64 - r))
                };
                let behind = if r == 0 {
                    word(w - q)
                } else {
                    (word(w - q) << r) | (word(w - q - 1) >> (64 - r))
                };
                let both = own & ahead & behind;
                *o = if d == 1 { both } else { *o & both };
            }
        }
        // The x-shift wraps across rows: clear the first and last voxel of every row, and the
        // border rows and slices whole.
        for k in 0..nz {
            for j in 0..ny {
                let row = nx * (j + ny * k);
                if k == 0 || k + 1 == nz || j == 0 || j + 1 == ny {
                    out.clear_range(row, row + nx);
                } else {
                    out.clear(row);
                    out.clear(row + nx - 1);
                }
            }
        }
        out
    }

    fn clear(&mut self, i: usize) {
        if i < self.len {
            self.words[i / 64] &= !(1 << (i % 64));
        }
    }

    /// Clears members `start..end`.
    fn clear_range(&mut self, start: usize, end: usize) {
        let end = end.min(self.len);
        let mut i = start;
        while i < end {
            if i.is_multiple_of(64) && i + 64 <= end {
                self.words[i / 64] = 0;
                i += 64;
            } else {
                self.clear(i);
                i += 1;
            }
        }
    }

    /// The members, ascending, a word at a time (a sparse hull skips empty words whole).
    pub fn indices(&self) -> impl Iterator<Item = usize> + '_ {
        self.words.iter().enumerate().flat_map(|(w, &word)| {
            let mut bits = word;
            std::iter::from_fn(move || {
                (bits != 0).then(|| {
                    let b = bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    w * 64 + b
                })
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_lists_the_members_in_order() {
        let members = [0u32, 5, 63, 64, 130, 199];
        let set = VoxelSet::from_indices(200, &members);
        let back: Vec<usize> = set.indices().collect();
        assert_eq!(back, members.map(|m| m as usize));
    }

    #[test]
    fn erosion_keeps_the_members_with_all_six_neighbours() {
        let dims = [70, 5, 6];
        let len = dims[0] * dims[1] * dims[2];
        let g = Grid {
            dims,
            ..Grid::default()
        };
        // A box touching the grid's x border, with a hole, and a lone voxel.
        let mut set = VoxelSet::new(len);
        for k in 1..5 {
            for j in 0..4 {
                for i in 0..69 {
                    set.insert(g.index(i, j, k));
                }
            }
        }
        set.clear(g.index(30, 2, 2));
        set.insert(g.index(65, 4, 5));
        let eroded = set.eroded(dims);
        for v in 0..len {
            let [i, j, k] = g.coords(v);
            let inner =
                i > 0 && j > 0 && k > 0 && i + 1 < dims[0] && j + 1 < dims[1] && k + 1 < dims[2];
            let expected = inner
                && set.contains(v)
                && [1, dims[0], dims[0] * dims[1]]
                    .iter()
                    .all(|&d| set.contains(v - d) && set.contains(v + d));
            assert_eq!(eroded.contains(v), expected, "voxel {i} {j} {k}");
        }
        assert!(eroded.count() > 0);
    }

    #[test]
    fn indices_and_centres_agree() {
        let g = Grid::default();
        let some: Vec<u32> = [0usize, 5, 149, 150, 151, 22_499, 22_500, 2_249_999]
            .iter()
            .map(|&v| v as u32)
            .collect();
        let fast = g.centers_of(&some);
        for (&v, c) in some.iter().zip(&fast) {
            assert!(
                (g.center_of_index(v as usize) - *c).length() < 1e-9,
                "voxel {v}"
            );
        }
        let idx = g.index(3, 140, 99);
        assert_eq!(g.coords(idx), [3, 140, 99]);
        let c = g.center_cm(3, 140, 99);
        assert_eq!(g.voxel_at(c), Some([3, 140, 99]));
        assert_eq!(g.voxel_at(g.max_cm() + DVec3::ONE), None);
    }

    #[test]
    fn bad_grids_are_errors() {
        let bad = Grid {
            voxel_cm: -1.0,
            ..Grid::default()
        };
        assert!(matches!(
            bad.validate(),
            Err(GridError::BadVoxelSize { .. })
        ));
        let huge = Grid {
            dims: [100_000, 100_000, 100_000],
            ..Grid::default()
        };
        assert!(matches!(huge.validate(), Err(GridError::TooLarge { .. })));
        let flat = Grid {
            dims: [10, 0, 10],
            ..Grid::default()
        };
        assert!(matches!(flat.validate(), Err(GridError::EmptyDims { .. })));
    }
}
