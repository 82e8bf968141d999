//! `voxarm carve PROJECT --frame K`: silhouettes and visual hull of one frame, with per-camera
//! coverage and blame. `--out hull.ply` writes the voxels (coloured by their skin label when
//! the carve labels skin, by height otherwise), `--mesh` the surface, `--masks DIR` each
//! camera's silhouettes as PNG (`DIR/<camera>_foreground.png`, `DIR/<camera>_skin.png`).

use std::path::PathBuf;
use std::time::Instant;

use serde_json::json;

use super::Outcome;
use crate::engine::hull_export::{self, PointColour, PointsConfig};
use crate::engine::pipeline::{FrameMasks, FramePipeline};
use crate::engine::project::Project;
use crate::engine::silhouette::SilhouetteMode;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The project file (calibrated: run `voxarm calibrate` first).
    pub project: PathBuf,
    /// Frame index.
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// Write the occupied voxels as a PLY point cloud, coloured by their skin label (skin
    /// orange, the rest grey) when the carve labels skin, by height otherwise.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the hull's surface as a PLY mesh.
    #[arg(long)]
    pub mesh: Option<PathBuf>,
    /// Write each camera's silhouettes into this folder (made if missing) as PNG:
    /// CAMERA_foreground.png and CAMERA_skin.png.
    #[arg(long, value_name = "DIR")]
    pub masks: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    let project = Project::load(&args.project)?;
    let pipeline = FramePipeline::new(project, &args.project)?;
    let images = pipeline.load_frame(args.frame)?;
    let started = Instant::now();
    let masks = pipeline.silhouettes(&images)?;
    let silhouette_ms = started.elapsed().as_secs_f64() * 1e3;
    let started = Instant::now();
    let hull = pipeline.carve(&masks)?;
    let carve_ms = started.elapsed().as_secs_f64() * 1e3;
    let blame = pipeline
        .carver
        .blame(&FrameMasks::views(&masks), &pipeline.project.carve)?;
    let coverage: Vec<f64> = (0..masks.len())
        .map(|c| pipeline.carver.coverage(&hull, c, &masks[c].carve))
        .collect();
    let colour = if hull.skin.is_some() {
        PointColour::Skin
    } else {
        PointColour::Height
    };
    if let Some(path) = &args.out {
        let config = PointsConfig {
            colour,
            ..Default::default()
        };
        hull_export::write_hull_points_ply(path, &hull, &config)?;
    }
    if let Some(path) = &args.mesh {
        let mesh = hull_export::mesh::surface_mesh(&hull.grid, &hull.set);
        hull_export::write_mesh_ply(path, &mesh, hull_export::PlyFormat::BinaryLittleEndian)?;
    }
    let mask_files = match &args.masks {
        Some(dir) => {
            let modes = camera_modes(&pipeline.project);
            let cameras: Vec<(&str, SilhouetteMode)> =
                modes.iter().map(|(n, m)| (n.as_str(), *m)).collect();
            hull_export::masks::write_frame_masks(dir, &cameras, &masks)?
        }
        None => Vec::new(),
    };
    let bbox = hull.bbox_cm();
    let skin = hull
        .skin
        .as_ref()
        .map(crate::engine::voxel::VoxelSet::count);
    let names: Vec<&str> = pipeline
        .carver
        .cameras()
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    let mut text = format!(
        "frame {}: {} voxels occupied{} (silhouettes {silhouette_ms:.2} ms, carve {carve_ms:.2} ms)\n",
        args.frame,
        hull.count(),
        skin.map_or_else(String::new, |s| format!(", {s} of them skin")),
    );
    if let Some([lo, hi]) = bbox {
        text += &format!(
            "bounding box: ({:.1}, {:.1}, {:.1}) .. ({:.1}, {:.1}, {:.1}) cm\n",
            lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]
        );
    }
    for (c, name) in names.iter().enumerate() {
        text += &format!(
            "  {name:<12} covers {:5.1}% of its silhouette; removed {} voxels the others kept\n",
            coverage[c] * 100.0,
            blame[c].removed
        );
    }
    if let Some(dir) = &args.masks {
        text += &format!("wrote {} masks into {}\n", mask_files.len(), dir.display());
    }
    let mask_files: Vec<String> = mask_files.iter().map(|p| p.display().to_string()).collect();
    Ok(Outcome {
        json: json!({
            "frame": args.frame,
            "occupied": hull.count(),
            "skin": skin,
            "bbox_cm": bbox,
            "coverage": coverage,
            "blame": blame.iter().map(|b| json!({"camera": b.camera, "removed": b.removed})).collect::<Vec<_>>(),
            "ms": carve_ms,
            "silhouette_ms": silhouette_ms,
            "masks": mask_files,
            "ply_colour": if colour == PointColour::Skin { "skin" } else { "height" },
        }),
        text,
        exit_code: 0,
    })
}

/// Each camera's name and silhouette mode (its overrides applied).
fn camera_modes(project: &Project) -> Vec<(String, SilhouetteMode)> {
    project
        .cameras
        .iter()
        .map(|c| {
            let mode = project.silhouette.with_overrides(&c.silhouette).mode;
            (c.name.clone(), mode)
        })
        .collect()
}
