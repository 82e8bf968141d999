//! Writing a studio run to disk: PNGs, `project.json`, `target.json`, `truth.json`.
//!
//! The project file is written last (atomically), so a folder with a `project.json` holds a
//! complete run.

use std::fs;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};

use super::disturb::Schedule;
use super::scene::PersonShape;
use super::truth::{self, Truth, TruthCamera, TruthFrame};
use super::{StudioConfig, StudioError};
use crate::engine::calib::Correspondence;
use crate::engine::calib::board::BoardSpec;
use crate::engine::camera::Camera;
use crate::engine::fsutil;
use crate::engine::motion::MotionClip;
use crate::engine::pose::{PARAM_NAMES, Side, arm_in_world};
use crate::engine::project::{CameraImages, InitialPose, Project, ProjectCamera};

fn write_err(path: &Path, e: impl std::fmt::Display) -> StudioError {
    StudioError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Hand length beyond the wrist, and the limb radius plus a voxel, kept inside the grid.
const HAND_REACH_CM: f64 = 18.0;
const LIMB_MARGIN_CM: f64 = 7.0;

pub fn image_rel(camera: &Camera, name: &str) -> PathBuf {
    PathBuf::from("images")
        .join(&camera.name)
        .join(format!("{name}.png"))
}

pub fn frame_pattern(camera: &Camera) -> String {
    format!("images/{}/frame_%06d.png", camera.name)
}

/// The board pictures have a folder of their own, so that a camera's folder holds one
/// numbered series (its frames) for `voxarm new`, and `--board NAME=DIR` can name them.
pub fn board_pattern(camera: &Camera) -> String {
    format!("images/{}/boards/board_%03d.png", camera.name)
}

pub fn board_rel(camera: &Camera, view: usize) -> PathBuf {
    image_rel(camera, &format!("boards/board_{view:03}"))
}

pub fn frame_rel(camera: &Camera, frame: usize) -> PathBuf {
    image_rel(camera, &format!("frame_{frame:06}"))
}

pub fn prepare_dirs(out_dir: &Path, cameras: &[Camera]) -> Result<(), StudioError> {
    for cam in cameras {
        let dir = out_dir.join("images").join(&cam.name).join("boards");
        fs::create_dir_all(&dir).map_err(|e| write_err(&dir, e))?;
    }
    Ok(())
}

/// 8-bit RGB PNG with fast compression (sensor noise does not compress anyway).
pub fn png(path: &Path, rgb: &image::RgbImage) -> Result<(), StudioError> {
    let file = fs::File::create(path).map_err(|e| write_err(path, e))?;
    let encoder =
        PngEncoder::new_with_quality(BufWriter::new(file), CompressionType::Fast, FilterType::Sub);
    encoder
        .write_image(
            rgb.as_raw(),
            rgb.width(),
            rgb.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| write_err(path, e))
}

pub fn project(
    out_dir: &Path,
    config: &StudioConfig,
    cameras: &[Camera],
    clicks: Vec<Vec<Correspondence>>,
    clip: &MotionClip,
    board: &BoardSpec,
) -> Result<(), StudioError> {
    let frames = clip.frames.len();
    let target_path = out_dir.join("target.json");
    fsutil::write_atomic(&target_path, super::target_json().as_bytes())
        .map_err(|e| write_err(&target_path, e))?;
    let cams = cameras
        .iter()
        .zip(clicks)
        .map(|(cam, correspondences)| ProjectCamera {
            name: cam.name.clone(),
            image_size_px: cam.image_size_px,
            image_from_world: None,
            distortion: Default::default(),
            correspondences,
            images: CameraImages {
                background: Some(image_rel(cam, "background")),
                calibration: Some(image_rel(cam, "calibration")),
                frames: Some(frame_pattern(cam)),
                board: (config.board_views > 0).then(|| board_pattern(cam)),
                ..CameraImages::default()
            },
            intrinsics: None,
            silhouette: Default::default(),
        })
        .collect();
    let mut project = Project::new("studio demo", cams);
    project.target = Some(PathBuf::from("target.json"));
    project.fps = Some(config.fps);
    project.calibration.board = *board;
    project.frame_count = frames;
    // The engine's default carve: the whole person from the foreground, skin labelled, so
    // the torso can be tracked and an arm hidden by it in one view survives.
    // The paper's space, grown where the filmed arms (hands included) reach beyond it.
    let skeleton = PersonShape::default().skeleton;
    let mut reach = Vec::new();
    for f in &clip.frames {
        for side in Side::BOTH {
            let arm = arm_in_world(&skeleton, &f.placement, &f.params_deg, side);
            let hand_dir = (arm.wrist_cm - arm.elbow_cm).normalize_or_zero();
            reach.extend([
                arm.shoulder_cm,
                arm.elbow_cm,
                arm.wrist_cm,
                arm.wrist_cm + hand_dir * HAND_REACH_CM,
            ]);
        }
    }
    project.grid = project.grid.grown_to_cover(&reach, LIMB_MARGIN_CM);
    // ... and to the torso and head wherever the clip moves them.
    project.grid = super::framing::grid_covering_upper_body(&project.grid, clip);
    let first = &clip.frames[0];
    project.initial_pose = Some(InitialPose {
        frame: 0,
        placement: first.placement,
        params_deg: first.params_deg,
    });
    let path = out_dir.join("project.json");
    project.save(&path).map_err(|e| write_err(&path, e))
}

pub fn truth(
    out_dir: &Path,
    cameras: &[Camera],
    clip: &MotionClip,
    shape: &PersonShape,
    schedule: &Schedule,
    disturbances: Vec<serde_json::Value>,
) -> Result<(), StudioError> {
    let frames = clip
        .frames
        .iter()
        .enumerate()
        .map(|(index, f)| TruthFrame {
            index,
            params_deg: f.params_deg,
            placement: f.placement,
            gesture: f.gesture.clone(),
            joints_cm: truth::joints_cm(&shape.skeleton, &f.placement, &f.params_deg),
            head_cm: super::person_at(clip, index)
                .0
                .head_center_in_world()
                .to_array(),
            disturbed: schedule.touches(index),
        })
        .collect();
    let truth = Truth {
        cameras: cameras.iter().map(TruthCamera::from_camera).collect(),
        fps: clip.fps,
        params: PARAM_NAMES.iter().map(|s| (*s).to_string()).collect(),
        disturbances,
        frames,
    };
    let path = out_dir.join("truth.json");
    let text = serde_json::to_string_pretty(&truth).map_err(|e| write_err(&path, e))?;
    fsutil::write_atomic(&path, text.as_bytes()).map_err(|e| write_err(&path, e))
}
