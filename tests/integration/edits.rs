//! Edits cost only what they change: a pipeline that takes new silhouette settings in place
//! cuts and carves exactly what a pipeline built afresh for them does.

use std::sync::atomic::AtomicBool;

use voxarm::engine::change::Change;
use voxarm::engine::pipeline::FramePipeline;
use voxarm::engine::silhouette::{SilhouetteMode, Threshold};
use voxarm::engine::studio::{self, StudioConfig};

#[test]
fn settings_taken_in_place_carve_what_a_fresh_pipeline_carves() {
    let dir = std::env::temp_dir().join(format!("voxarm-test-edits-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = StudioConfig {
        frames: 2,
        ..Default::default()
    };
    studio::generate(&config, &dir, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    let path = dir.join("project.json");
    let project = super::track::calibrate(&path);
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
