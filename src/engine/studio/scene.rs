//! The studio's scene: a person in front of a blue backdrop, the calibration cube on its
//! stand, and moving occluders (paper section 5), built from the analytic primitives of
//! [`super::shapes`] and lit as in [`super::room`].
//!
//! World frame: right-handed, cm, X the person's front, Y the person's left, Z up, origin at
//! the person's waist, floor at z = -100. The person is made of smooth TAPERED shapes
//! (ellipsoids and round cones), deliberately not the tracker's elliptic cylinders, so a
//! fit against the studio's images carries a real model-shape error. The arm joints come
//! from [`pose::arm_in_world`], so the rendered arms match the truth exactly.
//!
//! Primitive ids: [`ROOM_ID`] for the room, `PERSON_ID_BASE + part` for the person,
//! [`marker_primitive_id`] for cube marker i, rods and stand above, occluders from
//! [`OCCLUDER_ID_BASE`]. Every primitive in one frame has its own id.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

pub use super::room::{DirectionalLight, Lighting, Room};
pub use super::shapes::{Aabb, Hit, Label, MIN_HIT_DISTANCE_CM, Material, Primitive, ROOM_ID};
use crate::engine::camera::Ray;
use crate::engine::pose::{self, ArmSkeleton, Side, TorsoPlacement};

pub const PERSON_ID_BASE: u32 = 100;
pub const MARKER_ID_BASE: u32 = 10_000;
pub const ROD_ID_BASE: u32 = 20_000;
pub const STAND_ID_BASE: u32 = 30_000;
pub const OCCLUDER_ID_BASE: u32 = 40_000;

/// Height of the floor (the person stands on it, the cube's stand starts there).
pub const FLOOR_Z_CM: f64 = -100.0;

/// A realistic light skin tone; far from the backdrop blue in hue.
pub const SKIN: Material = Material::new([0.80, 0.58, 0.46], Label::Skin);
/// A grey-green sleeveless shirt: neither skin-like nor blue.
pub const SHIRT: Material = Material::new([0.36, 0.46, 0.33], Label::Shirt);
pub const TROUSERS: Material = Material::new([0.15, 0.15, 0.18], Label::Trousers);
pub const HAIR: Material = Material::new([0.12, 0.08, 0.06], Label::Hair);
pub const SHOES: Material = Material::new([0.07, 0.07, 0.07], Label::Shoes);
/// Dark rods, so the cube's edges do not read as markers.
pub const ROD: Material = Material::new([0.10, 0.10, 0.11], Label::Rod);
/// Bright yellow markers: high contrast against blue and dark rods, clearly not skin.
pub const MARKER: Material = Material::new([0.95, 0.85, 0.15], Label::Marker);
pub const STAND: Material = Material::new([0.22, 0.22, 0.24], Label::Stand);
/// A dark brown-grey occluder (a cupboard, a pole): not skin, not blue.
pub const OCCLUDER: Material = Material::new([0.24, 0.20, 0.17], Label::Occluder);

/// Radius of the cube's edge rods (thin, as a real wire frame).
pub const ROD_RADIUS_CM: f64 = 0.7;
/// Radius of a reference-point marker (several pixels wide at 3.5 m and 800 px focal).
pub const MARKER_RADIUS_CM: f64 = 1.6;
const STAND_POLE_RADIUS_CM: f64 = 1.5;
const STAND_FOOT_HALF_CM: DVec3 = DVec3::new(18.0, 18.0, 1.0);
/// Points this close to the cube's lowest height count as its bottom (where the stand holds).
const CUBE_BOTTOM_TOLERANCE_CM: f64 = 1.0;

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
        }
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
        let center = arm.wrist_cm + dir * (half_length - 0.5);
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

