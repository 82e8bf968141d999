//! Which voxel faces can be seen: the GPU instance list of a scene.
//!
//! A carved visual hull is solid, so most of its voxels are buried and most faces touch a
//! neighbour. Each instance gets a 6-bit mask of its uncovered faces (bit `2 * axis` for the
//! face on the -axis side, `2 * axis + 1` for the +axis side); voxels with no uncovered face
//! are left out. An opaque face is covered only by an opaque neighbour (a ghost in front of it
//! lets it show through); a ghost face by any neighbour, so a ghost block reads as one shell.

use std::collections::HashSet;

use super::VoxelInstance;

/// The instance layout of `viewport.wgsl`'s `vs_voxel`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuVoxel {
    pub ijk: [u32; 3],
    pub rgba: u32,
    pub faces: u32,
}

/// Largest bounding box (cells) looked up through a dense bitset: 2^27 bits is 16 MB per set,
/// and the project's grids (150 x 150 x 100 at 1 cm) are 2.25 M cells. Larger or sparse
/// boxes (a stray voxel far away) fall back to a hash set.
const DENSE_CELLS_MAX: u64 = 1 << 27;

/// Alpha below which a voxel is a translucent ghost.
const OPAQUE_ALPHA: u32 = 255;

pub fn is_ghost(rgba: u32) -> bool {
    (rgba >> 24) < OPAQUE_ALPHA
}

/// The voxels that show at least one face, opaque ones first; returns them and how many
/// are opaque.
pub fn visible_voxels(voxels: &[VoxelInstance]) -> (Vec<GpuVoxel>, usize) {
    if voxels.is_empty() {
        return (Vec::new(), 0);
    }
    let occupancy = Occupancy::new(voxels);
    let mut opaque = Vec::new();
    let mut ghosts = Vec::new();
    for voxel in voxels {
        let ghost = is_ghost(voxel.rgba);
        let mut faces = 0;
        for axis in 0..3 {
            for (side, step) in [(0, -1_i64), (1, 1)] {
                let mut neighbour = voxel.ijk.map(i64::from);
                neighbour[axis] += step;
                let covered = if ghost {
                    occupancy.any(neighbour)
                } else {
                    occupancy.opaque(neighbour)
                };
                if !covered {
                    faces |= 1 << (2 * axis + side);
                }
            }
        }
        if faces != 0 {
            let gpu = GpuVoxel {
                ijk: voxel.ijk,
                rgba: voxel.rgba,
                faces,
            };
            if ghost {
                ghosts.push(gpu);
            } else {
                opaque.push(gpu);
            }
        }
    }
    let opaque_count = opaque.len();
    opaque.append(&mut ghosts);
    (opaque, opaque_count)
}

/// Which grid cells hold a voxel (any, and opaque).
enum Occupancy {
    Dense {
        min: [i64; 3],
        dims: [i64; 3],
        any: Vec<u64>,
        opaque: Vec<u64>,
    },
    Sparse {
        any: HashSet<[u32; 3]>,
        opaque: HashSet<[u32; 3]>,
    },
}

impl Occupancy {
    fn new(voxels: &[VoxelInstance]) -> Self {
        let mut min = [i64::MAX; 3];
        let mut max = [i64::MIN; 3];
        for voxel in voxels {
            for axis in 0..3 {
                min[axis] = min[axis].min(i64::from(voxel.ijk[axis]));
                max[axis] = max[axis].max(i64::from(voxel.ijk[axis]));
            }
        }
        let dims =
            [0, 1, 2].map(|axis| max[axis].saturating_sub(min[axis]).saturating_add(1).max(0));
        let cells = dims
            .iter()
            .try_fold(1_u64, |acc, &d| acc.checked_mul(u64::try_from(d).ok()?));
        match cells.filter(|&cells| cells <= DENSE_CELLS_MAX) {
            Some(cells) => {
                let words = usize::try_from(cells.div_ceil(64)).unwrap_or(0);
                let mut any = vec![0_u64; words];
                let mut opaque = vec![0_u64; words];
                for voxel in voxels {
                    let Some(bit) = dense_bit(min, dims, voxel.ijk.map(i64::from)) else {
                        continue;
                    };
                    any[bit / 64] |= 1 << (bit % 64);
                    if !is_ghost(voxel.rgba) {
                        opaque[bit / 64] |= 1 << (bit % 64);
                    }
                }
                Self::Dense {
                    min,
                    dims,
                    any,
                    opaque,
                }
            }
            None => Self::Sparse {
                any: voxels.iter().map(|v| v.ijk).collect(),
                opaque: voxels
                    .iter()
                    .filter(|v| !is_ghost(v.rgba))
                    .map(|v| v.ijk)
                    .collect(),
            },
        }
    }

