//! Tracking the default studio demo end to end, against its truth.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use voxarm::engine::pipeline::FramePipeline;
use voxarm::engine::project::Project;
use voxarm::engine::studio::truth::Truth;
use voxarm::engine::studio::{self, StudioConfig};
use voxarm::engine::track::{self, TrackError, TrackRun, metrics};

/// Tracks `project` (its file at `path`) with the runs asked, no progress shown, never
/// cancelled.
pub(crate) fn track_runs(
    project: Project,
    path: &Path,
    runs: track::KalmanRuns,
) -> Result<Vec<TrackRun>, TrackError> {
    let filter = project.filter.clone();
    let pipeline = FramePipeline::new(project, path).unwrap();
    track::track(
        &pipeline,
        &filter,
        runs,
        &|_, _| {},
        &AtomicBool::new(false),
    )
}

pub(crate) fn calibrate(path: &Path) -> Project {
    let mut project = Project::load(path).unwrap();
    let target = project.load_target(path).unwrap();
    let config = project.calibration;
    for report in project.solve_cameras(&target, &config) {
        report.unwrap();
    }
    project.save(path).unwrap();
    project
}

#[test]
fn tracking_the_default_demo_meets_the_accuracy_targets() {
    let dir = std::env::temp_dir().join(format!("voxarm-test-track-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    studio::generate(
        &StudioConfig::default(),
        &dir,
        &|_, _| {},
        &AtomicBool::new(false),
    )
    .unwrap();
    let path = dir.join("project.json");
    let project = calibrate(&path);
    let voxel = project.grid.voxel_cm;
    let runs = track_runs(project, &path, track::KalmanRuns::Both).unwrap();
    let truth = Truth::load(&dir.join("truth.json")).unwrap();
    let shared = metrics::shared_low_match(&runs);
    let on = metrics::evaluate(&runs[0], &truth, &shared);
    let off = metrics::evaluate(&runs[1], &truth, &shared);
    println!("kalman on: {on:?}\nkalman off: {off:?}");
    // The targets, in voxels: a joint within 2 (elbow) or 3 (wrist, further down the chain)
    // voxels on average; angles within 5 deg RMS (1 voxel at the 30 cm upper arm is ~2 deg).
    assert!(
        on.elbow_err_cm.mean <= 2.0 * voxel,
        "elbow {:?}",
        on.elbow_err_cm
    );
    assert!(
        on.wrist_err_cm.mean <= 3.0 * voxel,
        "wrist {:?}",
        on.wrist_err_cm
    );
    assert!(on.angle_rmse_deg <= 5.0, "angle RMSE {}", on.angle_rmse_deg);
    // The demo's occlusion hides the left forearm from one camera; the occlusion-aware carve
    // keeps it (three cameras still see its skin), so those frames stay tracked.
    let occlusion = truth
        .disturbances
        .iter()
        .find(|d| d["kind"] == "occlusion")
        .unwrap();
    let [first, last] = [0, 1].map(|i| occlusion["frames"][i].as_u64().unwrap() as usize);
    let occluded_wrist: Vec<f64> = runs[0]
        .frames
        .iter()
        .filter(|f| (first..=last).contains(&f.index))
        .map(|f| {
            let w = truth.frames[f.index].joints_cm["left_wrist"];
            (glam::DVec3::from(f.joints_cm[0][2]) - glam::DVec3::from(w)).length()
        })
        .collect();
    let mean = occluded_wrist.iter().sum::<f64>() / occluded_wrist.len() as f64;
    assert!(mean <= 3.0 * voxel, "occluded left wrist {mean:.2} cm off");

    // The paper's experiment on the same footage: arms carved from skin alone, the torso
    // fixed. There the occlusion cuts the forearm out of the hull, the frames are low-match,
    // and the filter's prediction must beat the raw fit.
    let mut paper = Project::load(&path).unwrap();
    paper.carve.volume = voxarm::engine::carve::ArmVolume::Silhouette;
    paper.model.torso = voxarm::engine::body::TorsoMode::Fixed;
    let runs = track_runs(paper, &path, track::KalmanRuns::Both).unwrap();
    let shared = metrics::shared_low_match(&runs);
    let on = metrics::evaluate(&runs[0], &truth, &shared);
    let off = metrics::evaluate(&runs[1], &truth, &shared);
    println!("paper, kalman on: {on:?}\npaper, kalman off: {off:?}");
    let flagged = shared
        .iter()
        .filter(|&&f| (first..=last).contains(&f))
        .count();
    assert!(
        flagged * 2 > last - first,
        "only {flagged} occluded frames flagged low-match"
    );
    // The bound: with the filter at most half the raw fit's wrist error there.
    assert!(
        on.low_match_wrist_err_cm <= 0.5 * off.low_match_wrist_err_cm,
        "low-match wrist error on {:.2} cm vs off {:.2} cm",
        on.low_match_wrist_err_cm,
        off.low_match_wrist_err_cm
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn tracking_bad_input_gives_typed_errors() {
    let dir = std::env::temp_dir().join(format!("voxarm-test-track-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = StudioConfig {
        frames: 1,
        cameras: 2,
        width: 160,
        height: 120,
        ..StudioConfig::default()
    };
    studio::generate(&config, &dir, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    let path = dir.join("project.json");
    let mut project = calibrate(&path);
    // One frame: nothing after the initial frame.
    let err = track_runs(project.clone(), &path, track::KalmanRuns::On).unwrap_err();
    assert!(matches!(err, TrackError::NoFrames { .. }), "{err}");
    // No initial pose.
    project.initial_pose = None;
    let err = track_runs(project.clone(), &path, track::KalmanRuns::On).unwrap_err();
    assert!(matches!(err, TrackError::NoInitialPose), "{err}");
    // An initial pose outside the joint limits is refused when the project loads.
    let mut text = std::fs::read_to_string(&path).unwrap();
    let mut json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["initial_pose"]["params_deg"][3] = serde_json::json!(-40.0);
    text = serde_json::to_string(&json).unwrap();
    let err = Project::from_json(&text, &path).unwrap_err();
    assert!(
        err.to_string().contains("outside the model's limits"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The fit scores its candidates in parallel (`fit::best_of`, the torso descent's two
/// steps, the chest's second start beside the main fit) but takes them in order: one thread
/// or two, every frame comes out the same, bit for bit.
#[test]
fn tracking_on_one_thread_or_two_gives_the_same_poses() {
    let dir = std::env::temp_dir().join(format!("voxarm-test-threads-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = StudioConfig {
        frames: 24,
        ..StudioConfig::default()
    };
    studio::generate(&config, &dir, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    let path = dir.join("project.json");
    let project = calibrate(&path);
    let run_on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let runs = pool
            .install(|| track_runs(project.clone(), &path, track::KalmanRuns::Both))
            .unwrap();
        runs.into_iter().map(|r| r.frames).collect::<Vec<_>>()
    };
    let (one, two) = (run_on(1), run_on(2));
    assert_eq!((one.len(), two.len()), (2, 2));
    for (a, b) in one.iter().zip(&two) {
        assert!(
            a.len() >= 23 && a.len() == b.len(),
            "{} and {} frames",
            a.len(),
            b.len()
        );
        for (fa, fb) in a.iter().zip(b) {
            assert_eq!(fa, fb, "frame {}", fa.index);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
