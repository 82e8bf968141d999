//! Sensor noise of a background difference and the automatic threshold derived from it.
//!
//! Where nothing moved, `image - background` is the noise of both exposures: per channel
//! about normal with a sigma `s` (sqrt(2) x the sensor sigma for two single exposures, less
//! with a median background). [`estimate_noise`] measures `s` robustly from a histogram of
//! the per-channel absolute differences of every [`NOISE_ROW_STEP`]-th row:
//! 1. the 25 % quantile of `|d|` gives a first sigma (that quantile stays a noise value even
//!    when up to 3/4 of the pixels are foreground, at the price of an over-estimate of
//!    about 1 / (1 - foreground share));
//! 2. pixels whose largest channel difference is beyond 4 first sigmas (+1 level of
//!    rounding) are dropped as foreground, and the median of `|d|` over the rest
//!    (the MAD, the differences have median 0) gives the sigma: `s = MAD / 0.6745`.
//!
//! Quantiles are interpolated inside the integer bins (`|d| = k` collects `[k - 0.5,
//! k + 0.5)`, `0` collects `[0, 0.5)`), so `s` is resolved well below one level.

use image::RgbImage;

use super::{DistanceMetric, SilhouetteError, check_pair};

/// Multiple of the noise sigma for [`super::Threshold::Auto`] with the Euclidean distance.
/// Noise alone gives `|d| / s` a chi distribution with 3 degrees of freedom (Maxwell);
/// `P(|d| > 5.5 s) = 2 Q(5.5) + sqrt(2 / pi) 5.5 exp(-5.5^2 / 2) ~ 1e-6`: about one false
/// pixel per million, 0.3 per 640 x 480 image, before the clean-up.
pub const AUTO_SIGMA_MULTIPLE_EUCLIDEAN: f64 = 5.5;
/// Multiple of the noise sigma for [`super::Threshold::Auto`] with the max-channel distance:
/// `P(max |d_c| > 5.1 s) = 1 - (1 - 2 Q(5.1))^3 ~ 6 Q(5.1) ~ 1e-6`, as for the Euclidean.
pub const AUTO_SIGMA_MULTIPLE_MAX_CHANNEL: f64 = 5.1;
/// Lowest automatic threshold (levels, 3 % of full scale). A clean synthetic image would
/// otherwise get a threshold near 0 and mark every rounding step; below ~8 levels a
/// difference is as likely 8-bit rounding, compression artefacts or slow light drift as an
/// object.
pub const AUTO_FLOOR_LEVELS: f64 = 8.0;
/// Rows sampled for the noise estimate: every 16th row of 480 gives 30 x 640 x 3 = 57 600
/// channel differences, which pin the MAD to ~0.5 % (its standard error is about
/// 1.25 s / sqrt(n)) at a sixteenth of the cost of a full pass.
pub const NOISE_ROW_STEP: usize = 16;

/// `|z|` quantiles of the standard normal: `P(|z| < q) = p` for p = 0.25 and 0.5.
const HALF_NORMAL_Q25: f64 = 0.318_639;
const HALF_NORMAL_Q50: f64 = 0.674_490;
/// Second pass keeps pixels whose channels are all within this many first-pass sigmas.
const FOREGROUND_CUT_SIGMAS: f64 = 4.0;

/// Robust estimate of the noise of a background difference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseEstimate {
    /// Sigma of one channel of `image - background`, in 8-bit levels.
    pub sigma_levels: f64,
    /// Channel differences the final median was taken over.
    pub samples: u64,
}

impl NoiseEstimate {
    /// The [`super::Threshold::Auto`] threshold (levels) for a metric.
    pub fn auto_threshold_levels(&self, metric: DistanceMetric) -> f64 {
        let multiple = match metric {
            // Shadow-aware: the Euclidean test, then the shadow test within the same
            // threshold (see `ShadowConfig::default`).
            DistanceMetric::Euclidean | DistanceMetric::ShadowAware => {
                AUTO_SIGMA_MULTIPLE_EUCLIDEAN
            }
            DistanceMetric::MaxChannel => AUTO_SIGMA_MULTIPLE_MAX_CHANNEL,
        };
        (multiple * self.sigma_levels).max(AUTO_FLOOR_LEVELS)
    }
}

/// Noise of `image - background` (see the module doc). Errors if either is empty or their
/// sizes differ.
pub fn estimate_noise(
    image: &RgbImage,
    background: &RgbImage,
) -> Result<NoiseEstimate, SilhouetteError> {
    check_pair(image, background)?;
    Ok(noise_of(image, background))
}

/// [`estimate_noise`] for a pair already checked to be non-empty and of one size.
pub(super) fn noise_of(image: &RgbImage, background: &RgbImage) -> NoiseEstimate {
    let row_len = image.width() as usize * 3;
    let rows = || {
        image
            .as_raw()
            .chunks_exact(row_len)
            .zip(background.as_raw().chunks_exact(row_len))
            .step_by(NOISE_ROW_STEP)
    };
    let mut all = [0u64; 256];
    for (img, bg) in rows() {
        for (&a, &b) in img.iter().zip(bg) {
            all[usize::from(a.abs_diff(b))] += 1;
        }
    }
    let first_sigma = abs_quantile(&all, 0.25) / HALF_NORMAL_Q25;
    // Truncation at 4 sigma drops ~2e-4 of the noise-only pixels: no visible bias.
    let cut = (FOREGROUND_CUT_SIGMAS * first_sigma + 1.0).min(255.0) as u8;
    let mut quiet = [0u64; 256];
    for (img, bg) in rows() {
        for (p, q) in img.chunks_exact(3).zip(bg.chunks_exact(3)) {
            let d = [
                p[0].abs_diff(q[0]),
                p[1].abs_diff(q[1]),
                p[2].abs_diff(q[2]),
            ];
            if d[0].max(d[1]).max(d[2]) <= cut {
                for v in d {
                    quiet[usize::from(v)] += 1;
                }
            }
        }
    }
    let samples: u64 = quiet.iter().sum();
    let sigma_levels = if samples == 0 {
        first_sigma
    } else {
        abs_quantile(&quiet, 0.5) / HALF_NORMAL_Q50
    };
    NoiseEstimate {
        sigma_levels,
        samples,
    }
}

/// The `p`-quantile of a histogram of absolute integer differences, interpolated inside
/// the bins (bin 0 covers `[0, 0.5)`, bin k covers `[k - 0.5, k + 0.5)`).
fn abs_quantile(hist: &[u64; 256], p: f64) -> f64 {
    let total: u64 = hist.iter().sum();
    if total == 0 {
        return 0.0;
    }
    let target = p * total as f64;
    let mut below = 0.0;
    for (k, &n) in hist.iter().enumerate() {
        let n = n as f64;
        if n > 0.0 && below + n >= target {
            let (lo, width) = if k == 0 {
                (0.0, 0.5)
            } else {
                (k as f64 - 0.5, 1.0)
            };
            return lo + width * (target - below) / n;
        }
        below += n;
    }
    255.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_interpolates_inside_bins() {
        let mut h = [0u64; 256];
        h[0] = 10;
        h[1] = 10;
        // Half of the mass is in [0, 0.5), the rest spread over [0.5, 1.5).
        assert!((abs_quantile(&h, 0.5) - 0.5).abs() < 1e-12);
        assert!((abs_quantile(&h, 0.75) - 1.0).abs() < 1e-12);
        assert!((abs_quantile(&h, 0.25) - 0.25).abs() < 1e-12);
        assert_eq!(abs_quantile(&[0; 256], 0.5), 0.0);
    }
}
