//! The real 4-camera take (`../shared/data/real/pose2sim_multiperson`) through the headless
//! path of the README's worked example: `new` from the videos, `calib import --format
//! qualisys`, a grid around the walkway, `background` from the sequence, `carve`, and the
//! first frame's pose set by hand (`pose --marks` from `tests/data/real_first_pose.json`).
//! Checks what holds today: the hand-marked wrists (`tests/data/real_wrists.json`) and joints
//! agree with the imported calibration, the carved hull holds every marked wrist, and the
//! pose set from the marked joints reproduces them. The tracking target of issue 13
//! (tracked wrists within 8 cm of the marks in 8 of 10 frames) is not met yet: the README
//! gives the measured numbers.

use std::path::{Path, PathBuf};

use glam::DVec3;
use serde_json::Value;
use voxarm::engine::camera::Camera;
use voxarm::engine::pipeline::FramePipeline;
use voxarm::engine::project::Project;
use voxarm::engine::score::{auto_visible_weight, rig_observability};

use crate::calib_formats::voxarm;

/// A marked wrist's marks lie within this of their triangulation: the marks are good to about
/// 10 px each, two views that disagree by more name different points.
const MARK_AGREEMENT_PX: f64 = 35.0;
/// A marked wrist lies within this of a carved voxel's centre: a 2 cm voxel's half diagonal
/// (1.7 cm) plus the marks' 2-3 cm.
const WRIST_IN_HULL_CM: f64 = 5.0;
/// The pose set from the marked joints reproduces each of them within this: the marks' 2-3 cm
/// plus the model's fixed bone lengths and shoulder span against this man's (a few cm).
const HAND_POSE_RESIDUAL_CM: f64 = 6.0;
/// Share of the grid the hull may fill: the two people (~0.15 m^3 each with their silhouettes'
/// blur) are ~5 % of the 2.5 x 2 x 2.3 m grid; a failed background would fill most of it.
const MAX_HULL_SHARE: f64 = 0.08;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// One wrist's marks: frame, side, and per camera the pixel.
type WristMarks = (usize, String, Vec<(String, [f64; 2])>);

/// The marks, by frame.
fn marks() -> Vec<WristMarks> {
    let text = include_str!("../data/real_wrists.json");
    let doc: Value = serde_json::from_str(text).unwrap();
    let mut out = Vec::new();
    for (frame, sides) in doc["frames"].as_object().unwrap() {
        for (side, views) in sides.as_object().unwrap() {
            let views = views
                .as_object()
                .unwrap()
                .iter()
                .map(|(cam, px)| {
                    let px: Vec<f64> = serde_json::from_value(px.clone()).unwrap();
                    (cam.clone(), [px[0], px[1]])
                })
                .collect();
            out.push((frame.parse().unwrap(), side.clone(), views));
        }
    }
    out.sort_by_key(|m| m.0);
    out
}

/// Least-squares (DLT) triangulation of pixels seen by `cameras`.
fn triangulate(cameras: &[Camera], views: &[(String, [f64; 2])]) -> DVec3 {
    let mut a = nalgebra::DMatrix::<f64>::zeros(2 * views.len(), 4);
    for (i, (name, [u, v])) in views.iter().enumerate() {
        let cam = cameras.iter().find(|c| &c.name == name).unwrap();
        let m = cam.image_from_world();
        for j in 0..4 {
            a[(2 * i, j)] = u * m[(2, j)] - m[(0, j)];
            a[(2 * i + 1, j)] = v * m[(2, j)] - m[(1, j)];
        }
    }
    let svd = a.svd(false, true);
    let vt = svd.v_t.unwrap();
    let (i, _) = svd.singular_values.argmin();
    let x = vt.row(i);
    DVec3::new(x[0] / x[3], x[1] / x[3], x[2] / x[3])
}

