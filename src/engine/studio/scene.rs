//! The studio's scene: a person in front of a blue backdrop, the calibration cube on its
//! stand, and moving occluders (paper section 5), built from the analytic primitives of
//! [`super::shapes`] and lit as in [`super::room`].
//!
//! World frame: right-handed, cm, X the person's front, Y the person's left, Z up, origin at
//! the person's waist, floor at z = -100. The person ([`person`]) is smooth TAPERED shapes,
//! not the tracker's elliptic cylinders; its arm joints are exactly the truth's.
//!
//! Primitive ids: [`ROOM_ID`] for the room, `PERSON_ID_BASE + part` for the person,
//! [`marker_primitive_id`] for cube marker i, rods and stand above, occluders from
//! [`OCCLUDER_ID_BASE`]. Every primitive in one frame has its own id.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

pub use super::room::{DirectionalLight, Lighting, Room};
pub use super::shapes::{
    Aabb, Hit, Label, MIN_HIT_DISTANCE_CM, Material, Primitive, ROOM_ID, nearest_hit,
};
use crate::engine::camera::Ray;

pub mod person;

pub use person::{
    HAIR, PERSON_ID_BASE, PersonPart, PersonShape, SHIRT, SHOES, SKIN, TROUSERS, person_primitives,
};

pub const MARKER_ID_BASE: u32 = 10_000;
pub const ROD_ID_BASE: u32 = 20_000;
pub const STAND_ID_BASE: u32 = 30_000;
pub const OCCLUDER_ID_BASE: u32 = 40_000;

/// Height of the floor (the person stands on it, the cube's stand starts there).
pub const FLOOR_Z_CM: f64 = -100.0;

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

/// Primitive id of the marker sphere on reference point `point_index`.
pub fn marker_primitive_id(point_index: usize) -> u32 {
    MARKER_ID_BASE + point_index as u32
}

/// The calibration cube: a wire frame of thin dark rods along `edges` (index pairs into
/// `points_in_world`; out-of-range pairs are skipped), a yellow marker sphere on every
/// reference point, and a stand pole from the floor to the middle of the cube's bottom
/// with arms to the outermost bottom points and a flat foot.
pub fn cube_frame_primitives(
    points_in_world: &[DVec3],
    edges: &[(usize, usize)],
) -> Vec<Primitive> {
    let mut out = Vec::with_capacity(points_in_world.len() + edges.len() + 6);
    for (i, &p) in points_in_world.iter().enumerate() {
        out.push(Primitive::sphere(
            marker_primitive_id(i),
            MARKER,
            p,
            MARKER_RADIUS_CM,
        ));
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
    out.push(Primitive::capsule(
        stand_id,
        STAND,
        foot,
        top,
        STAND_POLE_RADIUS_CM,
    ));
    stand_id += 1;
    out.push(Primitive::cuboid(
        stand_id,
        STAND,
        foot,
        DMat3::IDENTITY,
        STAND_FOOT_HALF_CM,
    ));
    // Arms from the pole's top to the outermost bottom points (a square's corners); not
    // to the others, whose arms would lie along the cube's own edges' sight lines.
    let reach = bottom
        .iter()
        .map(|p| (*p - top).length())
        .fold(0.0, f64::max);
    for &p in &bottom {
        let d = (p - top).length();
        if d > MARKER_RADIUS_CM && d >= reach - CUBE_BOTTOM_TOLERANCE_CM {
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
        nearest_hit(&self.objects, ray, f64::INFINITY).or_else(|| self.room.first_hit(ray))
    }

    /// Is `primitive_id` the first thing hit on the way from `eye_in_world` to
    /// `target_in_world` (a point on or inside that primitive, e.g. a marker's centre)?
    pub fn sees_primitive(
        &self,
        eye_in_world: DVec3,
        target_in_world: DVec3,
        primitive_id: u32,
    ) -> bool {
        let Some(dir) = (target_in_world - eye_in_world).try_normalize() else {
            return false;
        };
        let ray = Ray {
            origin_in_world: eye_in_world,
            dir_in_world: dir,
        };
        self.first_hit(&ray)
            .is_some_and(|h| h.primitive_id == primitive_id)
    }

    /// Share of a sphere's visible disc (centre plus a ring at 60 % of its radius, seen
    /// from `eye_in_world`) whose first hit is `primitive_id`: 1 for a fully visible marker,
    /// 0.5 to 0.7 when its own rod, seen nearly end-on, covers its centre, 0 when hidden.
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
        self.first_hit(ray).map_or(DVec3::ZERO, |h| {
            self.lighting.shade(h.albedo_rgb, h.normal_in_world)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    /// The paper's 50 cm cube (corners and edge midpoints) where the built-in target
    /// stands: x, y in [-25, 25], z in [-10, 40].
    fn cube50() -> (Vec<DVec3>, Vec<(usize, usize)>) {
        let (mut points, edges) = unit_cube_points(25.0, DVec3::new(0.0, 0.0, 15.0));
        let mids: Vec<DVec3> = edges
            .iter()
            .map(|&(i, j)| (points[i] + points[j]) / 2.0)
            .collect();
        points.extend(mids);
        (points, edges)
    }

    #[test]
    fn cube_markers_are_identified_and_visible_from_the_front() {
        let (points, edges) = cube50();
        let prims = cube_frame_primitives(&points, &edges);
        assert_eq!(
            prims
                .iter()
                .filter(|p| p.material.label == Label::Rod)
                .count(),
            12
        );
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
        assert_eq!(centre_seen, points.len() - 8);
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
        assert_eq!(
            (hit.primitive_id, hit.label),
            (OCCLUDER_ID_BASE, Label::Occluder)
        );
    }
}
