//! The articulated arm model (paper section 3) and its match against a carved volume (eq. 6).
//!
//! A tree of rigid parts rooted at the torso: per side an upper arm (3 DOF at the shoulder)
//! and a forearm (1 DOF at the elbow), 8 parameters as in [`super::pose`] (zero pose: arms
//! hanging, elbows straight). Each part is an elliptic cylinder from its proximal joint along
//! the segment (`length`, and two radii: along the segment's local x, which points forward in
//! the zero pose, and local y, lateral). Dimensions, shoulder positions and joint limits live in
//! a model file (`assets/models/arm.json`), stored in the project.
//!
//! The torso (trunk, neck and head, [`super::body`]) carries the arms; its placement
//! ([`TorsoPlacement`]: position, yaw, lean) is tracked with the arms unless the model says
//! `"torso": "fixed"` (the paper's 8-DOF model). How a pose is scored against a carved
//! volume is [`super::score`].

use std::collections::BTreeMap;
use std::path::Path;

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use super::body::{BodyShape, TorsoMode};
use super::fsutil;
use super::pose::{self, ArmSkeleton, PARAM_COUNT, Side, TorsoPlacement};

/// Largest part length or radius accepted: twice the longest human upper arm (~45 cm), so any
/// real person fits while a size typed in millimetres (300 for 30 cm) is refused; it also
/// bounds the number of samples a part gets (a 1e9 cm arm would never finish sampling).
pub const MAX_PART_CM: f64 = 100.0;

pub const ARM_JSON: &str = include_str!("../../assets/models/arm.json");

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ModelError {
    #[error("model file {source_name}: {message}; see assets/models/arm.json for the layout")]
    Parse {
        source_name: String,
        message: String,
    },
    #[error("cannot read the model file: {0}")]
    Io(String),
    /// A model file that parses but does not hold a usable model.
    #[error("model file {source_name}: {error}")]
    InFile {
        source_name: String,
        error: Box<ModelError>,
    },
    #[error(
        "model: {what} is {value} cm; every length and radius must be a positive number of at most {max} cm",
        max = MAX_PART_CM
    )]
    BadSize { what: &'static str, value: f64 },
    #[error(
        "model: the {joint} limits [{min}, {max}] deg are empty or not finite; give min <= max"
    )]
    BadLimits {
        joint: &'static str,
        min: f64,
        max: f64,
    },
    #[error(
        "pose: {param} = {value} deg is outside the model's limits [{min}, {max}]; move it inside or widen the limits"
    )]
    OutsideLimits {
        param: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
}

/// Joint limits in degrees, `[min, max]` each (both arms).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    pub flexion: [f64; 2],
    pub abduction: [f64; 2],
    pub twist: [f64; 2],
    pub elbow: [f64; 2],
}

impl Limits {
    /// Limits of the 4 parameters of one arm, in parameter order.
    pub fn per_arm(&self) -> [[f64; 2]; 4] {
        [self.flexion, self.abduction, self.twist, self.elbow]
    }

    /// Limits of parameter `i` of the 8.
    pub fn of_param(&self, i: usize) -> [f64; 2] {
        self.per_arm()[i % 4]
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmModel {
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Whether tracking follows the torso (default) or keeps the initial placement (the
    /// paper's 8-DOF model).
    #[serde(default)]
    pub torso: TorsoMode,
    pub skeleton: ArmSkeleton,
    pub upper_arm_radii_cm: [f64; 2],
    pub forearm_radii_cm: [f64; 2],
    /// Trunk, neck and head.
    #[serde(default)]
    pub body: BodyShape,
    pub limits_deg: Limits,
    /// The torso's lean limits.
    #[serde(default)]
    pub lean_limits_deg: LeanLimits,
    /// The head's tilt on the neck (forward, sideways; [`TorsoPlacement::head_tilt_deg`]).
    #[serde(default = "LeanLimits::head")]
    pub head_limits_deg: LeanLimits,
    /// Where each number comes from (free text per key; the file's comments).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub sources: BTreeMap<String, String>,
}

/// Limits of the torso's lean, or of the head's tilt on it (degrees), `[min, max]` each.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeanLimits {
    pub forward: [f64; 2],
    pub side: [f64; 2],
}

impl Default for LeanLimits {
    /// Trunk flexion to 90 (bending over to pick something up; the hips add to the spine's
    /// ~80), extension 30 (AAOS normal ranges of the thoracolumbar spine, rounded up).
    /// Sideways 90 each way: upright this angle is the spine's lateral flexion (AAOS 35,
    /// rounded to 40), but once the trunk is bent forward it also carries the spine's axial
    /// rotation (AAOS 45) and the hips' turn, which this Euler convention cannot put in the
    /// yaw; CMU 02_06 (bending to scoop) reaches -83, and a 40 limit lost the trunk there.
    fn default() -> Self {
        Self {
            forward: [-30.0, 90.0],
            side: [-90.0, 90.0],
        }
    }
}

impl LeanLimits {
    /// The head on the trunk: cervical flexion, extension and lateral flexion 45 each
    /// (AAOS normal ranges).
    pub fn head() -> Self {
        Self {
            forward: [-45.0, 45.0],
            side: [-45.0, 45.0],
        }
    }
}

impl Default for ArmModel {
    fn default() -> Self {
        // The built-in file is compiled in and covered by a test.
        Self::from_json(ARM_JSON, "built-in arm.json").unwrap_or_else(|e| panic!("{e}"))
    }
}

/// The 4 parts, in tree order per side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Part {
    LeftUpperArm,
    LeftForearm,
    RightUpperArm,
    RightForearm,
}

impl Part {
    pub const ALL: [Part; 4] = [
        Part::LeftUpperArm,
        Part::LeftForearm,
        Part::RightUpperArm,
        Part::RightForearm,
    ];

