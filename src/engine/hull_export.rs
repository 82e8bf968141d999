//! Export of a carved volume for other tools (MeshLab, Blender, CloudCompare) as PLY.
//!
//! - [`write_points_ply`]: one point per occupied voxel centre, optionally coloured by height;
//!   [`write_hull_points_ply`] also by the hull's skin label.
//! - [`masks::write_frame_masks`]: a frame's silhouettes as PNG, per camera.
//! - [`write_mesh_ply`]: the closed surface of the occupancy ([`mesh::surface_mesh`],
//!   marching cubes), triangles wound counter-clockwise seen from outside (normals out).
//!
//! Coordinates are world centimetres as everywhere in voxarm (right-handed: X the person's
//! front, Y the person's left, Z up), written as 32-bit floats, the PLY type every reader
//! takes; the header says so in a comment. Files are written atomically
//! ([`fsutil::write_atomic_with`]), ASCII or binary little-endian.

use std::io::{self, BufWriter, Write};
use std::path::Path;

use glam::DVec3;

use super::carve::Hull;
use super::fsutil::{self, FsError};
use super::voxel::{Grid, VoxelSet};

pub mod masks;
pub mod mesh;

pub use mesh::{Mesh, surface_mesh};

#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error(transparent)]
    Io(#[from] FsError),
    /// PLY face lists index vertices with 32-bit signed integers.
    #[error(
        "the mesh has {vertices} vertices, more than a PLY face list can index ({max}); use bigger voxels"
    )]
    TooManyVertices { vertices: usize, max: usize },
}

/// PLY body encoding.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PlyFormat {
    /// Text, one element per line: easy to read, about 3x bigger and slower to load.
    Ascii,
    #[default]
    BinaryLittleEndian,
}

impl PlyFormat {
    fn header_name(self) -> &'static str {
        match self {
            PlyFormat::Ascii => "ascii",
            PlyFormat::BinaryLittleEndian => "binary_little_endian",
        }
    }
}

/// Per-point colour of a point export.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PointColour {
    /// No colour properties: the viewer's default.
    None,
    /// A blue (lowest voxel) to red (highest) ramp over Z: shows the shape at a glance.
    #[default]
    Height,
    /// By the hull's skin label ([`Hull::skin`]): skin voxels [`SKIN_RGB`], the others
    /// [`NOT_SKIN_RGB`] (every voxel when the hull has no skin label).
    Skin,
}

/// Colour of a skin voxel in a [`PointColour::Skin`] export: a light skin tone.
pub const SKIN_RGB: [u8; 3] = [235, 170, 130];
/// Colour of the other voxels: mid grey, which no skin tone is near.
pub const NOT_SKIN_RGB: [u8; 3] = [128, 128, 128];

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PointsConfig {
    pub format: PlyFormat,
    pub colour: PointColour,
}

const HEADER_COMMENT: &str =
    "comment voxarm: world cm, right-handed, X the person's front, Y the person's left, Z up";

/// Writes the occupied voxel centres of `occupied` (a set over `grid`) to `path`; returns
/// the number of points.
pub fn write_points_ply(
    path: &Path,
    grid: &Grid,
    occupied: &VoxelSet,
    config: &PointsConfig,
) -> Result<usize, ExportError> {
    write_labelled_points_ply(path, grid, occupied, None, config)
}

/// Writes a hull's voxel centres (see [`write_points_ply`]), with its skin label for
/// [`PointColour::Skin`].
pub fn write_hull_points_ply(
    path: &Path,
    hull: &Hull,
    config: &PointsConfig,
) -> Result<usize, ExportError> {
    write_labelled_points_ply(path, &hull.grid, &hull.set, hull.skin.as_ref(), config)
}

fn write_labelled_points_ply(
    path: &Path,
    grid: &Grid,
    occupied: &VoxelSet,
    skin: Option<&VoxelSet>,
    config: &PointsConfig,
) -> Result<usize, ExportError> {
    let mut count = 0;
    fsutil::write_atomic_with(path, |file| {
        let mut w = BufWriter::new(file);
        count = write_labelled_points(&mut w, grid, occupied, skin, config)?;
        w.flush()
    })?;
    Ok(count)
}

/// [`write_points_ply`] into any writer.
pub fn write_points(
    w: &mut impl Write,
    grid: &Grid,
    occupied: &VoxelSet,
    config: &PointsConfig,
) -> io::Result<usize> {
    write_labelled_points(w, grid, occupied, None, config)
}

