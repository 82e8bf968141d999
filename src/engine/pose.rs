//! The 8 motion parameters of the arms and their forward kinematics.
//!
//! Order of the parameter vector (degrees), per arm the shoulder's 3 DOF then the elbow:
//! `[L flexion, L abduction, L twist, L elbow, R flexion, R abduction, R twist, R elbow]`.
//!
//! Zero pose: both arms hang straight down (-Z), elbows straight. Angles are in the torso
//! frame (X front, Y left, Z up; the world frame turned by the torso's yaw), and the right arm
//! is the mirror image of the left through the torso's XZ plane, so one number means the same
//! anatomical motion on both sides:
//! - flexion: the arm swings forward (+X) and up; 90 = pointing forward, 180 = straight up;
//!   negative = extension (backward);
//! - abduction: the arm swings out to its own side (+Y for the left arm, -Y for the right);
//!   90 = horizontal to the side (the convention's singular pose: flexion and twist then turn
//!   about the same axis); negative = across the body;
//! - twist: rotation about the upper arm's own axis; positive = external rotation (with the
//!   elbow bent at 90 in the zero pose, the forearm turns outward);
//! - elbow: flexion of the forearm, 0 = straight; in the zero pose the forearm swings forward.
//!
//! Left shoulder rotation: `R = Ry(-flexion) * Rx(abduction) * Rz(twist)`; right shoulder:
//! `S R S` with `S = diag(1, -1, 1)`, i.e. `Ry(-flexion) * Rx(-abduction) * Rz(-twist)`.
//! Forearm: `R * Ry(-elbow)`. A segment's direction is its rotation applied to `(0, 0, -1)`.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

pub const PARAM_COUNT: usize = 8;

pub const PARAM_NAMES: [&str; PARAM_COUNT] = [
    "left_shoulder_flexion",
    "left_shoulder_abduction",
    "left_shoulder_twist",
    "left_elbow_flexion",
    "right_shoulder_flexion",
    "right_shoulder_abduction",
    "right_shoulder_twist",
    "right_elbow_flexion",
];

/// Anatomical joint limits (degrees) used by the studio and as the model's default limits.
/// Wide enough for waving, reaching overhead and crossing the arms; abduction stops a little
/// past the singular 90 (higher lateral poses are reached by flexion above 90). The sources
/// of each number are in `assets/models/arm.json` (`sources`).
pub const DEFAULT_LIMITS_DEG: [[f64; 2]; 4] = [
    [-90.0, 180.0],  // flexion
    [-60.0, 100.0],  // abduction
    [-135.0, 135.0], // twist: clinical rotation plus what the Euler twist absorbs
    [0.0, 150.0],    // elbow
];

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    Left,
    Right,
}

impl Side {
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    /// Offset of this arm's four parameters in the parameter vector.
    pub fn offset(self) -> usize {
        match self {
            Side::Left => 0,
            Side::Right => 4,
        }
    }

    /// +1 for the left arm, -1 for the right (the mirror through the XZ plane).
    pub fn mirror(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }

    /// The other arm.
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
}

/// One arm's angles in degrees.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ArmAngles {
    pub flexion_deg: f64,
    pub abduction_deg: f64,
    pub twist_deg: f64,
    pub elbow_deg: f64,
}

impl ArmAngles {
    pub fn from_params(params_deg: &[f64; PARAM_COUNT], side: Side) -> Self {
        let o = side.offset();
        Self {
            flexion_deg: params_deg[o],
            abduction_deg: params_deg[o + 1],
            twist_deg: params_deg[o + 2],
            elbow_deg: params_deg[o + 3],
        }
    }

    pub fn write_to(&self, params_deg: &mut [f64; PARAM_COUNT], side: Side) {
        let o = side.offset();
        params_deg[o] = self.flexion_deg;
        params_deg[o + 1] = self.abduction_deg;
        params_deg[o + 2] = self.twist_deg;
        params_deg[o + 3] = self.elbow_deg;
    }

