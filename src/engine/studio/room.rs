//! The studio's room and light: a blue box room seen from inside and diffuse lighting.
//!
//! The room is an axis-aligned box (world frame, cm, Z up, floor at z = -100) intersected
//! analytically as six planes. Its walls are a keying blue with a smooth, deterministic
//! low-frequency variation in brightness and a little in hue (as a real painted or draped
//! backdrop under uneven light), so background subtraction is not trivially exact. The floor
//! is a slightly different blue-grey.
//!
//! Light is ordinary diffuse studio light: ambient plus a key and a fill directional light
//! with "wrapped" Lambert falloff (soft terminators, as from large soft boxes). No shadows.
//! Radiance is in display units: 1.0 is the white level (8-bit 255).

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::shapes::{Hit, Label, ROOM_ID};
use crate::engine::camera::Ray;

/// A directional light: direction towards the light (need not be unit) and intensity.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DirectionalLight {
    pub towards_light_in_world: [f64; 3],
    pub intensity: f64,
}

/// Ambient plus two soft directional lights, times a gain.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lighting {
    /// Overall multiplier (a lighting-change disturbance scales it).
    pub gain: f64,
    /// Light arriving from everywhere (bounce light in a small room).
    pub ambient: f64,
    pub key: DirectionalLight,
    pub fill: DirectionalLight,
    /// Lambert wrap in [0, 1): 0 is plain Lambert, larger softens the falloff to the back.
    pub wrap: f64,
}

impl Default for Lighting {
    /// Key light high in front-left of the person, weaker fill from front-right; a surface
    /// facing the key reaches about 0.9 of white, so skin and markers stay below clipping.
    fn default() -> Self {
        Self {
            gain: 1.0,
            ambient: 0.38,
            key: DirectionalLight {
                towards_light_in_world: [0.7, 0.35, 0.6],
                intensity: 0.45,
            },
            fill: DirectionalLight {
                towards_light_in_world: [0.5, -0.75, 0.25],
                intensity: 0.18,
            },
            wrap: 0.3,
        }
    }
}

impl Lighting {
    /// Radiance of a diffuse surface with this albedo and outward unit normal.
    pub fn shade(&self, albedo_rgb: [f64; 3], normal_in_world: DVec3) -> DVec3 {
        self.prepare().shade(albedo_rgb, normal_in_world)
    }

    /// The same light with unit directions and folded constants, for shading many points.
    pub fn prepare(&self) -> PreparedLighting {
        let light = |l: &DirectionalLight| {
            let dir = DVec3::from(l.towards_light_in_world).normalize_or_zero();
            (dir, l.intensity * self.gain / (1.0 + self.wrap))
        };
        PreparedLighting {
            ambient: self.ambient * self.gain,
            key: light(&self.key),
            fill: light(&self.fill),
            wrap: self.wrap,
        }
    }
}

/// [`Lighting`] ready to shade: unit light directions, gain and wrap folded in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreparedLighting {
    ambient: f64,
    key: (DVec3, f64),
    fill: (DVec3, f64),
    wrap: f64,
}

impl PreparedLighting {
    /// Radiance of a diffuse surface with this albedo and outward unit normal.
    #[inline]
    pub fn shade(&self, albedo_rgb: [f64; 3], normal_in_world: DVec3) -> DVec3 {
        let wrapped =
            |(dir, scale): (DVec3, f64)| scale * (normal_in_world.dot(dir) + self.wrap).max(0.0);
        DVec3::from(albedo_rgb) * (self.ambient + wrapped(self.key) + wrapped(self.fill))
    }
}

/// The box room with its colours.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Room {
    pub min_cm: [f64; 3],
    pub max_cm: [f64; 3],
    pub wall_albedo_rgb: [f64; 3],
    pub floor_albedo_rgb: [f64; 3],
    /// Relative brightness variation over walls and floor (a fraction, e.g. 0.09 = +-9 %).
    pub brightness_variation: f64,
    /// Relative red/green shift of the hue variation (a fraction).
    pub hue_variation: f64,
}

impl Default for Room {
    /// 7 m deep (2.5 m behind the person, 4.5 m in front for the cameras), 7 m wide, 3.3 m
    /// high; walls a saturated keying blue, floor a duller blue-grey; +-9 % brightness and
    /// +-4 % hue variation (enough that a single-colour key leaves errors).
    fn default() -> Self {
        Self {
            min_cm: [-250.0, -350.0, -100.0],
            max_cm: [450.0, 350.0, 230.0],
            wall_albedo_rgb: [0.10, 0.24, 0.78],
            floor_albedo_rgb: [0.26, 0.33, 0.52],
            brightness_variation: 0.09,
            hue_variation: 0.04,
        }
    }
}

/// Wavelengths (cm) of the variation patterns: much longer than any body part (~10 cm), so
/// the backdrop is smooth at the scale of a silhouette edge.
const VARIATION_WAVELENGTHS_CM: [f64; 4] = [83.0, 57.0, 121.0, 139.0];

