//! `voxarm bench PROJECT`: times each stage over many frames after a warm-up, prints medians.
//!
//! Frames are decoded first (decoding is its own figure), then silhouettes, carving, the
//! person's part of the hull, the fit and the filter are timed per frame on the decoded
//! images; `frame_ms` is their sum. The fit and filter are the tracker's own
//! ([`crate::engine::track::Tracker`], Kalman on), over the sequence from the initial frame
//! (the rest pose when the project has none), restarted at each pass.

use std::path::PathBuf;
use std::time::Instant;

use serde_json::json;

use super::Outcome;
use glam::DVec3;

use crate::engine::carve::Hull;
use crate::engine::change::Change;
use crate::engine::fault::Fault;
use crate::engine::frame_cache::FrameCache;
use crate::engine::pipeline::FramePipeline;
use crate::engine::project::Project;
use crate::engine::score::HullIndex;
use crate::engine::silhouette::Threshold;
use crate::engine::track::{FrameInput, Tracker, frame, median};

mod carve;

/// Frames run untimed first (caches, thread pool, page faults).
const WARM_UP_FRAMES: usize = 3;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The project file (calibrated).
    pub project: PathBuf,
    /// Frames to time (cycled through the sequence if it is shorter).
    #[arg(long, default_value_t = 50)]
    pub frames: usize,
    /// Time opening the project instead, as the workbench does (load, tables, backgrounds, the
    /// first frame carved), then scrubbing through `--frames` frames with the bounded frame
    /// cache; reports the process's peak memory.
    #[arg(long)]
    pub open: bool,
    /// Time edits instead, through the workbench's engine path, on the initial frame (frame 0
    /// without one): a threshold edit (re-cut and re-carve of the decoded frame), a pose edit
    /// (the pose re-scored against the volume) and a click edit (its camera solved again);
    /// medians of `--frames` edits each.
    #[arg(long)]
    pub edits: bool,
    /// Time the silhouettes and the carve alone (what `../shared/peers` times), on the
    /// project's grid or the same box at `--voxel-cm`.
    #[arg(long)]
    pub carve: bool,
    /// With `--carve`: the voxel size to carve the project's grid box at (0.5 for the paper's
    /// box at 300 x 300 x 200).
    #[arg(long, requires = "carve")]
    pub voxel_cm: Option<f64>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The first line of a timing report: what was timed and on what.
fn setup_line(pipeline: &FramePipeline, frames: usize, setup_ms: f64) -> String {
    let grid = pipeline.carver.grid();
    format!(
        "{frames} frames, {} cameras, grid {:?} @ {} cm, {} threads (tables built in {setup_ms:.0} ms)",
        pipeline.carver.cameras().len(),
        grid.dims,
        grid.voxel_cm,
        rayon::current_num_threads()
    )
}

/// `fields` with what was timed and on what (`frames`, `cameras`, `grid`, `voxel_cm`,
/// `threads`, `setup_ms`).
fn with_setup(
    mut fields: serde_json::Value,
    pipeline: &FramePipeline,
    frames: usize,
    setup_ms: f64,
) -> serde_json::Value {
    let grid = pipeline.carver.grid();
    let setup = json!({
        "frames": frames,
        "cameras": pipeline.carver.cameras().len(),
        "grid": grid.dims,
        "voxel_cm": grid.voxel_cm,
        "threads": rayon::current_num_threads(),
        "setup_ms": setup_ms,
    });
    if let (Some(out), serde_json::Value::Object(setup)) = (fields.as_object_mut(), setup) {
        out.extend(setup);
    }
    fields
}

