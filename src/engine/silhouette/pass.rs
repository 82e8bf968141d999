//! The per-pixel pass: background difference and skin key in integer arithmetic, parallel
//! over bands of rows, one byte (0 or 1) out per pixel and mask.

use rayon::prelude::*;

use super::{DistanceMetric, SkinKey};

/// Rows per parallel task: 30 tasks for 480 rows, enough to balance two to eight cores
/// while keeping the per-task overhead (~1 us) far below the work (~10 us).
const ROWS_PER_TASK: usize = 16;

/// Background difference test: foreground when the distance is strictly above the threshold.
#[derive(Clone, Copy, Debug)]
pub(super) struct DiffTest {
    metric: DistanceMetric,
    /// Largest distance that is still background: `floor(t^2)` for the Euclidean distance
    /// (compared with the squared distance, no square root), `floor(t)` for the max.
    /// Distances are integers, so `d > t` is `d > floor(t)` exactly.
    limit: i32,
}

impl DiffTest {
    pub(super) fn new(metric: DistanceMetric, threshold_levels: f64) -> Self {
        let t = threshold_levels.max(0.0);
        let limit = match metric {
            DistanceMetric::Euclidean => (t * t).floor(),
            DistanceMetric::MaxChannel => t.floor(),
        };
        // 3 * 255^2 is the largest squared distance: clamp there (also handles +inf).
        Self {
            metric,
            limit: limit.min(f64::from(3 * 255 * 255)) as i32,
        }
    }
}

/// [`SkinKey`] as integer bounds on `256 Y`, `256 (Cb - 128)` and `256 (Cr - 128)`.
/// With 8-bit inputs these fit 16 bits: `256 Y <= 65 280` (u16) and the chroma terms stay
/// within +-32 640 at every partial sum (i16), so the block code runs in 16-bit lanes.
#[derive(Clone, Copy, Debug)]
pub(super) struct SkinTest {
    y256_min: u16,
    cb256: (i16, i16),
    cr256: (i16, i16),
}

impl SkinTest {
    pub(super) fn new(key: &SkinKey) -> Self {
        // Inclusive bounds: v / 256 >= lo is v >= ceil(256 lo), v / 256 <= hi is
        // v <= floor(256 hi), exactly, for integer v. Levels were checked to be in 0..=255.
        let lo = |v: f64| (256.0 * v).ceil().clamp(-32_768.0, 32_767.0) as i16;
        let hi = |v: f64| (256.0 * v).floor().clamp(-32_768.0, 32_767.0) as i16;
        Self {
            y256_min: (256.0 * key.y_min).ceil().clamp(0.0, 65_535.0) as u16,
            cb256: (lo(key.cb_min - 128.0), hi(key.cb_max - 128.0)),
            cr256: (lo(key.cr_min - 128.0), hi(key.cr_max - 128.0)),
        }
    }

    /// BT.601 full range with 8-bit coefficients (each row of Cb, Cr sums to 0).
    #[inline(always)]
    fn is_skin(self, r: u8, g: u8, b: u8) -> bool {
        let y = 77 * u16::from(r) + 150 * u16::from(g) + 29 * u16::from(b);
        let (r, g, b) = (i16::from(r), i16::from(g), i16::from(b));
        let cb = -43 * r - 85 * g + 128 * b;
        let cr = 128 * r - 107 * g - 21 * b;
        (y >= self.y256_min)
            & (cb >= self.cb256.0)
            & (cb <= self.cb256.1)
            & (cr >= self.cr256.0)
            & (cr <= self.cr256.1)
    }

    #[inline(always)]
    fn block(self, p: &[u8; 3 * BLOCK_PX], out: &mut [u8; BLOCK_PX]) {
        for (k, o) in out.iter_mut().enumerate() {
            *o = u8::from(self.is_skin(p[3 * k], p[3 * k + 1], p[3 * k + 2]));
        }
    }
}

/// Pixels per block of the inner loops: fixed-size arrays let the compiler unroll the RGB
/// de-interleaving and vectorise the arithmetic (about twice as fast as pixel by pixel).
const BLOCK_PX: usize = 32;

impl DiffTest {
    #[inline(always)]
    fn pixel(self, p: &[u8], q: &[u8]) -> u8 {
        let d = [
            p[0].abs_diff(q[0]),
            p[1].abs_diff(q[1]),
            p[2].abs_diff(q[2]),
        ];
        let distance = match self.metric {
            DistanceMetric::Euclidean => d.iter().map(|&v| i32::from(v) * i32::from(v)).sum(),
            DistanceMetric::MaxChannel => i32::from(d[0].max(d[1]).max(d[2])),
        };
        u8::from(distance > self.limit)
    }

