//! A printed board (a chessboard, or a ChArUco board: a chessboard with an ArUco marker in
//! every white square) held in front of a camera in the empty room (the lens calibration's
//! images). The board is a flat sheet: every pixel's ray meets its plane in closed form; a
//! pixel whose four corners fall on one square or marker bit (or all off the sheet) takes one
//! sample,
//! any other 4 x 4, so the square edges are anti-aliased as a lens would blur them and the
//! corners' sub-pixel positions carry no rendering bias. Sensor noise as in the frames.

use glam::{DVec2, DVec3};
use image::RgbImage;
use rayon::prelude::*;

use super::{CameraRenderer, RenderSettings, quantise};
use crate::engine::calib::board::BoardSpec;
use crate::engine::camera::Ray;
use crate::engine::studio::noise::{gaussian_noise, image_key};

/// White paper and black print (albedo).
const PAPER: [f64; 3] = [0.82, 0.82, 0.80];
const INK: [f64; 3] = [0.05, 0.05, 0.05];
/// White margin around the squares, in squares.
const MARGIN_SQUARES: f64 = 0.6;
const SUPERSAMPLES: usize = 4;

/// A board somewhere in the room: inner corner (0, 0) at `origin_in_world`, the grid's
/// columns along `x_axis_in_world` and rows along `y_axis_in_world` (unit, orthogonal).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlacedBoard {
    pub spec: BoardSpec,
    pub origin_in_world: DVec3,
    pub x_axis_in_world: DVec3,
    pub y_axis_in_world: DVec3,
}

/// What a ray sees of the board.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Patch {
    Off,
    Margin,
    Square(i64, i64),
    /// Bit cell (column, row) of the marker in square (a, b), border included.
    Bit(i64, i64, usize, usize),
}

/// The ChArUco markers' codes by square, row by row (`None`: no marker), placed as the
/// detector's own board description places them.
fn marker_codes(spec: &BoardSpec) -> Vec<Option<u64>> {
    let [cols, rows] = spec.squares().map(|n| n as usize);
    let mut by_square = vec![None; cols * rows];
    let Some(board) = spec
        .charuco_spec()
        .and_then(|b| calib_targets::charuco::CharucoBoard::new(b).ok())
    else {
        return by_square;
    };
    let codes = board.spec().dictionary.codes();
    for id in 0..board.marker_count() {
        if let (Some(cell), Some(&code)) = (board.marker_position(id as u32), codes.get(id))
            && let Some(slot) = by_square.get_mut(cell.v as usize * cols + cell.u as usize)
        {
            *slot = Some(code);
        }
    }
    by_square
}

impl PlacedBoard {
    /// Inner corner (column, row) in the world.
    pub fn corner_in_world(&self, column: u32, row: u32) -> DVec3 {
        let s = self.spec.square_cm;
        self.origin_in_world
            + self.x_axis_in_world * (f64::from(column) * s)
            + self.y_axis_in_world * (f64::from(row) * s)
    }

    /// The sheet's four outer corners (margin included).
    pub fn sheet_corners_in_world(&self) -> [DVec3; 4] {
        let s = self.spec.square_cm;
        let [c, r] = self.spec.inner_corners.map(f64::from);
        let (u0, u1) = (-(1.0 + MARGIN_SQUARES) * s, (c + MARGIN_SQUARES) * s);
        let (v0, v1) = (-(1.0 + MARGIN_SQUARES) * s, (r + MARGIN_SQUARES) * s);
        [(u0, v0), (u1, v0), (u1, v1), (u0, v1)].map(|(u, v)| {
            self.origin_in_world + self.x_axis_in_world * u + self.y_axis_in_world * v
        })
    }

    fn normal(&self) -> DVec3 {
        self.x_axis_in_world.cross(self.y_axis_in_world)
    }

    /// Board-plane coordinates (cm) where a ray meets the sheet's plane, if in front.
    fn hit(&self, ray: &Ray) -> Option<DVec2> {
        let n = self.normal();
        let denom = ray.dir_in_world.dot(n);
        if denom.abs() < 1e-12 {
            return None;
        }
        let s = (self.origin_in_world - ray.origin_in_world).dot(n) / denom;
        if s <= 0.0 {
            return None;
        }
        let p = ray.at(s) - self.origin_in_world;
        Some(DVec2::new(
            p.dot(self.x_axis_in_world),
            p.dot(self.y_axis_in_world),
        ))
    }

