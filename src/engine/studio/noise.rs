//! Counter-based sensor noise for the studio renderer.
//!
//! Every value is a pure function of (seed, stream, pixel, channel): a splitmix64 hash
//! split into twelve 5-bit uniforms, four per channel, whose Irwin-Hall sum, centred and scaled, is close to a
//! standard normal (within +-3.46 sigma, exact variance). So the noise of an image does not
//! depend on the order in which threads render it, and costs one hash per pixel.

/// The 64-bit golden ratio, splitmix64's increment.
const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// splitmix64's finaliser: a bijective, well-mixed hash of a 64-bit counter.
pub fn splitmix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Key of one image's noise (mix the stream in before the seed, so nearby seeds and streams
/// do not give shifted copies of each other).
pub fn image_key(seed: u64, stream: u64) -> u64 {
    splitmix64(splitmix64(seed.wrapping_add(GOLDEN)) ^ stream.wrapping_mul(GOLDEN))
}

/// Bits per uniform: 12 uniforms (4 per channel) from one 64-bit hash. 32 levels per
/// uniform make the sum step 0.05 sigma, far finer than the 8-bit rounding that follows.
const PIECE_BITS: u32 = 5;
const PIECE_MASK: u64 = (1 << PIECE_BITS) - 1;
const PIECE_LEVELS: f64 = (1u64 << PIECE_BITS) as f64;

/// Approximately standard-normal noise for the three channels of one pixel.
#[inline]
pub fn gaussian_noise(key: u64, pixel_index: u64) -> [f64; 3] {
    // Irwin-Hall of 4 uniforms: a piece u stands for (u + 0.5) / L, mean 1/2, variance
    // (1 - 1/L^2) / 12; four of them have mean 2 and variance (1 - 1/L^2) / 3.
    let scale = (3.0 / (1.0 - 1.0 / (PIECE_LEVELS * PIECE_LEVELS))).sqrt() / PIECE_LEVELS;
    let h = splitmix64(key ^ pixel_index.wrapping_mul(GOLDEN));
    std::array::from_fn(|channel| {
        let bits = h >> (4 * PIECE_BITS * channel as u32);
        let sum = (bits & PIECE_MASK)
            + ((bits >> PIECE_BITS) & PIECE_MASK)
            + ((bits >> (2 * PIECE_BITS)) & PIECE_MASK)
            + ((bits >> (3 * PIECE_BITS)) & PIECE_MASK);
        // At most 4 * 31: exact in i32 and f64.
        (f64::from(sum as i32) + 2.0 - 2.0 * PIECE_LEVELS) * scale
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_deterministic_standard_and_independent_across_streams() {
        let (a, b) = (image_key(7, 3), image_key(7, 4));
        assert_eq!(gaussian_noise(a, 12), gaussian_noise(a, 12));
        let n = 200_000u64;
        let (mut sum, mut sum_sq, mut cross) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let x = gaussian_noise(a, i);
            let y = gaussian_noise(b, i);
            sum += x[0];
            sum_sq += x[2] * x[2];
            // Across streams and across channels of one pixel.
            cross += x[1] * y[1] + x[0] * x[1];
        }
        let nf = n as f64;
        // Standard errors: 1/sqrt(n) ~ 0.0022 for the mean and the correlation, about
        // sqrt(2/n) ~ 0.003 for the variance; allow 5 of them.
        assert!((sum / nf).abs() < 0.012);
        assert!((sum_sq / nf - 1.0).abs() < 0.016);
        assert!((cross / nf).abs() < 0.02);
    }
}
