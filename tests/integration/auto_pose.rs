//! Start and recover without help: the automatic pose from one frame's hull against the
//! studio's truth (the default demo and the first frame of every clip of
//! `../shared/data/mocap/BAR_CLIPS`), and tracking the demo from a wrong first pose.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use voxarm::engine::pipeline::FramePipeline;
use voxarm::engine::project::{InitialPose, Project};
use voxarm::engine::studio::truth::Truth;
use voxarm::engine::studio::{self, StudioConfig};
use voxarm::engine::track::{self, frame, metrics};

use super::calib_formats::voxarm;
use super::identifiability::{clip_config, shared_data};
use super::track::{calibrate, track_runs};

/// The issue's target: every shoulder, elbow and wrist within this of the truth (cm), on the
/// demo and on every real-motion clip. Measured 4.75 cm at worst (005_03, which leans and
/// looks down on its first frame); 5.5 cm on renders an earlier session made of the same
/// clips, whose image noise differed. The margin is thin; the assertion is the target itself.
const TARGET_CM: f64 = 5.0;

fn render(dir: &Path, config: &StudioConfig) -> Project {
    let _ = std::fs::remove_dir_all(dir);
    studio::generate(config, dir, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    calibrate(&dir.join("project.json"))
}

/// The largest distance between the automatic pose's joints and the truth's on `frame`.
fn auto_error_cm(dir: &Path, project: Project, frame_index: usize) -> f64 {
    let truth = Truth::load(&dir.join("truth.json")).unwrap();
    let t = &truth.frames[frame_index];
    let pipeline = FramePipeline::new(project, &dir.join("project.json")).unwrap();
    let hull = frame::frame_hull(&pipeline, frame_index).unwrap();
    let (_, check) = frame::auto_on_hull(&pipeline.project, &hull, frame_index, None).unwrap();
    // The truth's joints as the studio placed them (shoulders moved by the clavicles).
    let mut worst: f64 = 0.0;
    for (side, name) in ["left", "right"].iter().enumerate() {
        for (j, joint) in ["shoulder", "elbow", "wrist"].iter().enumerate() {
            let want = t.joints_cm[&format!("{name}_{joint}")];
            let got = glam::DVec3::from(check.joints_cm[side][j]);
            worst = worst.max(got.distance(glam::DVec3::from(want)));
        }
    }
    worst
}

#[test]
fn the_automatic_pose_finds_every_joint_of_the_demo() {
    let dir = std::env::temp_dir().join(format!("voxarm-test-auto-{}", std::process::id()));
    let config = StudioConfig {
        frames: 12,
        ..StudioConfig::default()
    };
    let project = render(&dir, &config);
    for frame_index in [0, 11] {
        let worst = auto_error_cm(&dir, project.clone(), frame_index);
        println!("demo frame {frame_index}: worst joint {worst:.2} cm");
        assert!(worst <= TARGET_CM, "frame {frame_index}: {worst:.2} cm");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_automatic_pose_finds_every_joint_of_each_real_motion_clip() {
    let Some(data) = shared_data() else { return };
    let mocap = data.join("mocap");
    let clips = std::fs::read_to_string(mocap.join("BAR_CLIPS")).unwrap();
    let mut report = Vec::new();
    for clip in clips.lines().map(str::trim).filter(|l| !l.is_empty()) {
        let dir = std::env::temp_dir().join(format!(
            "voxarm-test-auto-{}-{}",
            std::process::id(),
            clip.replace('/', "_")
        ));
        let project = render(&dir, &clip_config(&mocap.join(clip), 2));
        let worst = auto_error_cm(&dir, project, 0);
        report.push((clip.to_string(), worst));
        let _ = std::fs::remove_dir_all(&dir);
    }
    let within = report.iter().filter(|(_, w)| *w <= TARGET_CM).count();
    for (clip, worst) in &report {
        println!("{clip}: worst joint {worst:.2} cm");
    }
    println!(
        "automatic pose: {within} of {} clips with every joint within {TARGET_CM} cm",
        report.len()
    );
    for (clip, worst) in &report {
        assert!(*worst <= TARGET_CM, "{clip}: {worst:.2} cm");
    }
}

#[test]
fn a_wrong_first_pose_is_recovered_within_a_few_frames() {
    let dir = std::env::temp_dir().join(format!("voxarm-test-wrong-{}", std::process::id()));
    let project = render(&dir, &StudioConfig::default());
    let path = dir.join("project.json");
    let truth = Truth::load(&dir.join("truth.json")).unwrap();
    let lost_after = |project: &Project, from: usize| {
        let runs = track_runs(project.clone(), &path, track::KalmanRuns::On).unwrap();
        let frames: Vec<_> = runs[0]
            .frames
            .iter()
            .filter(|f| f.index >= from)
            .cloned()
            .collect();
        let run = track::TrackRun {
            frames,
            ..runs[0].clone()
        };
        let m = metrics::evaluate(&run, &truth, &[]);
        (m.lost_frames, run.frames.len(), runs[0].reacquire_tally())
    };
    let (lost_true, n, _) = lost_after(&project, 15);
    // The issue's wrong start: an arm raised and bent, the other thrown out straight.
    let mut wrong = project.clone();
    let initial = project.initial_pose.unwrap();
    let mut params = initial.params_deg;
    params[0] = 90.0; // left_shoulder_flexion
    params[3] = 90.0; // left_elbow_flexion
    params[5] = 60.0; // right_shoulder_abduction
    params[7] = 0.0; // right_elbow_flexion
    wrong.initial_pose = Some(InitialPose {
        params_deg: params,
        ..initial
    });
    let (lost_wrong, _, tally) = lost_after(&wrong, 15);
    println!(
        "from frame 15 on: {lost_wrong} of {n} frames lost from the wrong start, {lost_true} from the true one; re-acquired {tally:?}"
    );
    assert!(tally.frames >= 1, "nothing was re-acquired");
    // The issue's target: from frame 15 on at most 1 % of the frames lost (measured 0 of
    // 135; the true start 1, where the arms cross in front of the belly).
    assert!(
        lost_wrong as f64 <= 0.01 * n as f64,
        "wrong start loses {lost_wrong} of {n}, true start {lost_true}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_pose_command_checks_a_pose_sets_one_from_joints_and_finds_one() {
    let dir = std::env::temp_dir().join(format!("voxarm-test-posecli-{}", std::process::id()));
    let config = StudioConfig {
        frames: 4,
        ..StudioConfig::default()
    };
    render(&dir, &config);
    let project = dir.join("project.json");
    let p = project.to_str().unwrap();
    let truth = Truth::load(&dir.join("truth.json")).unwrap();
    // No change asked: what the fit sees of the stored (true) pose on frame 3.
    let (code, out) = voxarm(&["pose", p, "--frame", "3"]);
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(out["saved"], false);
    assert_eq!(out["frame"], 3);
    for key in [
        "placement",
        "params_deg",
        "ratios",
        "score",
        "confidence",
        "joints_cm",
    ] {
        assert!(!out[key].is_null(), "{key} missing: {out}");
    }
    // The true pose on frame 0 fits its hull: confident arms.
    let (_, at0) = voxarm(&["pose", p]);
    for c in at0["confidence"].as_array().unwrap() {
        assert!(c.as_f64().unwrap() > 0.8, "{at0}");
    }
    // A pose from the truth's joints of frame 2: every joint within a centimetre (the
    // studio's clavicles move the shoulders a little off the rigid model's).
    let t = &truth.frames[2];
    let joints: Vec<Vec<[f64; 3]>> = ["left", "right"]
        .iter()
        .map(|side| {
            ["shoulder", "elbow", "wrist"]
                .iter()
                .map(|j| t.joints_cm[&format!("{side}_{j}")])
                .collect()
        })
        .collect();
    let file = dir.join("joints.json");
    std::fs::write(
        &file,
        serde_json::json!({ "joints_cm": joints }).to_string(),
    )
    .unwrap();
    let (code, out) = voxarm(&[
        "pose",
        p,
        "--joints",
        file.to_str().unwrap(),
        "--frame",
        "2",
    ]);
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(out["saved"], true);
    for side in out["residual_cm"].as_array().unwrap() {
        for r in side.as_array().unwrap() {
            assert!(r.as_f64().unwrap() < 1.0, "{out}");
        }
    }
    // The same joints marked in the images (the truth projected into every camera): the
    // triangulation finds them again.
    let cameras = voxarm::engine::project::Project::load(&project)
        .unwrap()
        .solved_cameras()
        .unwrap();
    let marked = |side: &str| {
        let arm: serde_json::Map<String, serde_json::Value> = ["shoulder", "elbow", "wrist"]
            .iter()
            .map(|j| {
                let point = glam::DVec3::from(t.joints_cm[&format!("{side}_{j}")]);
                let views: serde_json::Map<String, serde_json::Value> = cameras
                    .iter()
                    .filter_map(|c| {
                        let px = c.project(point)?;
                        Some((c.name.clone(), serde_json::json!([px.x, px.y])))
                    })
                    .collect();
                (j.to_string(), serde_json::Value::Object(views))
            })
            .collect();
        serde_json::Value::Object(arm)
    };
    let marks = dir.join("marks.json");
    let doc = serde_json::json!({"frame": 2, "joints": {"left": marked("left"), "right": marked("right")}});
    std::fs::write(&marks, doc.to_string()).unwrap();
    let (code, out) = voxarm(&["pose", p, "--marks", marks.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(out["initial_pose"]["frame"], 2, "{out}");
    // Per side (left, right) the shoulder's, elbow's and wrist's figure.
    let all_under = |key: &str, limit: f64| {
        let per_side: [[f64; 3]; 2] = serde_json::from_value(out[key].clone()).unwrap();
        per_side.iter().flatten().all(|&v| v < limit)
    };
    assert!(all_under("marks_px", 0.1), "{out}");
    assert!(all_under("residual_cm", 1.0), "{out}");
    // The marks stay in the project for the Pose panel to show and correct.
    let kept = voxarm::engine::project::Project::load(&project)
        .unwrap()
        .pose_marks
        .expect("the marks kept");
    assert_eq!(kept.frame, Some(2));
    assert!(kept.complete());
    // Marks that cannot be triangulated, or name a camera the project lacks, or another
    // frame than --frame: clear errors.
    let mut one_view = doc.clone();
    let first = cameras[0].name.clone();
    one_view["joints"]["left"]["elbow"] =
        serde_json::json!({ first.clone(): doc["joints"]["left"]["elbow"][&first].clone() });
    std::fs::write(&marks, one_view.to_string()).unwrap();
    let (code, out) = voxarm(&["pose", p, "--marks", marks.to_str().unwrap()]);
    assert_eq!(code, Some(1));
    assert!(
        out["error"]
            .as_str()
            .unwrap()
            .contains("left elbow is marked in 1 camera"),
        "{out}"
    );
    let mut unknown = doc.clone();
    unknown["joints"]["right"]["wrist"]["no_such_camera"] = serde_json::json!([1.0, 2.0]);
    std::fs::write(&marks, unknown.to_string()).unwrap();
    let (code, out) = voxarm(&["pose", p, "--marks", marks.to_str().unwrap()]);
    assert_eq!(code, Some(1));
    assert!(
        out["error"].as_str().unwrap().contains("'no_such_camera'"),
        "{out}"
    );
    std::fs::write(&marks, doc.to_string()).unwrap();
    let (code, out) = voxarm(&[
        "pose",
        p,
        "--marks",
        marks.to_str().unwrap(),
        "--frame",
        "1",
    ]);
    assert_eq!(code, Some(1));
    assert!(
        out["error"]
            .as_str()
            .unwrap()
            .contains("marks are of frame 2"),
        "{out}"
    );
    // A joints file of the wrong shape: a clear error, nothing saved.
    std::fs::write(&file, r#"{"joints_cm": [[1, 2, 3]]}"#).unwrap();
    let (code, out) = voxarm(&["pose", p, "--joints", file.to_str().unwrap()]);
    assert_eq!(code, Some(1));
    assert!(
        out["error"].as_str().unwrap().contains("not a joints file"),
        "{out}"
    );
    // The automatic pose on frame 1: prints the layout the issue asks for.
    let (code, out) = voxarm(&["pose", p, "--auto", "--frame", "1"]);
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(out["frame"], 1);
    assert_eq!(out["initial_pose"]["frame"], 1);
    assert_eq!(out["joints_cm"].as_array().unwrap().len(), 2);
    assert!(out["hypotheses"].as_array().is_some_and(|h| !h.is_empty()));
    let _ = std::fs::remove_dir_all(&dir);
}
