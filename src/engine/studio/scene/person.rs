//! The person of the studio: smooth TAPERED shapes around the arm skeleton.
//!
//! Torso frame (as [`pose`]): origin at the waist, X front, Y left, Z up, cm; placed in the
//! world by [`TorsoPlacement`]. The torso is overlapping ellipsoids (chest, waist, hips),
//! the limbs round cones, the hands flattened ellipsoids: deliberately not the tracker's
//! elliptic cylinders, so a fit to the studio's images carries a real model-shape error.
//! Arm joints come from [`pose::arm_in_world`], so the rendered arms match the truth. The
//! neck and head turn together about the neck's base, from upright to
//! [`PersonShape::head_dir_in_torso`] (the shortest rotation), so a retargeted clip's head
//! tilts as the mocap's does.

use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

use super::{FLOOR_Z_CM, Label, Material, Primitive};
use crate::engine::pose::{self, ArmSkeleton, Side, TorsoPlacement};

/// Ids of the person's primitives start here (the room is 0, the cube's parts far above).
pub const PERSON_ID_BASE: u32 = 100;

/// A realistic light skin tone; far from the backdrop blue in hue.
pub const SKIN: Material = Material::new([0.80, 0.58, 0.46], Label::Skin);
/// A grey-green sleeveless shirt: neither skin-like nor blue.
pub const SHIRT: Material = Material::new([0.36, 0.46, 0.33], Label::Shirt);
pub const TROUSERS: Material = Material::new([0.15, 0.15, 0.18], Label::Trousers);
pub const HAIR: Material = Material::new([0.12, 0.08, 0.06], Label::Hair);
pub const SHOES: Material = Material::new([0.07, 0.07, 0.07], Label::Shoes);

// Body proportions of an average adult (cm, torso frame) beyond the PersonShape fields.
/// Head semi-axes (depth, width, height): a 20 x 16 x 23 cm head.
const HEAD_RADII_CM: DVec3 = DVec3::new(9.8, 7.8, 11.5);
/// The head sits slightly forward of the spine.
const HEAD_FORWARD_CM: f64 = 1.5;
/// Hair: a cap a little larger than the head, shifted back and up so the face (below a
/// hairline at about 6 cm under the head top) stays skin.
const HAIR_OFFSET_CM: DVec3 = DVec3::new(-2.0, 0.0, 4.0);
const HAIR_RADII_CM: DVec3 = DVec3::new(10.6, 8.5, 9.0);
/// Neck radius at its base and under the head.
const NECK_RADII_CM: [f64; 2] = [6.2, 5.4];
/// The shoulder line under the shirt: radius, and its half length as a share of the
/// shoulder joints' half spacing (it ends where the bare shoulder begins).
const SHOULDER_GIRDLE_RADIUS_CM: f64 = 6.5;
const SHOULDER_GIRDLE_SPAN: f64 = 0.6;
/// Leg joints: hip height below the waist, knee and ankle heights above the floor, and the
/// legs' half spacing; radii at hip, knee and ankle (trousers included).
const HIP_Z_CM: f64 = -14.0;
const KNEE_ABOVE_FLOOR_CM: f64 = 50.0;
const ANKLE_ABOVE_FLOOR_CM: f64 = 9.0;
const LEG_HALF_SPACING_CM: [f64; 3] = [9.5, 10.0, 10.5];
const LEG_RADII_CM: [f64; 3] = [8.5, 5.8, 4.3];
/// Shoe semi-axes (a 26 cm long, 10 cm wide, 8 cm high shoe) and its forward offset.
const SHOE_RADII_CM: DVec3 = DVec3::new(13.0, 5.0, 4.0);
const SHOE_FORWARD_CM: f64 = 4.0;
/// The hand starts this far inside the wrist sphere, so no gap opens at the wrist.
const HAND_OVERLAP_CM: f64 = 0.5;
/// The neck's base: this far forward of the spine and below the shoulder joints.
const NECK_BASE_FORWARD_CM: f64 = 0.5;
const NECK_BASE_BELOW_SHOULDERS_CM: f64 = 2.0;

