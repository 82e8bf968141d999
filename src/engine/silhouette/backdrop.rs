//! Backdrop keying ([`super::SilhouetteMode::Backdrop`]): the silhouette against a plain black,
//! blue or green backdrop, with no background image.
//!
//! - The backdrop's colour is the per-channel median of the image's border, a band
//!   [`BACKDROP_BORDER_PX`] wide: it stays the backdrop's while the object covers less than
//!   half of the border (an object may leave the frame).
//! - A pixel is foreground when its distance to that colour (the difference settings'
//!   [`DistanceMetric`]; Euclidean unless it is the max-channel one) is strictly above the
//!   threshold: [`Threshold::Levels`], or for [`Threshold::Auto`] one from the border's own
//!   spread ([`BackdropEstimate::auto_threshold_levels`]), like the background difference's
//!   threshold from the noise.
//! - The spread is measured on [`BORDER_STRETCHES`] stretches of the border (4 per side): each
//!   stretch's 99 % distance quantile, and their median. An object leaving the frame raises
//!   the stretches it crosses; the median ignores them while they are fewer than half.
//!
//! The per-pixel pass is integer code over bands of rows in parallel, as in `pass.rs`:
//! squared distances against a squared threshold, blocks of 32 pixels.

use image::RgbImage;
use rayon::prelude::*;

use super::{DistanceMetric, SilhouetteError, Threshold, check_image};

/// Width of the border band the backdrop is measured on (px): 17 664 pixels of a 640x480
/// image (a quantile from them moves by well under a level), narrow enough to stay on the
/// backdrop around an object that nearly fills the frame.
pub const BACKDROP_BORDER_PX: u32 = 8;
/// Lowest automatic threshold (levels, 12.5 % of full scale). A backdrop is one surface under
/// uneven light, brightest where the lamps aim, in the middle of the frame: there it departs
/// from the border's colour by more than the border itself varies (the Middlebury dino's
/// black cloth: 25-35 levels at its lit folds where the border stays under 10). A backdrop
/// is chosen to stand out from the subject by far more than that (the dino's plaster is
/// 100+ levels from its cloth; skin, 100+ from a blue or green screen).
pub const BACKDROP_FLOOR_LEVELS: f64 = 32.0;
/// The automatic threshold as a multiple of the border's spread (its 99 % distance quantile),
/// Euclidean distance: for a backdrop of sensor noise alone (sigma `s` per channel, the
/// distance chi-distributed with 3 degrees of freedom, 99 % quantile 3.368 s) this is
/// `5.5 s`, where the background difference puts its automatic threshold
/// ([`super::AUTO_SIGMA_MULTIPLE_EUCLIDEAN`]: about one false pixel in a million).
pub const BACKDROP_SPREAD_MULTIPLE_EUCLIDEAN: f64 = 5.5 / 3.368;
/// As [`BACKDROP_SPREAD_MULTIPLE_EUCLIDEAN`] for the max-channel distance: its noise-only 99 %
/// quantile is 2.935 s, the background difference's threshold 5.1 s
/// ([`super::AUTO_SIGMA_MULTIPLE_MAX_CHANNEL`]).
pub const BACKDROP_SPREAD_MULTIPLE_MAX_CHANNEL: f64 = 5.1 / 2.935;
/// Stretches of the border the spread is the median of: 4 per side, so an object that leaves
/// the frame through one side (or two corners' worth) leaves most of them on the backdrop,
/// each still ~1 100 pixels at 640x480.
pub const BORDER_STRETCHES: usize = 16;
const STRETCHES_PER_SIDE: usize = BORDER_STRETCHES / 4;
const SPREAD_QUANTILE: f64 = 0.99;
/// Rows per parallel task, as in the other per-pixel passes.
const ROWS_PER_TASK: usize = 16;
/// Pixels per block of the inner loop (fixed-size arrays vectorise).
const BLOCK_PX: usize = 32;
/// Largest Euclidean distance between two 8-bit colours, floored: sqrt(3) * 255.
const MAX_DISTANCE: usize = 441;