/// [`write_points`] with the skin label `skin` (a set over `grid`) for [`PointColour::Skin`].
pub fn write_labelled_points(
    w: &mut impl Write,
    grid: &Grid,
    occupied: &VoxelSet,
    skin: Option<&VoxelSet>,
    config: &PointsConfig,
) -> io::Result<usize> {
    let len = grid.len().min(occupied.len());
    let voxels: Vec<usize> = (0..len).filter(|&v| occupied.contains(v)).collect();
    let points: Vec<DVec3> = voxels.iter().map(|&v| grid.center_of_index(v)).collect();
    let is_skin = |v: usize| skin.is_some_and(|s| s.contains(v));
    let (z_lo, z_hi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.z), hi.max(p.z))
        });
    let colour = |v: usize, p: DVec3| match config.colour {
        PointColour::None => None,
        PointColour::Height => Some(height_colour(if z_hi > z_lo {
            (p.z - z_lo) / (z_hi - z_lo)
        } else {
            0.5
        })),
        PointColour::Skin => Some(if is_skin(v) { SKIN_RGB } else { NOT_SKIN_RGB }),
    };
    writeln!(w, "ply\nformat {} 1.0", config.format.header_name())?;
    writeln!(w, "{HEADER_COMMENT}")?;
    writeln!(
        w,
        "comment {} occupied voxels of {} cm",
        points.len(),
        grid.voxel_cm
    )?;
    if config.colour == PointColour::Skin {
        let [s, n] = [SKIN_RGB, NOT_SKIN_RGB].map(|c| format!("{} {} {}", c[0], c[1], c[2]));
        writeln!(w, "comment colour: skin label, skin {s}, not skin {n}")?;
    }
    writeln!(w, "element vertex {}", points.len())?;
    writeln!(w, "property float x\nproperty float y\nproperty float z")?;
    if config.colour != PointColour::None {
        writeln!(
            w,
            "property uchar red\nproperty uchar green\nproperty uchar blue"
        )?;
    }
    writeln!(w, "end_header")?;
    for (&v, &p) in voxels.iter().zip(&points) {
        let xyz = p.as_vec3().to_array();
        match config.format {
            PlyFormat::Ascii => {
                write!(w, "{} {} {}", xyz[0], xyz[1], xyz[2])?;
                if let Some([r, g, b]) = colour(v, p) {
                    write!(w, " {r} {g} {b}")?;
                }
                writeln!(w)?;
            }
            PlyFormat::BinaryLittleEndian => {
                for v in xyz {
                    w.write_all(&v.to_le_bytes())?;
                }
                if let Some(rgb) = colour(v, p) {
                    w.write_all(&rgb)?;
                }
            }
        }
    }
    Ok(points.len())
}

/// Writes a triangle mesh to `path`.
pub fn write_mesh_ply(path: &Path, mesh: &Mesh, format: PlyFormat) -> Result<(), ExportError> {
    let max = i32::MAX as usize;
    if mesh.vertices_cm.len() > max {
        return Err(ExportError::TooManyVertices {
            vertices: mesh.vertices_cm.len(),
            max,
        });
    }
    fsutil::write_atomic_with(path, |file| {
        let mut w = BufWriter::new(file);
        write_mesh(&mut w, mesh, format)?;
        w.flush()
    })?;
    Ok(())
}

/// [`write_mesh_ply`] into any writer (the caller checks the vertex count).
pub fn write_mesh(w: &mut impl Write, mesh: &Mesh, format: PlyFormat) -> io::Result<()> {
    writeln!(w, "ply\nformat {} 1.0", format.header_name())?;
    writeln!(w, "{HEADER_COMMENT}")?;
    writeln!(w, "comment surface of a voxel occupancy (marching cubes)")?;
    writeln!(w, "element vertex {}", mesh.vertices_cm.len())?;
    writeln!(w, "property float x\nproperty float y\nproperty float z")?;
    writeln!(w, "element face {}", mesh.triangles.len())?;
    writeln!(w, "property list uchar int vertex_indices\nend_header")?;
    match format {
        PlyFormat::Ascii => {
            for v in &mesh.vertices_cm {
                let v = v.as_vec3();
                writeln!(w, "{} {} {}", v.x, v.y, v.z)?;
            }
            for [a, b, c] in &mesh.triangles {
                writeln!(w, "3 {a} {b} {c}")?;
            }
        }
        PlyFormat::BinaryLittleEndian => {
            for v in &mesh.vertices_cm {
                for c in v.as_vec3().to_array() {
                    w.write_all(&c.to_le_bytes())?;
                }
            }
            for t in &mesh.triangles {
                w.write_all(&[3])?;
                for &i in t {
                    // Indices fit: write_mesh_ply checked the vertex count against i32::MAX.
                    w.write_all(&(i as i32).to_le_bytes())?;
                }
            }
        }
    }
    Ok(())
}

/// Blue -> cyan -> green -> yellow -> red for `t` in 0..1.
fn height_colour(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 5] = [
        [0.0, 0.0, 1.0],
        [0.0, 1.0, 1.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
        [1.0, 0.0, 0.0],
    ];
    let x = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    [0, 1, 2].map(|c| {
        let v = STOPS[i][c] + (STOPS[i + 1][c] - STOPS[i][c]) * f;
        (v * 255.0).round() as u8
    })
}

#[cfg(test)]
mod tests;