/// The person's parts, one primitive each; `PERSON_ID_BASE + part as u32` is its id.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PersonPart {
    Pelvis,
    Abdomen,
    Chest,
    ShoulderGirdle,
    Neck,
    Head,
    Hair,
    LeftThigh,
    LeftShin,
    LeftShoe,
    RightThigh,
    RightShin,
    RightShoe,
    LeftUpperArm,
    LeftForearm,
    LeftHand,
    RightUpperArm,
    RightForearm,
    RightHand,
}

impl PersonPart {
    pub fn id(self) -> u32 {
        PERSON_ID_BASE + self as u32
    }

    /// The three arm parts of one side: upper arm, forearm, hand.
    pub fn arm(side: Side) -> [PersonPart; 3] {
        match side {
            Side::Left => [Self::LeftUpperArm, Self::LeftForearm, Self::LeftHand],
            Side::Right => [Self::RightUpperArm, Self::RightForearm, Self::RightHand],
        }
    }
}

/// Body sizes around the arm skeleton (cm). The skeleton and placement are the truth the
/// tracker is measured against; the rest shapes the flesh.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PersonShape {
    pub skeleton: ArmSkeleton,
    pub placement: TorsoPlacement,
    /// Chest half width (Y) and half depth (X) at its widest.
    pub chest_half_width_cm: f64,
    pub chest_half_depth_cm: f64,
    /// Upper arm radius at the shoulder and at the elbow.
    pub upper_arm_radii_cm: [f64; 2],
    /// Forearm radius at the elbow and at the wrist.
    pub forearm_radii_cm: [f64; 2],
    /// Hand length from the wrist, half width and half thickness.
    pub hand_length_cm: f64,
    pub hand_half_width_cm: f64,
    pub hand_half_thickness_cm: f64,
    /// Top of the head above the waist (the floor is 100 cm below the waist).
    pub head_top_cm: f64,
    /// Where the neck points in the torso frame (any length; upright `[0, 0, 1]`): the neck
    /// and head turn to it about the neck's base.
    #[serde(default = "upright")]
    pub head_dir_in_torso: [f64; 3],
}

fn upright() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

impl Default for PersonShape {
    /// An adult of about 175 cm (head top 75 cm above the waist, which is 100 cm above the
    /// floor) with the default arm skeleton; chest 36 x 22 cm; bare arms tapering
    /// 5.5 -> 4.2 -> 3 cm; an 18 cm hand.
    fn default() -> Self {
        Self {
            skeleton: ArmSkeleton::default(),
            placement: TorsoPlacement::default(),
            chest_half_width_cm: 18.0,
            chest_half_depth_cm: 11.0,
            upper_arm_radii_cm: [5.5, 4.2],
            forearm_radii_cm: [4.2, 3.0],
            hand_length_cm: 18.0,
            hand_half_width_cm: 4.3,
            hand_half_thickness_cm: 1.6,
            head_top_cm: 75.0,
            head_dir_in_torso: upright(),
        }
    }
}

impl PersonShape {
    /// The neck's base in the torso frame: the pivot of the head's tilt.
    fn neck_base_in_torso(&self) -> DVec3 {
        let shoulder_z = self.skeleton.left_shoulder_in_torso_cm[2];
        DVec3::new(
            NECK_BASE_FORWARD_CM,
            0.0,
            shoulder_z - NECK_BASE_BELOW_SHOULDERS_CM,
        )
    }

    /// Rotation (torso frame) of the neck and head from upright; a zero or non-finite
    /// direction keeps them upright.
    pub fn head_tilt(&self) -> DMat3 {
        let dir = DVec3::from(self.head_dir_in_torso)
            .try_normalize()
            .unwrap_or(DVec3::Z);
        DMat3::from_quat(DQuat::from_rotation_arc(DVec3::Z, dir))
    }

    /// A point of the upright neck or head (torso frame) where the tilted head has it (the
    /// very same point for an upright head, so the paper's person renders bit for bit as
    /// before the head could tilt).
    fn tilted_in_torso(&self, point_in_torso: DVec3) -> DVec3 {
        let tilt = self.head_tilt();
        if tilt == DMat3::IDENTITY {
            return point_in_torso;
        }
        let base = self.neck_base_in_torso();
        base + tilt * (point_in_torso - base)
    }

