//! `voxarm track PROJECT`: silhouettes -> carve -> fit -> filter over the whole sequence, with
//! the Kalman filter on, off or both; compared with `truth.json` when the project has one.
//! Frames with a camera left out ([`crate::engine::fault`]) are counted: `fault_frames` and
//! `faults` (per kind) in `--json`.

use std::io::Write as _;

use clap::builder::TypedValueParser as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use serde_json::json;

use super::Outcome;
use crate::engine::fault::FaultTally;
use crate::engine::pipeline::FramePipeline;
use crate::engine::project::Project;
use crate::engine::studio::truth::Truth;
use crate::engine::track::metrics::{self, RunSummary};
use crate::engine::track::{self, KalmanRuns, TrackRun, export};

/// `--kalman on|off|both`.
fn kalman_runs() -> impl clap::builder::TypedValueParser<Value = KalmanRuns> {
    clap::builder::PossibleValuesParser::new(["on", "off", "both"]).map(|s| match s.as_str() {
        "on" => KalmanRuns::On,
        "off" => KalmanRuns::Off,
        _ => KalmanRuns::Both,
    })
}

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The project file (calibrated, with an initial pose).
    pub project: PathBuf,
    /// Run with the AR Kalman filter on, off, or both (same carved volumes).
    #[arg(long, default_value = "both", value_parser = kalman_runs())]
    pub kalman: KalmanRuns,
    /// Write the poses: `.csv` (per frame), `.json` (every run) or `.bvh` (Blender). With two
    /// runs, the filter-off run goes to `NAME_kalman_off.EXT`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the per-frame summary CSV (frame, ratios, low-match, prediction used).
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

fn with_suffix(path: &Path, suffix: &str) -> PathBuf {
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    path.with_file_name(format!("{stem}{suffix}{ext}"))
}

fn write_outputs(args: &Args, project: &Project, runs: &[TrackRun]) -> anyhow::Result<()> {
    let Some(path) = &args.out else {
        return Ok(());
    };
    let Some(format) = export::Format::of_path(path) else {
        anyhow::bail!(
            "--out {}: use a .csv, .json or .bvh file name",
            path.display()
        );
    };
    if format == export::Format::Json {
        export::write(runs, project, format, path)?;
        return Ok(());
    }
    for (i, run) in runs.iter().enumerate() {
        let target = if run.kalman || runs.len() == 1 {
            path.clone()
        } else {
            with_suffix(path, "_kalman_off")
        };
        export::write(&runs[i..=i], project, format, &target)?;
    }
    Ok(())
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    let project = Project::load(&args.project)?;
    let filter = project.filter.clone();
    let pipeline = FramePipeline::new(project, &args.project)?;
    let show = !args.json;
    let progress = |done: usize, total: usize| {
        if show && (done.is_multiple_of(10) || done == total) {
            eprint!("\rtracking {done}/{total} frames");
            let _ = std::io::stderr().flush();
        }
    };
    let runs = track::track(
        &pipeline,
        &filter,
        args.kalman,
        &progress,
        &AtomicBool::new(false),
    )?;
    if show {
        eprintln!();
    }
    write_outputs(args, &pipeline.project, &runs)?;
    if let Some(path) = &args.summary {
        export::write(
            &runs[..1],
            &pipeline.project,
            export::Format::SummaryCsv,
            path,
        )?;
    }
    let truth = Truth::load(&Project::resolve(&args.project, Path::new("truth.json"))).ok();
    let shared = metrics::shared_low_match(&runs);
    let mut text = String::new();
    let mut runs_json = Vec::new();
    for summary in RunSummary::of_runs(&runs, truth.as_ref()) {
        let tally = summary.reacquired;
        let mut entry = json!({
            "kalman": summary.kalman,
            "frames": summary.frames,
            "low_match_frames": summary.low_match_frames,
            "reacquired_frames": tally.frames,
            "reacquired": {"left": tally.per_arm[0], "right": tally.per_arm[1]},
            "global_search_frames": tally.searched_frames,
            "ms_per_frame": summary.ms_per_frame,
            "fit_ms": summary.fit_ms,
            "filter_ms": summary.filter_ms,
            "pipeline_ms": summary.pipeline_ms,
        });
        text += &summary.line();
        text.push('\n');
        if let (Some(m), Some(line)) = (&summary.truth, summary.truth_line()) {
            text += &format!("  {line}\n");
            entry["elbow_err_cm"] = json!(m.elbow_err_cm);
            entry["wrist_err_cm"] = json!(m.wrist_err_cm);
            entry["angle_rmse_deg"] = json!(m.angle_rmse_deg);
            entry["angle_rmse_all_deg"] = json!(m.angle_rmse_all_deg);
            entry["low_match_wrist_err_cm"] = json!(m.low_match_wrist_err_cm);
            entry["lost_frames"] = json!(m.lost_frames);
            entry["torso_err_cm"] = json!(m.torso_err_cm);
        }
        runs_json.push(entry);
    }
    // Every run carves the same volumes, so the first run's faults are every run's.
    let tally = FaultTally::of(
        runs.first()
            .into_iter()
            .flat_map(|r| &r.frames)
            .map(|f| f.faults.as_slice()),
    );
    if !tally.is_empty() {
        text += &format!("{}; those cameras were left out\n", tally.summary());
    }
    Ok(Outcome {
        json: json!({
            "runs": runs_json,
            "shared_low_match_frames": shared,
            "fault_frames": tally.frames,
            "faults": tally.by_kind,
        }),
        text,
        exit_code: 0,
    })
}
