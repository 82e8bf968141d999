//! Only the person: the connected part of the hull the body is in.
//!
//! A hull carved from real footage holds more than the tracked person: another person near
//! them, a shadow or a box that the background difference saw, phantoms where few cameras
//! see the grid. None of it belongs to the body model, and every such voxel counts against a
//! fit that wants the hull explained. [`Hull::person`] labels the hull's connected parts and
//! keeps the one nearest a seed (the tracked torso), or the largest without one.
//!
//! Connectivity bridges small gaps: the grid is cut into cubes of [`PERSON_GAP_CM`] (at least
//! one voxel) and two occupied cubes touching by a face, an edge or a corner are one part, so
//! a wrist or elbow that a silhouette's crack or a thin forearm left a voxel or two apart stays
//! with its body, while a second person a hand's width away does not.

use glam::DVec3;

use super::Hull;
use crate::engine::union_find::{find, union};
use crate::engine::voxel::VoxelSet;

/// Gaps up to about this size join two parts of the hull: a crack across a forearm in one
/// silhouette (a few pixels, 1-2 voxels) closes, the space between two people standing apart
/// (tens of cm) does not.
pub const PERSON_GAP_CM: f64 = 3.0;

/// What [`Hull::person`] kept.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PersonPick {
    /// Connected parts of the whole hull.
    pub parts: usize,
    /// Voxels kept, and of the whole hull.
    pub kept: usize,
    pub total: usize,
    /// The kept part's centroid (world cm): the next frame's seed.
    pub centroid_cm: DVec3,
}

impl Hull {
    /// The connected part nearest `seed_cm` (its nearest voxel; ties to the larger), or the
    /// largest without a seed. An empty hull comes back unchanged.
    #[must_use]
    pub fn person(&self, seed_cm: Option<DVec3>) -> (Hull, PersonPick) {
        let grid = self.grid;
        let cube = (PERSON_GAP_CM / grid.voxel_cm).ceil().max(1.0) as usize;
        let cdims = grid.dims.map(|d| d.div_ceil(cube));
        // Per voxel (in `occupied` order) its cube and its centre.
        let mut cube_of = Vec::with_capacity(self.occupied.len());
        let mut centres = Vec::with_capacity(self.occupied.len());
        grid.walk_coords(&self.occupied, |_, [i, j, k]| {
            cube_of.push((i / cube) + cdims[0] * ((j / cube) + cdims[1] * (k / cube)));
            centres.push(grid.center_cm(i, j, k));
        });
        let n_cubes = cdims[0] * cdims[1] * cdims[2];
        // Occupied cubes get a slot; union-find over slots.
        let mut slot = vec![u32::MAX; n_cubes];
        let mut cubes: Vec<usize> = Vec::new();
        for &c in &cube_of {
            if slot[c] == u32::MAX {
                slot[c] = cubes.len() as u32;
                cubes.push(c);
            }
        }
        let mut parent: Vec<u32> = (0..cubes.len() as u32).collect();
        for (s, &c) in cubes.iter().enumerate() {
            let (ci, cj, ck) = (
                c % cdims[0],
                (c / cdims[0]) % cdims[1],
                c / (cdims[0] * cdims[1]),
            );
            // Half of the 26 neighbours (the others reach this cube from their side).
            for (di, dj, dk) in HALF_NEIGHBOURS {
                let (ni, nj, nk) = (ci as isize + di, cj as isize + dj, ck as isize + dk);
                if ni < 0 || nj < 0 || nk < 0 {
                    continue;
                }
                let (ni, nj, nk) = (ni as usize, nj as usize, nk as usize);
                if ni >= cdims[0] || nj >= cdims[1] || nk >= cdims[2] {
                    continue;
                }
                let other = slot[ni + cdims[0] * (nj + cdims[1] * nk)];
                if other != u32::MAX {
                    union(&mut parent, s as u32, other);
                }
            }
        }
        let roots: Vec<u32> = (0..cubes.len() as u32)
            .map(|s| find(&mut parent, s))
            .collect();
        // Per root: voxel count, centroid sum, nearest distance to the seed.
        let mut size = vec![0usize; cubes.len()];
        let mut sum = vec![DVec3::ZERO; cubes.len()];
        let mut nearest = vec![f64::INFINITY; cubes.len()];
        for (&c, &p) in cube_of.iter().zip(&centres) {
            let r = roots[slot[c] as usize] as usize;
            size[r] += 1;
            sum[r] += p;
            if let Some(seed) = seed_cm {
                nearest[r] = nearest[r].min(p.distance_squared(seed));
            }
        }
        let parts = size.iter().filter(|&&s| s > 0).count();
        let best = (0..cubes.len()).filter(|&r| size[r] > 0).min_by(|&a, &b| {
            nearest[a]
                .total_cmp(&nearest[b])
                .then(size[b].cmp(&size[a]))
        });
        let Some(best) = best else {
            let pick = PersonPick {
                parts: 0,
                kept: 0,
                total: 0,
                centroid_cm: seed_cm.unwrap_or(DVec3::ZERO),
            };
            return (self.clone(), pick);
        };
        let occupied: Vec<u32> = self
            .occupied
            .iter()
            .zip(&cube_of)
            .filter(|&(_, &c)| roots[slot[c] as usize] as usize == best)
            .map(|(&v, _)| v)
            .collect();
        let set = VoxelSet::from_indices(grid.len(), &occupied);
        let skin = self.skin.as_ref().map(|s| {
            let mut kept = VoxelSet::new(grid.len());
            for &v in &occupied {
                if s.contains(v as usize) {
                    kept.insert(v as usize);
                }
            }
            kept
        });
        let pick = PersonPick {
            parts,
            kept: occupied.len(),
            total: self.occupied.len(),
            centroid_cm: sum[best] / size[best] as f64,
        };
        (
            Hull {
                grid,
                occupied,
                set,
                skin,
            },
            pick,
        )
    }
}

