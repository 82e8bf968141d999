//! `voxarm carve PROJECT --frame K`: silhouettes and visual hull of one frame, with per-camera
//! coverage and blame.

use std::path::PathBuf;
use std::time::Instant;

use serde_json::json;

use super::Outcome;
use crate::engine::pipeline::{FrameMasks, FramePipeline};
use crate::engine::project::Project;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The project file (calibrated: run `voxarm calibrate` first).
    pub project: PathBuf,
    /// Frame index.
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// Write the occupied voxels as a PLY point cloud.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the hull's surface as a PLY mesh.
    #[arg(long)]
    pub mesh: Option<PathBuf>,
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
    if let Some(path) = &args.out {
        crate::engine::export::write_points_ply(path, &hull.grid, &hull.set, &Default::default())?;
    }
    if let Some(path) = &args.mesh {
        let mesh = crate::engine::export::mesh::surface_mesh(&hull.grid, &hull.set);
        crate::engine::export::write_mesh_ply(
            path,
            &mesh,
            crate::engine::export::PlyFormat::BinaryLittleEndian,
        )?;
    }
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
        }),
        text,
        exit_code: 0,
    })
}
