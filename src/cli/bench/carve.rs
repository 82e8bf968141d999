//! `voxarm bench PROJECT --carve [--voxel-cm S]`: the silhouettes and the carve alone, per
//! frame, on decoded images: the work `../shared/peers/numba_carve.py` does, so the two can
//! be run side by side (`benches/peers.sh`).

use std::time::Instant;

use serde_json::json;

use super::{Args, WARM_UP_FRAMES, ms_since, setup_line, silhouettes_and_carve, with_setup};
use crate::cli::Outcome;
use crate::engine::pipeline::FramePipeline;
use crate::engine::project::Project;
use crate::engine::track::median;
use crate::engine::voxel::Grid;

/// The project's grid box at voxel size `voxel_cm` (the same origin, the dims rounded to
/// cover the same extent).
fn regridded(grid: &Grid, voxel_cm: f64) -> anyhow::Result<Grid> {
    anyhow::ensure!(
        voxel_cm.is_finite() && voxel_cm > 0.0,
        "--voxel-cm must be a positive number of cm, not {voxel_cm}"
    );
    let regridded = Grid {
        origin_cm: grid.origin_cm,
        voxel_cm,
        dims: grid
            .dims
            .map(|d| ((d as f64 * grid.voxel_cm / voxel_cm).round() as usize).max(1)),
    };
    regridded.validate()?;
    Ok(regridded)
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    let mut project = Project::load(&args.project)?;
    if let Some(voxel_cm) = args.voxel_cm {
        project.grid = regridded(&project.grid, voxel_cm)?;
    }
    let started = Instant::now();
    let pipeline = FramePipeline::new(project, &args.project)?;
    let setup_ms = ms_since(started);
    let count = pipeline.frame_count();
    anyhow::ensure!(count > 0, "the project has no frames to time");
    let n = args.frames.max(1);
    let frames = (0..n.min(count))
        .map(|i| pipeline.load_frame(i))
        .collect::<Result<Vec<_>, _>>()?;
    let (mut silhouette, mut carve, mut voxels) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..n + WARM_UP_FRAMES {
        let images = &frames[k % frames.len()];
        let (hull, s, c) = silhouettes_and_carve(&pipeline, images)?;
        if k >= WARM_UP_FRAMES {
            silhouette.push(s);
            carve.push(c);
            voxels.push(hull.count() as f64);
        }
    }
    let silhouette_ms = median(&mut silhouette);
    let carve_ms = median(&mut carve);
    let voxels = median(&mut voxels);
    let text = format!(
        "{}\n\
         median per frame: silhouettes {silhouette_ms:.2} ms, carve {carve_ms:.2} ms ({voxels:.0} voxels kept), both {:.2} ms\n",
        setup_line(&pipeline, n, setup_ms),
        silhouette_ms + carve_ms
    );
    Ok(Outcome {
        json: with_setup(
            json!({
                "silhouette_ms": silhouette_ms,
                "carve_ms": carve_ms,
                "total_ms": silhouette_ms + carve_ms,
                "voxels": voxels,
            }),
            &pipeline,
            n,
            setup_ms,
        ),
        text,
        exit_code: 0,
    })
}
