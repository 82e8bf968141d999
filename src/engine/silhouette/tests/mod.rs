//! Tests of the silhouette cutter on synthetic images with known shapes.
//!
//! The scene: a blue backdrop with a gentle brightness gradient, a skin-coloured disc shaded
//! from half to full light (as a limb turning away from the key light), and a grey-green
//! rectangle (the shirt), all with Gaussian sensor noise of 2 levels per channel in both the
//! background and the frame. Colours are the studio's albedos times the light.

use image::{Rgb, RgbImage};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::*;

const W: u32 = 160;
const H: u32 = 120;
const NOISE_SIGMA: f64 = 2.0;
const DISC: (f64, f64, f64) = (50.0, 60.0, 25.0);
const RECT: (u32, u32, u32, u32) = (100, 30, 140, 90);
/// Albedos of the studio's materials (0..1 per channel).
const SKIN: [f64; 3] = [0.80, 0.58, 0.46];
const SHIRT: [f64; 3] = [0.36, 0.46, 0.33];
const WALL: [f64; 3] = [0.10, 0.24, 0.78];
const FLOOR: [f64; 3] = [0.26, 0.33, 0.52];
const TROUSERS: [f64; 3] = [0.15, 0.15, 0.18];
const HAIR: [f64; 3] = [0.12, 0.08, 0.06];
const OCCLUDER: [f64; 3] = [0.24, 0.20, 0.17];

fn in_disc(x: u32, y: u32) -> bool {
    let (dx, dy) = (f64::from(x) + 0.5 - DISC.0, f64::from(y) + 0.5 - DISC.1);
    dx * dx + dy * dy < DISC.2 * DISC.2
}

fn in_rect(x: u32, y: u32) -> bool {
    (RECT.0..RECT.2).contains(&x) && (RECT.1..RECT.3).contains(&y)
}

fn lit(albedo: [f64; 3], light: f64) -> [f64; 3] {
    albedo.map(|a| a * light * 255.0)
}

/// Renders `colour(x, y)` (levels) with Gaussian noise, rounded and clamped to 8 bits.
fn render(seed: u64, sigma: f64, colour: impl Fn(u32, u32) -> [f64; 3]) -> RgbImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let Ok(noise) = Normal::new(0.0, sigma) else {
        panic!("bad sigma {sigma}");
    };
    RgbImage::from_fn(W, H, |x, y| {
        Rgb(colour(x, y).map(|v| (v + noise.sample(&mut rng)).round().clamp(0.0, 255.0) as u8))
    })
}

fn backdrop(x: u32, _y: u32) -> [f64; 3] {
    lit(WALL, 0.9 + 0.2 * f64::from(x) / f64::from(W))
}

/// Background and frame of the synthetic scene.
fn scene(seed: u64) -> (RgbImage, RgbImage) {
    let background = render(seed, NOISE_SIGMA, backdrop);
    let frame = render(seed + 1, NOISE_SIGMA, |x, y| {
        if in_disc(x, y) {
            // Half light on the left edge of the disc, full light on the right.
            let t = (f64::from(x) + 0.5 - (DISC.0 - DISC.2)) / (2.0 * DISC.2);
            lit(SKIN, 0.5 + 0.5 * t)
        } else if in_rect(x, y) {
            lit(SHIRT, 1.0)
        } else {
            backdrop(x, y)
        }
    });
    (background, frame)
}

/// Share of all pixels where the mask and the truth disagree.
fn error_rate(mask: &Mask, truth: impl Fn(u32, u32) -> bool) -> f64 {
    let mut wrong = 0usize;
    for y in 0..H {
        for x in 0..W {
            wrong += usize::from(mask.get(x as usize, y as usize) != truth(x, y));
        }
    }
    wrong as f64 / f64::from(W * H)
}

fn cutter(
    mode: SilhouetteMode,
    background: Option<RgbImage>,
    cleanup: CleanupConfig,
) -> SilhouetteCutter {
    let config = SilhouetteConfig {
        mode,
        cleanup,
        ..SilhouetteConfig::default()
    };
    match SilhouetteCutter::new(config, background) {
        Ok(c) => c,
        Err(e) => panic!("{e}"),
    }
}

const NO_CLEANUP: CleanupConfig = CleanupConfig {
    radius_px: 0,
    min_area_px: 0,
};

