//! The renderer's per-camera geometry: the ray of every pixel centre and the screen tiles
//! with the objects that may be seen in each.
//!
//! Rays are stored as undistorted normalised camera coordinates (x/z, y/z) of the pixel
//! centres, computed once with [`Camera::ray_through`], so radial distortion is honoured
//! exactly. Camera frame: x right, y down, z forward; image: px, origin top-left, y down.

use glam::{DMat3, DVec2, DVec3};
use rayon::prelude::*;

use super::super::shapes::Primitive;
use crate::engine::camera::{Camera, Ray};

/// Screen tile side in pixels: small enough that a limb's tiles hold few candidates, large
/// enough that binning costs nothing next to ray casting.
pub const TILE_PX: usize = 16;
/// Extra margin (px) around a tile's samples when binning, for rounding.
const BIN_MARGIN_PX: f64 = 2.0;
/// Bounding-box corners nearer than this depth (cm) are not projected; the rectangle test
/// is skipped for that primitive (it reaches around the camera) and only the cone test
/// bins it.
const NEAR_DEPTH_CM: f64 = 1.0;

/// The rays of one camera's pixel centres.
pub(super) struct RayTable {
    pub(super) width: usize,
    pub(super) height: usize,
    eye_in_world: DVec3,
    world_from_camera: DMat3,
    camera_from_world: DMat3,
    camera_from_world_translation: DVec3,
    normalised: Vec<DVec2>,
}

impl RayTable {
    pub(super) fn new(camera: &Camera) -> Self {
        let [w, h] = camera.image_size_px;
        let (width, height) = (w as usize, h as usize);
        let d = camera.decomposition();
        let r = &d.camera_from_world_rotation;
        let camera_from_world = DMat3::from_cols(
            DVec3::new(r[(0, 0)], r[(1, 0)], r[(2, 0)]),
            DVec3::new(r[(0, 1)], r[(1, 1)], r[(2, 1)]),
            DVec3::new(r[(0, 2)], r[(1, 2)], r[(2, 2)]),
        );
        let t = &d.camera_from_world_translation_cm;
        let normalised = (0..width * height)
            .into_par_iter()
            .map(|k| {
                let px = DVec2::new((k % width) as f64 + 0.5, (k / width) as f64 + 0.5);
                let c = camera_from_world * camera.ray_through(px).dir_in_world;
                DVec2::new(c.x / c.z, c.y / c.z)
            })
            .collect();
        Self {
            width,
            height,
            eye_in_world: camera.center_in_world(),
            world_from_camera: camera_from_world.transpose(),
            camera_from_world,
            camera_from_world_translation: DVec3::new(t.x, t.y, t.z),
            normalised,
        }
    }

    /// The ray through pixel (x, y) plus a sub-pixel offset: exact at the centre; off
    /// centre it follows the local derivative of the table (exact without distortion, as
    /// undistorted normalised coordinates are then affine in pixels).
    pub(super) fn ray(&self, x: usize, y: usize, offset: [f64; 2]) -> Ray {
        let mut n = self.normalised[y * self.width + x];
        if offset != [0.0, 0.0] {
            let (jx, jy) = self.jacobian(x, y);
            n += jx * offset[0] + jy * offset[1];
        }
        Ray {
            origin_in_world: self.eye_in_world,
            dir_in_world: self.dir_in_world(n),
        }
    }

    fn dir_in_world(&self, normalised: DVec2) -> DVec3 {
        (self.world_from_camera * normalised.extend(1.0)).normalize_or_zero()
    }

    /// Derivatives of the normalised coordinates per pixel step in x and in y.
    fn jacobian(&self, x: usize, y: usize) -> (DVec2, DVec2) {
        let at = |x: usize, y: usize| self.normalised[y * self.width + x];
        let diff = |lo: DVec2, hi: DVec2, steps: usize| (hi - lo) / steps.max(1) as f64;
        let (x0, x1) = (x.saturating_sub(1), (x + 1).min(self.width - 1));
        let (y0, y1) = (y.saturating_sub(1), (y + 1).min(self.height - 1));
        (
            diff(at(x0, y), at(x1, y), x1 - x0),
            diff(at(x, y0), at(x, y1), y1 - y0),
        )
    }
}

/// Bounds of one tile's samples: a rectangle in normalised camera coordinates and the cone
/// of world directions around it.
#[derive(Clone, Copy, Debug)]
struct TileBounds {
    min: DVec2,
    max: DVec2,
    axis_in_world: DVec3,
    cos_half_angle: f64,
    sin_half_angle: f64,
}

impl TileBounds {
    /// Does a sphere (centre, radius) reach into the tile's cone of rays from `eye`?
    fn cone_meets_sphere(&self, eye: DVec3, center: DVec3, radius: f64) -> bool {
        let v = center - eye;
        let dist = v.length();
        if dist <= radius {
            return true;
        }
        // The angle to the centre must be at most half_angle + asin(radius / dist).
        let sin_b = radius / dist;
        let cos_b = (1.0 - sin_b * sin_b).sqrt();
        let cos_limit = self.cos_half_angle * cos_b - self.sin_half_angle * sin_b;
        v.dot(self.axis_in_world) >= cos_limit * dist
    }
}

/// The screen tiles of one camera.
pub(super) struct Tiles {
    pub(super) tiles_x: usize,
    bounds: Vec<TileBounds>,
}