/// Torso, head and legs, built in the torso frame and placed in the world.
fn torso_primitives(shape: &PersonShape) -> Vec<Primitive> {
    let world_from_torso = shape.placement.world_from_torso_rotation();
    let at = |p: DVec3| shape.placement.point_in_world(p);
    let ellipsoid = |part: PersonPart, m: Material, c: DVec3, radii: DVec3| {
        Primitive::ellipsoid(part.id(), m, at(c), world_from_torso, radii)
    };
    let cone = |part: PersonPart, m: Material, a: DVec3, ra: f64, b: DVec3, rb: f64| {
        Primitive::round_cone(part.id(), m, at(a), ra, at(b), rb)
    };
    let (w, d) = (shape.chest_half_width_cm, shape.chest_half_depth_cm);
    let shoulder = DVec3::from(shape.skeleton.left_shoulder_in_torso_cm);
    let head_top = shape.head_top_cm;
    let head_radii = DVec3::new(9.8, 7.8, 11.5);
    let head_center = DVec3::new(1.5, 0.0, head_top - head_radii.z);
    let neck_base = DVec3::new(0.5, 0.0, shoulder.z - 2.0);
    let floor = FLOOR_Z_CM - shape.placement.position_cm[2];
    let mut out = vec![
        // Chest widest at mid height, abdomen narrower (the waist), pelvis wider again.
        ellipsoid(
            PersonPart::Chest,
            SHIRT,
            DVec3::new(0.0, 0.0, shoulder.z - 15.0),
            DVec3::new(d, w, 17.0),
        ),
        ellipsoid(
            PersonPart::Abdomen,
            SHIRT,
            DVec3::new(0.0, 0.0, 12.0),
            DVec3::new(0.92 * d, 0.85 * w, 16.5),
        ),
        ellipsoid(
            PersonPart::Pelvis,
            TROUSERS,
            DVec3::new(-0.5, 0.0, -9.0),
            DVec3::new(0.98 * d, 0.95 * w, 13.0),
        ),
        // The shoulder line, from one side of the neck to the other, under the shirt.
        cone(
            PersonPart::ShoulderGirdle,
            SHIRT,
            DVec3::new(-0.5, -0.6 * shoulder.y, shoulder.z - 2.5),
            6.5,
            DVec3::new(-0.5, 0.6 * shoulder.y, shoulder.z - 2.5),
            6.5,
        ),
        cone(
            PersonPart::Neck,
            SKIN,
            neck_base,
            6.2,
            DVec3::new(1.0, 0.0, head_center.z - 5.0),
            5.4,
        ),
        ellipsoid(PersonPart::Head, SKIN, head_center, head_radii),
        // Hair: a slightly larger cap shifted up and back, so the face stays skin.
        ellipsoid(
            PersonPart::Hair,
            HAIR,
            head_center + DVec3::new(-2.0, 0.0, 4.0),
            DVec3::new(10.6, 8.5, 9.0),
        ),
    ];
    for side in Side::BOTH {
        let y = side.mirror() * 9.5;
        let hip = DVec3::new(0.0, y, -14.0);
        let knee = DVec3::new(1.5, side.mirror() * 10.0, floor + 50.0);
        let ankle = DVec3::new(-1.0, side.mirror() * 10.5, floor + 9.0);
        let [thigh, shin, shoe] = match side {
            Side::Left => [PersonPart::LeftThigh, PersonPart::LeftShin, PersonPart::LeftShoe],
            Side::Right => [
                PersonPart::RightThigh,
                PersonPart::RightShin,
                PersonPart::RightShoe,
            ],
        };
        out.push(cone(thigh, TROUSERS, hip, 8.5, knee, 5.8));
        out.push(cone(shin, TROUSERS, knee, 5.8, ankle, 4.3));
        out.push(ellipsoid(
            shoe,
            SHOES,
            DVec3::new(4.0, side.mirror() * 10.5, floor + 4.0),
            DVec3::new(13.0, 5.0, 4.0),
        ));
    }
    out
}

/// Primitive id of the marker sphere on reference point `point_index`.
pub fn marker_primitive_id(point_index: usize) -> u32 {
    MARKER_ID_BASE + point_index as u32
}

