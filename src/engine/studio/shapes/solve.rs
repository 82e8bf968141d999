//! Ray equations behind [`super::Primitive`]: quadratic roots, the box slab test and the
//! round cone (tapered capsule) as three surface patches.
//!
//! Rays have unit directions, so a root is a distance in cm; roots at or below
//! [`MIN_HIT_DISTANCE_CM`] are behind the ray (or on its starting surface).

use glam::DVec3;

use super::MIN_HIT_DISTANCE_CM;

/// Relative tolerance under which a round cone's end spheres count as nested (then the
/// shape is just the larger sphere; the tangent cone would be degenerate).
const NESTED_SPHERES_REL: f64 = 1e-9;

/// At most this many bounding spheres per round cone (a limb is 5-8 radii long).
const MAX_BOUND_PIECES: f64 = 8.0;

/// The convex hull of the spheres (a, ra) and (b, rb) with its tangent-cone angle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct RoundCone {
    a: DVec3,
    axis: DVec3,
    length: f64,
    ra: f64,
    rb: f64,
    sin_phi: f64,
    cos_phi: f64,
}

impl RoundCone {
    /// `None` when one sphere holds the other (no tangent cone; the hull is a sphere).
    pub(super) fn new(a: DVec3, ra: f64, b: DVec3, rb: f64) -> Option<Self> {
        let length = (b - a).length();
        if length <= (ra - rb).abs() + NESTED_SPHERES_REL * ra.max(rb).max(1.0) {
            return None;
        }
        let axis = (b - a).try_normalize()?;
        let sin_phi = (ra - rb) / length;
        Some(Self {
            a,
            axis,
            length,
            ra,
            rb,
            sin_phi,
            cos_phi: (1.0 - sin_phi * sin_phi).max(0.0).sqrt(),
        })
    }

    /// Spheres covering the hull, pieces about as long as the cone is thick. The hull lies
    /// in the union of spheres along the axis whose radius goes linearly from ra to rb, so
    /// a piece [s0, s1] fits in a sphere of radius (s1 - s0) / 2 + max(r(s0), r(s1)).
    pub(super) fn for_each_bounding_sphere(&self, mut f: impl FnMut(DVec3, f64)) {
        let (ra, rb, length) = (self.ra, self.rb, self.length);
        let pieces = (length / (2.0 * ra.max(rb)).max(f64::MIN_POSITIVE)).ceil();
        let pieces = pieces.clamp(1.0, MAX_BOUND_PIECES);
        let step = length / pieces;
        let radius_at = |s: f64| ra + (rb - ra) * (s / length);
        for k in 0..pieces as usize {
            let (s0, s1) = (step * k as f64, step * (k + 1) as f64);
            let center = self.a + self.axis * ((s0 + s1) / 2.0);
            f(center, step / 2.0 + radius_at(s0).max(radius_at(s1)));
        }
    }

    /// Nearest valid crossing of the three surface patches: the cap of sphere a, the cap of
    /// sphere b and the tangent cone band between them. In an axial half-plane (s along the
    /// axis from a, rho from the axis) the tangent line is `s sin(phi) + rho cos(phi) = ra`
    /// with `sin(phi) = (ra - rb) / length`; it touches sphere a at `s = ra sin(phi)` and
    /// sphere b at `s = length + rb sin(phi)`.
    pub(super) fn intersect(&self, o: DVec3, d: DVec3) -> Option<(f64, DVec3)> {
        let (sin, cos) = (self.sin_phi, self.cos_phi);
        let s_band_a = self.ra * sin;
        let s_band_b = self.length + self.rb * sin;
        let w0 = o - self.a;
        // Quick reject: the hull lies inside the infinite cylinder of the larger radius, so
        // a ray whose line passes farther than that from the axis misses.
        let across = d.cross(self.axis);
        let r_max = self.ra.max(self.rb);
        let gap = w0.dot(across);
        if gap * gap > r_max * r_max * across.length_squared() {
            return None;
        }
        // Axial coordinate along the ray: s(t) = s0 + t k.
        let s0 = w0.dot(self.axis);
        let k = d.dot(self.axis);
        let mut best = (f64::INFINITY, Patch::Band);
        // Roots come ascending, so the first valid root of a patch is its nearest.
        let mut take = |roots: [f64; 2], patch: Patch, on_patch: &dyn Fn(f64) -> bool| {
            if let Some(t) = roots
                .into_iter()
                .find(|&t| t > MIN_HIT_DISTANCE_CM && on_patch(s0 + t * k))
                && t < best.0
            {
                best = (t, patch);
            }
        };
        // Cone band: cos^2 (|w|^2 - s^2) = (ra - s sin)^2 with w = w0 + t d.
        let q = self.ra - sin * s0;
        let qa = cos * cos - k * k;
        let half_b = cos * cos * (w0.dot(d) - s0 * k) + sin * k * q;
        let c = cos * cos * (w0.length_squared() - s0 * s0) - q * q;
        if let Some(roots) = quadratic_roots(qa, half_b, c) {
            take(roots, Patch::Band, &|s| (s_band_a..=s_band_b).contains(&s));
        }
        if let Some(roots) = sphere_roots(w0, d, self.ra) {
            take(roots, Patch::CapA, &|s| s <= s_band_a);
        }
        let b = self.a + self.axis * self.length;
        if let Some(roots) = sphere_roots(o - b, d, self.rb) {
            take(roots, Patch::CapB, &|s| s >= s_band_b);
        }
        let (t, patch) = best;
        if !t.is_finite() {
            return None;
        }
        let p = o + d * t;
        let normal = match patch {
            Patch::Band => {
                let radial = (p - self.a - self.axis * (s0 + t * k)).normalize_or_zero();
                radial * cos + self.axis * sin
            }
            Patch::CapA => (p - self.a) / self.ra,
            Patch::CapB => (p - b) / self.rb,
        };
        Some((t, normal.normalize_or_zero()))
    }
}