/// The backdrop of one image, measured on its border.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BackdropEstimate {
    /// Per-channel median of the border pixels.
    pub colour: [u8; 3],
    /// Median over the border's stretches of their 99 % quantile of the distance to
    /// `colour` (levels, the metric's).
    pub spread_levels: f64,
    /// Share of the border's pixels beyond the automatic threshold: the object where it
    /// leaves the frame.
    pub object_share: f64,
}

impl BackdropEstimate {
    /// The [`Threshold::Auto`] threshold (levels): the spread times the metric's multiple,
    /// never below [`BACKDROP_FLOOR_LEVELS`].
    pub fn auto_threshold_levels(&self, metric: DistanceMetric) -> f64 {
        let multiple = if is_max_channel(metric) {
            BACKDROP_SPREAD_MULTIPLE_MAX_CHANNEL
        } else {
            BACKDROP_SPREAD_MULTIPLE_EUCLIDEAN
        };
        (multiple * self.spread_levels).max(BACKDROP_FLOOR_LEVELS)
    }

    /// The threshold (levels) `threshold` gives with this backdrop.
    pub fn threshold_levels(&self, threshold: Threshold, metric: DistanceMetric) -> f64 {
        match threshold {
            Threshold::Levels(t) => t,
            Threshold::Auto => self.auto_threshold_levels(metric),
        }
    }
}

fn is_max_channel(metric: DistanceMetric) -> bool {
    matches!(metric, DistanceMetric::MaxChannel)
}

/// Measures the backdrop on an image's border (see the module doc). Errors on an empty image.
pub fn estimate_backdrop(
    image: &RgbImage,
    metric: DistanceMetric,
) -> Result<BackdropEstimate, SilhouetteError> {
    check_image(image, "frame")?;
    Ok(backdrop_of(image, metric))
}

/// [`estimate_backdrop`] of an image already checked to be non-empty.
pub(super) fn backdrop_of(image: &RgbImage, metric: DistanceMetric) -> BackdropEstimate {
    let mut channels = [[0u64; 256]; 3];
    for_border(image, |_, pixels| {
        for p in pixels.chunks_exact(3) {
            for (hist, &v) in channels.iter_mut().zip(p) {
                hist[usize::from(v)] += 1;
            }
        }
    });
    let colour = channels.map(|hist| quantile(&hist, 0.5) as u8);
    let mut stretches = vec![[0u64; MAX_DISTANCE + 1]; BORDER_STRETCHES];
    for_border(image, |stretch, pixels| {
        let hist = &mut stretches[stretch];
        for p in pixels.chunks_exact(3) {
            hist[distance(p, colour, metric)] += 1;
        }
    });
    let mut spreads: Vec<usize> = stretches
        .iter()
        .filter(|hist| hist.iter().any(|&n| n > 0))
        .map(|hist| quantile(hist, SPREAD_QUANTILE))
        .collect();
    spreads.sort_unstable();
    // The lower median: with an even count, the object's stretches cannot tip it.
    let spread = spreads.get(spreads.len().saturating_sub(1) / 2).copied();
    let mut estimate = BackdropEstimate {
        colour,
        spread_levels: spread.unwrap_or(0) as f64,
        object_share: 0.0,
    };
    let beyond = estimate.auto_threshold_levels(metric).floor() as usize;
    let (mut over, mut total) = (0u64, 0u64);
    for hist in &stretches {
        over += hist[(beyond + 1).min(MAX_DISTANCE + 1)..]
            .iter()
            .sum::<u64>();
        total += hist.iter().sum::<u64>();
    }
    estimate.object_share = over as f64 / total.max(1) as f64;
    estimate
}