    /// Clamps every angle into [`DEFAULT_LIMITS_DEG`].
    #[must_use]
    pub fn clamped(&self) -> Self {
        let l = DEFAULT_LIMITS_DEG;
        Self {
            flexion_deg: self.flexion_deg.clamp(l[0][0], l[0][1]),
            abduction_deg: self.abduction_deg.clamp(l[1][0], l[1][1]),
            twist_deg: self.twist_deg.clamp(l[2][0], l[2][1]),
            elbow_deg: self.elbow_deg.clamp(l[3][0], l[3][1]),
        }
    }
}

/// Rotation of the upper arm in the torso frame.
pub fn shoulder_rotation(side: Side, angles: &ArmAngles) -> DMat3 {
    let m = side.mirror();
    DMat3::from_rotation_y(-angles.flexion_deg.to_radians())
        * DMat3::from_rotation_x(m * angles.abduction_deg.to_radians())
        * DMat3::from_rotation_z(m * angles.twist_deg.to_radians())
}

/// Rotation of the forearm in the torso frame.
pub fn forearm_rotation(side: Side, angles: &ArmAngles) -> DMat3 {
    shoulder_rotation(side, angles) * DMat3::from_rotation_y(-angles.elbow_deg.to_radians())
}

/// Direction of a segment whose rest direction is straight down.
pub const SEGMENT_REST_DIR: DVec3 = DVec3::new(0.0, 0.0, -1.0);

/// Names of the torso's 6 tracked parameters ([`TorsoPlacement::params`]): position of the
/// waist (cm), yaw, forward and sideways lean (deg).
pub const TORSO_PARAM_NAMES: [&str; TORSO_PARAM_COUNT] = [
    "torso_x",
    "torso_y",
    "torso_z",
    "torso_yaw",
    "torso_lean_forward",
    "torso_lean_side",
];
pub const TORSO_PARAM_COUNT: usize = 6;

/// Where the torso stands and how it leans: the waist's position, the yaw about world Z, the
/// forward lean (the torso's up axis tips towards its front, +X) and the sideways lean
/// (towards its own left, +Y), pivoting at the waist:
/// `world_from_torso = Rz(yaw) * Ry(lean_forward) * Rx(-lean_side)`.
/// `shoulder_offset_cm` moves each shoulder (left, right) in the torso frame away from the
/// skeleton's rest position, as the clavicles do (x forward = protraction, z = elevation); the
/// studio fills it from mocap, the paper's rigid torso keeps it 0.
/// `head_tilt_deg` (forward, sideways) tips the neck and head about the neck's base
/// (`head_from_torso = Ry(forward) * Rx(-sideways)`, [`Self::head_rotation`]): a head that
/// looks down or cocks aside moves 5 to 13 cm from its rest place in real motion, and a
/// rigid head then drags the whole torso after it. The fit finds it each frame from the
/// head's voxels; it is carried from frame to frame, not filtered.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorsoPlacement {
    pub position_cm: [f64; 3],
    pub yaw_deg: f64,
    #[serde(default)]
    pub lean_forward_deg: f64,
    #[serde(default)]
    pub lean_side_deg: f64,
    #[serde(default)]
    pub shoulder_offset_cm: [[f64; 3]; 2],
    #[serde(default, skip_serializing_if = "is_upright")]
    pub head_tilt_deg: [f64; 2],
}

fn is_upright(tilt: &[f64; 2]) -> bool {
    *tilt == [0.0; 2]
}

/// The head tilt (forward, sideways, degrees) whose rotation takes the torso's up axis to
/// `dir` (torso frame): the inverse of [`TorsoPlacement::head_rotation`] applied to Z.
pub fn head_tilt_towards(dir: DVec3) -> [f64; 2] {
    let d = dir.try_normalize().unwrap_or(DVec3::Z);
    [
        d.x.atan2(d.z).to_degrees(),
        d.y.clamp(-1.0, 1.0).asin().to_degrees(),
    ]
}

impl TorsoPlacement {
    /// Standing upright at `position_cm`, turned by `yaw_deg`.
    pub fn upright(position_cm: [f64; 3], yaw_deg: f64) -> Self {
        Self {
            position_cm,
            yaw_deg,
            ..Self::default()
        }
    }