    pub fn side(self) -> Side {
        match self {
            Part::LeftUpperArm | Part::LeftForearm => Side::Left,
            Part::RightUpperArm | Part::RightForearm => Side::Right,
        }
    }

    pub fn is_forearm(self) -> bool {
        matches!(self, Part::LeftForearm | Part::RightForearm)
    }

    pub fn name(self) -> &'static str {
        match self {
            Part::LeftUpperArm => "left_upper_arm",
            Part::LeftForearm => "left_forearm",
            Part::RightUpperArm => "right_upper_arm",
            Part::RightForearm => "right_forearm",
        }
    }
}

/// A part's placement: its proximal joint and its rotation (world from part).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PartPose {
    pub origin_cm: DVec3,
    pub rotation: DMat3,
}

impl ArmModel {
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let text = fsutil::read_to_string(path).map_err(|e| ModelError::Io(e.to_string()))?;
        Self::from_json(&text, &path.display().to_string())
    }

    pub fn from_json(text: &str, source_name: &str) -> Result<Self, ModelError> {
        let model: ArmModel = serde_json::from_str(text).map_err(|e| ModelError::Parse {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })?;
        model.validate().map_err(|error| ModelError::InFile {
            source_name: source_name.to_string(),
            error: Box::new(error),
        })?;
        Ok(model)
    }

    pub fn validate(&self) -> Result<(), ModelError> {
        let sizes = [
            ("upper arm length", self.skeleton.upper_arm_cm),
            ("forearm length", self.skeleton.forearm_cm),
            ("upper arm radius (x)", self.upper_arm_radii_cm[0]),
            ("upper arm radius (y)", self.upper_arm_radii_cm[1]),
            ("forearm radius (x)", self.forearm_radii_cm[0]),
            ("forearm radius (y)", self.forearm_radii_cm[1]),
        ];
        for (what, value) in sizes {
            if !(value.is_finite() && value > 0.0 && value <= MAX_PART_CM) {
                return Err(ModelError::BadSize { what, value });
            }
        }
        if !self
            .skeleton
            .left_shoulder_in_torso_cm
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(ModelError::BadSize {
                what: "shoulder position",
                value: f64::NAN,
            });
        }
        if let Err(what) = self.body.validate() {
            return Err(ModelError::BadSize {
                what,
                value: f64::NAN,
            });
        }
        let l = &self.limits_deg;
        for (joint, [min, max]) in [
            ("flexion", l.flexion),
            ("abduction", l.abduction),
            ("twist", l.twist),
            ("elbow", l.elbow),
            ("torso lean forward", self.lean_limits_deg.forward),
            ("torso lean side", self.lean_limits_deg.side),
            ("head tilt forward", self.head_limits_deg.forward),
            ("head tilt side", self.head_limits_deg.side),
        ] {
            if !(min.is_finite() && max.is_finite() && min <= max) {
                return Err(ModelError::BadLimits { joint, min, max });
            }
        }
        Ok(())
    }

    /// Checks a pose against the joint limits.
    pub fn check_pose(&self, params_deg: &[f64; PARAM_COUNT]) -> Result<(), ModelError> {
        for (i, &value) in params_deg.iter().enumerate() {
            let [min, max] = self.limits_deg.of_param(i);
            if !(value >= min && value <= max) {
                return Err(ModelError::OutsideLimits {
                    param: pose::PARAM_NAMES[i],
                    value,
                    min,
                    max,
                });
            }
        }
        Ok(())
    }

    /// Clamps a pose into the joint limits.
    pub fn clamp(&self, params_deg: &mut [f64; PARAM_COUNT]) {
        for (i, v) in params_deg.iter_mut().enumerate() {
            let [min, max] = self.limits_deg.of_param(i);
            *v = v.clamp(min, max);
        }
    }

    /// Clamps the torso's lean into its limits.
    pub fn clamp_torso(&self, placement: &mut TorsoPlacement) {
        let l = &self.lean_limits_deg;
        placement.lean_forward_deg = placement.lean_forward_deg.clamp(l.forward[0], l.forward[1]);
        placement.lean_side_deg = placement.lean_side_deg.clamp(l.side[0], l.side[1]);
        let h = &self.head_limits_deg;
        let [f, s] = &mut placement.head_tilt_deg;
        *f = f.clamp(h.forward[0], h.forward[1]);
        *s = s.clamp(h.side[0], h.side[1]);
    }

    pub fn length_cm(&self, part: Part) -> f64 {
        if part.is_forearm() {
            self.skeleton.forearm_cm
        } else {
            self.skeleton.upper_arm_cm
        }
    }

    pub fn radii_cm(&self, part: Part) -> [f64; 2] {
        if part.is_forearm() {
            self.forearm_radii_cm
        } else {
            self.upper_arm_radii_cm
        }
    }

    /// Forward kinematics of every part.
    pub fn part_poses(
        &self,
        placement: &TorsoPlacement,
        params_deg: &[f64; PARAM_COUNT],
    ) -> [PartPose; 4] {
        let arm = |side| pose::arm_in_world(&self.skeleton, placement, params_deg, side);
        let (l, r) = (arm(Side::Left), arm(Side::Right));
        [
            PartPose {
                origin_cm: l.shoulder_cm,
                rotation: l.upper_arm_rotation,
            },
            PartPose {
                origin_cm: l.elbow_cm,
                rotation: l.forearm_rotation,
            },
            PartPose {
                origin_cm: r.shoulder_cm,
                rotation: r.upper_arm_rotation,
            },
            PartPose {
                origin_cm: r.elbow_cm,
                rotation: r.forearm_rotation,
            },
        ]
    }

    /// Whether a world point lies inside a part at its pose.
    pub fn part_contains(&self, part: Part, pose: &PartPose, point_cm: DVec3) -> bool {
        let local = pose.rotation.transpose() * (point_cm - pose.origin_cm);
        let [a, b] = self.radii_cm(part);
        local.z <= 0.0
            && -local.z <= self.length_cm(part)
            && (local.x / a).powi(2) + (local.y / b).powi(2) <= 1.0
    }

    /// Sample points of a part in its own frame: a lattice at `spacing_cm` filling the
    /// elliptic cylinder (axis along -z from the joint).
    /// The lattice is never finer than [`MAX_PART_SAMPLES`] points allow: sampling below the
    /// grid's resolution of a tiny voxel adds cost, not information about the share.
    pub fn part_samples(&self, part: Part, spacing_cm: f64) -> Vec<DVec3> {
        let [a, b] = self.radii_cm(part);
        let length = self.length_cm(part);
        let volume_cm3 = std::f64::consts::PI * a * b * length;
        let s = spacing_cm
            .max(1e-3)
            .max((volume_cm3 / MAX_PART_SAMPLES as f64).cbrt());
        let (na, nb, nl) = (
            (a / s).ceil() as i64,
            (b / s).ceil() as i64,
            (length / s).ceil() as i64,
        );
        let mut out = Vec::new();
        for k in 0..nl {
            let z = -(k as f64 + 0.5) * s;
            if -z > length {
                continue;
            }
            for i in -na..=na {
                for j in -nb..=nb {
                    let (x, y) = (i as f64 * s, j as f64 * s);
                    if (x / a).powi(2) + (y / b).powi(2) <= 1.0 {
                        out.push(DVec3::new(x, y, z));
                    }
                }
            }
        }
        out
    }
}

