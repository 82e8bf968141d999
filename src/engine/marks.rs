//! Joints marked in the images: the first frame's pose fitted by hand from clicks.
//!
//! The user marks each arm's shoulder, elbow and wrist in two or more cameras (pixels, the
//! image convention of [`super`]); each joint is triangulated with the calibration
//! ([`crate::engine::calib::checks::triangulate`], lens distortion removed) and the pose
//! follows by inverse kinematics ([`crate::engine::track::frame::pose_from_joints`]). The
//! project keeps the marks (`pose_marks`) so they survive a restart and can be corrected;
//! `voxarm pose --marks FILE.json` reads the same layout from a file:
//!
//! ```json
//! {"frame": 0, "joints": {"left": {"shoulder": {"front": [412.0, 180.5], "above": [...]},
//!   "elbow": {...}, "wrist": {...}}, "right": {...}}}
//! ```

use std::collections::BTreeMap;

use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::calib::checks::triangulate;
use super::camera::Camera;
use super::pose::Side;

/// One joint's marks: camera name to pixel.
pub type JointMarks = BTreeMap<String, [f64; 2]>;

/// The joints of an arm, in the order of the track export's `joints_cm`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Joint {
    Shoulder,
    Elbow,
    Wrist,
}

impl Joint {
    pub const ALL: [Joint; 3] = [Joint::Shoulder, Joint::Elbow, Joint::Wrist];

    pub fn name(self) -> &'static str {
        match self {
            Joint::Shoulder => "shoulder",
            Joint::Elbow => "elbow",
            Joint::Wrist => "wrist",
        }
    }
}

/// One arm's marks.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmMarks {
    #[serde(default)]
    pub shoulder: JointMarks,
    #[serde(default)]
    pub elbow: JointMarks,
    #[serde(default)]
    pub wrist: JointMarks,
}

impl ArmMarks {
    pub fn joint(&self, joint: Joint) -> &JointMarks {
        match joint {
            Joint::Shoulder => &self.shoulder,
            Joint::Elbow => &self.elbow,
            Joint::Wrist => &self.wrist,
        }
    }

    pub fn joint_mut(&mut self, joint: Joint) -> &mut JointMarks {
        match joint {
            Joint::Shoulder => &mut self.shoulder,
            Joint::Elbow => &mut self.elbow,
            Joint::Wrist => &mut self.wrist,
        }
    }
}

/// Both arms' marks.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SideMarks {
    #[serde(default)]
    pub left: ArmMarks,
    #[serde(default)]
    pub right: ArmMarks,
}

/// Marked joints of one frame (the project's `pose_marks`, or a `--marks` file).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseMarks {
    /// How the marks were made (free text, kept as it is).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub about: Option<String>,
    /// The frame the marks are of.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame: Option<usize>,
    pub joints: SideMarks,
}

/// Marked joints triangulated.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Triangulated {
    /// Per side (left, right) the shoulder, elbow and wrist (world cm), the layout
    /// `pose --joints` and the track export use.
    pub joints_cm: [[[f64; 3]; 3]; 2],
    /// Per joint, the largest distance (px) from one of its marks to the image of its
    /// triangulation: how well the marks agree.
    pub marks_px: [[f64; 3]; 2],
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MarksError {
    #[error(
        "the {side} {joint} is marked in camera '{camera}', which the project does not have (its cameras: {cameras})"
    )]
    UnknownCamera {
        side: &'static str,
        joint: &'static str,
        camera: String,
        cameras: String,
    },
    #[error("the {side} {joint}'s mark in camera '{camera}' is not a finite pixel")]
    NotFinite {
        side: &'static str,
        joint: &'static str,
        camera: String,
    },
    #[error(
        "the {side} {joint} is marked in {views} camera(s); mark it in two or more so it can be triangulated"
    )]
    TooFewViews {
        side: &'static str,
        joint: &'static str,
        views: usize,
    },
}

impl PoseMarks {
    pub fn arm(&self, side: Side) -> &ArmMarks {
        match side {
            Side::Left => &self.joints.left,
            Side::Right => &self.joints.right,
        }
    }

    pub fn arm_mut(&mut self, side: Side) -> &mut ArmMarks {
        match side {
            Side::Left => &mut self.joints.left,
            Side::Right => &mut self.joints.right,
        }
    }

    /// Every joint is marked in two or more cameras.
    pub fn complete(&self) -> bool {
        Side::BOTH
            .iter()
            .all(|&s| Joint::ALL.iter().all(|&j| self.arm(s).joint(j).len() >= 2))
    }

