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

    pub fn count(&self) -> usize {
        self.words.iter().map(|w| w.count_ones() as usize).sum()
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
    fn indices_and_centres_agree() {
        let g = Grid::default();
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