/// One frame's silhouettes and carve, with the time of each (ms).
fn silhouettes_and_carve(
    pipeline: &FramePipeline,
    images: &[image::RgbImage],
) -> anyhow::Result<(Hull, f64, f64)> {
    let t = Instant::now();
    let masks = pipeline.silhouettes(images)?;
    let s = ms_since(t);
    let t = Instant::now();
    let hull = pipeline.carve(&masks)?;
    Ok((hull, s, ms_since(t)))
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The process's peak resident memory in MiB (Linux; `None` elsewhere).
fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn run_open(args: &Args) -> anyhow::Result<Outcome> {
    let started = Instant::now();
    let project = Project::load(&args.project)?;
    let pipeline = FramePipeline::new(project, &args.project)?;
    let count = pipeline.frame_count();
    anyhow::ensure!(count > 0, "the project has no frames to open");
    let mut cache = FrameCache::default();
    let images = cache.get_or_load(0, 0, || pipeline.load_frame(0))?;
    pipeline.carve(&pipeline.silhouettes(&images)?)?;
    let open_ms = ms_since(started);
    let n = args.frames.max(1);
    // Scrub forward through the sequence, spread over all of it, as dragging the timeline does.
    let mut step = Vec::new();
    for k in 0..n {
        let index = k * count / n;
        let t = Instant::now();
        let images = cache.get_or_load(0, index, || pipeline.load_frame(index))?;
        pipeline.carve(&pipeline.silhouettes(&images)?)?;
        step.push(ms_since(t));
    }
    let step_ms = median(&mut step);
    let peak = peak_rss_mib();
    let cache_mib = cache.bytes() as f64 / f64::from(1u32 << 20);
    let cameras = pipeline.project.cameras.len();
    let size = pipeline
        .project
        .cameras
        .first()
        .map_or([0, 0], |c| c.image_size_px);
    let text = format!(
        "{cameras} cameras of {}x{} px, {count} frames: opened with the first frame carved in {open_ms:.0} ms; \
         {n} frames scrubbed, median {step_ms:.1} ms each; frame cache {cache_mib:.0} MiB; peak memory {} MiB\n",
        size[0],
        size[1],
        peak.map_or_else(|| "?".into(), |p| format!("{p:.0}"))
    );
    Ok(Outcome {
        json: json!({
            "frames": count,
            "cameras": cameras,
            "image_size_px": size,
            "open_ms": open_ms,
            "scrub_frames": n,
            "scrub_ms": step_ms,
            "cache_mib": cache_mib,
            "peak_rss_mib": peak,
        }),
        text,
        exit_code: 0,
    })
}

/// Edits timed as the workbench makes them: the project cloned (the undo step), the change
/// found ([`Change::between`]), then only its consumer's work.
fn run_edits(args: &Args) -> anyhow::Result<Outcome> {
    let mut project = Project::load(&args.project)?;
    if project.initial_pose.is_none() {
        project.initial_pose = Some(project.rest_pose(0));
    }
    let target = project.load_target(&args.project)?;
    let mut pipeline = FramePipeline::new(project.clone(), &args.project)?;
    let frame = project.initial_pose.map_or(0, |p| p.frame);
    // Decoded once, as the workbench's frame cache holds the frame shown.
    let loaded = pipeline.load_frame_tolerant(frame)?;
    let images: Vec<Option<&image::RgbImage>> = loaded.iter().map(|l| l.as_ref().ok()).collect();
    let load_faults = || {
        loaded
            .iter()
            .zip(&project.cameras)
            .filter_map(|(l, cam)| l.as_ref().err().map(|&k| Fault::new(cam.name.clone(), k)))
            .collect::<Vec<_>>()
    };
    let n = args.frames.max(1);
    let base = pipeline.project.silhouette.difference.threshold;
    let base_levels = match base {
        Threshold::Levels(v) => v,
        Threshold::Auto => 40.0,
    };
    let mut threshold = Vec::new();
    let mut current = project.clone();
    let mut hull = None;
    for k in 0..n + WARM_UP_FRAMES {
        let t = Instant::now();
        let mut edited = current.clone();
        edited.silhouette.difference.threshold = Threshold::Levels(base_levels + (k % 2) as f64);
        let change = Change::between(&current, &edited);
        if change.volume {
            pipeline.reconfigure(edited.clone())?;
            hull = pipeline.recut(&images, load_faults())?.outcome.hull;
        }
        current = edited;
        if k >= WARM_UP_FRAMES {
            threshold.push(ms_since(t));
        }
    }
    let hull = hull.ok_or_else(|| {
        anyhow::anyhow!("frame {frame} has no volume to score a pose on: check the silhouettes")
    })?;
    // Kept with the frame shown, as the Pose panel keeps it.
    let index = HullIndex::new(&hull.grid, &hull.set);
    let mut pose = Vec::new();
    for k in 0..n + WARM_UP_FRAMES {
        let t = Instant::now();
        let mut edited = current.clone();
        if let Some(p) = &mut edited.initial_pose {
            p.params_deg[3] += if k % 2 == 0 { 1.0 } else { -1.0 };
        }
        let change = Change::between(&current, &edited);
        if change.pose && !change.volume {
            let body = edited.initial_pose.map(|p| p.body()).unwrap_or_default();
            std::hint::black_box(frame::pose_confidence(&edited, &hull, &index, &body));
        }
        current = edited;
        if k >= WARM_UP_FRAMES {
            pose.push(ms_since(t));
        }
    }
    let clicked = current
        .cameras
        .iter()
        .position(|c| !c.correspondences.is_empty())
        .ok_or_else(|| anyhow::anyhow!("no camera has clicks to time a click edit on"))?;
    let mut click = Vec::new();
    let config = current.calibration;
    for k in 0..n + WARM_UP_FRAMES {
        let t = Instant::now();
        let mut edited = current.clone();
        edited.cameras[clicked].correspondences[0].pixel_px[0] +=
            if k % 2 == 0 { 0.5 } else { -0.5 };
        let change = Change::between(&current, &edited);
        for &i in &change.solve {
            // A camera with too few clicks keeps its matrix, as in the workbench.
            let _ = edited.solve_camera(i, &target, &config);
        }
        current = edited;
        if k >= WARM_UP_FRAMES {
            click.push(ms_since(t));
        }
    }
    let (threshold_ms, pose_ms, click_ms) = (
        median(&mut threshold),
        median(&mut pose),
        median(&mut click),
    );
    let text = format!(
        "median of {n} edits on frame {frame}: threshold {threshold_ms:.2} ms (re-cut + re-carve), pose {pose_ms:.2} ms (re-score), click {click_ms:.2} ms (camera '{}' solved again)\n",
        current.cameras[clicked].name
    );
    Ok(Outcome {
        json: json!({
            "edits": n,
            "frame": frame,
            "threshold_edit_ms": threshold_ms,
            "pose_edit_ms": pose_ms,
            "click_edit_ms": click_ms,
        }),
        text,
        exit_code: 0,
    })
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    if args.open {
        return run_open(args);
    }
    if args.edits {
        return run_edits(args);
    }
    if args.carve {
        return carve::run(args);
    }
    let mut project = Project::load(&args.project)?;
    // Without an initial pose the tracker starts from the rest pose, so the fit still runs.
    if project.initial_pose.is_none() {
        project.initial_pose = Some(project.rest_pose(0));
    }
    let started = Instant::now();
    let pipeline = FramePipeline::new(project, &args.project)?;
    let setup_ms = ms_since(started);
    let project = &pipeline.project;
    let count = pipeline.frame_count();
    let first = project.initial_pose.map_or(0, |p| p.frame);
    anyhow::ensure!(
        count > first,
        "the project has no frames from its initial frame {first} on to time"
    );
    let n = args.frames.max(1);
    // The sequence from the initial frame, cycled: tracking restarts at each pass.
    let indices: Vec<usize> = (0..n + WARM_UP_FRAMES)
        .map(|i| first + i % (count - first))
        .collect();
    let mut decode = Vec::new();
    let mut frames = Vec::new();
    for &i in &indices {
        let t = Instant::now();
        frames.push(pipeline.load_frame(i)?);
        decode.push(ms_since(t));
    }
    let (mut silhouette, mut carve, mut voxels) = (Vec::new(), Vec::new(), Vec::new());
    let mut person = Vec::new();
    let (mut fit_ms, mut filter_ms, mut frame_ms) = (Vec::new(), Vec::new(), Vec::new());
    // Fit and filter exactly as `voxarm track --kalman on` does (the same tracker).
    let filter = project.filter.clone();
    let mut tracker = Tracker::new(project, &filter, true)?;
    for (k, (images, &index)) in frames.iter().zip(&indices).enumerate() {
        if index == first && k > 0 {
            tracker = Tracker::new(project, &filter, true)?;
        }
        let (hull, s, c) = silhouettes_and_carve(&pipeline, images)?;
        let t = Instant::now();
        let seed = DVec3::from_array(tracker.position_cm());
        let hull = frame::person_hull(project, hull, Some(seed));
        let p = ms_since(t);
        let filters = tracker.times_ms().1.len();
        let t = Instant::now();
        let input = FrameInput {
            index,
            scorer: Some(frame::scorer_for(project, &hull)),
            faults: Vec::new(),
        };
        tracker.step(project, &input);
        let step = ms_since(t);
        // The filter's share of the step (none on the initial frame, which is evaluated);
        // the rest is the fit.
        let k_ms = tracker.times_ms().1.get(filters).copied().unwrap_or(0.0);
        let f = step - k_ms;
        if k >= WARM_UP_FRAMES {
            silhouette.push(s);
            carve.push(c);
            person.push(p);
            fit_ms.push(f);
            filter_ms.push(k_ms);
            frame_ms.push(s + c + p + step);
            voxels.push(hull.count() as f64);
        }
    }
    let decode_ms = median(&mut decode[WARM_UP_FRAMES..]);
    let silhouette_ms = median(&mut silhouette);
    let carve_ms = median(&mut carve);
    let person_ms = median(&mut person);
    let voxels = median(&mut voxels);
    let fit_ms = median(&mut fit_ms);
    let filter_ms = median(&mut filter_ms);
    let frame_ms = median(&mut frame_ms);
    let text = format!(
        "{}\n\
         median per frame: decode {decode_ms:.2} ms, silhouettes {silhouette_ms:.2} ms, carve {carve_ms:.2} ms, the person's part of the hull {person_ms:.2} ms ({voxels:.0} voxels), fit {fit_ms:.2} ms, filter {filter_ms:.3} ms; frame (without decode) {frame_ms:.2} ms\n",
        setup_line(&pipeline, n, setup_ms)
    );
    Ok(Outcome {
        json: with_setup(
            json!({
                "decode_ms": decode_ms,
                "silhouette_ms": silhouette_ms,
                "carve_ms": carve_ms,
                "person_ms": person_ms,
                "fit_ms": fit_ms,
                "filter_ms": filter_ms,
                "frame_ms": frame_ms,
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
