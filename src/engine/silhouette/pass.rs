//! The per-pixel pass: background difference and skin key in integer arithmetic, parallel
//! over bands of rows, one byte (0 or 1) out per pixel and mask. The two statistical tests,
//! the shadow test of [`DistanceMetric::ShadowAware`] and the Gaussian skin model, run in
//! `f32` on integer inputs (products of 8-bit values are exact in `f32` up to 2^24).

use rayon::prelude::*;

use super::{DistanceMetric, ShadowConfig, SkinKey, SkinModel};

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
    /// [`DistanceMetric::ShadowAware`]: what a foreground pixel by the Euclidean test may
    /// still be explained by.
    light: LightTest,
}

impl DiffTest {
    /// The test with the default [`ShadowConfig`] (see [`Self::with_shadow`]).
    pub(super) fn new(metric: DistanceMetric, threshold_levels: f64) -> Self {
        let t = threshold_levels.max(0.0);
        let limit = match metric {
            DistanceMetric::Euclidean | DistanceMetric::ShadowAware => (t * t).floor(),
            DistanceMetric::MaxChannel => t.floor(),
        };
        // 3 * 255^2 is the largest squared distance: clamp there (also handles +inf).
        Self {
            metric,
            limit: limit.min(f64::from(3 * 255 * 255)) as i32,
            light: LightTest::new(&ShadowConfig::default(), t),
        }
    }

    /// This test with the shadow and highlight range of `shadow` (used by
    /// [`DistanceMetric::ShadowAware`] only).
    pub(super) fn with_shadow(self, shadow: &ShadowConfig) -> Self {
        let t = f64::from(self.light.cd2_limit).sqrt();
        Self {
            light: LightTest::new(shadow, t),
            ..self
        }
    }
}

/// Horprasert's brightness and chromaticity distortions of a pixel `I` against its
/// background `B`, without a division or a square root: with `alpha = I.B / B.B`,
/// `alpha_low <= alpha` is `I.B >= alpha_low B.B`, and since `|I x B| = |B| CD`,
/// `CD <= t` is `|I x B|^2 <= t^2 B.B`. The cross product's components are exact integers
/// in `f32`; the sum of their squares (up to 1.3e10) is rounded by at most 1e-7 relative,
/// with no cancellation (a sum of squares).
#[derive(Clone, Copy, Debug)]
struct LightTest {
    alpha_low: f32,
    alpha_high: f32,
    /// `t^2`, levels^2.
    cd2_limit: f32,
}

impl LightTest {
    fn new(shadow: &ShadowConfig, threshold_levels: f64) -> Self {
        Self {
            alpha_low: shadow.alpha_low as f32,
            alpha_high: shadow.alpha_high as f32,
            cd2_limit: (threshold_levels * threshold_levels).min(f64::from(f32::MAX)) as f32,
        }
    }

    /// `I` is `B` darker (a shadow) or a little brighter (a highlight), same chroma. A black
    /// background pixel explains nothing (its chroma is undefined).
    #[inline(always)]
    fn explains(self, p: &[u8], q: &[u8]) -> bool {
        let i = [f32::from(p[0]), f32::from(p[1]), f32::from(p[2])];
        let b = [f32::from(q[0]), f32::from(q[1]), f32::from(q[2])];
        let bb = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
        let ib = i[0] * b[0] + i[1] * b[1] + i[2] * b[2];
        let cross = [
            i[1] * b[2] - i[2] * b[1],
            i[2] * b[0] - i[0] * b[2],
            i[0] * b[1] - i[1] * b[0],
        ];
        let cd2_bb = cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2];
        (bb > 0.0)
            & (ib >= self.alpha_low * bb)
            & (ib <= self.alpha_high * bb)
            & (cd2_bb <= self.cd2_limit * bb)
    }
}