    /// Foreground bytes of one block; returns their OR (non-zero if any pixel is on).
    #[inline(always)]
    fn block(self, p: &[u8; 3 * BLOCK_PX], q: &[u8; 3 * BLOCK_PX], out: &mut [u8; BLOCK_PX]) -> u8 {
        let mut any = 0;
        match self.metric {
            DistanceMetric::Euclidean => {
                // Squares of |d| <= 255 fit u16; the sum of three needs u32.
                let mut sq = [0u16; 3 * BLOCK_PX];
                for ((s, &a), &b) in sq.iter_mut().zip(p).zip(q) {
                    let d = u16::from(a.abs_diff(b));
                    *s = d * d;
                }
                let limit = self.limit as u32;
                for (k, o) in out.iter_mut().enumerate() {
                    let sum =
                        u32::from(sq[3 * k]) + u32::from(sq[3 * k + 1]) + u32::from(sq[3 * k + 2]);
                    *o = u8::from(sum > limit);
                    any |= *o;
                }
            }
            DistanceMetric::MaxChannel => {
                let mut d = [0u8; 3 * BLOCK_PX];
                for ((v, &a), &b) in d.iter_mut().zip(p).zip(q) {
                    *v = a.abs_diff(b);
                }
                for (k, o) in out.iter_mut().enumerate() {
                    let m = d[3 * k].max(d[3 * k + 1]).max(d[3 * k + 2]);
                    *o = u8::from(i32::from(m) > self.limit);
                    any |= *o;
                }
            }
        }
        any
    }
}

/// Splits a band into whole blocks and the pixels left over.
struct Blocks<'a> {
    image: &'a [[u8; 3 * BLOCK_PX]],
    image_rest: &'a [u8],
}

impl<'a> Blocks<'a> {
    fn new(rgb: &'a [u8]) -> Self {
        let (image, image_rest) = rgb.as_chunks::<{ 3 * BLOCK_PX }>();
        Self { image, image_rest }
    }
}

/// Foreground (0/1 per pixel) of an RGB image (`width * height * 3` bytes) against its
/// background of the same size (the caller checked the sizes).
pub(super) fn difference(
    image: &[u8],
    background: &[u8],
    width: usize,
    height: usize,
    test: DiffTest,
) -> Vec<u8> {
    let band = width * ROWS_PER_TASK;
    let mut fg = vec![0u8; width * height];
    fg.par_chunks_mut(band).enumerate().for_each(|(i, out)| {
        let rgb = i * band * 3..(i * band + out.len()) * 3;
        difference_band(&image[rgb.clone()], &background[rgb], out, test);
    });
    fg
}

fn difference_band(image: &[u8], background: &[u8], out: &mut [u8], test: DiffTest) {
    let (img, bg) = (Blocks::new(image), Blocks::new(background));
    let (out_blocks, out_rest) = out.as_chunks_mut::<BLOCK_PX>();
    for ((o, p), q) in out_blocks.iter_mut().zip(img.image).zip(bg.image) {
        test.block(p, q, o);
    }
    let rest = img
        .image_rest
        .chunks_exact(3)
        .zip(bg.image_rest.chunks_exact(3));
    for (o, (p, q)) in out_rest.iter_mut().zip(rest) {
        *o = test.pixel(p, q);
    }
}

/// Skin key (0/1 per pixel) of an RGB image.
pub(super) fn skin(image: &[u8], width: usize, height: usize, test: SkinTest) -> Vec<u8> {
    let band = width * ROWS_PER_TASK;
    let mut skin = vec![0u8; width * height];
    skin.par_chunks_mut(band).enumerate().for_each(|(i, out)| {
        let img = Blocks::new(&image[i * band * 3..(i * band + out.len()) * 3]);
        let (out_blocks, out_rest) = out.as_chunks_mut::<BLOCK_PX>();
        for (o, p) in out_blocks.iter_mut().zip(img.image) {
            test.block(p, o);
        }
        for (o, p) in out_rest.iter_mut().zip(img.image_rest.chunks_exact(3)) {
            *o = u8::from(test.is_skin(p[0], p[1], p[2]));
        }
    });
    skin
}