    fn upright_head_center_in_torso(&self) -> DVec3 {
        DVec3::new(HEAD_FORWARD_CM, 0.0, self.head_top_cm - HEAD_RADII_CM.z)
    }

    /// Centre of the head (of its skin ellipsoid), world cm.
    pub fn head_center_in_world(&self) -> DVec3 {
        let center = self.tilted_in_torso(self.upright_head_center_in_torso());
        self.placement.point_in_world(center)
    }

    /// Top of the hair, along the head's own up axis, world cm.
    pub fn head_top_in_world(&self) -> DVec3 {
        let hair = self.upright_head_center_in_torso() + HAIR_OFFSET_CM;
        let top = hair + DVec3::new(0.0, 0.0, HAIR_RADII_CM.z);
        self.placement.point_in_world(self.tilted_in_torso(top))
    }
}

/// The person's primitives for one pose (`params_deg` as in [`pose::PARAM_NAMES`]).
pub fn person_primitives(shape: &PersonShape, params_deg: &[f64; 8]) -> Vec<Primitive> {
    let mut out = torso_primitives(shape);
    for side in Side::BOTH {
        let arm = pose::arm_in_world(&shape.skeleton, &shape.placement, params_deg, side);
        let [upper, fore, hand] = PersonPart::arm(side);
        let [r_shoulder, r_elbow] = shape.upper_arm_radii_cm;
        let [r_elbow_fore, r_wrist] = shape.forearm_radii_cm;
        out.push(Primitive::round_cone(
            upper.id(),
            SKIN,
            arm.shoulder_cm,
            r_shoulder,
            arm.elbow_cm,
            r_elbow,
        ));
        out.push(Primitive::round_cone(
            fore.id(),
            SKIN,
            arm.elbow_cm,
            r_elbow_fore,
            arm.wrist_cm,
            r_wrist,
        ));
        // The hand follows the forearm, flat across the forearm frame's local Y (in the
        // zero pose the palm faces the thigh); it starts just inside the wrist sphere.
        let half_length = shape.hand_length_cm / 2.0;
        let dir = arm.forearm_rotation * pose::SEGMENT_REST_DIR;
        let center = arm.wrist_cm + dir * (half_length - HAND_OVERLAP_CM);
        let radii = DVec3::new(
            shape.hand_half_width_cm,
            shape.hand_half_thickness_cm,
            half_length,
        );
        out.push(Primitive::ellipsoid(
            hand.id(),
            SKIN,
            center,
            arm.forearm_rotation,
            radii,
        ));
    }
    out
}