/// BT.601 full range with 8-bit coefficients (each row of Cb, Cr sums to 0):
/// `(256 Y, 256 (Cb - 128), 256 (Cr - 128))`. With 8-bit inputs these fit 16 bits:
/// `256 Y <= 65 280` (u16) and the chroma terms stay within +-32 640 at every partial sum
/// (i16), so the block code runs in 16-bit lanes.
#[inline(always)]
pub(super) fn ycbcr256(r: u8, g: u8, b: u8) -> (u16, i16, i16) {
    let y = 77 * u16::from(r) + 150 * u16::from(g) + 29 * u16::from(b);
    let (r, g, b) = (i16::from(r), i16::from(g), i16::from(b));
    (y, -43 * r - 85 * g + 128 * b, 128 * r - 107 * g - 21 * b)
}

/// The skin test on the [`ycbcr256`] values: a luma floor and a chroma test.
#[derive(Clone, Copy, Debug)]
pub(super) struct SkinTest {
    y256_min: u16,
    chroma: ChromaTest,
}

#[derive(Clone, Copy, Debug)]
enum ChromaTest {
    /// [`SkinKey`]'s box as inclusive integer bounds on `256 (Cb - 128)`, `256 (Cr - 128)`.
    Box {
        cb256: (i16, i16),
        cr256: (i16, i16),
    },
    /// A [`super::GaussianSkin`] in the same units: `d^2 = a x^2 + 2 b x y + c y^2 <= d2_max`
    /// with `(x, y)` the chroma minus the mean, both times 256.
    Gaussian {
        mean256: [f32; 2],
        precision: [f32; 3],
        d2_max: f32,
    },
}

impl SkinTest {
    /// The box of `key`.
    pub(super) fn new(key: &SkinKey) -> Self {
        // Inclusive bounds: v / 256 >= lo is v >= ceil(256 lo), v / 256 <= hi is
        // v <= floor(256 hi), exactly, for integer v. Levels were checked to be in 0..=255.
        let lo = |v: f64| (256.0 * v).ceil().clamp(-32_768.0, 32_767.0) as i16;
        let hi = |v: f64| (256.0 * v).floor().clamp(-32_768.0, 32_767.0) as i16;
        Self {
            y256_min: y256(key.y_min),
            chroma: ChromaTest::Box {
                cb256: (lo(key.cb_min - 128.0), hi(key.cb_max - 128.0)),
                cr256: (lo(key.cr_min - 128.0), hi(key.cr_max - 128.0)),
            },
        }
    }

    /// The test `model` asks for: the box of `key`, or the Gaussian (an unusable covariance,
    /// which validation refuses, accepts nothing).
    pub(super) fn with_model(key: &SkinKey, model: &SkinModel) -> Self {
        let SkinModel::Gaussian(g) = model else {
            return Self::new(key);
        };
        let (precision, d2_max) = match g.precision() {
            // Chroma in units of 1/256 level: d^2 = (x / 256)^T P (x / 256).
            Some(p) => (p.map(|v| (v / 65_536.0) as f32), g.max_mahalanobis.powi(2)),
            None => ([0.0; 3], -1.0),
        };
        Self {
            y256_min: y256(g.y_min),
            chroma: ChromaTest::Gaussian {
                mean256: g.mean.map(|m| (256.0 * (m - 128.0)) as f32),
                precision,
                d2_max: d2_max as f32,
            },
        }
    }

    #[inline(always)]
    pub(super) fn is_skin(self, r: u8, g: u8, b: u8) -> bool {
        let (y, cb, cr) = ycbcr256(r, g, b);
        (y >= self.y256_min) & self.chroma.accepts(cb, cr)
    }

