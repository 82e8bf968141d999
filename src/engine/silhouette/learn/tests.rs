//! Learning a skin model on synthetic images: skin next to a beige wall whose chroma lies
//! inside the fixed box.

use image::Rgb;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::*;
use crate::engine::silhouette::{SilhouetteConfig, SilhouetteCutter, SilhouetteMode};

const W: u32 = 120;
const H: u32 = 80;
const NOISE_SIGMA: f64 = 2.0;
/// Albedos (0..1 per channel): the studio's skin, and a beige wall (Cb ~110, Cr ~140: inside
/// the default box, 20 levels of Cr away from the skin).
const SKIN: [f64; 3] = [0.80, 0.58, 0.46];
const BEIGE: [f64; 3] = [0.82, 0.74, 0.62];
/// Skin on the left third, shaded from 0.7 to 1.0 of the light down the rows (a chest
/// turning from the light); the wall on the rest.
fn scene(seed: u64) -> RgbImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let Ok(noise) = Normal::new(0.0, NOISE_SIGMA) else {
        panic!("sigma")
    };
    RgbImage::from_fn(W, H, |x, y| {
        let (albedo, light) = if x < W / 3 {
            (SKIN, 0.7 + 0.3 * f64::from(y) / f64::from(H))
        } else {
            (BEIGE, 0.9)
        };
        Rgb(albedo.map(|a| {
            (a * light * 255.0 + noise.sample(&mut rng))
                .round()
                .clamp(0.0, 255.0) as u8
        }))
    })
}

const SKIN_BOX: PixelRect = PixelRect {
    x: 5,
    y: 5,
    w: 30,
    h: 70,
};
const WALL_BOX: PixelRect = PixelRect {
    x: 60,
    y: 10,
    w: 50,
    h: 60,
};

#[test]
fn learned_gaussian_keeps_the_skin_and_rejects_a_beige_wall_the_box_accepts() {
    let image = scene(5);
    let Ok(learned) = learn_skin_model(&image, &[SKIN_BOX], &[WALL_BOX]) else {
        panic!("learn")
    };
    let marked = [MarkedImage {
        image: &image,
        skin: &[SKIN_BOX],
        background: &[WALL_BOX],
    }];
    let Ok(the_box) = skin_rates(&SkinKey::default(), &SkinModel::Box {}, &marked) else {
        panic!("box rates")
    };
    // The wall is far outside the skin's spread (2 levels of noise, a few of shading), so
    // the Gaussian reaches the background target while keeping nearly all skin; the box
    // accepts the wall.
    assert!(learned.rates.skin_kept >= 0.98, "{learned:?}");
    assert!(
        learned.rates.background_rejected >= Some(BACKGROUND_REJECTED_TARGET),
        "{learned:?}"
    );
    assert!(the_box.background_rejected < Some(0.1), "{the_box:?}");
    assert_eq!(learned.pixels, [30 * 70, 50 * 60]);
    // The mean is the skin's chroma (rounding of the 8-bit coefficients < 1 level).
    let expect = |rgb: [f64; 3]| {
        let y = 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2];
        [128.0 + 0.564 * (rgb[2] - y), 128.0 + 0.713 * (rgb[0] - y)]
    };
    let mid = expect(SKIN.map(|a| a * 0.85 * 255.0));
    for k in 0..2 {
        assert!(
            (learned.model.mean[k] - mid[k]).abs() < 1.5,
            "{learned:?} vs {mid:?}"
        );
    }
    // The cutter with the learned model: skin in, wall out.
    let config = SilhouetteConfig {
        mode: SilhouetteMode::Skin,
        skin_model: SkinModel::Gaussian(learned.model),
        ..SilhouetteConfig::default()
    };
    let Ok(mask) = SilhouetteCutter::new(config, None).and_then(|c| c.mask(&image)) else {
        panic!("mask")
    };
    assert!(mask.get(20, 40) && !mask.get(80, 40));
}

#[test]
fn without_background_the_threshold_is_the_default_and_no_rejection_is_reported() {
    let image = scene(6);
    let Ok(learned) = learn_skin_model(&image, &[SKIN_BOX], &[]) else {
        panic!("learn")
    };
    assert_eq!(learned.model.max_mahalanobis, DEFAULT_MAX_MAHALANOBIS);
    assert_eq!(learned.rates.background_rejected, None);
    // A Gaussian keeps 98.9 % within 3; the shading makes the skin a little less Gaussian.
    assert!(learned.rates.skin_kept > 0.95, "{learned:?}");
}

#[test]
fn background_like_the_skin_cannot_be_rejected_and_most_skin_is_kept() {
    let image = scene(7);
    // The "background" box is skin too: rejecting 99 % of it would drop the skin.
    let other_skin = PixelRect {
        x: 10,
        y: 0,
        w: 20,
        h: 80,
    };
    let Ok(learned) = learn_skin_model(&image, &[SKIN_BOX], &[other_skin]) else {
        panic!("learn")
    };
    assert!(learned.rates.skin_kept >= MIN_SKIN_KEPT, "{learned:?}");
    assert!(learned.rates.background_rejected < Some(0.5), "{learned:?}");
}

#[test]
fn bad_marks_are_refused_with_a_reason() {
    let image = scene(8);
    assert!(matches!(
        learn_skin_model(&image, &[], &[WALL_BOX]),
        Err(SkinLearnError::NoSkinBox)
    ));
    let outside = PixelRect {
        x: 100,
        y: 10,
        w: 30,
        h: 10,
    };
    let Err(e) = learn_skin_model(&image, &[outside], &[]) else {
        panic!("outside accepted")
    };
    assert!(e.to_string().contains("100,10,30,10"), "{e}");
    let tiny = PixelRect {
        x: 5,
        y: 5,
        w: 4,
        h: 4,
    };
    assert!(matches!(
        learn_skin_model(&image, &[tiny], &[]),
        Err(SkinLearnError::TooFewSkinPixels { got: 16, .. })
    ));
}

#[test]
fn boxes_parse_from_text() {
    assert_eq!(
        "560,330,60,90".parse::<PixelRect>(),
        Ok(PixelRect {
            x: 560,
            y: 330,
            w: 60,
            h: 90
        })
    );
    assert!("560,330,0,90".parse::<PixelRect>().is_err());
    assert!("560,330,60".parse::<PixelRect>().is_err());
    assert!("a,b,c,d".parse::<PixelRect>().is_err());
    assert_eq!(
        PixelRect::from_corners([10, 40], [4, 20]),
        PixelRect {
            x: 4,
            y: 20,
            w: 6,
            h: 20
        }
    );
}