// The objects are > 100 levels from the backdrop against a threshold of ~16 levels, and the
// skin disc's chroma is > 4 levels inside the key at its darkest: noise (2 levels) flips
// essentially no pixel. What is left is the clean-up nibbling the few corner pixels of the
// digital disc, a few dozen at most, well under 1 % of the 19 200 pixels.
const MAX_ERROR_RATE: f64 = 0.01;

#[test]
fn each_mode_matches_the_known_shapes() {
    let (background, frame) = scene(1);
    for cleanup in [CleanupConfig::default(), NO_CLEANUP] {
        let both = |x, y| in_disc(x, y) || in_rect(x, y);
        let diff = cutter(
            SilhouetteMode::Difference,
            Some(background.clone()),
            cleanup,
        );
        let skin = cutter(SilhouetteMode::Skin, None, cleanup);
        let combined = cutter(
            SilhouetteMode::SkinAndForeground,
            Some(background.clone()),
            cleanup,
        );
        let Ok(diff_mask) = diff.mask(&frame) else {
            panic!("difference")
        };
        let Ok(skin_mask) = skin.mask(&frame) else {
            panic!("skin")
        };
        let Ok(combined_mask) = combined.mask(&frame) else {
            panic!("combined")
        };
        assert!(error_rate(&diff_mask, both) < MAX_ERROR_RATE, "{cleanup:?}");
        assert!(
            error_rate(&skin_mask, in_disc) < MAX_ERROR_RATE,
            "{cleanup:?}"
        );
        assert!(
            error_rate(&combined_mask, in_disc) < MAX_ERROR_RATE,
            "{cleanup:?}"
        );
        // The difference includes the shirt, the skin key excludes it entirely.
        let rect_px = |m: &Mask| {
            (RECT.1..RECT.3)
                .flat_map(|y| (RECT.0..RECT.2).map(move |x| (x, y)))
                .filter(|&(x, y)| m.get(x as usize, y as usize))
                .count()
        };
        assert!(rect_px(&diff_mask) > 2300, "{}", rect_px(&diff_mask));
        assert_eq!(rect_px(&skin_mask), 0);
        assert_eq!(rect_px(&combined_mask), 0);

        let Ok(masks) = combined.masks(&frame) else {
            panic!("masks")
        };
        assert!(error_rate(&masks.foreground, both) < MAX_ERROR_RATE);
        assert!(error_rate(&masks.skin, in_disc) < MAX_ERROR_RATE);
        let outside = masks
            .skin
            .bytes()
            .iter()
            .zip(masks.foreground.bytes())
            .filter(|&(&s, &f)| s > f)
            .count();
        assert_eq!(outside, 0, "skin must lie inside the foreground");
    }
}

/// Studio materials over the light range of the default lighting (ambient 0.38 alone up to
/// a surface facing the key, ~1.1): skin is always skin, nothing else ever is.
#[test]
fn skin_key_separates_the_studio_materials_at_every_light_level() {
    let key = SkinTest::new(&SkinKey::default());
    let cut = |c: [f64; 3]| {
        let image = RgbImage::from_pixel(1, 1, Rgb(c.map(|v| v.round().clamp(0.0, 255.0) as u8)));
        pass::skin(image.as_raw(), 1, 1, key) == [1]
    };
    for step in 0..=20 {
        let light = 0.38 + (1.1 - 0.38) * f64::from(step) / 20.0;
        assert!(cut(lit(SKIN, light)), "skin at light {light}");
        for (name, albedo) in [
            ("shirt", SHIRT),
            ("wall", WALL),
            ("floor", FLOOR),
            ("trousers", TROUSERS),
            ("hair", HAIR),
            ("occluder", OCCLUDER),
        ] {
            assert!(!cut(lit(albedo, light)), "{name} at light {light}");
        }
    }
}

