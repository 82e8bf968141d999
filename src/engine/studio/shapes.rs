//! Analytic primitives of the synthetic studio: spheres, ellipsoids, round cones (tapered
//! capsules) and boxes, each with exact ray intersection and outward normals.
//!
//! Conventions: world frame (right-handed, cm, X the person's front, Y the person's left,
//! Z up). A ray's direction must have unit length (as [`Ray`] promises), so a hit's
//! parameter is its distance in cm. A ray that starts inside a primitive hits its surface on
//! the way out; the normal is always the outward one.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use crate::engine::camera::Ray;

mod solve;

use solve::{RoundCone, first_positive, quadratic_roots, slab_hit, sphere_roots};

/// Hits closer than this to the ray origin are ignored, so a ray started on a surface does
/// not hit that surface again through rounding (far below any scene detail, 0.7 cm rods).
pub const MIN_HIT_DISTANCE_CM: f64 = 1e-7;

/// Primitive id of the room (walls, floor, ceiling); objects use ids above it.
pub const ROOM_ID: u32 = 0;

/// What a surface is, for truth masks and label buffers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Label {
    /// The room: blue walls, floor and ceiling.
    #[default]
    Background,
    Skin,
    Shirt,
    Trousers,
    Hair,
    Shoes,
    Occluder,
    /// The calibration cube's edge rods.
    Rod,
    /// The calibration cube's reference-point spheres.
    Marker,
    /// The pole and foot that hold the calibration cube.
    Stand,
}

impl Label {
    /// Is this surface part of the person (what a perfect silhouette would contain)?
    pub fn is_person(self) -> bool {
        matches!(
            self,
            Label::Skin | Label::Shirt | Label::Trousers | Label::Hair | Label::Shoes
        )
    }
}

/// Diffuse reflectance (RGB in [0, 1]; under unit irradiance 1.0 is level 255) and what the
/// surface is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    pub albedo_rgb: [f64; 3],
    pub label: Label,
}

impl Material {
    pub const fn new(albedo_rgb: [f64; 3], label: Label) -> Self {
        Self { albedo_rgb, label }
    }
}

/// The nearest surface along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub distance_cm: f64,
    pub primitive_id: u32,
    pub label: Label,
    /// Outward unit normal at the hit point.
    pub normal_in_world: DVec3,
    pub albedo_rgb: [f64; 3],
}

/// An axis-aligned box in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min_cm: DVec3,
    pub max_cm: DVec3,
}

impl Aabb {
    pub fn corners(&self) -> [DVec3; 8] {
        let (a, b) = (self.min_cm, self.max_cm);
        std::array::from_fn(|i| {
            DVec3::new(
                if i & 1 == 0 { a.x } else { b.x },
                if i & 2 == 0 { a.y } else { b.y },
                if i & 4 == 0 { a.z } else { b.z },
            )
        })
    }

    pub fn contains(&self, p: DVec3) -> bool {
        p.cmpge(self.min_cm).all() && p.cmple(self.max_cm).all()
    }
}

/// The geometry with everything a ray test needs precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Shape {
    Sphere {
        center: DVec3,
        radius: f64,
    },
    /// `local = local_from_world * (p - center)` maps the ellipsoid to the unit sphere.
    Ellipsoid {
        center: DVec3,
        local_from_world: DMat3,
    },
    /// Convex hull of two spheres.
    RoundCone(RoundCone),
    Cuboid {
        center: DVec3,
        world_from_local: DMat3,
        half_extents: DVec3,
    },
}

/// One analytic primitive with its material and id.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Primitive {
    pub id: u32,
    pub material: Material,
    shape: Shape,
    bound_center: DVec3,
    bound_radius: f64,
    aabb: Aabb,
}

impl Primitive {
    pub fn sphere(id: u32, material: Material, center: DVec3, radius_cm: f64) -> Self {
        let r = radius_cm.abs();
        let shape = Shape::Sphere { center, radius: r };
        let aabb = Aabb {
            min_cm: center - DVec3::splat(r),
            max_cm: center + DVec3::splat(r),
        };
        Self::with_bounds(id, material, shape, center, r, aabb)
    }