    fn patch(&self, ray: &Ray) -> Patch {
        let Some(uv) = self.hit(ray) else {
            return Patch::Off;
        };
        let s = self.spec.square_cm;
        let [c, r] = self.spec.inner_corners.map(f64::from);
        let on_sheet = uv.x >= -(1.0 + MARGIN_SQUARES) * s
            && uv.x <= (c + MARGIN_SQUARES) * s
            && uv.y >= -(1.0 + MARGIN_SQUARES) * s
            && uv.y <= (r + MARGIN_SQUARES) * s;
        if !on_sheet {
            return Patch::Off;
        }
        let (a, b) = ((uv.x / s).floor() as i64, (uv.y / s).floor() as i64);
        // c inner corners across (at 0, s, .. (c - 1) s) lie between c + 1 squares.
        let inside = (-1..c as i64).contains(&a) && (-1..r as i64).contains(&b);
        if !inside {
            return Patch::Margin;
        }
        match self.spec.markers {
            Some(m) if (a + b).rem_euclid(2) == 1 => {
                let local = uv / s - DVec2::new(a as f64, b as f64);
                let start = 0.5 * (1.0 - m.size);
                let cells = m.cells();
                let cell = |t: f64| {
                    let k = ((t - start) / m.size * cells as f64).floor();
                    (0.0..cells as f64).contains(&k).then_some(k as usize)
                };
                match (cell(local.x), cell(local.y)) {
                    (Some(i), Some(j)) => Patch::Bit(a, b, i, j),
                    _ => Patch::Square(a, b),
                }
            }
            _ => Patch::Square(a, b),
        }
    }
}

/// Ink or paper at a marker's bit cell (i, j) of square (a, b) (inner-corner indices, so
/// the board's square is (a + 1, b + 1)).
fn bit_is_ink(spec: &BoardSpec, codes: &[Option<u64>], a: i64, b: i64, i: usize, j: usize) -> bool {
    let Some(markers) = spec.markers else {
        return false;
    };
    let cells = markers.cells();
    if i == 0 || j == 0 || i == cells - 1 || j == cells - 1 {
        return true;
    }
    let cols = i64::from(spec.squares()[0]);
    let square = ((b + 1) * cols + a + 1) as usize;
    let bits = cells - 2;
    codes
        .get(square)
        .copied()
        .flatten()
        .is_some_and(|code| (code >> ((j - 1) * bits + (i - 1))) & 1 == 1)
}

impl CameraRenderer {
    /// The empty room with `board` in it, as this camera films it.
    pub fn render_board(&self, board: &PlacedBoard, settings: &RenderSettings) -> RgbImage {
        let (w, h) = (self.table.width, self.table.height);
        let normal = board.normal();
        // The lit side: the one facing the camera.
        let facing = if normal.dot(self.table.ray(w / 2, h / 2, [0.0, 0.0]).dir_in_world) < 0.0 {
            normal
        } else {
            -normal
        };
        let paper = self.lighting.shade(PAPER, facing);
        let ink = self.lighting.shade(INK, facing);
        let codes = marker_codes(&board.spec);
        let shade = |patch: Patch, background: DVec3| match patch {
            Patch::Off => background,
            Patch::Square(a, b) if (a + b).rem_euclid(2) == 0 => ink,
            Patch::Bit(a, b, i, j) if bit_is_ink(&board.spec, &codes, a, b, i, j) => ink,
            Patch::Square(..) | Patch::Bit(..) | Patch::Margin => paper,
        };
        let gain = settings.gain * 255.0;
        let key = image_key(settings.seed, settings.stream);
        let mut rgb = RgbImage::new(w as u32, h as u32);
        rgb.par_chunks_mut(w * 3).enumerate().for_each(|(y, out)| {
            for (x, px) in out.chunks_exact_mut(3).enumerate() {
                let index = y * w + x;
                let background = DVec3::from(self.background[index].map(f64::from));
                let corners = [[-0.5, -0.5], [0.5, -0.5], [-0.5, 0.5], [0.5, 0.5]]
                    .map(|o| board.patch(&self.table.ray(x, y, o)));
                let value = if corners.iter().all(|c| *c == corners[0]) {
                    shade(corners[0], background)
                } else {
                    let mut sum = DVec3::ZERO;
                    for i in 0..SUPERSAMPLES {
                        for j in 0..SUPERSAMPLES {
                            let o = [
                                (i as f64 + 0.5) / SUPERSAMPLES as f64 - 0.5,
                                (j as f64 + 0.5) / SUPERSAMPLES as f64 - 0.5,
                            ];
                            sum += shade(board.patch(&self.table.ray(x, y, o)), background);
                        }
                    }
                    sum / (SUPERSAMPLES * SUPERSAMPLES) as f64
                };
                let noise = if settings.noise_sigma > 0.0 {
                    gaussian_noise(key, index as u64).map(|n| n * settings.noise_sigma)
                } else {
                    [0.0; 3]
                };
                for c in 0..3 {
                    px[c] = quantise(value[c] * gain + noise[c]);
                }
            }
        });
        rgb
    }
}
