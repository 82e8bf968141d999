//! The studio's CPU renderer: films the scene with one calibrated camera.
//!
//! Built once per camera, [`CameraRenderer`] keeps the ray of every pixel centre (as
//! undistorted normalised camera coordinates, so radial distortion is honoured exactly) and
//! the noise-free anti-aliased image of the empty room. A frame then only ray-casts the
//! pixels of the 16 x 16 screen tiles where some object may be seen ([`tiles`]) and copies
//! the room everywhere else. Silhouette edges (pixels whose 3 x 3 neighbourhood shows
//! more than one primitive id) get 8 extra samples on a rotated grid. Sensor noise is a
//! counter-based hash of (seed, stream, pixel) ([`super::noise`]), so an image is the same
//! bytes whatever the thread schedule.
//!
//! Image conventions: pixels, origin at the top-left corner, x right, y down, the centre of
//! pixel (i, j) at (i + 0.5, j + 0.5). Radiance is in display units (1.0 = level 255).

use glam::DVec3;
use image::RgbImage;
use rayon::prelude::*;

use super::noise::{gaussian_noise, image_key};
use super::room::{Lighting, PreparedLighting, Room};
use super::shapes::{Hit, Label, Primitive, ROOM_ID, nearest_hit};
use crate::engine::camera::{Camera, Ray};

mod board;
mod tiles;

pub use board::PlacedBoard;

pub use tiles::TILE_PX;
use tiles::{RayTable, Tiles};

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

/// A camera's precomputed rays and empty-room image.
pub struct CameraRenderer {
    table: RayTable,
    tiles: Tiles,
    /// Anti-aliased radiance of the empty room, before the per-image gain (f32: half the
    /// memory traffic per image, far finer than an 8-bit level).
    background: Vec<[f32; 3]>,
    lighting: PreparedLighting,
    room: Room,
}

impl CameraRenderer {
    pub fn new(camera: &Camera, room: &Room, lighting: &Lighting) -> Self {
        let table = RayTable::new(camera);
        let tiles = Tiles::new(&table);
        let background = background_image(&table, room, lighting);
        Self {
            table,
            tiles,
            background,
            lighting: lighting.prepare(),
            room: *room,
        }
    }

    pub fn image_size_px(&self) -> [u32; 2] {
        [self.table.width as u32, self.table.height as u32]
    }

    /// The ray through the centre of pixel `pixel` = [x, y] (None outside the image).
    pub fn ray_at_pixel(&self, pixel: [u32; 2]) -> Option<Ray> {
        let (x, y) = (pixel[0] as usize, pixel[1] as usize);
        (x < self.table.width && y < self.table.height).then(|| self.table.ray(x, y, [0.0, 0.0]))
    }

    /// What the centre of a pixel sees: the nearest object, else the room.
    pub fn first_hit_at_pixel(&self, objects: &[Primitive], pixel: [u32; 2]) -> Option<Hit> {
        let ray = self.ray_at_pixel(pixel)?;
        nearest_hit(objects, &ray, f64::INFINITY).or_else(|| self.room.first_hit(&ray))
    }

    /// Renders the objects in this camera's room.
    pub fn render(&self, objects: &[Primitive], settings: &RenderSettings) -> Rendered {
        let (w, h) = (self.table.width, self.table.height);
        let bins = self.tiles.bin(&self.table, objects);
        let band = w * TILE_PX;
        // Only pixels of tiles with candidates are written; the rest stay untouched zeros.
        let mut radiance = vec![[0.0f32; 3]; w * h];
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
        let key = image_key(settings.seed, settings.stream);
        rgb.par_chunks_mut(w * 3).enumerate().for_each(|(y, out)| {
            let row_bins = &bins[(y / TILE_PX) * self.tiles.tiles_x..][..self.tiles.tiles_x];
            for (x, px) in out.chunks_exact_mut(3).enumerate() {
                let index = y * w + x;
                let bin = &row_bins[x / TILE_PX];
                // A pixel of a tile without candidates sees the room in every sample.
                let value = if bin.is_empty() {
                    self.background[index]
                } else if self.is_edge(&ids, x, y) {
                    self.supersample(objects, bin, x, y, radiance[index].map(f64::from))
                } else if ids[index] == ROOM_ID {
                    self.background[index]
                } else {
                    radiance[index]
                };
                let noise = if settings.noise_sigma > 0.0 {
                    gaussian_noise(key, index as u64).map(|n| n * settings.noise_sigma)
                } else {
                    [0.0; 3]
                };
                for c in 0..3 {
                    px[c] = quantise(f64::from(value[c]) * gain + noise[c]);
                }
            }
        });
        Rendered {
            rgb,
            labels,
            primitive_ids: ids,
        }
    }

