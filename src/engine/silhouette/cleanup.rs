//! Morphological clean-up of a raw mask: opening, closing (square structuring element of
//! radius r, `(2 r + 1)^2` px), then removal of 8-connected blobs under a minimum area.
//!
//! Speed: all work is done on the bounding box of the on-pixels grown by r + 1 px (a person
//! covers a third of the image or less). The result is the same as on the whole image: an
//! opening stays inside the input and a closing inside its r-dilation, so the pixels of the
//! margin's outer ring are off at every step, whatever a window clipped to the box assumes
//! beyond it. Radius 1 (the default) takes a separable 3 x 3 min/max on the mask bytes;
//! other radii use `imageproc`'s morphology (distance transform, L-infinity norm). Blobs
//! are found as runs of on-pixels joined row to row by a union-find. Tests check both fast
//! paths against `imageproc` (`morphology::{open, close}`, `connected_components`), which
//! took ~3 ms per 640 x 480 mask for r = 1 and ~3.6 ms for the labelling: several times
//! the whole budget of a silhouette (~1 ms per image per core).
//! Windows are clipped to the image: erosion sees no background beyond the border, dilation
//! no foreground, as in `imageproc`.

use image::GrayImage;
use imageproc::distance_transform::Norm;
use imageproc::morphology::{close_mut, open_mut};

use super::CleanupConfig;
use crate::engine::mask::Mask;
use crate::engine::union_find::{find, union};

/// Cleans a mask (see the module doc).
pub fn clean_up(mask: &Mask, config: &CleanupConfig) -> Mask {
    let bytes = clean_bytes(mask.bytes().to_vec(), mask.width(), mask.height(), config);
    Mask::from_bytes(mask.width(), mask.height(), bytes).unwrap_or_else(|| mask.clone())
}

/// Cleans `width * height` bytes (non-zero = on); the result is 0 or 1 per pixel.
pub(super) fn clean_bytes(
    mut bytes: Vec<u8>,
    width: usize,
    height: usize,
    config: &CleanupConfig,
) -> Vec<u8> {
    if bytes.len() != width * height || (config.radius_px == 0 && config.min_area_px == 0) {
        return bytes;
    }
    let Some(bbox) = bounding_box(&bytes, width, height) else {
        return bytes;
    };
    let crop = bbox.grown(usize::from(config.radius_px) + 1, width, height);
    let (cw, ch) = (crop.x1 - crop.x0, crop.y1 - crop.y0);
    let mut sub = vec![0u8; cw * ch];
    for (dst, y) in sub.chunks_exact_mut(cw).zip(crop.y0..crop.y1) {
        dst.copy_from_slice(&bytes[y * width + crop.x0..y * width + crop.x1]);
    }
    sub = clean_all(sub, cw, ch, config);
    for (src, y) in sub.chunks_exact(cw).zip(crop.y0..crop.y1) {
        bytes[y * width + crop.x0..y * width + crop.x1].copy_from_slice(src);
    }
    bytes
}

/// The clean-up on a whole (cropped) buffer.
fn clean_all(mut bytes: Vec<u8>, w: usize, h: usize, config: &CleanupConfig) -> Vec<u8> {
    for v in &mut bytes {
        *v = u8::from(*v != 0);
    }
    match config.radius_px {
        0 => {}
        1 => open_close_3x3(&mut bytes, w, h),
        r => {
            let (Ok(w32), Ok(h32)) = (u32::try_from(w), u32::try_from(h)) else {
                return bytes;
            };
            let Some(mut gray) = GrayImage::from_raw(w32, h32, bytes) else {
                // Unreachable: the buffer has w * h bytes.
                return vec![0; w * h];
            };
            open_mut(&mut gray, Norm::LInf, r);
            close_mut(&mut gray, Norm::LInf, r);
            bytes = gray.into_raw();
            for v in &mut bytes {
                *v = u8::from(*v != 0);
            }
        }
    }
    if config.min_area_px > 0 {
        drop_small_blobs(&mut bytes, w, h, config.min_area_px);
    }
    bytes
}

/// Half-open pixel rectangle `[x0, x1) x [y0, y1)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Rect {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

