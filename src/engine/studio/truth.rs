//! `truth.json`: what the studio filmed, exactly, for measuring every later step.
//!
//! ```json
//! {"cameras": [{"name", "image_size_px": [w, h], "image_from_world": [[4], [4], [4]],
//!               "center_cm": [x, y, z], "k1"}],
//!  "fps": 30.0,
//!  "params": ["left_shoulder_flexion", ...],
//!  "disturbances": [{"kind": "occlusion", "camera", "hides", "frames": [first, last]}, ...],
//!  "frames": [{"index", "params_deg": [8 values],
//!              "placement": {"position_cm": [x, y, z], "yaw_deg", "lean_forward_deg",
//!                            "lean_side_deg", "shoulder_offset_cm": [[l], [r]]},
//!              "gesture", "joints_cm": {"left_shoulder": [x, y, z], "left_elbow", "left_wrist",
//!              "right_shoulder", "right_elbow", "right_wrist"}, "head_cm": [x, y, z],
//!              "disturbed": bool}]}
//! ```
//! `image_from_world` is normalised as in `engine::camera` (depth = third coordinate, cm).
//! Angles follow `engine::pose` (degrees); positions are world cm. `placement` is the
//! torso's [`TorsoPlacement`]: the waist's position, yaw, forward and sideways lean
//! (`world_from_torso = Rz(yaw) * Ry(lean_forward) * Rx(-lean_side)`), and each shoulder's
//! offset from the skeleton's rest position in the torso frame (left, right; 0 for the
//! procedural and `--bvh-root fixed` person). `joints_cm` are the arm joints with those
//! offsets applied; `head_cm` is the centre of the rendered head (tilted with the neck),
//! absent (read as the origin) in files written before it existed.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::engine::camera::{Camera, matrix_to_rows};
use crate::engine::fsutil;
use crate::engine::pose::{self, PARAM_COUNT, Side, TorsoPlacement};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthCamera {
    pub name: String,
    pub image_size_px: [u32; 2],
    pub image_from_world: [[f64; 4]; 3],
    pub center_cm: [f64; 3],
    #[serde(default)]
    pub k1: f64,
}

impl TruthCamera {
    /// The true camera (with its lens distortion).
    pub fn camera(&self) -> Result<Camera, crate::engine::camera::CameraError> {
        Ok(Camera::new(
            &self.name,
            self.image_size_px,
            crate::engine::camera::matrix_from_rows(&self.image_from_world),
        )?
        .with_distortion(crate::engine::camera::RadialDistortion {
            k1: self.k1,
            k2: 0.0,
        }))
    }

    pub fn from_camera(camera: &Camera) -> Self {
        Self {
            name: camera.name.clone(),
            image_size_px: camera.image_size_px,
            image_from_world: matrix_to_rows(camera.image_from_world()),
            center_cm: camera.center_in_world().to_array(),
            k1: camera.distortion().k1,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TruthFrame {
    pub index: usize,
    pub params_deg: [f64; PARAM_COUNT],
    pub placement: TorsoPlacement,
    pub gesture: String,
    /// `left_shoulder`, `left_elbow`, `left_wrist`, `right_...`: world cm.
    pub joints_cm: BTreeMap<String, [f64; 3]>,
    /// Centre of the head, world cm.
    #[serde(default)]
    pub head_cm: [f64; 3],
    pub disturbed: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    pub cameras: Vec<TruthCamera>,
    pub fps: f64,
    pub params: Vec<String>,
    pub disturbances: Vec<serde_json::Value>,
    pub frames: Vec<TruthFrame>,
}

impl Truth {
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = fsutil::read_to_string(path).map_err(|e| e.to_string())?;
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
    }

    pub fn camera(&self, name: &str) -> Option<&TruthCamera> {
        self.cameras.iter().find(|c| c.name == name)
    }
}

/// The six joints of a pose, keyed as in the truth file.
pub fn joints_cm(
    skeleton: &pose::ArmSkeleton,
    placement: &TorsoPlacement,
    params_deg: &[f64; PARAM_COUNT],
) -> BTreeMap<String, [f64; 3]> {
    let mut out = BTreeMap::new();
    for side in Side::BOTH {
        let arm = pose::arm_in_world(skeleton, placement, params_deg, side);
        let s = side.name();
        out.insert(format!("{s}_shoulder"), arm.shoulder_cm.to_array());
        out.insert(format!("{s}_elbow"), arm.elbow_cm.to_array());
        out.insert(format!("{s}_wrist"), arm.wrist_cm.to_array());
    }
    out
}