    pub fn world_from_torso_rotation(&self) -> DMat3 {
        DMat3::from_rotation_z(self.yaw_deg.to_radians())
            * DMat3::from_rotation_y(self.lean_forward_deg.to_radians())
            * DMat3::from_rotation_x(-self.lean_side_deg.to_radians())
    }

    pub fn point_in_world(&self, point_in_torso: DVec3) -> DVec3 {
        DVec3::from(self.position_cm) + self.world_from_torso_rotation() * point_in_torso
    }

    /// The 6 tracked parameters in [`TORSO_PARAM_NAMES`] order.
    pub fn params(&self) -> [f64; TORSO_PARAM_COUNT] {
        let [x, y, z] = self.position_cm;
        [
            x,
            y,
            z,
            self.yaw_deg,
            self.lean_forward_deg,
            self.lean_side_deg,
        ]
    }

    /// This placement with the 6 tracked parameters replaced (shoulder offsets kept).
    #[must_use]
    pub fn with_params(&self, p: &[f64; TORSO_PARAM_COUNT]) -> Self {
        Self {
            position_cm: [p[0], p[1], p[2]],
            yaw_deg: p[3],
            lean_forward_deg: p[4],
            lean_side_deg: p[5],
            ..*self
        }
    }

    /// The head's rotation in the torso frame about the neck's base (see the type's docs).
    pub fn head_rotation(&self) -> DMat3 {
        let [forward, side] = self.head_tilt_deg;
        DMat3::from_rotation_y(forward.to_radians()) * DMat3::from_rotation_x(-side.to_radians())
    }

    /// The placement whose rotation is `world_from_torso` (yaw, forward and sideways lean as
    /// Z-Y-X Euler angles; `previous_yaw_deg` picks the turn of the yaw nearest to it).
    pub fn from_rotation(
        position_cm: [f64; 3],
        world_from_torso: DMat3,
        previous_yaw_deg: f64,
    ) -> Self {
        let (z, y, x) = world_from_torso.to_euler(glam::EulerRot::ZYX);
        let yaw = z.to_degrees();
        Self {
            position_cm,
            yaw_deg: yaw + 360.0 * ((previous_yaw_deg - yaw) / 360.0).round(),
            lean_forward_deg: y.to_degrees(),
            lean_side_deg: -x.to_degrees(),
            ..Self::default()
        }
    }

    /// Where a shoulder sits in the torso frame: the skeleton's rest position plus this
    /// placement's offset for that side.
    pub fn shoulder_in_torso(&self, skeleton: &ArmSkeleton, side: Side) -> DVec3 {
        let i = usize::from(side == Side::Right);
        skeleton.shoulder_in_torso(side) + DVec3::from(self.shoulder_offset_cm[i])
    }
}

/// A whole pose: the torso's placement and the 8 arm parameters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BodyPose {
    pub placement: TorsoPlacement,
    pub params_deg: [f64; PARAM_COUNT],
}

/// Bone lengths and the left shoulder's position in the torso frame (the right one mirrored).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSkeleton {
    pub left_shoulder_in_torso_cm: [f64; 3],
    pub upper_arm_cm: f64,
    pub forearm_cm: f64,
}

impl Default for ArmSkeleton {
    /// An adult of about 175 cm: shoulders 46 cm above the waist and 38 cm apart,
    /// upper arm 30 cm (shoulder to elbow), forearm 26 cm (elbow to wrist).
    fn default() -> Self {
        Self {
            left_shoulder_in_torso_cm: [0.0, 19.0, 46.0],
            upper_arm_cm: 30.0,
            forearm_cm: 26.0,
        }
    }
}

impl ArmSkeleton {
    pub fn shoulder_in_torso(&self, side: Side) -> DVec3 {
        let [x, y, z] = self.left_shoulder_in_torso_cm;
        DVec3::new(x, side.mirror() * y, z)
    }
}

/// One arm's joints and segment rotations in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmInWorld {
    pub shoulder_cm: DVec3,
    pub elbow_cm: DVec3,
    pub wrist_cm: DVec3,
    pub upper_arm_rotation: DMat3,
    pub forearm_rotation: DMat3,
}

