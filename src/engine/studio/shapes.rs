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

/// Hits closer than this to the ray origin are ignored, so a ray started on a surface does
/// not hit that surface again through rounding (far below any scene detail, 0.7 cm rods).
pub const MIN_HIT_DISTANCE_CM: f64 = 1e-7;

/// Primitive id of the room (walls, floor, ceiling); objects use ids above it.
pub const ROOM_ID: u32 = 0;

/// Relative tolerance under which a round cone's end spheres count as nested (then the
/// shape is just the larger sphere; the tangent cone would be degenerate).
const NESTED_SPHERES_REL: f64 = 1e-9;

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

/// Diffuse reflectance (linear RGB in [0, 1]) and what the surface is.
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
    /// Convex hull of the spheres (a, ra) and (b, rb), `ra >= rb` not required.
    RoundCone {
        a: DVec3,
        axis: DVec3,
        length: f64,
        ra: f64,
        rb: f64,
        sin_phi: f64,
        cos_phi: f64,
    },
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
    pub fn round_cone(id: u32, material: Material, a: DVec3, ra_cm: f64, b: DVec3, rb_cm: f64) -> Self {
        let (ra, rb) = (ra_cm.abs(), rb_cm.abs());
        let aabb = Aabb {
            min_cm: (a - DVec3::splat(ra)).min(b - DVec3::splat(rb)),
            max_cm: (a + DVec3::splat(ra)).max(b + DVec3::splat(rb)),
        };
        let length = (b - a).length();
        let nested = length <= (ra - rb).abs() + NESTED_SPHERES_REL * ra.max(rb).max(1.0);
        let axis = (b - a).try_normalize();
        let Some(axis) = axis.filter(|_| !nested) else {
            let (center, radius) = if ra >= rb { (a, ra) } else { (b, rb) };
            let shape = Shape::Sphere { center, radius };
            return Self::with_bounds(id, material, shape, center, radius, aabb);
        };
        let sin_phi = (ra - rb) / length;
        let cos_phi = (1.0 - sin_phi * sin_phi).max(0.0).sqrt();
        let shape = Shape::RoundCone {
            a,
            axis,
            length,
            ra,
            rb,
            sin_phi,
            cos_phi,
        };
        let bound_radius = length / 2.0 + ra.max(rb);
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
            Shape::RoundCone {
                a,
                axis,
                length,
                ra,
                rb,
                sin_phi,
                cos_phi,
            } => {
                let cone = RoundConeRef {
                    a,
                    axis,
                    length,
                    ra,
                    rb,
                    sin_phi,
                    cos_phi,
                };
                cone.intersect(o, d)
            }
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

/// Borrowed view of a round cone's precomputed values.
struct RoundConeRef {
    a: DVec3,
    axis: DVec3,
    length: f64,
    ra: f64,
    rb: f64,
    sin_phi: f64,
    cos_phi: f64,
}

impl RoundConeRef {
    /// Nearest valid crossing of the three surface patches: the cap of sphere a, the cap of
    /// sphere b and the tangent cone band between them. In an axial half-plane (s along the
    /// axis from a, rho from the axis) the tangent line is `s sin(phi) + rho cos(phi) = ra`
    /// with `sin(phi) = (ra - rb) / length`; it touches sphere a at `s = ra sin(phi)` and
    /// sphere b at `s = length + rb sin(phi)`.
    fn intersect(&self, o: DVec3, d: DVec3) -> Option<(f64, DVec3)> {
        let (sin, cos) = (self.sin_phi, self.cos_phi);
        let s_band_a = self.ra * sin;
        let s_band_b = self.length + self.rb * sin;
        let w0 = o - self.a;
        let s0 = w0.dot(self.axis);
        let k = d.dot(self.axis);
        let mut best: Option<(f64, DVec3)> = None;
        let mut consider = |t: f64, normal: DVec3| {
            if t > MIN_HIT_DISTANCE_CM && best.is_none_or(|(bt, _)| t < bt) {
                best = Some((t, normal));
            }
        };
        // Cone band: cos^2 (|w|^2 - s^2) = (ra - s sin)^2 with w = w0 + t d, s = s0 + t k.
        let q = self.ra - sin * s0;
        let qa = cos * cos - k * k;
        let half_b = cos * cos * (w0.dot(d) - s0 * k) + sin * k * q;
        let c = cos * cos * (w0.length_squared() - s0 * s0) - q * q;
        if let Some(roots) = quadratic_roots(qa, half_b, c) {
            for t in roots {
                let s = s0 + t * k;
                if (s_band_a..=s_band_b).contains(&s) {
                    let radial = (w0 + d * t - self.axis * s).normalize_or_zero();
                    consider(t, (radial * cos + self.axis * sin).normalize_or_zero());
                }
            }
        }
        for (center, radius, is_a) in [(self.a, self.ra, true), (self.a + self.axis * self.length, self.rb, false)] {
            let Some(roots) = sphere_roots(o - center, d, radius) else {
                continue;
            };
            for t in roots {
                let s = (o + d * t - self.a).dot(self.axis);
                let on_cap = if is_a { s <= s_band_a } else { s >= s_band_b };
                if on_cap {
                    consider(t, ((o + d * t - center) / radius).normalize_or_zero());
                }
            }
        }
        best
    }
}

/// Roots of `|oc + t d|^2 = r^2` for a unit `d`, ascending.
fn sphere_roots(oc: DVec3, d: DVec3, radius: f64) -> Option<[f64; 2]> {
    quadratic_roots(1.0, oc.dot(d), oc.length_squared() - radius * radius)
}

/// Real roots of `a t^2 + 2 half_b t + c = 0`, ascending; a tiny `a` falls back to the
/// linear equation (a ray parallel to a cone's side line).
fn quadratic_roots(a: f64, half_b: f64, c: f64) -> Option<[f64; 2]> {
    const LINEAR_A: f64 = 1e-14;
    if a.abs() < LINEAR_A {
        if half_b == 0.0 {
            return None;
        }
        let t = -c / (2.0 * half_b);
        return Some([t, t]);
    }
    let disc = half_b * half_b - a * c;
    if disc < 0.0 {
        return None;
    }
    // The numerically stable form: q = -(half_b + sign(half_b) sqrt(disc)).
    let q = -(half_b + half_b.signum() * disc.sqrt());
    let (t1, t2) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
    Some(if t1 <= t2 { [t1, t2] } else { [t2, t1] })
}

fn first_positive(roots: [f64; 2]) -> Option<f64> {
    roots.into_iter().find(|&t| t > MIN_HIT_DISTANCE_CM)
}

/// Slab test against the box `[lo, hi]` in its own frame: (t, axis, normal sign).
fn slab_hit(o: DVec3, d: DVec3, lo: DVec3, hi: DVec3) -> Option<(f64, usize, f64)> {
    let (mut t_near, mut near_axis, mut near_sign) = (f64::NEG_INFINITY, 0, 0.0);
    let (mut t_far, mut far_axis, mut far_sign) = (f64::INFINITY, 0, 0.0);
    for i in 0..3 {
        if d[i] == 0.0 {
            if o[i] < lo[i] || o[i] > hi[i] {
                return None;
            }
            continue;
        }
        let (t0, t1) = ((lo[i] - o[i]) / d[i], (hi[i] - o[i]) / d[i]);
        // Entering through the face the ray looks at: its normal points against d.
        let (t_in, t_out) = if t0 < t1 { (t0, t1) } else { (t1, t0) };
        let sign = -d[i].signum();
        if t_in > t_near {
            (t_near, near_axis, near_sign) = (t_in, i, sign);
        }
        if t_out < t_far {
            (t_far, far_axis, far_sign) = (t_out, i, -sign);
        }
    }
    if t_near > t_far {
        return None;
    }
    if t_near > MIN_HIT_DISTANCE_CM {
        Some((t_near, near_axis, near_sign))
    } else if t_far > MIN_HIT_DISTANCE_CM && t_far.is_finite() {
        Some((t_far, far_axis, far_sign))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const M: Material = Material::new([0.5, 0.5, 0.5], Label::Skin);

    fn ray(o: [f64; 3], d: [f64; 3]) -> Ray {
        Ray {
            origin_in_world: DVec3::from(o),
            dir_in_world: DVec3::from(d).normalize_or_zero(),
        }
    }

    fn assert_hit(hit: Option<(f64, DVec3)>, t: f64, n: [f64; 3]) {
        let (got_t, got_n) = hit.expect("expected a hit");
        assert_relative_eq!(got_t, t, epsilon = 1e-9);
        let n = DVec3::from(n).normalize_or_zero();
        assert!((got_n - n).length() < 1e-9, "normal {got_n} != {n}");
    }

    #[test]
    fn sphere_front_miss_and_inside() {
        let s = Primitive::sphere(1, M, DVec3::new(10.0, 0.0, 0.0), 2.0);
        assert_hit(s.intersect(&ray([0.0; 3], [1.0, 0.0, 0.0])), 8.0, [-1.0, 0.0, 0.0]);
        assert!(s.intersect(&ray([0.0, 2.1, 0.0], [1.0, 0.0, 0.0])).is_none());
        assert!(s.intersect(&ray([0.0; 3], [-1.0, 0.0, 0.0])).is_none());
        assert_hit(s.intersect(&ray([10.0, 0.0, 0.0], [0.0, 0.0, 1.0])), 2.0, [0.0, 0.0, 1.0]);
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
        assert_hit(e.intersect(&ray([10.0, 0.0, 0.0], [-1.0, 0.0, 0.0])), 8.0, [1.0, 0.0, 0.0]);
        assert_hit(e.intersect(&ray([0.0, -10.0, 0.0], [0.0, 1.0, 0.0])), 9.0, [0.0, -1.0, 0.0]);
        assert_hit(e.intersect(&ray([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])), 3.0, [0.0, 0.0, 1.0]);
        // Off-axis: x^2/4 + z^2/9 = 1 at x = 1 gives z = sqrt(27/4); normal ~ (x/4, 0, z/9).
        let z = (27.0f64 / 4.0).sqrt();
        assert_hit(
            e.intersect(&ray([1.0, 0.0, 10.0], [0.0, 0.0, -1.0])),
            10.0 - z,
            [0.25, 0.0, z / 9.0],
        );
        assert!(e.intersect(&ray([2.01, 0.0, 10.0], [0.0, 0.0, -1.0])).is_none());
        let aabb = e.aabb();
        assert!((aabb.max_cm - DVec3::new(2.0, 1.0, 3.0)).length() < 1e-12);
    }

    /// A round cone from (0,0,0) r 2 to (10,0,0) r 1: sin(phi) = 0.1.
    fn cone() -> Primitive {
        Primitive::round_cone(1, M, DVec3::ZERO, 2.0, DVec3::new(10.0, 0.0, 0.0), 1.0)
    }

    #[test]
    fn round_cone_side_hit_lies_on_the_tangent_line() {
        let c = cone();
        // Straight down at s = 5: the side line s sin + rho cos = 2 gives rho = 1.5 / cos.
        let (sin, cos) = (0.1f64, (1.0f64 - 0.01).sqrt());
        let rho = (2.0 - 5.0 * sin) / cos;
        assert_hit(c.intersect(&ray([5.0, 0.0, 10.0], [0.0, 0.0, -1.0])), 10.0 - rho, [sin, 0.0, cos]);
        // From the side in Y, mirrored.
        assert_hit(c.intersect(&ray([5.0, -10.0, 0.0], [0.0, 1.0, 0.0])), 10.0 - rho, [sin, -cos, 0.0]);
        assert!(c.intersect(&ray([5.0, 0.0, 10.0], [0.0, 1.0, 0.0])).is_none());
    }

    #[test]
    fn round_cone_caps_are_the_end_spheres() {
        let c = cone();
        assert_hit(c.intersect(&ray([-10.0, 0.0, 0.0], [1.0, 0.0, 0.0])), 8.0, [-1.0, 0.0, 0.0]);
        assert_hit(c.intersect(&ray([20.0, 0.0, 0.0], [-1.0, 0.0, 0.0])), 9.0, [1.0, 0.0, 0.0]);
        // Straight down over the centre of sphere a: s = 0 < ra sin = 0.2, so the cap.
        assert_hit(c.intersect(&ray([0.0, 0.0, 10.0], [0.0, 0.0, -1.0])), 8.0, [0.0, 0.0, 1.0]);
        // Beyond sphere b's tip: a miss.
        assert!(c.intersect(&ray([11.01, 0.0, 10.0], [0.0, 0.0, -1.0])).is_none());
        // From inside (on the axis), the exit through the cone band.
        let (sin, cos) = (0.1f64, (1.0f64 - 0.01).sqrt());
        let rho = (2.0 - 5.0 * sin) / cos;
        assert_hit(c.intersect(&ray([5.0, 0.0, 0.0], [0.0, 0.0, 1.0])), rho, [sin, 0.0, cos]);
    }

    #[test]
    fn capsule_and_nested_spheres() {
        let c = Primitive::capsule(1, M, DVec3::ZERO, DVec3::new(0.0, 0.0, 10.0), 1.0);
        assert_hit(c.intersect(&ray([5.0, 0.0, 4.0], [-1.0, 0.0, 0.0])), 4.0, [1.0, 0.0, 0.0]);
        assert_hit(c.intersect(&ray([0.0, 0.0, 20.0], [0.0, 0.0, -1.0])), 9.0, [0.0, 0.0, 1.0]);
        let nested = Primitive::round_cone(1, M, DVec3::ZERO, 3.0, DVec3::X, 1.0);
        assert_hit(nested.intersect(&ray([0.0, 10.0, 0.0], [0.0, -1.0, 0.0])), 7.0, [0.0, 1.0, 0.0]);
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
        let (t, n) = b.intersect(&ray([0.0, 0.1, 0.0], [1.0, 0.0, 0.0])).expect("hit");
        assert_relative_eq!(t, 10.0 - 2f64.sqrt() + 0.1, epsilon = 1e-9);
        assert!((n - DVec3::new(-1.0, 1.0, 0.0).normalize_or_zero()).length() < 1e-9);
        assert_hit(b.intersect(&ray([10.0, 0.0, 0.0], [0.0, 0.0, 1.0])), 2.0, [0.0, 0.0, 1.0]);
        assert!(b.intersect(&ray([0.0, 0.0, 2.5], [1.0, 0.0, 0.0])).is_none());
        let axis_box = Primitive::cuboid(1, M, DVec3::ZERO, DMat3::IDENTITY, DVec3::ONE);
        assert_hit(axis_box.intersect(&ray([0.5, 0.5, 5.0], [0.0, 0.0, -1.0])), 4.0, [0.0, 0.0, 1.0]);
    }

    #[test]
    fn bounding_sphere_test_is_conservative() {
        let c = cone();
        for (o, d) in [([5.0, 0.0, 10.0], [0.0, 0.0, -1.0]), ([-10.0, 0.0, 0.0], [1.0, 0.0, 0.0])] {
            let r = ray(o, d);
            let (t, _) = c.intersect(&r).expect("hit");
            assert!(c.may_hit(&r, t + 1e-6));
        }
        assert!(!c.may_hit(&ray([5.0, 0.0, 10.0], [0.0, 0.0, 1.0]), f64::INFINITY));
    }
}