    /// An ellipsoid with semi-axes `radii_cm` along the columns of `world_from_local`
    /// (a rotation).
    pub fn ellipsoid(
        id: u32,
        material: Material,
        center: DVec3,
        world_from_local: DMat3,
        radii_cm: DVec3,
    ) -> Self {
        let radii = radii_cm.abs().max(DVec3::splat(f64::MIN_POSITIVE));
        let local_from_world = DMat3::from_diagonal(radii.recip()) * world_from_local.transpose();
        // Exact AABB: half extent along world axis i is |row i of (R diag(radii))|.
        let scaled = world_from_local * DMat3::from_diagonal(radii);
        let rows = scaled.transpose();
        let half = DVec3::new(
            rows.x_axis.length(),
            rows.y_axis.length(),
            rows.z_axis.length(),
        );
        let shape = Shape::Ellipsoid {
            center,
            local_from_world,
        };
        let aabb = Aabb {
            min_cm: center - half,
            max_cm: center + half,
        };
        Self::with_bounds(id, material, shape, center, radii.max_element(), aabb)
    }

    /// The convex hull of the spheres (a, ra) and (b, rb): a tapered capsule.
    pub fn round_cone(
        id: u32,
        material: Material,
        a: DVec3,
        ra_cm: f64,
        b: DVec3,
        rb_cm: f64,
    ) -> Self {
        let (ra, rb) = (ra_cm.abs(), rb_cm.abs());
        let aabb = Aabb {
            min_cm: (a - DVec3::splat(ra)).min(b - DVec3::splat(rb)),
            max_cm: (a + DVec3::splat(ra)).max(b + DVec3::splat(rb)),
        };
        let Some(cone) = RoundCone::new(a, ra, b, rb) else {
            // One end sphere holds the other: the hull is the larger sphere.
            let (center, radius) = if ra >= rb { (a, ra) } else { (b, rb) };
            let shape = Shape::Sphere { center, radius };
            return Self::with_bounds(id, material, shape, center, radius, aabb);
        };
        let bound_radius = (b - a).length() / 2.0 + ra.max(rb);
        let shape = Shape::RoundCone(cone);
        Self::with_bounds(id, material, shape, (a + b) / 2.0, bound_radius, aabb)
    }

    /// A capsule: a round cone with equal end radii.
    pub fn capsule(id: u32, material: Material, a: DVec3, b: DVec3, radius_cm: f64) -> Self {
        Self::round_cone(id, material, a, radius_cm, b, radius_cm)
    }

    /// A box with half sizes `half_extents_cm` along the columns of `world_from_local`.
    pub fn cuboid(
        id: u32,
        material: Material,
        center: DVec3,
        world_from_local: DMat3,
        half_extents_cm: DVec3,
    ) -> Self {
        let half_extents = half_extents_cm.abs();
        let r = world_from_local;
        let half = DVec3::new(
            r.row(0).abs().dot(half_extents),
            r.row(1).abs().dot(half_extents),
            r.row(2).abs().dot(half_extents),
        );
        let shape = Shape::Cuboid {
            center,
            world_from_local,
            half_extents,
        };
        let aabb = Aabb {
            min_cm: center - half,
            max_cm: center + half,
        };
        Self::with_bounds(id, material, shape, center, half_extents.length(), aabb)
    }

    fn with_bounds(
        id: u32,
        material: Material,
        shape: Shape,
        bound_center: DVec3,
        bound_radius: f64,
        aabb: Aabb,
    ) -> Self {
        Self {
            id,
            material,
            shape,
            bound_center,
            bound_radius,
            aabb,
        }
    }

    /// The world AABB (exact for spheres, ellipsoids and boxes, conservative for cones).
    pub fn aabb(&self) -> Aabb {
        self.aabb
    }

    /// Spheres that together contain the primitive, tighter than one bounding sphere for
    /// long round cones (split into pieces about as long as they are thick). Calls `f` with
    /// (centre, radius) for each.
    pub fn for_each_bounding_sphere(&self, mut f: impl FnMut(DVec3, f64)) {
        match &self.shape {
            Shape::RoundCone(cone) => cone.for_each_bounding_sphere(&mut f),
            _ => f(self.bound_center, self.bound_radius),
        }
    }

    /// Could this primitive be hit closer than `max_distance_cm`? A cheap bounding-sphere test.
    #[inline]
    pub fn may_hit(&self, ray: &Ray, max_distance_cm: f64) -> bool {
        let oc = ray.origin_in_world - self.bound_center;
        let b = oc.dot(ray.dir_in_world);
        let c = oc.length_squared() - self.bound_radius * self.bound_radius;
        if c > 0.0 && b > 0.0 {
            return false;
        }
        let disc = b * b - c;
        disc >= 0.0 && -b - disc.sqrt() < max_distance_cm
    }