/// Difference sigma = sqrt(2 (2^2 + 1/12)) = 2.86 levels (two exposures, each with 2 levels
/// of noise and the 8-bit rounding), with 23 % of the pixels foreground. 3 840 sampled
/// channel differences (every 16th row) give the MAD a standard error ~2 %, the bin interpolation a bias of
/// a few %: 10 % is a safe bound.
#[test]
fn noise_estimate_ignores_the_foreground() {
    let (background, frame) = scene(3);
    let Ok(noise) = estimate_noise(&frame, &background) else {
        panic!("noise")
    };
    let expected = (2.0 * (NOISE_SIGMA * NOISE_SIGMA + 1.0 / 12.0)).sqrt();
    assert!(
        (noise.sigma_levels / expected - 1.0).abs() < 0.10,
        "{noise:?} vs {expected}"
    );
    let t = noise.auto_threshold_levels(DistanceMetric::Euclidean);
    assert!(
        (t / (AUTO_SIGMA_MULTIPLE_EUCLIDEAN * expected) - 1.0).abs() < 0.10,
        "{t}"
    );
    // A noise-free pair falls back to the floor.
    let clean = render(0, 0.0, backdrop);
    let Ok(none) = estimate_noise(&clean, &clean) else {
        panic!("noise")
    };
    assert!(none.sigma_levels < 0.5, "{none:?}");
    assert_eq!(
        none.auto_threshold_levels(DistanceMetric::MaxChannel),
        AUTO_FLOOR_LEVELS
    );
}

/// Nine frames, a red bar moving 5 px a frame, 12 px wide: each pixel is covered in at most
/// 3 of 9 frames. The median of 9 noisy values has sigma ~1.25 x 2 / 3 = 0.83 levels, so
/// over 57 600 channel values the largest error stays under ~5 sigma = 4.2; allow 6.
#[test]
fn median_background_removes_what_moves() {
    let bar = |i: u32| {
        move |x: u32, y: u32| {
            if (5 * i..5 * i + 12).contains(&x) {
                [220.0, 30.0, 30.0]
            } else {
                backdrop(x, y)
            }
        }
    };
    let frames: Vec<RgbImage> = (0..9)
        .map(|i| render(100 + u64::from(i), NOISE_SIGMA, bar(i)))
        .collect();
    let Ok(median) = median_background(&frames) else {
        panic!("median")
    };
    let truth = render(0, 0.0, backdrop);
    let errors: Vec<u8> = median
        .as_raw()
        .iter()
        .zip(truth.as_raw())
        .map(|(a, b)| a.abs_diff(*b))
        .collect();
    let mean = errors.iter().map(|&e| f64::from(e)).sum::<f64>() / errors.len() as f64;
    assert!(
        errors.iter().all(|&e| e <= 6),
        "max {:?}",
        errors.iter().max()
    );
    assert!(mean < 1.0, "mean {mean}");
    // Noise-free frames give the background exactly, for odd and even counts.
    for n in [8, 9] {
        let frames: Vec<RgbImage> = (0..n).map(|i| render(0, 0.0, bar(i))).collect();
        let Ok(median) = median_background(&frames) else {
            panic!("median")
        };
        assert_eq!(median, truth, "{n} frames");
    }
}

#[test]
fn cleanup_removes_specks_and_small_blobs_and_keeps_the_shape() {
    let big = |x: usize, y: usize| (10..40).contains(&x) && (10..40).contains(&y);
    let blob = |x: usize, y: usize| (50..54).contains(&x) && (10..14).contains(&y);
    let specks = [(5, 5), (45, 30), (60, 45), (2, 47), (58, 20)];
    let pinhole = (25, 25);
    let raw = Mask::from_fn(64, 48, |x, y| {
        ((big(x, y) && (x, y) != pinhole) || blob(x, y)) || specks.contains(&(x, y))
    });
    let cleaned = clean_up(&raw, &CleanupConfig::default());
    assert_eq!(
        cleaned,
        Mask::from_fn(64, 48, big),
        "specks, blob and pinhole"
    );
    // Radius 2 goes through imageproc: a 5 x 5 opening alone removes the 4 x 4 blob.
    let r2 = CleanupConfig {
        radius_px: 2,
        min_area_px: 0,
    };
    assert_eq!(clean_up(&raw, &r2), Mask::from_fn(64, 48, big));
    // Area only: the 16-px blob goes below 17 px, stays at 16; specks always go.
    let area = |min_area_px| CleanupConfig {
        radius_px: 0,
        min_area_px,
    };
    assert!(!clean_up(&raw, &area(17)).get(51, 11));
    assert!(clean_up(&raw, &area(16)).get(51, 11));
    assert!(!clean_up(&raw, &area(2)).get(5, 5));
    assert_eq!(clean_up(&raw, &NO_CLEANUP), raw);
}