/// The calibration cube: a wire frame of thin dark rods along `edges` (index pairs into
/// `points_in_world`; out-of-range pairs are skipped), a yellow marker sphere on every
/// reference point, and a stand pole from the floor to the middle of the cube's bottom
/// with short arms to the bottom points and a flat foot.
pub fn cube_frame_primitives(points_in_world: &[DVec3], edges: &[(usize, usize)]) -> Vec<Primitive> {
    let mut out = Vec::with_capacity(points_in_world.len() + edges.len() + 6);
    for (i, &p) in points_in_world.iter().enumerate() {
        out.push(Primitive::sphere(marker_primitive_id(i), MARKER, p, MARKER_RADIUS_CM));
    }
    let mut rod_id = ROD_ID_BASE;
    for &(i, j) in edges {
        let (Some(&a), Some(&b)) = (points_in_world.get(i), points_in_world.get(j)) else {
            continue;
        };
        out.push(Primitive::capsule(rod_id, ROD, a, b, ROD_RADIUS_CM));
        rod_id += 1;
    }
    let Some(bottom_z) = points_in_world.iter().map(|p| p.z).min_by(f64::total_cmp) else {
        return out;
    };
    if bottom_z <= FLOOR_Z_CM {
        return out;
    }
    let bottom: Vec<DVec3> = points_in_world
        .iter()
        .copied()
        .filter(|p| p.z <= bottom_z + CUBE_BOTTOM_TOLERANCE_CM)
        .collect();
    let centre = bottom.iter().sum::<DVec3>() / bottom.len() as f64;
    let top = DVec3::new(centre.x, centre.y, bottom_z);
    let foot = DVec3::new(centre.x, centre.y, FLOOR_Z_CM + STAND_FOOT_HALF_CM.z);
    let mut stand_id = STAND_ID_BASE;
    out.push(Primitive::capsule(stand_id, STAND, foot, top, STAND_POLE_RADIUS_CM));
    stand_id += 1;
    out.push(Primitive::cuboid(stand_id, STAND, foot, DMat3::IDENTITY, STAND_FOOT_HALF_CM));
    for &p in &bottom {
        if (p - top).length() > MARKER_RADIUS_CM {
            stand_id += 1;
            out.push(Primitive::capsule(stand_id, STAND, top, p, ROD_RADIUS_CM));
        }
    }
    out
}

/// Rays around the centre in [`Scene::visible_fraction`] and their ring radius (a fraction
/// of the sphere's radius: well inside its silhouette, outside a rod through its centre).
const VISIBILITY_RING_SAMPLES: u32 = 8;
const VISIBILITY_RING_RADIUS: f64 = 0.6;

/// The shape of an occluder.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OccluderShape {
    /// A box with these half sizes along its own axes.
    Box { half_extents_cm: [f64; 3] },
    /// A capsule pole along its own Z axis.
    Pole { radius_cm: f64, half_length_cm: f64 },
}

/// A dark object moved in front of the person (the caller moves it per frame).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Occluder {
    pub center_in_world: [f64; 3],
    /// Rotation about world Z, then the object's tilt about its own X axis.
    pub yaw_deg: f64,
    pub tilt_deg: f64,
    pub shape: OccluderShape,
}

impl Occluder {
    pub fn world_from_local(&self) -> DMat3 {
        DMat3::from_rotation_z(self.yaw_deg.to_radians())
            * DMat3::from_rotation_x(self.tilt_deg.to_radians())
    }

    /// Its primitive, with id `OCCLUDER_ID_BASE + slot` (one slot per occluder in a frame).
    pub fn primitive(&self, slot: u32) -> Primitive {
        let id = OCCLUDER_ID_BASE + slot;
        let center = DVec3::from(self.center_in_world);
        let r = self.world_from_local();
        match self.shape {
            OccluderShape::Box { half_extents_cm } => {
                Primitive::cuboid(id, OCCLUDER, center, r, DVec3::from(half_extents_cm))
            }
            OccluderShape::Pole {
                radius_cm,
                half_length_cm,
            } => {
                let half = r * DVec3::new(0.0, 0.0, half_length_cm);
                Primitive::capsule(id, OCCLUDER, center - half, center + half, radius_cm)
            }
        }
    }
}

/// Objects in the room under a light: what a ray from a camera sees.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    pub objects: Vec<Primitive>,
    pub room: Room,
    pub lighting: Lighting,
}

impl Scene {
    /// The nearest surface along the ray among the objects, else the room.
    pub fn first_hit(&self, ray: &Ray) -> Option<Hit> {
        nearest_object_hit(&self.objects, ray, f64::INFINITY).or_else(|| self.room.first_hit(ray))
    }

    /// Is `primitive_id` the first thing hit on the way from `eye_in_world` to
    /// `target_in_world` (a point on or inside that primitive, e.g. a marker's centre)?
    pub fn sees_primitive(&self, eye_in_world: DVec3, target_in_world: DVec3, primitive_id: u32) -> bool {
        let Some(dir) = (target_in_world - eye_in_world).try_normalize() else {
            return false;
        };
        let ray = Ray {
            origin_in_world: eye_in_world,
            dir_in_world: dir,
        };
        self.first_hit(&ray).is_some_and(|h| h.primitive_id == primitive_id)
    }