    /// Centre samples of the tiles with candidates in one band (`TILE_PX` rows).
    fn cast_band(
        &self,
        objects: &[Primitive],
        bins: &[Vec<u32>],
        ty: usize,
        radiance: &mut [[f32; 3]],
        ids: &mut [u32],
        labels: &mut [Label],
    ) {
        let rows = radiance.len() / self.table.width;
        for tx in 0..self.tiles.tiles_x {
            let bin = &bins[ty * self.tiles.tiles_x + tx];
            if bin.is_empty() {
                continue;
            }
            for row in 0..rows {
                let y = ty * TILE_PX + row;
                for x in tx * TILE_PX..((tx + 1) * TILE_PX).min(self.table.width) {
                    let Some(hit) = cast(objects, bin, &self.table.ray(x, y, [0.0, 0.0])) else {
                        continue;
                    };
                    let k = row * self.table.width + x;
                    radiance[k] = to_f32(self.lighting.shade(hit.albedo_rgb, hit.normal_in_world));
                    ids[k] = hit.primitive_id;
                    labels[k] = hit.label;
                }
            }
        }
    }

    /// Does the 3 x 3 neighbourhood of (x, y) show more than one primitive id?
    fn is_edge(&self, ids: &[u32], x: usize, y: usize) -> bool {
        let centre = ids[y * self.table.width + x];
        let (x0, x1) = (x.saturating_sub(1), (x + 1).min(self.table.width - 1));
        let (y0, y1) = (y.saturating_sub(1), (y + 1).min(self.table.height - 1));
        (y0..=y1).any(|yy| {
            ids[yy * self.table.width + x0..=yy * self.table.width + x1]
                .iter()
                .any(|&id| id != centre)
        })
    }

    /// Mean radiance of the centre sample and the edge samples of one pixel; a sample that
    /// misses every object takes the pixel's empty-room radiance.
    fn supersample(
        &self,
        objects: &[Primitive],
        bin: &[u32],
        x: usize,
        y: usize,
        centre: [f64; 3],
    ) -> [f32; 3] {
        let background = DVec3::from(self.background[y * self.table.width + x].map(f64::from));
        let mut sum = DVec3::from(centre);
        for offset in EDGE_SAMPLES {
            sum += cast(objects, bin, &self.table.ray(x, y, offset)).map_or(background, |hit| {
                self.lighting.shade(hit.albedo_rgb, hit.normal_in_world)
            });
        }
        to_f32(sum / (EDGE_SAMPLES.len() + 1) as f64)
    }
}

/// Nearest hit among the candidate objects of a tile.
fn cast(objects: &[Primitive], bin: &[u32], ray: &Ray) -> Option<Hit> {
    nearest_hit(
        bin.iter().map(|&i| &objects[i as usize]),
        ray,
        f64::INFINITY,
    )
}

/// The empty room's anti-aliased radiance image (centre plus [`BACKGROUND_SAMPLES`]).
fn background_image(table: &RayTable, room: &Room, lighting: &Lighting) -> Vec<[f32; 3]> {
    let lighting = lighting.prepare();
    let radiance = |ray: &Ray| {
        room.first_hit(ray).map_or(DVec3::ZERO, |h| {
            lighting.shade(h.albedo_rgb, h.normal_in_world)
        })
    };
    (0..table.width * table.height)
        .into_par_iter()
        .map(|k| {
            let (x, y) = (k % table.width, k / table.width);
            let mut sum = radiance(&table.ray(x, y, [0.0, 0.0]));
            for offset in BACKGROUND_SAMPLES {
                sum += radiance(&table.ray(x, y, offset));
            }
            to_f32(sum / (BACKGROUND_SAMPLES.len() + 1) as f64)
        })
        .collect()
}

fn to_f32(v: DVec3) -> [f32; 3] {
    v.as_vec3().to_array()
}

/// Rounds a level to the nearest 8-bit value, clamping to [0, 255]. (Adding 0.5 and
/// truncating equals `round` for non-negative values and avoids a libm call per channel.)
#[inline]
fn quantise(level: f64) -> u8 {
    (level.clamp(0.0, 255.0) + 0.5) as u8
}

#[cfg(test)]
mod tests;
