//! The closed surface of a voxel occupancy by marching cubes.
//!
//! Samples are the voxel centres (1 inside, 0 outside, and 0 beyond the grid so the surface
//! always closes); the marching cubes are the cells between 2x2x2 neighbouring centres. A
//! surface vertex sits at the midpoint of every cell edge whose ends differ, the iso-level
//! 0.5 of binary data, so flat walls lie on the voxel faces and the enclosed volume matches
//! the voxel count.
//!
//! Instead of the classic 256-case table (whose ambiguous faces can leave cracks), each
//! cell's polygons are traced from its faces by one rule that only looks at the face's four
//! corners, so both cells that share a face agree: on each face, every cyclic run of inside
//! corners is cut off by a segment from the edge where the run starts to the edge where it
//! ends (walking the face counter-clockwise seen from outside the cell). Diagonal inside
//! corners on a face are thus kept apart. The segments of a cell chain into closed loops,
//! oriented so that their normal points from inside to outside. A loop of three is one
//! triangle; a loop of four is split along a diagonal that no other cell can hold (its two
//! ends lie on no common cell face); any other loop becomes a fan around its centroid, a
//! vertex of its own. Every mesh edge therefore belongs to exactly two triangles, wound
//! oppositely: the mesh is closed, manifold along edges and consistently oriented outwards.

use std::collections::HashMap;
use std::sync::OnceLock;

use glam::DVec3;

use crate::engine::voxel::{Grid, VoxelSet};

/// A triangle mesh, vertices in world cm.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub vertices_cm: Vec<DVec3>,
    /// Vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Volume enclosed by a closed, outward-wound mesh (divergence theorem), cm^3; negative
    /// when the triangles face inwards.
    pub fn enclosed_volume_cm3(&self) -> f64 {
        let v = |i: u32| self.vertices_cm[i as usize];
        self.triangles
            .iter()
            .map(|&[a, b, c]| v(a).dot(v(b).cross(v(c))))
            .sum::<f64>()
            / 6.0
    }
}

/// Corner `c` of a cell is at offset `(c & 1, (c >> 1) & 1, (c >> 2) & 1)`.
const CORNERS: usize = 8;

/// A cell edge: its lower corner and its axis (the upper corner is `lower | 1 << axis`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct CellEdge {
    lower: u8,
    axis: u8,
}

/// Per cell configuration (bit `c` set when corner `c` is inside): the loops, as edge ids.
struct Tables {
    edges: [CellEdge; 12],
    /// The two faces (0..6) each edge lies on.
    edge_faces: [[u8; 2]; 12],
    loops: Vec<Vec<Vec<u8>>>,
}

fn tables() -> &'static Tables {
    static TABLES: OnceLock<Tables> = OnceLock::new();
    TABLES.get_or_init(Tables::build)
}

impl Tables {
    fn build() -> Self {
        let mut edges = [CellEdge { lower: 0, axis: 0 }; 12];
        let mut n = 0;
        for axis in 0..3u8 {
            for lower in 0..CORNERS as u8 {
                if lower & (1 << axis) == 0 {
                    edges[n] = CellEdge { lower, axis };
                    n += 1;
                }
            }
        }
        let edge_id = |a: u8, b: u8| -> u8 {
            let (lower, upper) = (a.min(b), a.max(b));
            let axis = (upper ^ lower).trailing_zeros() as u8;
            let found = edges
                .iter()
                .position(|e| e.lower == lower && e.axis == axis);
            found.unwrap_or(0) as u8
        };
        let faces = faces();
        let mut edge_faces = [[u8::MAX; 2]; 12];
        for (f, face) in faces.iter().enumerate() {
            for i in 0..4 {
                let e = edge_id(face[i], face[(i + 1) % 4]) as usize;
                let slot = usize::from(edge_faces[e][0] != u8::MAX);
                edge_faces[e][slot] = f as u8;
            }
        }
        let loops = (0..256u16)
            .map(|config| cell_loops(config as u8, &faces, edge_id))
            .collect();
        Self {
            edges,
            edge_faces,
            loops,
        }
    }

    fn share_a_face(&self, a: u8, b: u8) -> bool {
        let (fa, fb) = (self.edge_faces[a as usize], self.edge_faces[b as usize]);
        fa.iter().any(|f| fb.contains(f))
    }
}

/// The 6 faces of a cell, corners counter-clockwise seen from outside.
fn faces() -> [[u8; 4]; 6] {
    let mut out = [[0u8; 4]; 6];
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in 0..2u8 {
            // (u, v) = (0,0), (1,0), (1,1), (0,1) turns counter-clockwise about +axis.
            let mut face = [(0, 0), (1, 0), (1, 1), (0, 1)]
                .map(|(du, dv): (u8, u8)| (side << axis) | (du << u) | (dv << v));
            if side == 0 {
                face.reverse(); // the outward normal is -axis
            }
            out[axis * 2 + usize::from(side)] = face;
        }
    }
    out
}