    #[inline(always)]
    fn block(self, p: &[u8; 3 * BLOCK_PX], out: &mut [u8; BLOCK_PX]) {
        // One loop per kind (the test inlined into it), so each vectorises without a
        // branch inside.
        let y256_min = self.y256_min;
        let fill = |out: &mut [u8; BLOCK_PX], chroma: fn(ChromaTest, i16, i16) -> bool| {
            for (k, o) in out.iter_mut().enumerate() {
                let (y, cb, cr) = ycbcr256(p[3 * k], p[3 * k + 1], p[3 * k + 2]);
                *o = u8::from((y >= y256_min) & chroma(self.chroma, cb, cr));
            }
        };
        match self.chroma {
            ChromaTest::Box { .. } => fill(out, ChromaTest::box_accepts),
            ChromaTest::Gaussian { .. } => fill(out, ChromaTest::gaussian_accepts),
        }
    }
}

impl ChromaTest {
    #[inline(always)]
    fn accepts(self, cb: i16, cr: i16) -> bool {
        match self {
            ChromaTest::Box { .. } => self.box_accepts(cb, cr),
            ChromaTest::Gaussian { .. } => self.gaussian_accepts(cb, cr),
        }
    }

    #[inline(always)]
    fn box_accepts(self, cb: i16, cr: i16) -> bool {
        let ChromaTest::Box { cb256, cr256 } = self else {
            return false;
        };
        (cb >= cb256.0) & (cb <= cb256.1) & (cr >= cr256.0) & (cr <= cr256.1)
    }

    #[inline(always)]
    fn gaussian_accepts(self, cb: i16, cr: i16) -> bool {
        let ChromaTest::Gaussian {
            mean256,
            precision: [a, b, c],
            d2_max,
        } = self
        else {
            return false;
        };
        let x = f32::from(cb) - mean256[0];
        let y = f32::from(cr) - mean256[1];
        a * x * x + 2.0 * b * x * y + c * y * y <= d2_max
    }
}

