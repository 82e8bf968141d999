//! `voxarm skin learn` through the binary on a one-frame studio render: a box on the
//! front camera's skin and one on its blue wall learn a Gaussian skin model that is saved as
//! that camera's own setting (or the shared one with `--camera all`); mistakes print one
//! JSON error and write nothing.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use voxarm::engine::fsutil::backup_path;
use voxarm::engine::mask::Mask;
use voxarm::engine::pipeline::{CameraImage, load_camera_image};
use voxarm::engine::project::Project;
use voxarm::engine::silhouette::{
    BACKGROUND_REJECTED_TARGET, MIN_SKIN_KEPT, SilhouetteCutter, SkinModel,
};
use voxarm::engine::studio::{self, StudioConfig};

use crate::calib_formats::voxarm;

fn studio_project(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxarm-test-skin-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let config = StudioConfig {
        frames: 1,
        ..Default::default()
    };
    studio::generate(&config, &dir, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    dir.join("project.json")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A square (`x,y,w,h`) inside the front camera's skin on frame 0, cut with the project's
/// own settings: the largest up to 16 px.
fn skin_box(path: &Path) -> String {
    let project = Project::load(path).unwrap();
    let image = load_camera_image(path, &project.cameras[0], CameraImage::Frame(0))
        .unwrap()
        .unwrap();
    let cam = &project.cameras[0];
    let background = load_camera_image(path, cam, CameraImage::Background).unwrap();
    let config = project.silhouette.with_overrides(&cam.silhouette);
    let masks = SilhouetteCutter::new(config, background)
        .and_then(|c| c.masks(&image))
        .unwrap();
    let skin: &Mask = &masks.skin;
    for side in (6..=16).rev() {
        for y in 0..skin.height() - side {
            for x in 0..skin.width() - side {
                if (y..y + side).all(|v| (x..x + side).all(|u| skin.get(u, v))) {
                    return format!("{x},{y},{side},{side}");
                }
            }
        }
    }
    panic!("the front camera shows no patch of skin")
}

/// The studio's blue wall: the top-left corner of the front image is never the person.
const WALL_BOX: &str = "4,4,56,36";

#[test]
fn learning_from_boxes_saves_a_gaussian_for_the_camera_or_for_all() {
    let path = studio_project("learn");
    let skin = skin_box(&path);
    let (code, json) = voxarm(&[
        "skin",
        "learn",
        s(&path),
        "--camera",
        "front",
        "--frame",
        "0",
        "--skin",
        &skin,
        "--background",
        WALL_BOX,
    ]);
    assert_eq!(code, Some(0), "{json}");
    assert!(
        json["learned"]["skin_kept"].as_f64().unwrap() >= MIN_SKIN_KEPT,
        "{json}"
    );
    assert!(
        json["learned"]["background_rejected"].as_f64().unwrap() >= BACKGROUND_REJECTED_TARGET,
        "{json}"
    );
    assert_eq!(json["before"]["model"], "box");
    assert_eq!(json["model"]["kind"], "gaussian");
    let project = Project::load(&path).unwrap();
    assert!(matches!(
        project.cameras[0].silhouette.skin_model,
        Some(SkinModel::Gaussian(_))
    ));
    assert_eq!(project.silhouette.skin_model, SkinModel::Box {});
    assert!(backup_path(&path).exists(), "saved through the atomic save");

    // Shared: each box names its camera.
    let on_front = format!("front:{skin}");
    let (code, json) = voxarm(&[
        "skin",
        "learn",
        s(&path),
        "--camera",
        "all",
        "--skin",
        &on_front,
    ]);
    assert_eq!(code, Some(0), "{json}");
    assert_eq!(
        json["learned"]["background_rejected"],
        serde_json::Value::Null
    );
    let project = Project::load(&path).unwrap();
    assert!(matches!(
        project.silhouette.skin_model,
        SkinModel::Gaussian(_)
    ));
}

#[test]
fn mistakes_are_one_json_error_and_leave_the_project_alone() {
    let path = studio_project("mistakes");
    let before = std::fs::read(&path).unwrap();
    for (args, says) in [
        (
            vec!["--camera", "all", "--skin", "10,10,20,20"],
            "say which camera",
        ),
        (
            vec!["--camera", "back", "--skin", "10,10,20,20"],
            "no camera 'back'",
        ),
        (
            vec!["--camera", "front", "--skin", "630,10,20,20"],
            "not inside",
        ),
        (
            vec!["--camera", "front", "--skin", "10,10,0,20"],
            "zero width",
        ),
        (
            vec!["--camera", "front", "--frame", "5", "--skin", "10,10,20,20"],
            "past the end",
        ),
        (
            vec!["--camera", "front", "--skin", "above:10,10,20,20"],
            "another camera",
        ),
    ] {
        let mut all = vec!["skin", "learn", s(&path)];
        all.extend(args);
        let (code, json) = voxarm(&all);
        assert_eq!(code, Some(1), "{all:?}: {json}");
        let error = json["error"].as_str().unwrap_or_default();
        assert!(error.contains(says), "{all:?}: {error}");
    }
    assert_eq!(std::fs::read(&path).unwrap(), before);
}