impl Rect {
    fn grown(self, margin: usize, width: usize, height: usize) -> Self {
        Self {
            x0: self.x0.saturating_sub(margin),
            y0: self.y0.saturating_sub(margin),
            x1: (self.x1 + margin).min(width),
            y1: (self.y1 + margin).min(height),
        }
    }
}

/// Smallest rectangle holding every non-zero byte, or None for an empty mask.
fn bounding_box(bytes: &[u8], width: usize, height: usize) -> Option<Rect> {
    let mut columns = vec![0u8; width];
    let (mut y0, mut y1) = (height, 0);
    for (y, row) in bytes.chunks_exact(width).enumerate() {
        // OR-folds vectorise; no early exit on purpose.
        let any = row.iter().fold(0u8, |a, &v| a | v);
        if any != 0 {
            y0 = y0.min(y);
            y1 = y + 1;
            for (c, &v) in columns.iter_mut().zip(row) {
                *c |= v;
            }
        }
    }
    let x0 = columns.iter().position(|&c| c != 0)?;
    let x1 = columns.iter().rposition(|&c| c != 0)? + 1;
    Some(Rect { x0, y0, x1, y1 })
}

/// A run of on-pixels `[x0, x1)` in row `y`.
#[derive(Clone, Copy, Debug)]
struct Run {
    y: u32,
    x0: u32,
    x1: u32,
}

/// Turns off the 8-connected blobs of 0/1 bytes with fewer than `min_area_px` pixels.
fn drop_small_blobs(bytes: &mut [u8], w: usize, h: usize, min_area_px: u32) {
    let mut runs: Vec<Run> = Vec::new();
    let mut row_starts = Vec::with_capacity(h + 1);
    let mut parent: Vec<u32> = Vec::new();
    for y in 0..h {
        row_starts.push(runs.len());
        let row = &bytes[y * w..(y + 1) * w];
        let mut x = 0;
        while x < w {
            let Some(start) = row[x..].iter().position(|&v| v != 0) else {
                break;
            };
            let x0 = x + start;
            let len = row[x0..].iter().position(|&v| v == 0).unwrap_or(w - x0);
            x = x0 + len;
            runs.push(Run {
                y: y as u32,
                x0: x0 as u32,
                x1: x as u32,
            });
            parent.push((runs.len() - 1) as u32);
        }
    }
    row_starts.push(runs.len());
    // Join each run with the runs of the row above that touch it, diagonals included.
    for y in 1..h {
        let above = row_starts[y - 1]..row_starts[y];
        let mut first = above.start;
        for cur in row_starts[y]..row_starts[y + 1] {
            let Run { x0, x1, .. } = runs[cur];
            // Runs above that end left of x0 - 1 touch no later run of this row either.
            while first < above.end && runs[first].x1 < x0 {
                first += 1;
            }
            let mut k = first;
            while k < above.end && runs[k].x0 <= x1 {
                union(&mut parent, cur as u32, k as u32);
                k += 1;
            }
        }
    }
    let mut area = vec![0u32; runs.len()];
    for (i, run) in runs.iter().enumerate() {
        area[find(&mut parent, i as u32) as usize] += run.x1 - run.x0;
    }
    for (i, run) in runs.iter().enumerate() {
        if area[find(&mut parent, i as u32) as usize] < min_area_px {
            let start = run.y as usize * w;
            bytes[start + run.x0 as usize..start + run.x1 as usize].fill(0);
        }
    }
}

/// Opening then closing with a 3 x 3 square, in place, on 0/1 bytes.
fn open_close_3x3(bytes: &mut [u8], w: usize, h: usize) {
    let mut tmp = vec![0u8; w * h];
    let mut other = vec![0u8; w * h];
    let and = |a: u8, b: u8| a & b;
    let or = |a: u8, b: u8| a | b;
    filter_3x3(bytes, &mut other, &mut tmp, w, h, and);
    filter_3x3(&other, bytes, &mut tmp, w, h, or);
    filter_3x3(bytes, &mut other, &mut tmp, w, h, or);
    filter_3x3(&other, bytes, &mut tmp, w, h, and);
}