/// Torso, head and legs, built in the torso frame and placed in the world. The shoulder
/// girdle's ends follow the shoulder offsets by their share of the clavicle (it pivots at
/// the sternum); the legs hang from the leaning hips to knees and feet that stand upright
/// on the floor (turned by the yaw only).
fn torso_primitives(shape: &PersonShape) -> Vec<Primitive> {
    let world_from_torso = shape.placement.world_from_torso_rotation();
    let at = |p: DVec3| shape.placement.point_in_world(p);
    let standing = TorsoPlacement::upright(shape.placement.position_cm, shape.placement.yaw_deg);
    let on_floor = |p: DVec3| standing.point_in_world(p);
    let ellipsoid = |part: PersonPart, m: Material, c: DVec3, radii: DVec3| {
        Primitive::ellipsoid(part.id(), m, at(c), world_from_torso, radii)
    };
    let cone = |part: PersonPart, m: Material, a: DVec3, ra: f64, b: DVec3, rb: f64| {
        Primitive::round_cone(part.id(), m, at(a), ra, at(b), rb)
    };
    let (w, d) = (shape.chest_half_width_cm, shape.chest_half_depth_cm);
    let shoulder = DVec3::from(shape.skeleton.left_shoulder_in_torso_cm);
    let head_center = shape.upright_head_center_in_torso();
    let neck_base = shape.neck_base_in_torso();
    let neck_top = DVec3::new(1.0, 0.0, head_center.z - 5.0);
    let head = |c: DVec3| shape.tilted_in_torso(c);
    let world_from_head = world_from_torso * shape.head_tilt();
    let head_ellipsoid = |part: PersonPart, m: Material, c: DVec3, radii: DVec3| {
        Primitive::ellipsoid(part.id(), m, at(head(c)), world_from_head, radii)
    };
    let girdle_y = SHOULDER_GIRDLE_SPAN * shoulder.y;
    let girdle_z = shoulder.z - 2.5;
    let girdle_shift = shape
        .placement
        .shoulder_offset_cm
        .map(|o| DVec3::from(o) * SHOULDER_GIRDLE_SPAN);
    let floor = FLOOR_Z_CM - standing.position_cm[2];
    let mut out = vec![
        // Chest widest below the shoulders tapering into a narrower waist (abdomen), hips
        // wider again (pelvis); the ellipsoids overlap deeply so the outline stays smooth.
        ellipsoid(
            PersonPart::Chest,
            SHIRT,
            DVec3::new(0.0, 0.0, shoulder.z - 17.0),
            DVec3::new(d, w, 21.0),
        ),
        ellipsoid(
            PersonPart::Abdomen,
            SHIRT,
            DVec3::new(0.3, 0.0, 7.0),
            DVec3::new(0.92 * d, 0.8 * w, 15.0),
        ),
        ellipsoid(
            PersonPart::Pelvis,
            TROUSERS,
            DVec3::new(-0.5, 0.0, -8.0),
            DVec3::new(0.98 * d, 0.95 * w, 14.0),
        ),
        cone(
            PersonPart::ShoulderGirdle,
            SHIRT,
            DVec3::new(-0.5, -girdle_y, girdle_z) + girdle_shift[1],
            SHOULDER_GIRDLE_RADIUS_CM,
            DVec3::new(-0.5, girdle_y, girdle_z) + girdle_shift[0],
            SHOULDER_GIRDLE_RADIUS_CM,
        ),
        cone(
            PersonPart::Neck,
            SKIN,
            neck_base,
            NECK_RADII_CM[0],
            head(neck_top),
            NECK_RADII_CM[1],
        ),
        head_ellipsoid(PersonPart::Head, SKIN, head_center, HEAD_RADII_CM),
        head_ellipsoid(
            PersonPart::Hair,
            HAIR,
            head_center + HAIR_OFFSET_CM,
            HAIR_RADII_CM,
        ),
    ];
    for side in Side::BOTH {
        let m = side.mirror();
        let [y_hip, y_knee, y_ankle] = LEG_HALF_SPACING_CM.map(|y| m * y);
        let [r_hip, r_knee, r_ankle] = LEG_RADII_CM;
        let hip = DVec3::new(0.0, y_hip, HIP_Z_CM);
        let knee = DVec3::new(1.5, y_knee, floor + KNEE_ABOVE_FLOOR_CM);
        let ankle = DVec3::new(-1.0, y_ankle, floor + ANKLE_ABOVE_FLOOR_CM);
        let [thigh, shin, shoe] = match side {
            Side::Left => [
                PersonPart::LeftThigh,
                PersonPart::LeftShin,
                PersonPart::LeftShoe,
            ],
            Side::Right => [
                PersonPart::RightThigh,
                PersonPart::RightShin,
                PersonPart::RightShoe,
            ],
        };
        let (knee, ankle) = (on_floor(knee), on_floor(ankle));
        let leg = |part: PersonPart, a: DVec3, ra: f64, b: DVec3, rb: f64| {
            Primitive::round_cone(part.id(), TROUSERS, a, ra, b, rb)
        };
        out.push(leg(thigh, at(hip), r_hip, knee, r_knee));
        out.push(leg(shin, knee, r_knee, ankle, r_ankle));
        let shoe_center = DVec3::new(SHOE_FORWARD_CM, y_ankle, floor + SHOE_RADII_CM.z);
        out.push(Primitive::ellipsoid(
            shoe.id(),
            SHOES,
            on_floor(shoe_center),
            standing.world_from_torso_rotation(),
            SHOE_RADII_CM,
        ));
    }
    out
}

#[cfg(test)]
mod tests;