    /// Share of a sphere's visible disc (centre plus a ring at 60 % of its radius, seen
    /// from `eye_in_world`) whose first hit is `primitive_id`: 1 for a fully visible marker,
    /// about 0.7 when its own rod, seen end-on, crosses its centre, 0 when hidden.
    pub fn visible_fraction(
        &self,
        eye_in_world: DVec3,
        center_in_world: DVec3,
        radius_cm: f64,
        primitive_id: u32,
    ) -> f64 {
        let Some(view) = (center_in_world - eye_in_world).try_normalize() else {
            return 0.0;
        };
        let across = view.any_orthonormal_pair();
        let samples = std::iter::once(DVec3::ZERO).chain((0..VISIBILITY_RING_SAMPLES).map(|k| {
            let angle = std::f64::consts::TAU * f64::from(k) / f64::from(VISIBILITY_RING_SAMPLES);
            (across.0 * angle.cos() + across.1 * angle.sin()) * (VISIBILITY_RING_RADIUS * radius_cm)
        }));
        let mut seen = 0u32;
        for offset in samples {
            if self.sees_primitive(eye_in_world, center_in_world + offset, primitive_id) {
                seen += 1;
            }
        }
        f64::from(seen) / f64::from(VISIBILITY_RING_SAMPLES + 1)
    }

    /// Radiance along the ray (display units, white = 1), black if it escapes the room.
    pub fn radiance(&self, ray: &Ray) -> DVec3 {
        self.first_hit(ray)
            .map_or(DVec3::ZERO, |h| self.lighting.shade(h.albedo_rgb, h.normal_in_world))
    }
}

