//! The studio's CPU renderer: films the scene with one calibrated camera.
//!
//! Built once per camera, [`CameraRenderer`] keeps the ray of every pixel centre (as
//! undistorted normalised camera coordinates, so radial distortion is honoured exactly) and
//! the noise-free anti-aliased image of the empty room. A frame then only ray-casts the
//! pixels of the 16 x 16 screen tiles that some object's projected bounding box touches and
//! copies the room everywhere else. Silhouette edges (pixels whose 3 x 3 neighbourhood shows
//! more than one primitive id) get 8 extra samples on a rotated grid. Sensor noise is a
//! counter-based hash of (seed, stream, pixel, channel), so an image is the same bytes
//! whatever the thread schedule.
//!
//! Image conventions: pixels, origin at the top-left corner, x right, y down, the centre of
//! pixel (i, j) at (i + 0.5, j + 0.5). Radiance is in display units (1.0 = level 255).

use glam::{DMat3, DVec2, DVec3};
use image::RgbImage;
use rayon::prelude::*;

use super::noise::gaussian_noise;
use super::room::{Lighting, Room};
use super::shapes::{Hit, Label, Primitive, ROOM_ID};
use crate::engine::camera::{Camera, Ray};

/// Screen tile side in pixels: small enough that a limb's tiles hold few candidates, large
/// enough that binning costs nothing next to ray casting.
pub const TILE_PX: usize = 16;
/// Extra margin (px) around a primitive's projected box when binning, for rounding.
const BIN_MARGIN_PX: f64 = 2.0;
/// Bounding-box corners nearer than this depth (cm) are not projected: the primitive is
/// then binned into every tile (it reaches around the camera).
const NEAR_DEPTH_CM: f64 = 1.0;
/// Supersample offsets (px from the pixel centre) of silhouette pixels: 8 queens on an
/// 8 x 8 grid, a rotated-grid pattern with no two samples on a row or column.
const EDGE_SAMPLES: [[f64; 2]; 8] = {
    const QUEENS: [usize; 8] = [0, 4, 7, 5, 2, 6, 1, 3];
    let mut out = [[0.0; 2]; 8];
    let mut k = 0;
    while k < 8 {
        out[k] = [
            (k as f64 + 0.5) / 8.0 - 0.5,
            (QUEENS[k] as f64 + 0.5) / 8.0 - 0.5,
        ];
        k += 1;
    }
    out
};
/// The empty room's supersamples (besides the centre): the 4-sample rotated grid; the room
/// only has a few straight corners, so this is plenty.
const BACKGROUND_SAMPLES: [[f64; 2]; 4] = [
    [0.125, -0.375],
    [0.375, 0.125],
    [-0.125, 0.375],
    [-0.375, -0.125],
];

/// Per-image settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// Standard deviation of Gaussian sensor noise, in 8-bit levels (0 = none).
    pub noise_sigma: f64,
    /// Lighting multiplier on top of the renderer's [`Lighting`] (a lighting change).
    pub gain: f64,
    pub seed: u64,
    /// Which image of the sequence (e.g. `camera * 1_000_000 + frame`), so every image's
    /// noise is independent and reproducible.
    pub stream: u64,
}

impl Default for RenderSettings {
    /// 2 levels of noise: a typical well-lit 8-bit sensor.
    fn default() -> Self {
        Self {
            noise_sigma: 2.0,
            gain: 1.0,
            seed: 0,
            stream: 0,
        }
    }
}

/// One rendered image with its per-pixel truth (row-major, `y * width + x`).
#[derive(Clone, Debug, PartialEq)]
pub struct Rendered {
    pub rgb: RgbImage,
    /// Label of each pixel's centre sample ([`Label::Background`] for the room).
    pub labels: Vec<Label>,
    /// Primitive id of each pixel's centre sample ([`ROOM_ID`] for the room).
    pub primitive_ids: Vec<u32>,
}

/// Bounds of one tile's samples in normalised camera coordinates (x/z, y/z).
#[derive(Clone, Copy, Debug)]
struct TileBounds {
    min: DVec2,
    max: DVec2,
}

/// A camera's precomputed rays and empty-room image.
pub struct CameraRenderer {
    width: usize,
    height: usize,
    tiles_x: usize,
    tiles_y: usize,
    eye_in_world: DVec3,
    world_from_camera: DMat3,
    camera_from_world: DMat3,
    camera_from_world_translation: DVec3,
    /// Undistorted normalised coordinates of every pixel centre.
    normalised: Vec<DVec2>,
    tile_bounds: Vec<TileBounds>,
    /// Anti-aliased radiance of the empty room, before the per-image gain.
    background: Vec<DVec3>,
    lighting: Lighting,
}