/// Traces the loops of one configuration (see the module doc).
fn cell_loops(config: u8, faces: &[[u8; 4]; 6], edge_id: impl Fn(u8, u8) -> u8) -> Vec<Vec<u8>> {
    let inside = |c: u8| config & (1 << c) != 0;
    let mut next = [u8::MAX; 12];
    for face in faces {
        for i in 0..4 {
            let (prev, start) = (face[i], face[(i + 1) % 4]);
            if inside(prev) || !inside(start) {
                continue;
            }
            // A run of inside corners starts at `start`; find where it ends.
            let mut j = (i + 1) % 4;
            while inside(face[(j + 1) % 4]) {
                j = (j + 1) % 4;
            }
            let entry = edge_id(prev, start);
            let exit = edge_id(face[j], face[(j + 1) % 4]);
            next[entry as usize] = exit;
        }
    }
    let mut seen = [false; 12];
    let mut loops = Vec::new();
    for first in 0..12u8 {
        if next[first as usize] == u8::MAX || seen[first as usize] {
            continue;
        }
        let mut cycle = Vec::new();
        let mut e = first;
        while !seen[e as usize] && next[e as usize] != u8::MAX {
            seen[e as usize] = true;
            cycle.push(e);
            e = next[e as usize];
        }
        loops.push(cycle);
    }
    loops
}

/// Extracts the closed surface of `occupied` (a set over `grid`).
pub fn surface_mesh(grid: &Grid, occupied: &VoxelSet) -> Mesh {
    let t = tables();
    let dims = grid.dims.map(|d| d as i64);
    let inside = |i: i64, j: i64, k: i64| {
        (0..dims[0]).contains(&i)
            && (0..dims[1]).contains(&j)
            && (0..dims[2]).contains(&k)
            && occupied.contains(grid.index(i as usize, j as usize, k as usize))
    };
    let origin = DVec3::from(grid.origin_cm);
    let s = grid.voxel_cm;
    let mut mesh = Mesh::default();
    let mut vertex_of: HashMap<u64, u32> = HashMap::new();
    // Lattice points run from -1 to dims per axis (one ring of empty samples around the grid).
    let key = |p: [i64; 3], axis: u8| -> u64 {
        let [a, b, c] = [p[0] + 1, p[1] + 1, p[2] + 1].map(|v| v as u64);
        let (w, h) = ((dims[0] + 2) as u64, (dims[1] + 2) as u64);
        (a + w * (b + h * c)) * 3 + u64::from(axis)
    };
    for ck in -1..dims[2] {
        for cj in -1..dims[1] {
            for ci in -1..dims[0] {
                let mut config = 0u8;
                for c in 0..CORNERS as u8 {
                    let (di, dj, dk) =
                        (i64::from(c & 1), i64::from((c >> 1) & 1), i64::from(c >> 2));
                    if inside(ci + di, cj + dj, ck + dk) {
                        config |= 1 << c;
                    }
                }
                if config == 0 || config == u8::MAX {
                    continue;
                }
                for cycle in &t.loops[config as usize] {
                    let ids: Vec<u32> = cycle
                        .iter()
                        .map(|&e| {
                            let edge = t.edges[e as usize];
                            let l = edge.lower;
                            let p = [
                                ci + i64::from(l & 1),
                                cj + i64::from((l >> 1) & 1),
                                ck + i64::from(l >> 2),
                            ];
                            *vertex_of.entry(key(p, edge.axis)).or_insert_with(|| {
                                let mut at = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
                                    + DVec3::splat(0.5);
                                at[edge.axis as usize] += 0.5;
                                mesh.vertices_cm.push(origin + at * s);
                                (mesh.vertices_cm.len() - 1) as u32
                            })
                        })
                        .collect();
                    emit_loop(&mut mesh, t, cycle, &ids);
                }
            }
        }
    }
    mesh
}

/// Triangulates one oriented loop (see the module doc for why this keeps the mesh manifold).
fn emit_loop(mesh: &mut Mesh, t: &Tables, cycle: &[u8], ids: &[u32]) {
    match ids.len() {
        0..=2 => {} // cannot happen: a loop crosses at least three cell faces
        3 => mesh.triangles.push([ids[0], ids[1], ids[2]]),
        4 if !t.share_a_face(cycle[0], cycle[2]) => {
            mesh.triangles.push([ids[0], ids[1], ids[2]]);
            mesh.triangles.push([ids[0], ids[2], ids[3]]);
        }
        4 if !t.share_a_face(cycle[1], cycle[3]) => {
            mesh.triangles.push([ids[1], ids[2], ids[3]]);
            mesh.triangles.push([ids[1], ids[3], ids[0]]);
        }
        n => {
            let centroid = ids
                .iter()
                .map(|&i| mesh.vertices_cm[i as usize])
                .sum::<DVec3>()
                / n as f64;
            mesh.vertices_cm.push(centroid);
            let c = (mesh.vertices_cm.len() - 1) as u32;
            for i in 0..n {
                mesh.triangles.push([c, ids[i], ids[(i + 1) % n]]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_configuration_loops_through_each_crossing_edge_once() {
        let t = tables();
        for config in 0..=255u8 {
            let inside = |c: u8| config & (1 << c) != 0;
            let mut used = [0; 12];
            for cycle in &t.loops[config as usize] {
                assert!(cycle.len() >= 3, "config {config:#010b}: loop {cycle:?}");
                for &e in cycle {
                    used[e as usize] += 1;
                }
            }
            for (e, edge) in t.edges.iter().enumerate() {
                let crossing = inside(edge.lower) != inside(edge.lower | (1 << edge.axis));
                assert_eq!(
                    used[e],
                    usize::from(crossing),
                    "config {config:#010b} edge {e}"
                );
            }
        }
        // One inside corner: one triangle; two adjacent: one quad; complements alike.
        assert_eq!(t.loops[0b0000_0001].len(), 1);
        assert_eq!(t.loops[0b0000_0011][0].len(), 4);
        assert_eq!(t.loops[0b1111_1110][0].len(), 3);
        // Opposite corners of a face stay apart.
        assert_eq!(t.loops[0b0000_1001].len(), 2);
    }
}