/// The nearest hit among `objects` closer than `max_distance_cm`.
pub fn nearest_object_hit(objects: &[Primitive], ray: &Ray, max_distance_cm: f64) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    let mut limit = max_distance_cm;
    for p in objects {
        if !p.may_hit(ray, limit) {
            continue;
        }
        if let Some((t, normal)) = p.intersect(ray).filter(|&(t, _)| t < limit) {
            limit = t;
            best = Some(Hit {
                distance_cm: t,
                primitive_id: p.id,
                label: p.material.label,
                normal_in_world: normal,
                albedo_rgb: p.material.albedo_rgb,
            });
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    fn unit_cube_points(half: f64, center: DVec3) -> (Vec<DVec3>, Vec<(usize, usize)>) {
        let points: Vec<DVec3> = (0..8)
            .map(|i| {
                let s = |bit: usize| if i & bit == 0 { -half } else { half };
                center + DVec3::new(s(1), s(2), s(4))
            })
            .collect();
        let mut edges = Vec::new();
        for i in 0..8usize {
            for bit in [1, 2, 4] {
                if i & bit == 0 {
                    edges.push((i, i | bit));
                }
            }
        }
        (points, edges)
    }

    #[test]
    fn person_arms_follow_forward_kinematics_and_ids_are_unique() {
        let shape = PersonShape::default();
        let params = [40.0, 20.0, 10.0, 80.0, 100.0, 5.0, -20.0, 30.0];
        let prims = person_primitives(&shape, &params);
        let ids: HashSet<u32> = prims.iter().map(|p| p.id).collect();
        assert_eq!(ids.len(), prims.len());
        let scene = Scene {
            objects: prims,
            ..Scene::default()
        };
        for side in Side::BOTH {
            let arm = pose::arm_in_world(&shape.skeleton, &shape.placement, &params, side);
            // A ray at the elbow from 1 m out along the elbow's hinge axis (the arm's local
            // Y, outward) meets the upper arm's tangent cone where it ends, at the axial
            // distance rb / cos(phi) from the elbow.
            let out = arm.upper_arm_rotation * (DVec3::Y * side.mirror());
            let eye = arm.elbow_cm + out * 100.0;
            let hit = scene
                .first_hit(&Ray {
                    origin_in_world: eye,
                    dir_in_world: -out,
                })
                .expect("hit");
            assert_eq!(hit.label, Label::Skin);
            let [upper, fore, _] = PersonPart::arm(side);
            assert!(hit.primitive_id == upper.id() || hit.primitive_id == fore.id());
            let [ra, rb] = shape.upper_arm_radii_cm;
            let sin_phi = (ra - rb) / shape.skeleton.upper_arm_cm;
            let expected = 100.0 - rb / (1.0 - sin_phi * sin_phi).sqrt();
            assert!((hit.distance_cm - expected).abs() < 1e-9, "{}", hit.distance_cm);
        }
    }

    #[test]
    fn person_spans_floor_to_head_top() {
        let shape = PersonShape::default();
        let prims = person_primitives(&shape, &[0.0; 8]);
        let lo = prims.iter().map(|p| p.aabb().min_cm.z).fold(f64::INFINITY, f64::min);
        let hi = prims.iter().map(|p| p.aabb().max_cm.z).fold(f64::NEG_INFINITY, f64::max);
        assert!((lo - FLOOR_Z_CM).abs() < 1e-9, "feet on the floor, got {lo}");
        assert!(hi > shape.head_top_cm && hi < shape.head_top_cm + 3.0, "hair just above the head");
        let width = prims
            .iter()
            .filter(|p| p.id == PersonPart::Chest.id())
            .map(|p| p.aabb().max_cm.y - p.aabb().min_cm.y)
            .sum::<f64>();
        assert!((width - 2.0 * shape.chest_half_width_cm).abs() < 1e-9);
    }

    /// The paper's 50 cm cube (corners and edge midpoints) where the built-in target
    /// stands: x, y in [-25, 25], z in [-10, 40].
    fn cube50() -> (Vec<DVec3>, Vec<(usize, usize)>) {
        let (mut points, edges) = unit_cube_points(25.0, DVec3::new(0.0, 0.0, 15.0));
        let mids: Vec<DVec3> = edges.iter().map(|&(i, j)| (points[i] + points[j]) / 2.0).collect();
        points.extend(mids);
        (points, edges)
    }

    #[test]
    fn cube_markers_are_identified_and_visible_from_the_front() {
        let (points, edges) = cube50();
        let prims = cube_frame_primitives(&points, &edges);
        assert_eq!(prims.iter().filter(|p| p.material.label == Label::Rod).count(), 12);
        let scene = Scene {
            objects: prims,
            ..Scene::default()
        };
        let eye = DVec3::new(350.0, 0.0, 20.0);
        let mut centre_seen = 0;
        for (i, &p) in points.iter().enumerate() {
            let fraction = scene.visible_fraction(eye, p, MARKER_RADIUS_CM, marker_primitive_id(i));
            assert!(fraction >= 0.5, "marker {i} at {p}: {fraction}");
            if scene.sees_primitive(eye, p, marker_primitive_id(i)) {
                centre_seen += 1;
            }
        }
        // Only the markers whose own rod points almost at the camera (the four edges along
        // X: their back ends and midpoints, 8 points) have that rod over their centre.
        assert!(centre_seen >= points.len() - 8, "{centre_seen}");
        // The pole stands under the cube: a ray at its middle from the front hits the stand.
        let hit = scene
            .first_hit(&Ray {
                origin_in_world: DVec3::new(350.0, 0.0, -60.0),
                dir_in_world: -DVec3::X,
            })
            .expect("hit");
        assert_eq!(hit.label, Label::Stand);
    }

    #[test]
    fn a_box_occluder_hides_a_marker() {
        let (points, edges) = unit_cube_points(25.0, DVec3::ZERO);
        let mut objects = cube_frame_primitives(&points, &edges);
        let occluder = Occluder {
            center_in_world: [150.0, 25.0, 25.0],
            yaw_deg: 30.0,
            tilt_deg: 0.0,
            shape: OccluderShape::Box {
                half_extents_cm: [5.0, 10.0, 10.0],
            },
        };
        objects.push(occluder.primitive(0));
        let scene = Scene {
            objects,
            ..Scene::default()
        };
        let eye = DVec3::new(350.0, 25.0, 25.0);
        let hidden = points
            .iter()
            .position(|p| (*p - DVec3::new(25.0, 25.0, 25.0)).length() < 1e-9)
            .expect("corner");
        assert!(!scene.sees_primitive(eye, points[hidden], marker_primitive_id(hidden)));
        let hit = scene
            .first_hit(&Ray {
                origin_in_world: eye,
                dir_in_world: -DVec3::X,
            })
            .expect("hit");
        assert_eq!((hit.primitive_id, hit.label), (OCCLUDER_ID_BASE, Label::Occluder));
    }
}