impl Tiles {
    pub(super) fn new(table: &RayTable) -> Self {
        let (w, h) = (table.width, table.height);
        let (tiles_x, tiles_y) = (w.div_ceil(TILE_PX), h.div_ceil(TILE_PX));
        let mut bounds = Vec::with_capacity(tiles_x * tiles_y);
        for ty in 0..tiles_y {
            for tx in 0..tiles_x {
                let mut min = DVec2::splat(f64::INFINITY);
                let mut max = DVec2::splat(f64::NEG_INFINITY);
                let mut reach = DVec2::ZERO;
                for y in ty * TILE_PX..((ty + 1) * TILE_PX).min(h) {
                    for x in tx * TILE_PX..((tx + 1) * TILE_PX).min(w) {
                        let n = table.normalised[y * w + x];
                        min = min.min(n);
                        max = max.max(n);
                        let (jx, jy) = table.jacobian(x, y);
                        reach = reach.max(jx.abs() + jy.abs());
                    }
                }
                // Samples lie within half a pixel of a centre; add the binning margin.
                let grow = reach * (0.5 + BIN_MARGIN_PX);
                bounds.push(tile_bounds(table, min - grow, max + grow));
            }
        }
        Self { tiles_x, bounds }
    }

    /// Indices of the objects that may be seen in each tile: the projected world AABB must
    /// overlap the tile's rectangle (unless the AABB reaches behind the camera), and one of
    /// the object's bounding spheres must meet the tile's cone of rays.
    pub(super) fn bin(&self, table: &RayTable, objects: &[Primitive]) -> Vec<Vec<u32>> {
        let mut bins = vec![Vec::new(); self.bounds.len()];
        let mut spheres = Vec::new();
        for (index, object) in objects.iter().enumerate() {
            let mut min = DVec2::splat(f64::INFINITY);
            let mut max = DVec2::splat(f64::NEG_INFINITY);
            let (mut behind, mut near) = (0, false);
            for corner in object.aabb().corners() {
                let c = table.camera_from_world * corner + table.camera_from_world_translation;
                if c.z <= 0.0 {
                    behind += 1;
                }
                if c.z < NEAR_DEPTH_CM {
                    near = true;
                    continue;
                }
                let n = DVec2::new(c.x / c.z, c.y / c.z);
                min = min.min(n);
                max = max.max(n);
            }
            if behind == 8 {
                continue;
            }
            spheres.clear();
            object.for_each_bounding_sphere(|c, r| spheres.push((c, r)));
            for (bin, tile) in bins.iter_mut().zip(&self.bounds) {
                let in_rect = near
                    || (min.x <= tile.max.x
                        && max.x >= tile.min.x
                        && min.y <= tile.max.y
                        && max.y >= tile.min.y);
                if in_rect
                    && spheres
                        .iter()
                        .any(|&(c, r)| tile.cone_meets_sphere(table.eye_in_world, c, r))
                {
                    bin.push(index as u32);
                }
            }
        }
        bins
    }
}

/// The rectangle [min, max] of normalised coordinates and the cone around its rays.
fn tile_bounds(table: &RayTable, min: DVec2, max: DVec2) -> TileBounds {
    let axis_in_world = table.dir_in_world((min + max) / 2.0);
    // The rectangle is convex and so is the cone's trace on the image plane: holding the
    // four corners holds the rectangle.
    let cos_half_angle = [min, DVec2::new(min.x, max.y), DVec2::new(max.x, min.y), max]
        .into_iter()
        .map(|corner| table.dir_in_world(corner).dot(axis_in_world))
        .fold(1.0f64, f64::min)
        .clamp(-1.0, 1.0);
    TileBounds {
        min,
        max,
        axis_in_world,
        cos_half_angle,
        sin_half_angle: (1.0 - cos_half_angle * cos_half_angle).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::camera::RadialDistortion;

    #[test]
    fn table_rays_match_the_camera_and_tile_cones_hold_their_rays() {
        let camera = Camera::look_at(
            "c",
            [100, 70],
            120.0,
            DVec3::new(300.0, 50.0, 20.0),
            DVec3::ZERO,
            DVec3::Z,
        )
        .expect("camera")
        .with_distortion(RadialDistortion { k1: -0.2, k2: 0.05 });
        let table = RayTable::new(&camera);
        let tiles = Tiles::new(&table);
        for (x, y) in [(0, 0), (99, 69), (50, 35), (17, 64)] {
            let px = DVec2::new(x as f64 + 0.5, y as f64 + 0.5);
            let expected = camera.ray_through(px).dir_in_world;
            assert!((table.ray(x, y, [0.0, 0.0]).dir_in_world - expected).length() < 1e-12);
            // Off centre, the first-order step from the table is close to the exact ray
            // (a small fraction of a pixel at this strong distortion).
            let off = camera.ray_through(px + DVec2::new(0.4, -0.3)).dir_in_world;
            let step = table.ray(x, y, [0.4, -0.3]).dir_in_world;
            assert!((off - step).length() < 0.05 / 120.0, "{x} {y}");
            // The sample's tile cone holds it (a zero-radius sphere along the ray).
            let tile = &tiles.bounds[(y / TILE_PX) * tiles.tiles_x + x / TILE_PX];
            let far = camera.center_in_world() + off * 500.0;
            assert!(tile.cone_meets_sphere(camera.center_in_world(), far, 0.0));
        }
    }
}