/// `dst = op` over the 3 x 3 window (clipped to the image) of `src`: a horizontal pass into
/// `tmp`, then a vertical one. `op` is `&` (erosion) or `|` (dilation) on 0/1 bytes.
fn filter_3x3(
    src: &[u8],
    dst: &mut [u8],
    tmp: &mut [u8],
    w: usize,
    h: usize,
    op: impl Fn(u8, u8) -> u8 + Copy,
) {
    for (s, t) in src.chunks_exact(w).zip(tmp.chunks_exact_mut(w)) {
        if w == 1 {
            t[0] = s[0];
            continue;
        }
        t[0] = op(s[0], s[1]);
        t[w - 1] = op(s[w - 2], s[w - 1]);
        let triples = s[..w - 2].iter().zip(&s[1..w - 1]).zip(&s[2..]);
        for (t, ((&a, &b), &c)) in t[1..w - 1].iter_mut().zip(triples) {
            *t = op(op(a, b), c);
        }
    }
    for y in 0..h {
        let row = |yy: usize| &tmp[yy * w..(yy + 1) * w];
        let (above, below) = (row(y.saturating_sub(1)), row((y + 1).min(h - 1)));
        let mid = row(y);
        let out = &mut dst[y * w..(y + 1) * w];
        for (o, ((&a, &b), &c)) in out.iter_mut().zip(above.iter().zip(mid).zip(below)) {
            *o = op(op(a, b), c);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;
    use imageproc::morphology::{close, open};
    use imageproc::region_labelling::{Connectivity, connected_components};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The radius-1 fast path equals imageproc's L-infinity opening + closing, borders and
    /// all, on random masks of several densities and odd shapes (1-px wide and tall too).
    #[test]
    fn fast_3x3_path_equals_imageproc() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for (w, h) in [(37u32, 23u32), (1, 9), (9, 1), (2, 2), (64, 48)] {
            for density in [0.1, 0.5, 0.9] {
                let bytes: Vec<u8> = (0..w * h)
                    .map(|_| u8::from(rng.random_bool(density)))
                    .collect();
                let mut fast = bytes.clone();
                open_close_3x3(&mut fast, w as usize, h as usize);
                let Some(gray) = GrayImage::from_raw(w, h, bytes) else {
                    panic!("size");
                };
                let slow = close(&open(&gray, Norm::LInf, 1), Norm::LInf, 1);
                let slow: Vec<u8> = slow.as_raw().iter().map(|&v| u8::from(v != 0)).collect();
                assert_eq!(fast, slow, "{w} x {h}, density {density}");
            }
        }
    }

    /// The run-based blob filter equals imageproc's labelling followed by an area count.
    #[test]
    fn run_labelling_equals_imageproc_components() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        for (w, h) in [(41u32, 29u32), (1, 12), (12, 1), (64, 48)] {
            for density in [0.2, 0.45, 0.6] {
                let bytes: Vec<u8> = (0..w * h)
                    .map(|_| u8::from(rng.random_bool(density)))
                    .collect();
                let mut fast = bytes.clone();
                drop_small_blobs(&mut fast, w as usize, h as usize, 6);
                let Some(gray) = GrayImage::from_raw(w, h, bytes) else {
                    panic!("size");
                };
                let labels = connected_components(&gray, Connectivity::Eight, Luma([0u8]));
                let mut areas = vec![0u32; (w * h + 1) as usize];
                for &l in labels.as_raw() {
                    areas[l as usize] += 1;
                }
                let slow: Vec<u8> = labels
                    .as_raw()
                    .iter()
                    .map(|&l| u8::from(l != 0 && areas[l as usize] >= 6))
                    .collect();
                assert_eq!(fast, slow, "{w} x {h}, density {density}");
            }
        }
    }

    /// Cleaning the bounding box (grown by r + 1) equals cleaning the whole image.
    #[test]
    fn cropped_cleanup_equals_whole_image_cleanup() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let (w, h) = (60usize, 40usize);
        for radius_px in [1u8, 2, 3] {
            let config = CleanupConfig {
                radius_px,
                min_area_px: 5,
            };
            let bytes: Vec<u8> = (0..w * h)
                .map(|i| {
                    let (x, y) = (i % w, i / w);
                    let inside = (15..40).contains(&x) && (10..30).contains(&y);
                    u8::from(inside && rng.random_bool(0.7))
                })
                .collect();
            let cropped = clean_bytes(bytes.clone(), w, h, &config);
            let whole = clean_all(bytes, w, h, &config);
            assert_eq!(cropped, whole, "radius {radius_px}");
        }
    }
}