/// The surface patch of a round cone a ray crosses.
#[derive(Clone, Copy)]
enum Patch {
    Band,
    CapA,
    CapB,
}

/// Roots of `|oc + t d|^2 = r^2` for a unit `d`, ascending.
pub(super) fn sphere_roots(oc: DVec3, d: DVec3, radius: f64) -> Option<[f64; 2]> {
    quadratic_roots(1.0, oc.dot(d), oc.length_squared() - radius * radius)
}

/// Real roots of `a t^2 + 2 half_b t + c = 0`, ascending; a tiny `a` falls back to the
/// linear equation (a ray parallel to a cone's side line).
pub(super) fn quadratic_roots(a: f64, half_b: f64, c: f64) -> Option<[f64; 2]> {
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

pub(super) fn first_positive(roots: [f64; 2]) -> Option<f64> {
    roots.into_iter().find(|&t| t > MIN_HIT_DISTANCE_CM)
}

/// Slab test against the box `[lo, hi]` in its own frame: (t, axis, normal sign).
pub(super) fn slab_hit(o: DVec3, d: DVec3, lo: DVec3, hi: DVec3) -> Option<(f64, usize, f64)> {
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
    use super::super::Primitive;
    use super::super::tests::{M, assert_hit, ray};
    use super::*;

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
        assert_hit(
            c.intersect(&ray([5.0, 0.0, 10.0], [0.0, 0.0, -1.0])),
            10.0 - rho,
            [sin, 0.0, cos],
        );
        // From the side in Y, mirrored.
        assert_hit(
            c.intersect(&ray([5.0, -10.0, 0.0], [0.0, 1.0, 0.0])),
            10.0 - rho,
            [sin, -cos, 0.0],
        );
        assert!(
            c.intersect(&ray([5.0, 0.0, 10.0], [0.0, 1.0, 0.0]))
                .is_none()
        );
    }

    #[test]
    fn round_cone_caps_are_the_end_spheres() {
        let c = cone();
        assert_hit(
            c.intersect(&ray([-10.0, 0.0, 0.0], [1.0, 0.0, 0.0])),
            8.0,
            [-1.0, 0.0, 0.0],
        );
        assert_hit(
            c.intersect(&ray([20.0, 0.0, 0.0], [-1.0, 0.0, 0.0])),
            9.0,
            [1.0, 0.0, 0.0],
        );
        // Straight down over the centre of sphere a: s = 0 < ra sin = 0.2, so the cap.
        assert_hit(
            c.intersect(&ray([0.0, 0.0, 10.0], [0.0, 0.0, -1.0])),
            8.0,
            [0.0, 0.0, 1.0],
        );
        // Beyond sphere b's tip: a miss.
        assert!(
            c.intersect(&ray([11.01, 0.0, 10.0], [0.0, 0.0, -1.0]))
                .is_none()
        );
        // From inside (on the axis), the exit through the cone band.
        let (sin, cos) = (0.1f64, (1.0f64 - 0.01).sqrt());
        let rho = (2.0 - 5.0 * sin) / cos;
        assert_hit(
            c.intersect(&ray([5.0, 0.0, 0.0], [0.0, 0.0, 1.0])),
            rho,
            [sin, 0.0, cos],
        );
    }

    #[test]
    fn quadratic_roots_are_sorted_and_fall_back_to_linear() {
        assert_eq!(quadratic_roots(1.0, 0.0, -4.0), Some([-2.0, 2.0]));
        assert_eq!(quadratic_roots(1.0, 0.0, 4.0), None);
        // 2 * 2 t - 8 = 0 with a = 0: t = 2.
        assert_eq!(quadratic_roots(0.0, 2.0, -8.0), Some([2.0, 2.0]));
        assert!(RoundCone::new(DVec3::ZERO, 3.0, DVec3::X, 1.0).is_none());
    }
}
