//! Edits cost only what they change: a pipeline that takes new silhouette settings in place
//! cuts and carves exactly what a pipeline built afresh for them does, and a run tracked
//! later on the kept volumes (the Kalman toggle) is the run a pass over both gives.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use voxarm::engine::change::Change;
use voxarm::engine::pipeline::FramePipeline;
use voxarm::engine::project::Project;
use voxarm::engine::silhouette::{SilhouetteMode, Threshold};
use voxarm::engine::studio::{self, StudioConfig};
use voxarm::engine::track::{self, KalmanRuns, Volumes};

/// A calibrated studio render of `frames` frames in its own folder `voxarm-test-NAME-PID`:
/// the folder, the project file and the project.
fn calibrated_studio(name: &str, frames: usize) -> (PathBuf, PathBuf, Project) {
    let dir = std::env::temp_dir().join(format!("voxarm-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = StudioConfig {
        frames,
        ..Default::default()
    };
    studio::generate(&config, &dir, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    let path = dir.join("project.json");
    let project = super::track::calibrate(&path);
    (dir, path, project)
}

#[test]
fn settings_taken_in_place_carve_what_a_fresh_pipeline_carves() {
    let (dir, path, project) = calibrated_studio("edits", 2);
    let mut pipeline = FramePipeline::new(project.clone(), &path).unwrap();
    let (_, before) = pipeline.process(1).unwrap();

    // A shared threshold, one camera's own, and another mode for a third camera.
    let mut edited = project.clone();
    edited.silhouette.difference.threshold = Threshold::Levels(25.0);
    edited.cameras[1].silhouette.threshold = Some(Threshold::Levels(70.0));
    edited.cameras[2].silhouette.mode = Some(SilhouetteMode::Difference);
    let change = Change::between(&project, &edited);
    assert!(change.volume && change.solve.is_empty() && !change.pose);
    pipeline.reconfigure(edited.clone()).unwrap();
    let (_, in_place) = pipeline.process(1).unwrap();
    let (_, fresh) = FramePipeline::new(edited, &path)
        .unwrap()
        .process(1)
        .unwrap();
    assert_eq!(in_place.set, fresh.set, "the same volume");
    assert_eq!(in_place.skin, fresh.skin, "the same skin voxels");
    assert_ne!(in_place.set, before.set, "the edit changed the volume");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_run_tracked_later_on_the_kept_volumes_equals_a_pass_over_both() {
    let (dir, path, project) = calibrated_studio("kept", 8);
    let filter = project.filter.clone();
    let pipeline = FramePipeline::new(project, &path).unwrap();
    let none = AtomicBool::new(false);
    let first = track::track_with(
        &pipeline,
        &filter,
        KalmanRuns::On,
        Volumes::CarveAndKeep,
        &|_, _| {},
        &none,
    )
    .unwrap();
    let kept = first.carved.expect("8 frames fit the budget");
    assert_eq!(kept.len(), 8);
    let later = track::track_with(
        &pipeline,
        &filter,
        KalmanRuns::Off,
        Volumes::Reuse(&kept),
        &|_, _| {},
        &none,
    )
    .unwrap();
    let both = track::track(&pipeline, &filter, KalmanRuns::Both, &|_, _| {}, &none).unwrap();
    let params = |run: &track::TrackRun| -> Vec<[f64; 8]> {
        run.frames.iter().map(|f| f.params_deg).collect()
    };
    assert_eq!(params(&first.runs[0]), params(&both[0]), "filter on");
    assert_eq!(
        params(&later.runs[0]),
        params(&both[1]),
        "filter off, on the kept volumes"
    );
    assert!(later.carved.is_none(), "a reusing pass keeps nothing new");
    let _ = std::fs::remove_dir_all(&dir);
}