/// Foreground, and skin AND foreground, in one pass. The key runs only on blocks with
/// some foreground (a person fills a fraction of the image).
pub(super) fn both(
    image: &[u8],
    background: &[u8],
    width: usize,
    height: usize,
    diff: DiffTest,
    key: SkinTest,
) -> (Vec<u8>, Vec<u8>) {
    let band = width * ROWS_PER_TASK;
    let (mut fg, mut skin) = (vec![0u8; width * height], vec![0u8; width * height]);
    fg.par_chunks_mut(band)
        .zip(skin.par_chunks_mut(band))
        .enumerate()
        .for_each(|(i, (fg_out, skin_out))| {
            let rgb = i * band * 3..(i * band + fg_out.len()) * 3;
            let (img, bg) = (
                Blocks::new(&image[rgb.clone()]),
                Blocks::new(&background[rgb]),
            );
            let (fg_blocks, fg_rest) = fg_out.as_chunks_mut::<BLOCK_PX>();
            let (skin_blocks, skin_rest) = skin_out.as_chunks_mut::<BLOCK_PX>();
            let blocks = fg_blocks.iter_mut().zip(skin_blocks.iter_mut());
            for ((f, s), (p, q)) in blocks.zip(img.image.iter().zip(bg.image)) {
                if diff.block(p, q, f) != 0 {
                    key.block(p, s);
                    for (s, &f) in s.iter_mut().zip(f.iter()) {
                        *s &= f;
                    }
                }
            }
            let rest = img
                .image_rest
                .chunks_exact(3)
                .zip(bg.image_rest.chunks_exact(3));
            for ((f, s), (p, q)) in fg_rest.iter_mut().zip(skin_rest.iter_mut()).zip(rest) {
                *f = diff.pixel(p, q);
                *s = *f & u8::from(key.is_skin(p[0], p[1], p[2]));
            }
        });
    (fg, skin)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The integer key agrees with the floating-point BT.601 definition except within one
    /// level of a bound (the coefficient rounding moves a colour by < 1 level).
    #[test]
    fn integer_key_matches_float_ycbcr_away_from_the_bounds() {
        let key = SkinKey::default();
        let test = SkinTest::new(&key);
        let mut checked = 0;
        for r in (0..=255u8).step_by(5) {
            for g in (0..=255u8).step_by(5) {
                for b in (0..=255u8).step_by(5) {
                    let [rf, gf, bf] = [r, g, b].map(f64::from);
                    let y = 0.299 * rf + 0.587 * gf + 0.114 * bf;
                    let cb = 128.0 - 0.168_736 * rf - 0.331_264 * gf + 0.5 * bf;
                    let cr = 128.0 + 0.5 * rf - 0.418_688 * gf - 0.081_312 * bf;
                    let margin = [
                        y - key.y_min,
                        cb - key.cb_min,
                        key.cb_max - cb,
                        cr - key.cr_min,
                        key.cr_max - cr,
                    ];
                    if margin.iter().any(|m| m.abs() < 1.0) {
                        continue;
                    }
                    let float_skin = margin.iter().all(|&m| m > 0.0);
                    assert_eq!(test.is_skin(r, g, b), float_skin, "{r} {g} {b}");
                    checked += 1;
                }
            }
        }
        assert!(checked > 100_000);
    }

    /// Blocks of 32 pixels and the leftover pixels (a 37 px wide image has both in every
    /// band) give the per-pixel definition, for both metrics and the skin key.
    #[test]
    fn block_and_pixel_paths_agree() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (w, h) = (37, 21);
        let mut image: Vec<u8> = (0..w * h * 3).map(|_| rng.random()).collect();
        // Skin-coloured stretches so the key is exercised on both sides of its bounds.
        for px in image.chunks_exact_mut(3).step_by(3) {
            px.copy_from_slice(&[
                rng.random_range(150..230),
                rng.random_range(100..170),
                rng.random_range(80..140),
            ]);
        }
        let background: Vec<u8> = image
            .iter()
            .map(|&v| v.saturating_add(rng.random_range(0..40)))
            .collect();
        let key = SkinTest::new(&SkinKey::default());
        for metric in [DistanceMetric::Euclidean, DistanceMetric::MaxChannel] {
            let diff = DiffTest::new(metric, 20.0);
            let fg_ref: Vec<u8> = image
                .chunks_exact(3)
                .zip(background.chunks_exact(3))
                .map(|(p, q)| diff.pixel(p, q))
                .collect();
            let skin_ref: Vec<u8> = image
                .chunks_exact(3)
                .map(|p| u8::from(key.is_skin(p[0], p[1], p[2])))
                .collect();
            assert!(fg_ref.contains(&0) && fg_ref.contains(&1) && skin_ref.contains(&1));
            assert_eq!(difference(&image, &background, w, h, diff), fg_ref);
            assert_eq!(skin(&image, w, h, key), skin_ref);
            let (fg, both_skin) = both(&image, &background, w, h, diff, key);
            assert_eq!(fg, fg_ref);
            let and: Vec<u8> = fg_ref.iter().zip(&skin_ref).map(|(a, b)| a & b).collect();
            assert_eq!(both_skin, and);
        }
    }

    #[test]
    fn threshold_is_strict_and_exact_in_integers() {
        let bg = [100u8, 100, 100];
        // Distance exactly 10 (6, 8, 0): not above a threshold of 10, above 9.99.
        let px = [106u8, 108, 100];
        for (metric, at, below) in [
            (DistanceMetric::Euclidean, 10.0, 9.99),
            (DistanceMetric::MaxChannel, 8.0, 7.99),
        ] {
            let fg = |t: f64| difference(&px, &bg, 1, 1, DiffTest::new(metric, t)) == [1];
            assert!(!fg(at), "{metric:?}");
            assert!(fg(below), "{metric:?}");
        }
    }
}