/// The 13 neighbour offsets with (dk, dj, di) lexicographically positive.
const HALF_NEIGHBOURS: [(isize, isize, isize); 13] = [
    (1, 0, 0),
    (-1, 1, 0),
    (0, 1, 0),
    (1, 1, 0),
    (-1, -1, 1),
    (0, -1, 1),
    (1, -1, 1),
    (-1, 0, 1),
    (0, 0, 1),
    (1, 0, 1),
    (-1, 1, 1),
    (0, 1, 1),
    (1, 1, 1),
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::voxel::Grid;

    fn hull_of(grid: Grid, voxels: &[[usize; 3]]) -> Hull {
        let occupied: Vec<u32> = voxels
            .iter()
            .map(|&[i, j, k]| grid.index(i, j, k) as u32)
            .collect();
        Hull {
            grid,
            set: VoxelSet::from_indices(grid.len(), &occupied),
            occupied,
            skin: None,
        }
    }

    #[test]
    fn keeps_the_part_at_the_seed_and_bridges_a_one_voxel_gap() {
        let grid = Grid {
            origin_cm: [0.0; 3],
            voxel_cm: 1.0,
            dims: [60, 10, 10],
        };
        // A "body" of 20 voxels along x at 0..20, an "arm" after a 1-voxel gap (21..25), and
        // a smaller "other person" 20 cm away (45..50).
        let mut voxels: Vec<[usize; 3]> = (0..20).map(|i| [i, 5, 5]).collect();
        voxels.extend((21..25).map(|i| [i, 5, 5]));
        voxels.extend((45..50).map(|i| [i, 5, 5]));
        let hull = hull_of(grid, &voxels);
        let (body, pick) = hull.person(None);
        assert_eq!(pick.parts, 2);
        assert_eq!(
            (pick.kept, pick.total),
            (24, 29),
            "largest: body with its arm"
        );
        assert!(body.set.contains(grid.index(22, 5, 5)));
        assert!(!body.set.contains(grid.index(46, 5, 5)));
        // Seeded at the other person: the small part wins over the large one.
        let (other, pick) = hull.person(Some(DVec3::new(47.5, 5.5, 5.5)));
        assert_eq!(pick.kept, 5);
        assert!(other.set.contains(grid.index(46, 5, 5)));
        assert!((pick.centroid_cm.x - 47.5).abs() < 1e-9);
    }

    #[test]
    fn the_surface_is_every_voxel_with_an_empty_neighbour_or_on_the_border() {
        let grid = Grid {
            origin_cm: [0.0; 3],
            voxel_cm: 1.0,
            dims: [6, 6, 6],
        };
        // A 3 x 3 x 3 block inside the grid, and a 2 x 2 x 1 slab on its border.
        let mut voxels = Vec::new();
        for k in 1..4 {
            for j in 1..4 {
                for i in 1..4 {
                    voxels.push([i, j, k]);
                }
            }
        }
        voxels.extend([[4, 4, 5], [5, 4, 5], [4, 5, 5], [5, 5, 5]]);
        let hull = hull_of(grid, &voxels);
        let surface = hull.surface();
        assert_eq!(surface.len(), 26 + 4, "all but the block's centre");
        assert!(!surface.contains(&(grid.index(2, 2, 2) as u32)));
        assert!(surface.contains(&(grid.index(5, 5, 5) as u32)));
    }
}
