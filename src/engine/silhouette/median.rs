//! Background from frames: the per-pixel, per-channel median.
//!
//! A pixel that shows the room in more than half of the frames gets the room's colour,
//! whatever moved over it the rest of the time. With an even count the two middle values
//! are averaged (rounded half up). The noise of the result is ~1.25 / sqrt(N) of a single
//! frame's, so a median of many frames is also a cleaner background than one exposure.

use image::RgbImage;
use rayon::prelude::*;

use super::SilhouetteError;

/// Per-pixel, per-channel median of frames of one size; parallel over rows.
pub fn median_background(frames: &[RgbImage]) -> Result<RgbImage, SilhouetteError> {
    let Some(first) = frames.first() else {
        return Err(SilhouetteError::NoFrames);
    };
    let (width, height) = first.dimensions();
    if width == 0 || height == 0 {
        return Err(SilhouetteError::EmptyImage {
            what: "first frame",
        });
    }
    for (index, f) in frames.iter().enumerate() {
        if f.dimensions() != (width, height) {
            return Err(SilhouetteError::FrameSizeMismatch {
                index,
                frame_px: [f.width(), f.height()],
                first_px: [width, height],
            });
        }
    }
    let row_len = width as usize * 3;
    let raws: Vec<&[u8]> = frames.iter().map(|f| f.as_raw().as_slice()).collect();
    let mut out = vec![0u8; row_len * height as usize];
    out.par_chunks_mut(row_len).enumerate().for_each_init(
        || vec![0u8; raws.len()],
        |values, (y, row)| {
            let start = y * row_len;
            for (i, o) in row.iter_mut().enumerate() {
                for (v, raw) in values.iter_mut().zip(&raws) {
                    *v = raw[start + i];
                }
                *o = median_of(values);
            }
        },
    );
    // The buffer has exactly width * height * 3 bytes.
    RgbImage::from_raw(width, height, out).ok_or(SilhouetteError::EmptyImage { what: "median" })
}

/// Median of a non-empty slice (reordered in place); mean of the two middles when even.
fn median_of(values: &mut [u8]) -> u8 {
    let n = values.len();
    let (left, mid, _) = values.select_nth_unstable(n / 2);
    let upper = *mid;
    if n % 2 == 1 {
        return upper;
    }
    // `left` holds the n/2 smallest values; its maximum is the lower middle.
    let lower = left.iter().copied().max().unwrap_or(upper);
    ((u16::from(lower) + u16::from(upper)).div_ceil(2)) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median_of(&mut [5]), 5);
        assert_eq!(median_of(&mut [9, 1, 5]), 5);
        assert_eq!(median_of(&mut [9, 1, 4, 5]), 5);
        assert_eq!(median_of(&mut [255, 254]), 255);
        assert_eq!(median_of(&mut [0, 255, 255, 0, 7]), 7);
    }
}