#[test]
fn bad_inputs_give_errors_that_say_what_to_do() {
    let (background, frame) = scene(5);
    let small = RgbImage::new(80, 60);
    let diff = cutter(
        SilhouetteMode::Difference,
        Some(background.clone()),
        NO_CLEANUP,
    );
    let Err(e) = diff.mask(&small) else {
        panic!("size mismatch accepted")
    };
    assert!(matches!(
        e,
        SilhouetteError::SizeMismatch {
            image_px: [80, 60],
            background_px: [160, 120]
        }
    ));
    let message = e.to_string();
    assert!(
        message.contains("80x60") && message.contains("160x120"),
        "{message}"
    );
    let Err(e) = diff.mask(&RgbImage::new(0, 0)) else {
        panic!("empty accepted")
    };
    assert!(matches!(e, SilhouetteError::EmptyImage { .. }), "{e}");

    let Err(e) = SilhouetteCutter::new(SilhouetteConfig::default(), None) else {
        panic!("no background accepted")
    };
    assert!(
        matches!(
            e,
            SilhouetteError::BackgroundMissing {
                mode: SilhouetteMode::SkinAndForeground
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("median_background"), "{e}");
    let skin_only = cutter(SilhouetteMode::Skin, None, NO_CLEANUP);
    assert!(skin_only.mask(&frame).is_ok());
    assert!(matches!(
        skin_only.masks(&frame),
        Err(SilhouetteError::BackgroundMissing { .. })
    ));

    assert!(matches!(
        median_background(&[]),
        Err(SilhouetteError::NoFrames)
    ));
    let Err(e) = median_background(&[frame.clone(), small.clone(), frame]) else {
        panic!("mixed sizes accepted")
    };
    assert!(
        matches!(
            e,
            SilhouetteError::FrameSizeMismatch {
                index: 1,
                frame_px: [80, 60],
                first_px: [160, 120]
            }
        ),
        "{e}"
    );

    let mut config = SilhouetteConfig::default();
    config.skin.cb_min = 130.0;
    assert!(matches!(
        SilhouetteCutter::new(config, Some(background.clone())),
        Err(SilhouetteError::InvalidConfig {
            field: "skin.cb_min",
            ..
        })
    ));
    config = SilhouetteConfig::default();
    config.difference.threshold = Threshold::Levels(f64::NAN);
    assert!(matches!(
        SilhouetteCutter::new(config, Some(background)),
        Err(SilhouetteError::InvalidConfig { .. })
    ));
}

#[test]
fn config_round_trips_and_rejects_unknown_fields() {
    let config = SilhouetteConfig {
        mode: SilhouetteMode::Difference,
        difference: DifferenceConfig {
            metric: DistanceMetric::MaxChannel,
            threshold: Threshold::Levels(12.5),
            ..DifferenceConfig::default()
        },
        ..SilhouetteConfig::default()
    };
    let Ok(json) = serde_json::to_string(&config) else {
        panic!("serialise")
    };
    let Ok(back) = serde_json::from_str::<SilhouetteConfig>(&json) else {
        panic!("{json}")
    };
    assert_eq!(back, config);
    let Ok(partial) = serde_json::from_str::<SilhouetteConfig>(
        r#"{"difference": {"threshold": "auto"}, "cleanup": {"radius_px": 2}}"#,
    ) else {
        panic!("partial")
    };
    assert_eq!(partial.mode, SilhouetteMode::SkinAndForeground);
    assert_eq!(partial.cleanup.radius_px, 2);
    assert_eq!(
        partial.cleanup.min_area_px,
        CleanupConfig::default().min_area_px
    );
    assert!(serde_json::from_str::<SilhouetteConfig>(r#"{"treshold": 3}"#).is_err());

    let overrides = SilhouetteOverrides {
        threshold: Some(Threshold::Levels(30.0)),
        ..SilhouetteOverrides::default()
    };
    let camera = SilhouetteConfig::default().with_overrides(&overrides);
    assert_eq!(camera.difference.threshold, Threshold::Levels(30.0));
    assert_eq!(camera.skin, SkinKey::default());
    assert_eq!(
        serde_json::to_string(&overrides).ok().as_deref(),
        Some(r#"{"threshold":{"levels":30.0}}"#)
    );
}

mod shadow;
mod skin_on_skin;
mod unknown;