/// Calls `f(stretch, pixels)` on runs of the border band's pixels (RGB bytes), every pixel
/// once; `stretch` numbers the [`BORDER_STRETCHES`] stretches, top and bottom rows (corners
/// included) by their column, the sides' remaining pixels by their row.
fn for_border(image: &RgbImage, mut f: impl FnMut(usize, &[u8])) {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let band = (BACKDROP_BORDER_PX as usize)
        .min(w.div_ceil(2))
        .min(h.div_ceil(2));
    let part = |i: usize, n: usize| (i * STRETCHES_PER_SIDE / n).min(STRETCHES_PER_SIDE - 1);
    for (y, row) in image.as_raw().chunks_exact(3 * w).enumerate() {
        // A row of the top or bottom band, or of an image too narrow for two side bands.
        if y < band || y >= h - band || 2 * band >= w {
            let side = if 2 * y < h { 0 } else { 2 };
            for k in 0..STRETCHES_PER_SIDE {
                let (x0, x1) = (k * w / STRETCHES_PER_SIDE, (k + 1) * w / STRETCHES_PER_SIDE);
                f(side * STRETCHES_PER_SIDE + k, &row[3 * x0..3 * x1]);
            }
        } else {
            // Only the band's pixels at either end of the row.
            let stretch = part(y, h);
            f(3 * STRETCHES_PER_SIDE + stretch, &row[..3 * band]);
            f(STRETCHES_PER_SIDE + stretch, &row[3 * (w - band)..]);
        }
    }
}