    /// One joint triangulated from its marks in `cameras` (by name), with the largest
    /// distance (px) from a mark to its image; `Ok(None)` with fewer than two marks.
    pub fn joint_point(
        &self,
        cameras: &[Camera],
        side: Side,
        joint: Joint,
    ) -> Result<Option<([f64; 3], f64)>, MarksError> {
        let views = self.arm(side).joint(joint);
        let mut pairs = Vec::with_capacity(views.len());
        for (name, px) in views {
            let Some(cam) = cameras.iter().find(|c| &c.name == name) else {
                return Err(MarksError::UnknownCamera {
                    side: side.name(),
                    joint: joint.name(),
                    camera: name.clone(),
                    cameras: cameras
                        .iter()
                        .map(|c| c.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            };
            if !px.iter().all(|v| v.is_finite()) {
                return Err(MarksError::NotFinite {
                    side: side.name(),
                    joint: joint.name(),
                    camera: name.clone(),
                });
            }
            pairs.push((cam, DVec2::from(*px)));
        }
        let Some(point) = triangulate(&pairs) else {
            return Ok(None);
        };
        let worst = pairs
            .iter()
            .map(|(cam, px)| {
                cam.project(point)
                    .map_or(f64::INFINITY, |p| p.distance(*px))
            })
            .fold(0.0, f64::max);
        Ok(Some((point.to_array(), worst)))
    }

    /// Every joint triangulated; an error names the first joint that cannot be.
    pub fn triangulate(&self, cameras: &[Camera]) -> Result<Triangulated, MarksError> {
        let mut out = Triangulated {
            joints_cm: [[[0.0; 3]; 3]; 2],
            marks_px: [[0.0; 3]; 2],
        };
        for (s, side) in Side::BOTH.into_iter().enumerate() {
            for (j, joint) in Joint::ALL.into_iter().enumerate() {
                let Some((point, worst)) = self.joint_point(cameras, side, joint)? else {
                    return Err(MarksError::TooFewViews {
                        side: side.name(),
                        joint: joint.name(),
                        views: self.arm(side).joint(joint).len(),
                    });
                };
                out.joints_cm[s][j] = point;
                out.marks_px[s][j] = worst;
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// The studio's four cameras, with a little lens distortion (undone by the triangulation).
    fn cameras() -> Vec<Camera> {
        let k = crate::engine::camera::RadialDistortion { k1: -0.05, k2: 0.0 };
        crate::engine::studio::rig::cameras(4, 640, 480, k).unwrap()
    }

    /// Marks of known joints, projected into every camera.
    fn marks_of(cameras: &[Camera], joints: [[DVec3; 3]; 2]) -> PoseMarks {
        let mut marks = PoseMarks::default();
        for (s, side) in Side::BOTH.into_iter().enumerate() {
            for (j, joint) in Joint::ALL.into_iter().enumerate() {
                for cam in cameras {
                    let px = cam.project(joints[s][j]).expect("in front");
                    marks
                        .arm_mut(side)
                        .joint_mut(joint)
                        .insert(cam.name.clone(), [px.x, px.y]);
                }
            }
        }
        marks
    }

    #[test]
    fn marks_of_known_joints_triangulate_back_to_them() {
        let cams = cameras();
        let joints = [
            [
                DVec3::new(0.0, 19.0, 46.0),
                DVec3::new(2.0, 24.0, 17.0),
                DVec3::new(20.0, 25.0, 0.0),
            ],
            [
                DVec3::new(0.0, -19.0, 46.0),
                DVec3::new(-3.0, -22.0, 16.0),
                DVec3::new(5.0, -30.0, -8.0),
            ],
        ];
        let marks = marks_of(&cams, joints);
        assert!(marks.complete());
        let t = marks.triangulate(&cams).unwrap();
        for ((found, truth), px) in t.joints_cm.iter().zip(&joints).zip(&t.marks_px) {
            for ((f, t), px) in found.iter().zip(truth).zip(px) {
                let d = DVec3::from(*f).distance(*t);
                assert!(d < 1e-6, "{t}: {d}");
                assert!(*px < 1e-6);
            }
        }
        // The file layout round-trips.
        let text = serde_json::to_string(&marks).unwrap();
        assert_eq!(serde_json::from_str::<PoseMarks>(&text).unwrap(), marks);
    }

    #[test]
    fn a_joint_in_one_view_or_an_unknown_camera_is_a_clear_error() {
        let cams = cameras();
        let mut marks = PoseMarks::default();
        marks
            .arm_mut(Side::Right)
            .joint_mut(Joint::Elbow)
            .insert(cams[0].name.clone(), [320.0, 240.0]);
        assert!(!marks.complete());
        let err = marks.triangulate(&cams).unwrap_err();
        assert_eq!(
            err,
            MarksError::TooFewViews {
                side: "left",
                joint: "shoulder",
                views: 0
            }
        );
        assert_eq!(
            marks.joint_point(&cams, Side::Right, Joint::Elbow),
            Ok(None)
        );
        marks
            .arm_mut(Side::Right)
            .joint_mut(Joint::Elbow)
            .insert("nowhere".into(), [1.0, 2.0]);
        let err = marks
            .joint_point(&cams, Side::Right, Joint::Elbow)
            .unwrap_err();
        assert!(err.to_string().contains("'nowhere'"), "{err}");
    }
}