impl CameraRenderer {
    pub fn new(camera: &Camera, room: &Room, lighting: &Lighting) -> Self {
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
        let normalised: Vec<DVec2> = (0..width * height)
            .into_par_iter()
            .map(|k| {
                let px = DVec2::new((k % width) as f64 + 0.5, (k / width) as f64 + 0.5);
                let c = camera_from_world * camera.ray_through(px).dir_in_world;
                DVec2::new(c.x / c.z, c.y / c.z)
            })
            .collect();
        let mut renderer = Self {
            width,
            height,
            tiles_x: width.div_ceil(TILE_PX),
            tiles_y: height.div_ceil(TILE_PX),
            eye_in_world: camera.center_in_world(),
            world_from_camera: camera_from_world.transpose(),
            camera_from_world,
            camera_from_world_translation: DVec3::new(t.x, t.y, t.z),
            normalised,
            tile_bounds: Vec::new(),
            background: Vec::new(),
            lighting: *lighting,
        };
        renderer.tile_bounds = renderer.compute_tile_bounds();
        renderer.background = renderer.compute_background(room);
        renderer
    }

    pub fn image_size_px(&self) -> [u32; 2] {
        [self.width as u32, self.height as u32]
    }

    /// The ray through pixel (x, y) plus a sub-pixel offset, from the table: exact at the
    /// centre; off-centre it follows the local derivative of the table (exact without
    /// distortion, since undistorted normalised coordinates are affine in pixels then).
    fn ray(&self, x: usize, y: usize, offset: [f64; 2]) -> Ray {
        let mut n = self.normalised[y * self.width + x];
        if offset != [0.0, 0.0] {
            let (jx, jy) = self.jacobian(x, y);
            n += jx * offset[0] + jy * offset[1];
        }
        let dir = self.world_from_camera * DVec3::new(n.x, n.y, 1.0);
        Ray {
            origin_in_world: self.eye_in_world,
            dir_in_world: dir.normalize_or_zero(),
        }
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

    /// The ray through the centre of pixel `pixel` = [x, y] (None outside the image).
    pub fn ray_at_pixel(&self, pixel: [u32; 2]) -> Option<Ray> {
        let (x, y) = (pixel[0] as usize, pixel[1] as usize);
        (x < self.width && y < self.height).then(|| self.ray(x, y, [0.0, 0.0]))
    }

    /// What the centre of a pixel sees: the nearest object, else the room.
    pub fn first_hit_at_pixel(&self, objects: &[Primitive], pixel: [u32; 2], room: &Room) -> Option<Hit> {
        let ray = self.ray_at_pixel(pixel)?;
        super::scene::nearest_object_hit(objects, &ray, f64::INFINITY).or_else(|| room.first_hit(&ray))
    }

    fn compute_tile_bounds(&self) -> Vec<TileBounds> {
        let mut out = Vec::with_capacity(self.tiles_x * self.tiles_y);
        for ty in 0..self.tiles_y {
            for tx in 0..self.tiles_x {
                let mut min = DVec2::splat(f64::INFINITY);
                let mut max = DVec2::splat(f64::NEG_INFINITY);
                let mut reach = DVec2::ZERO;
                for y in ty * TILE_PX..((ty + 1) * TILE_PX).min(self.height) {
                    for x in tx * TILE_PX..((tx + 1) * TILE_PX).min(self.width) {
                        let n = self.normalised[y * self.width + x];
                        min = min.min(n);
                        max = max.max(n);
                        let (jx, jy) = self.jacobian(x, y);
                        reach = reach.max(jx.abs() + jy.abs());
                    }
                }
                // Samples lie within half a pixel of a centre; add the binning margin.
                let grow = reach * (0.5 + BIN_MARGIN_PX);
                out.push(TileBounds {
                    min: min - grow,
                    max: max + grow,
                });
            }
        }
        out
    }

    fn compute_background(&self, room: &Room) -> Vec<DVec3> {
        let radiance = |ray: &Ray| {
            room.first_hit(ray)
                .map_or(DVec3::ZERO, |h| self.lighting.shade(h.albedo_rgb, h.normal_in_world))
        };
        (0..self.width * self.height)
            .into_par_iter()
            .map(|k| {
                let (x, y) = (k % self.width, k / self.width);
                let mut sum = radiance(&self.ray(x, y, [0.0, 0.0]));
                for offset in BACKGROUND_SAMPLES {
                    sum += radiance(&self.ray(x, y, offset));
                }
                sum / (BACKGROUND_SAMPLES.len() + 1) as f64
            })
            .collect()
    }

    /// Indices of the objects whose projected bounds touch each tile.
    fn bin(&self, objects: &[Primitive]) -> Vec<Vec<u32>> {
        let mut bins = vec![Vec::new(); self.tile_bounds.len()];
        for (index, object) in objects.iter().enumerate() {
            let mut min = DVec2::splat(f64::INFINITY);
            let mut max = DVec2::splat(f64::NEG_INFINITY);
            let (mut behind, mut near) = (0, false);
            for corner in object.aabb().corners() {
                let c = self.camera_from_world * corner + self.camera_from_world_translation;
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
            for (bin, tile) in bins.iter_mut().zip(&self.tile_bounds) {
                let overlaps = near
                    || (min.x <= tile.max.x
                        && max.x >= tile.min.x
                        && min.y <= tile.max.y
                        && max.y >= tile.min.y);
                if overlaps {
                    bin.push(index as u32);
                }
            }
        }
        bins
    }

    /// Renders the objects in this camera's room.
    pub fn render(&self, objects: &[Primitive], settings: &RenderSettings) -> Rendered {
        let (w, h) = (self.width, self.height);
        let bins = self.bin(objects);
        let band = w * TILE_PX;
        let mut radiance = vec![DVec3::ZERO; w * h];
        let mut ids = vec![ROOM_ID; w * h];
        let mut labels = vec![Label::Background; w * h];
        radiance
            .par_chunks_mut(band)
            .zip(ids.par_chunks_mut(band))
            .zip(labels.par_chunks_mut(band))
            .enumerate()
            .for_each(|(ty, ((radiance, ids), labels))| {
                self.cast_band(objects, &bins, ty, radiance, ids, labels);
            });
        let mut rgb = RgbImage::new(w as u32, h as u32);
        let gain = settings.gain * 255.0;
        rgb.par_chunks_mut(band * 3).enumerate().for_each(|(ty, out)| {
            for (k, px) in out.chunks_exact_mut(3).enumerate() {
                let index = ty * band + k;
                let (x, y) = (index % w, index / w);
                let value = if self.is_edge(&ids, x, y) {
                    let bin = &bins[(y / TILE_PX) * self.tiles_x + x / TILE_PX];
                    self.supersample(objects, bin, x, y, radiance[index])
                } else {
                    radiance[index]
                };
                let noise = gaussian_noise(settings.seed, settings.stream, index as u64);
                for c in 0..3 {
                    let level = value[c] * gain + settings.noise_sigma * noise[c];
                    px[c] = level.round().clamp(0.0, 255.0) as u8;
                }
            }
        });
        Rendered {
            rgb,
            labels,
            primitive_ids: ids,
        }
    }

    /// Centre samples of one band of tiles (`TILE_PX` rows).
    fn cast_band(
        &self,
        objects: &[Primitive],
        bins: &[Vec<u32>],
        ty: usize,
        radiance: &mut [DVec3],
        ids: &mut [u32],
        labels: &mut [Label],
    ) {
        let rows = radiance.len() / self.width;
        for row in 0..rows {
            let y = ty * TILE_PX + row;
            for x in 0..self.width {
                let k = row * self.width + x;
                let index = y * self.width + x;
                let bin = &bins[ty * self.tiles_x + x / TILE_PX];
                let hit = if bin.is_empty() {
                    None
                } else {
                    self.cast(objects, bin, &self.ray(x, y, [0.0, 0.0]))
                };
                match hit {
                    Some(hit) => {
                        radiance[k] = self.lighting.shade(hit.albedo_rgb, hit.normal_in_world);
                        ids[k] = hit.primitive_id;
                        labels[k] = hit.label;
                    }
                    None => radiance[k] = self.background[index],
                }
            }
        }
    }

    /// Nearest hit among the candidate objects.
    fn cast(&self, objects: &[Primitive], bin: &[u32], ray: &Ray) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut limit = f64::INFINITY;
        for &i in bin {
            let p = &objects[i as usize];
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

    /// Does the 3 x 3 neighbourhood of (x, y) show more than one primitive id?
    fn is_edge(&self, ids: &[u32], x: usize, y: usize) -> bool {
        let centre = ids[y * self.width + x];
        let (x0, x1) = (x.saturating_sub(1), (x + 1).min(self.width - 1));
        let (y0, y1) = (y.saturating_sub(1), (y + 1).min(self.height - 1));
        (y0..=y1).any(|yy| ids[yy * self.width + x0..=yy * self.width + x1].iter().any(|&id| id != centre))
    }

    /// Mean radiance of the centre sample and the edge samples of one pixel; a sample that
    /// misses every object takes the pixel's empty-room radiance.
    fn supersample(&self, objects: &[Primitive], bin: &[u32], x: usize, y: usize, centre: DVec3) -> DVec3 {
        let background = self.background[y * self.width + x];
        let mut sum = centre;
        for offset in EDGE_SAMPLES {
            sum += self
                .cast(objects, bin, &self.ray(x, y, offset))
                .map_or(background, |hit| self.lighting.shade(hit.albedo_rgb, hit.normal_in_world));
        }
        sum / (EDGE_SAMPLES.len() + 1) as f64
    }
}