fn y256(y_min: f64) -> u16 {
    (256.0 * y_min).ceil().clamp(0.0, 65_535.0) as u16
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
            DistanceMetric::Euclidean | DistanceMetric::ShadowAware => {
                d.iter().map(|&v| i32::from(v) * i32::from(v)).sum()
            }
            DistanceMetric::MaxChannel => i32::from(d[0].max(d[1]).max(d[2])),
        };
        let lit = self.metric == DistanceMetric::ShadowAware && self.light.explains(p, q);
        u8::from(distance > self.limit && !lit)
    }

    /// Foreground bytes of one block; returns their OR (non-zero if any pixel is on).
    #[inline(always)]
    fn block(self, p: &[u8; 3 * BLOCK_PX], q: &[u8; 3 * BLOCK_PX], out: &mut [u8; BLOCK_PX]) -> u8 {
        let mut any = 0;
        match self.metric {
            DistanceMetric::Euclidean | DistanceMetric::ShadowAware => {
                // Squares of |d| <= 255 fit u16; the sum of three needs u32. Summed over
                // every run of three bytes (contiguous, so it vectorises), of which each
                // pixel's is the one at its first byte.
                let mut sq = [0u32; 3 * BLOCK_PX + 2];
                for ((s, &a), &b) in sq.iter_mut().zip(p).zip(q) {
                    let d = u16::from(a.abs_diff(b));
                    *s = u32::from(d * d);
                }
                let limit = self.limit as u32;
                let mut over = [0u8; 3 * BLOCK_PX];
                for (i, v) in over.iter_mut().enumerate() {
                    *v = u8::from(sq[i] + sq[i + 1] + sq[i + 2] > limit);
                }
                for (k, o) in out.iter_mut().enumerate() {
                    *o = over[3 * k];
                    any |= *o;
                }
                if self.metric == DistanceMetric::ShadowAware && any != 0 {
                    // Only the few pixels the Euclidean test calls foreground.
                    any = 0;
                    for (k, o) in out.iter_mut().enumerate() {
                        let px = 3 * k..3 * k + 3;
                        if *o != 0 && self.light.explains(&p[px.clone()], &q[px]) {
                            *o = 0;
                        }
                        any |= *o;
                    }
                }
            }
            DistanceMetric::MaxChannel => {
                // `limit` is at least 0; from 255 on nothing is foreground, as `m > 255` for
                // a u8: the compare stays in 8-bit lanes. The max of three channels is above
                // it when any channel is: each byte compared, then the OR over every run of
                // three bytes (contiguous, so both vectorise), of which each pixel's is the
                // one at its first byte.
                let limit = self.limit.clamp(0, 255) as u8;
                let mut over = [0u8; 3 * BLOCK_PX + 2];
                for ((v, &a), &b) in over.iter_mut().zip(p).zip(q) {
                    *v = u8::from(a.abs_diff(b) > limit);
                }
                let mut runs = [0u8; 3 * BLOCK_PX];
                for (i, v) in runs.iter_mut().enumerate() {
                    *v = over[i] | over[i + 1] | over[i + 2];
                }
                for (k, o) in out.iter_mut().enumerate() {
                    *o = runs[3 * k];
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

    /// The block code (32 pixels at a time, the channels run together) gives what the
    /// per-pixel definition gives, for every metric and at thresholds on and around the
    /// 8-bit edges, on an image whose width leaves pixels outside whole blocks.
    #[test]
    fn the_block_difference_equals_the_per_pixel_test() {
        let (w, h) = (137, 11);
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut noise = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let background: Vec<u8> = (0..w * h * 3).map(|_| (noise() % 256) as u8).collect();
        // Near the background (noise), far from it (a person), and saturated channels.
        let image: Vec<u8> = background
            .iter()
            .map(|&b| match noise() % 4 {
                0 => b.saturating_add((noise() % 9) as u8),
                1 => (noise() % 256) as u8,
                2 => 255,
                _ => b.saturating_sub((noise() % 60) as u8),
            })
            .collect();
        for metric in [
            DistanceMetric::MaxChannel,
            DistanceMetric::Euclidean,
            DistanceMetric::ShadowAware,
        ] {
            for t in [
                0.0, 0.5, 1.0, 8.0, 40.0, 254.0, 254.5, 255.0, 256.0, 441.0, 442.0, 1e9,
            ] {
                let test = DiffTest::new(metric, t);
                let fg = difference(&image, &background, w, h, test);
                for (i, &f) in fg.iter().enumerate() {
                    let px = 3 * i..3 * i + 3;
                    let expected = test.pixel(&image[px.clone()], &background[px]);
                    assert_eq!(f, expected, "{metric:?} at {t}: pixel {i}");
                }
            }
        }
    }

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
        // Every fifth pixel is its background in a shadow (0.6 of it, +-1 level), so the
        // shadow-aware test explains some pixels and not others.
        for (p, q) in image
            .chunks_exact_mut(3)
            .zip(background.chunks_exact(3))
            .step_by(5)
        {
            for (a, &b) in p.iter_mut().zip(q) {
                *a = (0.6 * f64::from(b) + rng.random_range(-1.0..1.0)).round() as u8;
            }
        }
        let gaussian = SkinModel::Gaussian(super::super::GaussianSkin {
            mean: [105.0, 152.0],
            cov: [[30.0, -10.0], [-10.0, 40.0]],
            max_mahalanobis: 2.5,
            y_min: 40.0,
        });
        let cases = [
            (DistanceMetric::Euclidean, SkinModel::default()),
            (DistanceMetric::MaxChannel, SkinModel::default()),
            (DistanceMetric::ShadowAware, gaussian),
        ];
        for (metric, model) in cases {
            let key = SkinTest::with_model(&SkinKey::default(), &model);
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
            assert!(skin_ref.contains(&0), "{model:?}");
            if metric == DistanceMetric::ShadowAware {
                let euclidean = DiffTest::new(DistanceMetric::Euclidean, 20.0);
                let explained = image
                    .chunks_exact(3)
                    .zip(background.chunks_exact(3))
                    .filter(|(p, q)| euclidean.pixel(p, q) == 1 && diff.pixel(p, q) == 0)
                    .count();
                assert!(explained > 0);
            }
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