/// Samples of one part at most (24 MB of points); the default upper arm reaches it only at
/// voxels under ~1.3 mm.
pub const MAX_PART_SAMPLES: usize = 1_000_000;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_model_is_valid_and_bad_models_are_refused() {
        let m = ArmModel::default();
        assert!(m.validate().is_ok());
        let mut bad = m.clone();
        bad.skeleton.forearm_cm = -3.0;
        assert!(matches!(bad.validate(), Err(ModelError::BadSize { .. })));
        let missing = ARM_JSON.replace("\"forearm_radii_cm\"", "\"forearm_radius\"");
        assert!(matches!(
            ArmModel::from_json(&missing, "t"),
            Err(ModelError::Parse { .. })
        ));
        let mut pose = [0.0; 8];
        pose[3] = -20.0;
        assert!(matches!(
            m.check_pose(&pose),
            Err(ModelError::OutsideLimits { .. })
        ));
    }

    #[test]
    fn a_tiny_voxel_does_not_explode_the_samples() {
        let m = ArmModel::default();
        for part in Part::ALL {
            let n = m.part_samples(part, 1e-6).len();
            // The lattice count of an ellipse exceeds area / s^2 by its boundary cells.
            assert!(n <= 2 * MAX_PART_SAMPLES, "{part:?}: {n}");
        }
    }

    #[test]
    fn samples_fill_the_cylinder_volume() {
        let m = ArmModel::default();
        for part in Part::ALL {
            let [a, b] = m.radii_cm(part);
            let volume = std::f64::consts::PI * a * b * m.length_cm(part);
            let n = m.part_samples(part, 0.5).len() as f64 * 0.125;
            assert!(
                (n - volume).abs() / volume < 0.05,
                "{part:?}: {n} vs {volume}"
            );
        }
    }
}