/// Forward kinematics of one arm.
pub fn arm_in_world(
    skeleton: &ArmSkeleton,
    placement: &TorsoPlacement,
    params_deg: &[f64; PARAM_COUNT],
    side: Side,
) -> ArmInWorld {
    let angles = ArmAngles::from_params(params_deg, side);
    let world_from_torso = placement.world_from_torso_rotation();
    let upper = world_from_torso * shoulder_rotation(side, &angles);
    let fore = world_from_torso * forearm_rotation(side, &angles);
    let shoulder = placement.point_in_world(placement.shoulder_in_torso(skeleton, side));
    let elbow = shoulder + upper * SEGMENT_REST_DIR * skeleton.upper_arm_cm;
    let wrist = elbow + fore * SEGMENT_REST_DIR * skeleton.forearm_cm;
    ArmInWorld {
        shoulder_cm: shoulder,
        elbow_cm: elbow,
        wrist_cm: wrist,
        upper_arm_rotation: upper,
        forearm_rotation: fore,
    }
}

/// Angles that point the upper arm along `upper_dir` and the forearm along `forearm_dir`
/// (both in the torso frame, any length). With a nearly straight elbow the twist is not
/// observable and `previous_twist_deg` is kept.
pub fn angles_from_directions(
    side: Side,
    upper_dir: DVec3,
    forearm_dir: DVec3,
    previous_twist_deg: f64,
) -> Option<ArmAngles> {
    let m = side.mirror();
    // Work in the left arm's mirror image.
    let u = upper_dir.try_normalize()?;
    let v = forearm_dir.try_normalize()?;
    let u = DVec3::new(u.x, m * u.y, u.z);
    let v = DVec3::new(v.x, m * v.y, v.z);
    // u = (cos a sin f, sin a, -cos a cos f)
    let abduction = u.y.clamp(-1.0, 1.0).asin();
    let flexion = u.x.atan2(-u.z);
    let without_twist = DMat3::from_rotation_y(-flexion) * DMat3::from_rotation_x(abduction);
    // w = (sin e cos t, sin e sin t, -cos e)
    let w = without_twist.transpose() * v;
    let elbow = (-w.z).clamp(-1.0, 1.0).acos();
    let sin_e = elbow.sin();
    let twist = if sin_e > (5.0f64).to_radians().sin() {
        w.y.atan2(w.x).to_degrees()
    } else {
        previous_twist_deg
    };
    Some(ArmAngles {
        flexion_deg: flexion.to_degrees(),
        abduction_deg: abduction.to_degrees(),
        twist_deg: twist,
        elbow_deg: elbow.to_degrees(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn dir(side: Side, angles: ArmAngles) -> (DVec3, DVec3) {
        (
            shoulder_rotation(side, &angles) * SEGMENT_REST_DIR,
            forearm_rotation(side, &angles) * SEGMENT_REST_DIR,
        )
    }

    #[test]
    fn conventions_match_the_docs() {
        let a = |f, ab, t, e| ArmAngles {
            flexion_deg: f,
            abduction_deg: ab,
            twist_deg: t,
            elbow_deg: e,
        };
        let (u, _) = dir(Side::Left, a(90.0, 0.0, 0.0, 0.0));
        assert_relative_eq!(u, DVec3::X, epsilon = 1e-12);
        let (u, _) = dir(Side::Left, a(0.0, 90.0, 0.0, 0.0));
        assert_relative_eq!(u, DVec3::Y, epsilon = 1e-12);
        let (u, _) = dir(Side::Right, a(0.0, 90.0, 0.0, 0.0));
        assert_relative_eq!(u, -DVec3::Y, epsilon = 1e-12);
        let (_, v) = dir(Side::Left, a(0.0, 0.0, 0.0, 90.0));
        assert_relative_eq!(v, DVec3::X, epsilon = 1e-12);
        let (_, v) = dir(Side::Left, a(0.0, 0.0, 90.0, 90.0));
        assert_relative_eq!(v, DVec3::Y, epsilon = 1e-12);
        let (_, v) = dir(Side::Right, a(0.0, 0.0, 90.0, 90.0));
        assert_relative_eq!(v, -DVec3::Y, epsilon = 1e-12);
    }

    #[test]
    fn directions_give_back_the_angles() {
        for side in Side::BOTH {
            for (f, ab, t, e) in [
                (30.0, 20.0, -40.0, 70.0),
                (120.0, -10.0, 35.0, 100.0),
                (-30.0, 60.0, 10.0, 45.0),
            ] {
                let angles = ArmAngles {
                    flexion_deg: f,
                    abduction_deg: ab,
                    twist_deg: t,
                    elbow_deg: e,
                };
                let (u, v) = dir(side, angles);
                let back = angles_from_directions(side, u, v, 0.0).unwrap();
                assert_relative_eq!(back.flexion_deg, f, epsilon = 1e-9);
                assert_relative_eq!(back.abduction_deg, ab, epsilon = 1e-9);
                assert_relative_eq!(back.twist_deg, t, epsilon = 1e-9);
                assert_relative_eq!(back.elbow_deg, e, epsilon = 1e-9);
            }
        }
    }

    #[test]
    fn lean_conventions_and_euler_round_trip() {
        let lean = |f, s| TorsoPlacement {
            lean_forward_deg: f,
            lean_side_deg: s,
            ..TorsoPlacement::default()
        };
        let up = |p: TorsoPlacement| p.world_from_torso_rotation() * DVec3::Z;
        assert!(up(lean(30.0, 0.0)).x > 0.49);
        assert!(up(lean(0.0, 30.0)).y > 0.49);
        let p = TorsoPlacement {
            position_cm: [1.0, 2.0, 3.0],
            yaw_deg: 400.0,
            lean_forward_deg: 25.0,
            lean_side_deg: -15.0,
            ..TorsoPlacement::default()
        };
        let back =
            TorsoPlacement::from_rotation(p.position_cm, p.world_from_torso_rotation(), 390.0);
        assert_relative_eq!(back.yaw_deg, 400.0, epsilon = 1e-9);
        assert_relative_eq!(back.lean_forward_deg, 25.0, epsilon = 1e-9);
        assert_relative_eq!(back.lean_side_deg, -15.0, epsilon = 1e-9);
        assert_eq!(p.with_params(&p.params()), p);
    }

    #[test]
    fn head_tilt_round_trips_through_its_direction() {
        for tilt in [[0.0, 0.0], [30.0, 0.0], [-20.0, 15.0], [45.0, -30.0]] {
            let p = TorsoPlacement {
                head_tilt_deg: tilt,
                ..TorsoPlacement::default()
            };
            let back = head_tilt_towards(p.head_rotation() * DVec3::Z);
            assert_relative_eq!(back[0], tilt[0], epsilon = 1e-9);
            assert_relative_eq!(back[1], tilt[1], epsilon = 1e-9);
        }
        // Forward tips the head's up axis to the torso's front (+X), sideways to its left.
        let tipped = |t: [f64; 2]| {
            TorsoPlacement {
                head_tilt_deg: t,
                ..TorsoPlacement::default()
            }
            .head_rotation()
                * DVec3::Z
        };
        assert!(tipped([30.0, 0.0]).x > 0.49);
        assert!(tipped([0.0, 30.0]).y > 0.49);
    }

    #[test]
    fn forward_kinematics_keeps_bone_lengths() {
        let skeleton = ArmSkeleton::default();
        let placement = TorsoPlacement {
            position_cm: [5.0, -3.0, 1.0],
            yaw_deg: 30.0,
            lean_forward_deg: 20.0,
            lean_side_deg: -10.0,
            shoulder_offset_cm: [[1.0, 0.0, 2.0], [-1.0, 0.0, 1.0]],
            head_tilt_deg: [0.0; 2],
        };
        let params = [40.0, 20.0, 10.0, 80.0, 100.0, 5.0, -20.0, 30.0];
        for side in Side::BOTH {
            let arm = arm_in_world(&skeleton, &placement, &params, side);
            assert_relative_eq!(
                (arm.elbow_cm - arm.shoulder_cm).length(),
                30.0,
                epsilon = 1e-9
            );
            assert_relative_eq!((arm.wrist_cm - arm.elbow_cm).length(), 26.0, epsilon = 1e-9);
        }
    }
}