impl Room {
    /// The room surface seen along the ray: the far side of the box (from inside that is
    /// the only crossing; from outside the near walls are see-through).
    pub fn first_hit(&self, ray: &Ray) -> Option<Hit> {
        let (o, d) = (ray.origin_in_world, ray.dir_in_world);
        let (lo, hi) = (DVec3::from(self.min_cm), DVec3::from(self.max_cm));
        let mut t_far = f64::INFINITY;
        let mut t_near = f64::NEG_INFINITY;
        let mut face = (0, 0.0);
        for i in 0..3 {
            if d[i] == 0.0 {
                if o[i] < lo[i] || o[i] > hi[i] {
                    return None;
                }
                continue;
            }
            let (t_lo, t_hi) = ((lo[i] - o[i]) / d[i], (hi[i] - o[i]) / d[i]);
            // Leaving through the high plane (d > 0) the inward normal points down the axis.
            let (t_out, t_in, inward) = if d[i] > 0.0 {
                (t_hi, t_lo, -1.0)
            } else {
                (t_lo, t_hi, 1.0)
            };
            t_near = t_near.max(t_in);
            if t_out < t_far {
                t_far = t_out;
                face = (i, inward);
            }
        }
        if !(t_far > 0.0 && t_far.is_finite() && t_near <= t_far) {
            return None;
        }
        let mut normal = DVec3::ZERO;
        normal[face.0] = face.1;
        let point = o + d * t_far;
        Some(Hit {
            distance_cm: t_far,
            primitive_id: ROOM_ID,
            label: Label::Background,
            normal_in_world: normal,
            albedo_rgb: self.albedo_at(point, face.0, face.1 > 0.0),
        })
    }

    /// Albedo of the room surface at a point on the face with normal along `axis`
    /// (`low_side`: the face at the minimum of that axis).
    fn albedo_at(&self, point: DVec3, axis: usize, low_side: bool) -> [f64; 3] {
        let is_floor = axis == 2 && low_side;
        let base = if is_floor {
            self.floor_albedo_rgb
        } else {
            self.wall_albedo_rgb
        };
        // In-plane coordinates and a per-face phase, so neighbouring faces differ.
        let (u, v) = match axis {
            0 => (point.y, point.z),
            1 => (point.x, point.z),
            _ => (point.x, point.y),
        };
        let phase = (axis * 2 + usize::from(low_side)) as f64 * 1.7;
        let [w0, w1, w2, w3] = VARIATION_WAVELENGTHS_CM;
        let brightness = 0.6 * (u / w0 + phase).sin() * (v / w1 + 0.5 * phase).sin()
            + 0.4 * ((0.6 * u - 0.8 * v) / w2 + 2.0 + phase).sin();
        let hue = (u / w3 + 1.0 + phase).sin() * (v / w0 - phase).cos();
        let b = 1.0 + self.brightness_variation * brightness;
        let h = self.hue_variation * hue;
        [
            base[0] * b * (1.0 - h),
            base[1] * b * (1.0 + h),
            base[2] * b,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn ray(o: [f64; 3], d: [f64; 3]) -> Ray {
        Ray {
            origin_in_world: DVec3::from(o),
            dir_in_world: DVec3::from(d).normalize_or_zero(),
        }
    }

    #[test]
    fn rays_from_inside_hit_the_right_wall_with_inward_normals() {
        let room = Room::default();
        let back = room
            .first_hit(&ray([350.0, 0.0, 20.0], [-1.0, 0.0, 0.0]))
            .expect("hit");
        assert_relative_eq!(back.distance_cm, 600.0, epsilon = 1e-9);
        assert_eq!(back.normal_in_world, DVec3::X);
        assert_eq!(back.label, Label::Background);
        let floor = room
            .first_hit(&ray([0.0, 0.0, 20.0], [0.0, 0.0, -1.0]))
            .expect("hit");
        assert_relative_eq!(floor.distance_cm, 120.0, epsilon = 1e-9);
        assert_eq!(floor.normal_in_world, DVec3::Z);
        assert!(
            floor.albedo_rgb[2] < back.albedo_rgb[2],
            "floor is duller than the walls"
        );
        let side = room
            .first_hit(&ray([0.0, 0.0, 0.0], [0.0, 1.0, 1e-3]))
            .expect("hit");
        assert_eq!(side.normal_in_world, -DVec3::Y);
    }

    #[test]
    fn wall_colour_varies_smoothly_within_bounds() {
        let room = Room::default();
        let mut min_b: f64 = f64::INFINITY;
        let mut max_b: f64 = 0.0;
        let mut previous: Option<f64> = None;
        for k in 0..700 {
            let y = -349.0 + f64::from(k);
            let hit = room
                .first_hit(&ray([0.0, y, 30.0], [-1.0, 0.0, 0.0]))
                .expect("hit");
            let blue = hit.albedo_rgb[2];
            min_b = min_b.min(blue);
            max_b = max_b.max(blue);
            if let Some(p) = previous {
                // 1 cm apart: the change is far below one 8-bit level (1/255 of white).
                assert!((blue - p).abs() < 0.3 / 255.0);
            }
            previous = Some(blue);
        }
        let base = room.wall_albedo_rgb[2];
        assert!(min_b >= base * (1.0 - room.brightness_variation) - 1e-12);
        assert!(max_b <= base * (1.0 + room.brightness_variation) + 1e-12);
        assert!(
            max_b - min_b > base * room.brightness_variation,
            "variation is visible"
        );
    }

    #[test]
    fn shading_scales_with_gain_and_favours_the_key_light() {
        let lighting = Lighting::default();
        let albedo = [0.5, 0.5, 0.5];
        let key = DVec3::from(lighting.key.towards_light_in_world).normalize_or_zero();
        let lit = lighting.shade(albedo, key);
        let back = lighting.shade(albedo, -key);
        assert!(lit.x > back.x);
        assert!(back.x >= lighting.ambient * 0.5 - 1e-12);
        let brighter = Lighting {
            gain: 1.5,
            ..lighting
        }
        .shade(albedo, key);
        assert_relative_eq!(brighter.x, 1.5 * lit.x, epsilon = 1e-12);
        assert!(
            lighting.shade([1.0; 3], key).x <= 1.0,
            "white facing the key does not clip"
        );
    }
}