    /// The first surface crossing along the ray: (distance in cm, outward unit normal).
    pub fn intersect(&self, ray: &Ray) -> Option<(f64, DVec3)> {
        let (o, d) = (ray.origin_in_world, ray.dir_in_world);
        match self.shape {
            Shape::Sphere { center, radius } => {
                let t = sphere_roots(o - center, d, radius).and_then(first_positive)?;
                Some((t, ((o + d * t - center) / radius).normalize_or_zero()))
            }
            Shape::Ellipsoid {
                center,
                local_from_world,
            } => {
                let lo = local_from_world * (o - center);
                let ld = local_from_world * d;
                let a = ld.length_squared();
                let half_b = lo.dot(ld);
                let c = lo.length_squared() - 1.0;
                let t = quadratic_roots(a, half_b, c).and_then(first_positive)?;
                let normal = local_from_world.transpose() * (lo + ld * t);
                Some((t, normal.normalize_or_zero()))
            }
            Shape::RoundCone(cone) => cone.intersect(o, d),
            Shape::Cuboid {
                center,
                world_from_local,
                half_extents,
            } => {
                let local_from_world = world_from_local.transpose();
                let lo = local_from_world * (o - center);
                let ld = local_from_world * d;
                let (t, axis, sign) = slab_hit(lo, ld, -half_extents, half_extents)?;
                let normal = world_from_local.col(axis) * sign;
                Some((t, normal))
            }
        }
    }
}