/// The metric's distance (floored to whole levels) between a pixel and the backdrop.
fn distance(p: &[u8], colour: [u8; 3], metric: DistanceMetric) -> usize {
    let d = [0, 1, 2].map(|c| u32::from(p[c].abs_diff(colour[c])));
    if is_max_channel(metric) {
        d[0].max(d[1]).max(d[2]) as usize
    } else {
        // Exact floor: below 2^18 a square root in f64 is off by far less than the gap
        // between sqrt(k^2 - 1) and k.
        f64::from(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() as usize
    }
}

/// The smallest value whose cumulative count reaches `p` of the total (0 when empty).
fn quantile(hist: &[u64], p: f64) -> usize {
    let total: u64 = hist.iter().sum();
    let target = (p * total as f64).ceil().max(1.0) as u64;
    let mut below = 0;
    for (value, &n) in hist.iter().enumerate() {
        below += n;
        if below >= target {
            return value;
        }
    }
    0
}

/// The key of one image: foreground where the distance to the backdrop colour is above the
/// threshold.
#[derive(Clone, Copy, Debug)]
pub(super) struct KeyTest {
    /// The backdrop colour repeated over a block, the `q` of every block's difference.
    colour_block: [u8; 3 * BLOCK_PX],
    max_channel: bool,
    /// Largest distance that is still backdrop: `floor(t^2)` for the Euclidean distance
    /// (compared with the squared distance), `floor(t)` for the max; `d > t` is
    /// `d > floor(t)` for integer distances.
    limit: u32,
}

impl KeyTest {
    pub(super) fn new(colour: [u8; 3], metric: DistanceMetric, threshold_levels: f64) -> Self {
        let t = threshold_levels.max(0.0);
        let max_channel = is_max_channel(metric);
        let limit = if max_channel {
            t.floor()
        } else {
            (t * t).floor()
        };
        let mut colour_block = [0; 3 * BLOCK_PX];
        for (i, v) in colour_block.iter_mut().enumerate() {
            *v = colour[i % 3];
        }
        Self {
            colour_block,
            max_channel,
            // 3 * 255^2 is the largest squared distance: clamp there (also handles +inf).
            limit: limit.min(f64::from(3 * 255 * 255)) as u32,
        }
    }

    #[inline(always)]
    fn pixel(&self, p: &[u8]) -> u8 {
        let d = [0, 1, 2].map(|c| u32::from(p[c].abs_diff(self.colour_block[c])));
        let distance = if self.max_channel {
            d[0].max(d[1]).max(d[2])
        } else {
            d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        };
        u8::from(distance > self.limit)
    }

    #[inline(always)]
    fn block(&self, p: &[u8; 3 * BLOCK_PX], out: &mut [u8; BLOCK_PX]) {
        if self.max_channel {
            let mut d = [0u8; 3 * BLOCK_PX];
            for ((v, &a), &b) in d.iter_mut().zip(p).zip(&self.colour_block) {
                *v = a.abs_diff(b);
            }
            for (k, o) in out.iter_mut().enumerate() {
                let m = d[3 * k].max(d[3 * k + 1]).max(d[3 * k + 2]);
                *o = u8::from(u32::from(m) > self.limit);
            }
        } else {
            // Squares of |d| <= 255 fit u16; the sum of three needs u32.
            let mut sq = [0u16; 3 * BLOCK_PX];
            for ((s, &a), &b) in sq.iter_mut().zip(p).zip(&self.colour_block) {
                let d = u16::from(a.abs_diff(b));
                *s = d * d;
            }
            for (k, o) in out.iter_mut().enumerate() {
                let sum =
                    u32::from(sq[3 * k]) + u32::from(sq[3 * k + 1]) + u32::from(sq[3 * k + 2]);
                *o = u8::from(sum > self.limit);
            }
        }
    }
}

/// Foreground (0/1 per pixel) of an RGB image (`width * height * 3` bytes).
pub(super) fn key(image: &[u8], width: usize, height: usize, test: &KeyTest) -> Vec<u8> {
    let band = width * ROWS_PER_TASK;
    let mut fg = vec![0u8; width * height];
    fg.par_chunks_mut(band).enumerate().for_each(|(i, out)| {
        let rgb = &image[i * band * 3..(i * band + out.len()) * 3];
        let (blocks, rest) = rgb.as_chunks::<{ 3 * BLOCK_PX }>();
        let (out_blocks, out_rest) = out.as_chunks_mut::<BLOCK_PX>();
        for (o, p) in out_blocks.iter_mut().zip(blocks) {
            test.block(p, o);
        }
        for (o, p) in out_rest.iter_mut().zip(rest.chunks_exact(3)) {
            *o = test.pixel(p);
        }
    });
    fg
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_distr::{Distribution, Normal};

    /// A backdrop of `colour` with Gaussian noise `sigma` per channel, and a disc of
    /// `object` colour in the middle.
    fn scene(colour: [u8; 3], sigma: f64, object: [u8; 3], radius: f64) -> RgbImage {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let noise = Normal::new(0.0, sigma).unwrap();
        RgbImage::from_fn(160, 120, |x, y| {
            let inside = (f64::from(x) - 80.0).hypot(f64::from(y) - 60.0) < radius;
            let base = if inside { object } else { colour };
            image::Rgb(base.map(|v| (f64::from(v) + noise.sample(&mut rng)).round() as u8))
        })
    }

    #[test]
    fn a_green_screen_is_measured_on_the_border_despite_an_object_leaving_the_frame() {
        let green = [40, 170, 60];
        // Radius 70 in a 160x120 frame: the disc leaves it at the top and the bottom, over
        // 94 of the 160 columns (~30 % of the border band).
        let image = scene(green, 2.0, [200, 150, 130], 70.0);
        let e = estimate_backdrop(&image, DistanceMetric::Euclidean).unwrap();
        assert!(
            e.colour.iter().zip(green).all(|(&a, b)| a.abs_diff(b) <= 1),
            "{e:?}"
        );
        assert!(e.object_share > 0.2 && e.object_share < 0.4, "{e:?}");
        // Noise alone: the spread is the 99 % quantile of a chi(3) of sigma 2, 6.7 levels;
        // one level of flooring either way.
        assert!((e.spread_levels - 3.368 * 2.0).abs() <= 1.5, "{e:?}");
        // The floor decides with this little noise.
        assert_eq!(
            e.auto_threshold_levels(DistanceMetric::Euclidean),
            BACKDROP_FLOOR_LEVELS
        );
        // Noisier: the threshold is where the background difference puts it, 5.5 sigma,
        // within the quantile's sampling error (~5 % from 264 pixels per stretch) and flooring.
        let noisy = scene(green, 12.0, [0, 0, 0], 0.0);
        let t = estimate_backdrop(&noisy, DistanceMetric::Euclidean)
            .unwrap()
            .auto_threshold_levels(DistanceMetric::Euclidean);
        assert!((t / (5.5 * 12.0) - 1.0).abs() <= 0.1, "{t}");
    }

    #[test]
    fn the_key_keeps_the_object_and_drops_the_backdrop() {
        let image = scene([10, 10, 14], 3.0, [180, 160, 150], 30.0);
        let e = backdrop_of(&image, DistanceMetric::Euclidean);
        let test = KeyTest::new(e.colour, DistanceMetric::Euclidean, 32.0);
        let fg = key(image.as_raw(), 160, 120, &test);
        let area = fg.iter().filter(|&&v| v == 1).count() as f64;
        let disc = std::f64::consts::PI * 30.0 * 30.0;
        // The disc's edge pixels either way (its perimeter, 2 pi r).
        assert!(
            (area - disc).abs() <= 2.0 * std::f64::consts::PI * 30.0,
            "{area} vs {disc}"
        );
        assert_eq!(fg[0], 0);
        assert_eq!(fg[60 * 160 + 80], 1);
    }

    /// Blocks and the pixels left over agree with the per-pixel definition, both metrics,
    /// and the threshold is strict.
    #[test]
    fn block_and_pixel_paths_agree() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (w, h) = (37, 21);
        let image: Vec<u8> = (0..w * h * 3).map(|_| rng.random()).collect();
        let colour = [90, 120, 30];
        for metric in [DistanceMetric::Euclidean, DistanceMetric::MaxChannel] {
            let test = KeyTest::new(colour, metric, 60.0);
            let reference: Vec<u8> = image.chunks_exact(3).map(|p| test.pixel(p)).collect();
            assert!(reference.contains(&0) && reference.contains(&1));
            assert_eq!(key(&image, w, h, &test), reference);
        }
        // Distance exactly 10 (6, 8, 0) from the colour: not above 10, above 9.99.
        let px = [96u8, 128, 30];
        let fg = |t| {
            key(
                &px,
                1,
                1,
                &KeyTest::new(colour, DistanceMetric::Euclidean, t),
            )
        };
        assert_eq!(fg(10.0), [0]);
        assert_eq!(fg(9.99), [1]);
    }

    #[test]
    fn every_pixel_of_the_border_band_is_visited_once() {
        for (w, h) in [(160, 120), (37, 21), (17, 4), (3, 1)] {
            // Each pixel holds its own index, so a pixel seen twice or never shows.
            let mut image = RgbImage::new(w, h);
            for (i, p) in image.pixels_mut().enumerate() {
                p.0 = [(i % 256) as u8, (i / 256 % 256) as u8, (i / 65_536) as u8];
            }
            let mut seen = vec![0u32; (w * h) as usize];
            let mut stretches = [0usize; BORDER_STRETCHES];
            for_border(&image, |stretch, pixels| {
                stretches[stretch] += pixels.len() / 3;
                for p in pixels.chunks_exact(3) {
                    let i =
                        usize::from(p[0]) + 256 * usize::from(p[1]) + 65_536 * usize::from(p[2]);
                    seen[i] += 1;
                }
            });
            let band = (BACKDROP_BORDER_PX as usize)
                .min(w.div_ceil(2) as usize)
                .min(h.div_ceil(2) as usize);
            for (i, &n) in seen.iter().enumerate() {
                let (x, y) = (i % w as usize, i / w as usize);
                let in_band =
                    x < band || y < band || x + band >= w as usize || y + band >= h as usize;
                assert_eq!(n, u32::from(in_band), "{w}x{h}: pixel ({x}, {y})");
            }
            if w >= 32 && h >= 32 {
                assert!(stretches.iter().all(|&n| n > 0), "{w}x{h}: {stretches:?}");
            }
        }
    }

    #[test]
    fn tiny_images_are_all_border() {
        let image = RgbImage::from_pixel(3, 1, image::Rgb([0, 0, 255]));
        let e = estimate_backdrop(&image, DistanceMetric::MaxChannel).unwrap();
        assert_eq!(e.colour, [0, 0, 255]);
        assert_eq!(e.spread_levels, 0.0);
        assert!(estimate_backdrop(&RgbImage::new(0, 4), DistanceMetric::Euclidean).is_err());
    }
}