#[test]
fn the_real_take_imports_carves_and_holds_the_marked_wrists() {
    let Some(data) = crate::identifiability::shared_data() else {
        return;
    };
    if !crate::footage::have_ffmpeg() {
        return;
    }
    let take = data.join("real/pose2sim_multiperson");
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("real-footage");
    let _ = std::fs::remove_dir_all(&dir);
    let project = dir.join("project.json");
    let mut args = vec!["new".to_string(), "--out".into(), s(&dir).into()];
    for c in 1..=4 {
        args.push("--camera".into());
        args.push(format!(
            "cam0{c}={}",
            s(&take.join(format!("videos/cam0{c}.mp4")))
        ));
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, out) = voxarm(&args);
    assert_eq!(code, Some(0), "{out}");
    let calib = take.join("calibration/Calib.qca.txt");
    let (code, out) = voxarm(&[
        "calib",
        "import",
        s(&project),
        "--format",
        "qualisys",
        s(&calib),
    ]);
    assert_eq!(code, Some(0), "{out}");
    // grid=auto: the box every camera sees, cut to the people's hull and an arm's reach.
    let (code, out) = voxarm(&["set", s(&project), "grid.voxel_cm=2"]);
    assert_eq!(code, Some(0), "{out}");
    let (code, out) = voxarm(&["set", s(&project), "grid=auto"]);
    assert_eq!(code, Some(0), "{out}");
    let auto: voxarm::engine::voxel::Grid =
        serde_json::from_value(out["grid_auto"]["grid"].clone()).unwrap();
    let cap = DVec3::new(-138.0, -2.0, 166.0);
    assert!(
        auto.voxel_at(cap).is_some(),
        "{auto:?} misses the man's cap"
    );
    // The walkway: the man moves along the lab's X from -145 to -55 cm, up to 1.75 m high.
    let grid = r#"grid={"origin_cm":[-230,-100,0],"voxel_cm":2,"dims":[125,100,115]}"#;
    let (code, out) = voxarm(&["set", s(&project), grid]);
    assert_eq!(code, Some(0), "{out}");
    let (code, out) = voxarm(&["background", s(&project), "--frames", "12"]);
    assert_eq!(code, Some(0), "{out}");
    for cam in out["cameras"].as_array().unwrap() {
        let share = cam["never_free_share"].as_f64().unwrap();
        println!("{}: {:.1} % never seen free", cam["name"], 100.0 * share);
        assert!(share < 0.25, "{cam}");
    }

    let loaded = Project::load(&project).unwrap();
    assert!(
        loaded.silhouette.difference.skin_on_skin,
        "a plate estimated from the take holds the man's own colour: skin over it is foreground"
    );
    let cameras = loaded.solved_cameras().unwrap();
    // The four cameras look along the walkway in two pairs: some horizontal direction at the
    // man is seen at under 45 deg by every camera, so the default (`fit.weights.visible`
    // "auto") weighs the arms' visibility fully.
    let o = rig_observability(&cameras, DVec3::new(-120.0, 0.0, 110.0));
    println!("rig observability at the man: {o:.3}");
    assert!(o < std::f64::consts::FRAC_1_SQRT_2, "{o}");
    assert_eq!(auto_visible_weight(o, 2.0, 27.0), 1.0);
    let pipeline = FramePipeline::new(loaded, &project).unwrap();
    let marks = marks();
    assert_eq!(
        marks
            .iter()
            .map(|m| m.0)
            .collect::<std::collections::BTreeSet<_>>()
            .len(),
        10
    );
    let mut hulls = std::collections::BTreeMap::new();
    for (frame, side, views) in &marks {
        let wrist = triangulate(&cameras, views);
        for (name, px) in views {
            let cam = cameras.iter().find(|c| &c.name == name).unwrap();
            let p = cam.project(wrist).unwrap();
            let off = p.distance(glam::DVec2::from(*px));
            assert!(
                off < MARK_AGREEMENT_PX,
                "frame {frame} {side} {name}: {off:.1} px"
            );
        }
        let hull = hulls
            .entry(*frame)
            .or_insert_with(|| pipeline.process(*frame).unwrap().1);
        let nearest = hull
            .occupied
            .iter()
            .map(|&v| hull.grid.center_of_index(v as usize).distance(wrist))
            .fold(f64::INFINITY, f64::min);
        println!("frame {frame} {side} wrist {wrist:.1}: nearest voxel {nearest:.1} cm");
        // Not a filled grid: two people and the floor take a few per cent of it.
        let share = hull.count() as f64 / hull.grid.len() as f64;
        assert!(
            share < MAX_HULL_SHARE,
            "frame {frame}: the hull fills {share:.3} of the grid"
        );
        assert!(
            nearest < WRIST_IN_HULL_CM,
            "frame {frame} {side}: {nearest:.1} cm"
        );
    }

    // The paper's start: the first frame's pose fitted by hand, here from joints marked in
    // the images (`pose --marks`: triangulated, then inverse kinematics).
    let marks_file = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/real_first_pose.json");
    let (code, out) = voxarm(&["pose", s(&project), "--marks", s(&marks_file)]);
    assert_eq!(code, Some(0), "{out}");
    assert_eq!(out["frame"], 0, "{out}");
    let marks_px: [[f64; 3]; 2] = serde_json::from_value(out["marks_px"].clone()).unwrap();
    let residuals: [[f64; 3]; 2] = serde_json::from_value(out["residual_cm"].clone()).unwrap();
    let marked: [[[f64; 3]; 3]; 2] =
        serde_json::from_value(out["marked_joints_cm"].clone()).unwrap();
    println!(
        "pose from the marked joints: marks within {marks_px:?} px, joints off by {residuals:?} cm, ratios {}",
        out["ratios"]
    );
    assert!(
        marks_px.iter().flatten().all(|&px| px < MARK_AGREEMENT_PX),
        "{marks_px:?}"
    );
    assert!(
        residuals
            .iter()
            .flatten()
            .all(|&r| r < HAND_POSE_RESIDUAL_CM),
        "{residuals:?}"
    );
    // Its wrists are the frame's marked wrists (the engine undistorts, this file's DLT does not).
    for (frame, side, views) in marks.iter().filter(|m| m.0 == 0) {
        let wrist = triangulate(&cameras, views);
        let s = usize::from(side == "right");
        let off = wrist.distance(DVec3::from(marked[s][2]));
        assert!(off < 1.0, "frame {frame} {side} wrist: {off:.2} cm");
    }
}