/// The nearest hit among `objects` closer than `max_distance_cm` (bounding spheres first).
pub fn nearest_hit<'a>(
    objects: impl IntoIterator<Item = &'a Primitive>,
    ray: &Ray,
    max_distance_cm: f64,
) -> Option<Hit> {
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
    use approx::assert_relative_eq;

    pub(super) const M: Material = Material::new([0.5, 0.5, 0.5], Label::Skin);

    pub(super) fn ray(o: [f64; 3], d: [f64; 3]) -> Ray {
        Ray {
            origin_in_world: DVec3::from(o),
            dir_in_world: DVec3::from(d).normalize_or_zero(),
        }
    }

    pub(super) fn assert_hit(hit: Option<(f64, DVec3)>, t: f64, n: [f64; 3]) {
        let (got_t, got_n) = hit.expect("expected a hit");
        assert_relative_eq!(got_t, t, epsilon = 1e-9);
        let n = DVec3::from(n).normalize_or_zero();
        assert!((got_n - n).length() < 1e-9, "normal {got_n} != {n}");
    }

    #[test]
    fn sphere_front_miss_and_inside() {
        let s = Primitive::sphere(1, M, DVec3::new(10.0, 0.0, 0.0), 2.0);
        assert_hit(
            s.intersect(&ray([0.0; 3], [1.0, 0.0, 0.0])),
            8.0,
            [-1.0, 0.0, 0.0],
        );
        assert!(
            s.intersect(&ray([0.0, 2.1, 0.0], [1.0, 0.0, 0.0]))
                .is_none()
        );
        assert!(s.intersect(&ray([0.0; 3], [-1.0, 0.0, 0.0])).is_none());
        assert_hit(
            s.intersect(&ray([10.0, 0.0, 0.0], [0.0, 0.0, 1.0])),
            2.0,
            [0.0, 0.0, 1.0],
        );
    }

    #[test]
    fn rotated_ellipsoid_matches_hand_computation() {
        // Radii (1, 2, 3) in a frame turned 90 deg about Z: the long 2 cm axis lies along X.
        let e = Primitive::ellipsoid(
            1,
            M,
            DVec3::ZERO,
            DMat3::from_rotation_z(std::f64::consts::FRAC_PI_2),
            DVec3::new(1.0, 2.0, 3.0),
        );
        assert_hit(
            e.intersect(&ray([10.0, 0.0, 0.0], [-1.0, 0.0, 0.0])),
            8.0,
            [1.0, 0.0, 0.0],
        );
        assert_hit(
            e.intersect(&ray([0.0, -10.0, 0.0], [0.0, 1.0, 0.0])),
            9.0,
            [0.0, -1.0, 0.0],
        );
        assert_hit(
            e.intersect(&ray([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])),
            3.0,
            [0.0, 0.0, 1.0],
        );
        // Off-axis: x^2/4 + z^2/9 = 1 at x = 1 gives z = sqrt(27/4); normal ~ (x/4, 0, z/9).
        let z = (27.0f64 / 4.0).sqrt();
        assert_hit(
            e.intersect(&ray([1.0, 0.0, 10.0], [0.0, 0.0, -1.0])),
            10.0 - z,
            [0.25, 0.0, z / 9.0],
        );
        assert!(
            e.intersect(&ray([2.01, 0.0, 10.0], [0.0, 0.0, -1.0]))
                .is_none()
        );
        let aabb = e.aabb();
        assert!((aabb.max_cm - DVec3::new(2.0, 1.0, 3.0)).length() < 1e-12);
    }

    #[test]
    fn capsule_and_nested_spheres() {
        let c = Primitive::capsule(1, M, DVec3::ZERO, DVec3::new(0.0, 0.0, 10.0), 1.0);
        assert_hit(
            c.intersect(&ray([5.0, 0.0, 4.0], [-1.0, 0.0, 0.0])),
            4.0,
            [1.0, 0.0, 0.0],
        );
        assert_hit(
            c.intersect(&ray([0.0, 0.0, 20.0], [0.0, 0.0, -1.0])),
            9.0,
            [0.0, 0.0, 1.0],
        );
        let nested = Primitive::round_cone(1, M, DVec3::ZERO, 3.0, DVec3::X, 1.0);
        assert_hit(
            nested.intersect(&ray([0.0, 10.0, 0.0], [0.0, -1.0, 0.0])),
            7.0,
            [0.0, 1.0, 0.0],
        );
    }

    #[test]
    fn rotated_box_front_inside_and_miss() {
        let b = Primitive::cuboid(
            1,
            M,
            DVec3::new(10.0, 0.0, 0.0),
            DMat3::from_rotation_z(std::f64::consts::FRAC_PI_4),
            DVec3::new(1.0, 1.0, 2.0),
        );
        // Along X the turned square shows its corner at 10 - sqrt 2; on the face next to it
        // (at y = 0.1) the normal is the face normal (-1, -1, 0)/sqrt 2 or (-1, 1, 0)/sqrt 2.
        let (t, n) = b
            .intersect(&ray([0.0, 0.1, 0.0], [1.0, 0.0, 0.0]))
            .expect("hit");
        assert_relative_eq!(t, 10.0 - 2f64.sqrt() + 0.1, epsilon = 1e-9);
        assert!((n - DVec3::new(-1.0, 1.0, 0.0).normalize_or_zero()).length() < 1e-9);
        assert_hit(
            b.intersect(&ray([10.0, 0.0, 0.0], [0.0, 0.0, 1.0])),
            2.0,
            [0.0, 0.0, 1.0],
        );
        assert!(
            b.intersect(&ray([0.0, 0.0, 2.5], [1.0, 0.0, 0.0]))
                .is_none()
        );
        let axis_box = Primitive::cuboid(1, M, DVec3::ZERO, DMat3::IDENTITY, DVec3::ONE);
        assert_hit(
            axis_box.intersect(&ray([0.5, 0.5, 5.0], [0.0, 0.0, -1.0])),
            4.0,
            [0.0, 0.0, 1.0],
        );
    }

    #[test]
    fn bounding_sphere_test_is_conservative() {
        let c = Primitive::round_cone(1, M, DVec3::ZERO, 2.0, DVec3::new(10.0, 0.0, 0.0), 1.0);
        for (o, d) in [
            ([5.0, 0.0, 10.0], [0.0, 0.0, -1.0]),
            ([-10.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ] {
            let r = ray(o, d);
            let (t, _) = c.intersect(&r).expect("hit");
            assert!(c.may_hit(&r, t + 1e-6));
        }
        assert!(!c.may_hit(&ray([5.0, 0.0, 10.0], [0.0, 0.0, 1.0]), f64::INFINITY));
        // The piecewise spheres cover the hull: sample surface points of the round cone.
        let mut spheres = Vec::new();
        c.for_each_bounding_sphere(|center, r| spheres.push((center, r)));
        assert!(spheres.len() > 1);
        for k in 0..=40 {
            let x = -2.0 + 13.0 * f64::from(k) / 40.0;
            if let Some((t, _)) = c.intersect(&ray([x, 0.0, 10.0], [0.0, 0.0, -1.0])) {
                let p = DVec3::new(x, 0.0, 10.0 - t);
                assert!(
                    spheres.iter().any(|&(s, r)| (p - s).length() <= r + 1e-9),
                    "{p}"
                );
            }
        }
    }
}