    fn any(&self, ijk: [i64; 3]) -> bool {
        match self {
            Self::Dense { min, dims, any, .. } => test_bit(any, dense_bit(*min, *dims, ijk)),
            Self::Sparse { any, .. } => sparse_key(ijk).is_some_and(|key| any.contains(&key)),
        }
    }

    fn opaque(&self, ijk: [i64; 3]) -> bool {
        match self {
            Self::Dense {
                min, dims, opaque, ..
            } => test_bit(opaque, dense_bit(*min, *dims, ijk)),
            Self::Sparse { opaque, .. } => sparse_key(ijk).is_some_and(|key| opaque.contains(&key)),
        }
    }
}

/// Bit index of `ijk` in a box starting at `min` of size `dims`; None outside the box.
fn dense_bit(min: [i64; 3], dims: [i64; 3], ijk: [i64; 3]) -> Option<usize> {
    let local = [0, 1, 2].map(|axis| ijk[axis] - min[axis]);
    if (0..3).any(|axis| local[axis] < 0 || local[axis] >= dims[axis]) {
        return None;
    }
    usize::try_from(local[0] + dims[0] * (local[1] + dims[1] * local[2])).ok()
}

fn test_bit(words: &[u64], bit: Option<usize>) -> bool {
    let Some(bit) = bit else {
        return false;
    };
    words
        .get(bit / 64)
        .is_some_and(|word| word & (1 << (bit % 64)) != 0)
}

fn sparse_key(ijk: [i64; 3]) -> Option<[u32; 3]> {
    Some([
        u32::try_from(ijk[0]).ok()?,
        u32::try_from(ijk[1]).ok()?,
        u32::try_from(ijk[2]).ok()?,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    const RED: u32 = 0xff00_00ff;
    const GHOST: u32 = 0x8000_ff00;

    fn voxel(ijk: [u32; 3], rgba: u32) -> VoxelInstance {
        VoxelInstance { ijk, rgba }
    }

    #[test]
    fn a_solid_block_shows_only_its_shell() {
        let voxels: Vec<_> = (0..27)
            .map(|n| voxel([n % 3, (n / 3) % 3, n / 9], RED))
            .collect();
        let (visible, opaque) = visible_voxels(&voxels);
        assert_eq!(visible.len(), 26, "the centre voxel is buried");
        assert_eq!(opaque, 26);
        let corner = visible.iter().find(|v| v.ijk == [0, 0, 0]).map(|v| v.faces);
        assert_eq!(
            corner,
            Some(0b01_0101),
            "the origin corner shows its three -axis faces"
        );
    }

    #[test]
    fn a_ghost_neighbour_does_not_hide_an_opaque_face() {
        let (visible, opaque) = visible_voxels(&[voxel([5, 5, 5], RED), voxel([6, 5, 5], GHOST)]);
        assert_eq!(opaque, 1);
        assert_eq!(
            visible[0].faces, 0b11_1111,
            "the opaque voxel shows all six faces"
        );
        assert_eq!(
            visible[1].faces, 0b11_1110,
            "the ghost's -x face touches the opaque one"
        );
    }

    #[test]
    fn far_apart_voxels_use_the_sparse_lookup_and_agree() {
        let far = u32::MAX - 1;
        let (visible, _) = visible_voxels(&[
            voxel([0, 0, 0], RED),
            voxel([1, 0, 0], RED),
            voxel([far, far, far], RED),
        ]);
        let faces: Vec<_> = visible.iter().map(|v| v.faces).collect();
        assert_eq!(faces, [0b11_1101, 0b11_1110, 0b11_1111]);
    }
}
