//! The shadow-aware background difference on a synthetic floor: a cast shadow and a lamp
//! turned up are background, a differently coloured object of the same brightness, a much
//! darker one and a white one are foreground.

use super::*;

/// A beige floor under full light.
const FLOOR_BEIGE: [f64; 3] = [0.60, 0.55, 0.45];
/// A green-grey object with the floor's brightness (same sum of channels, same luma within
/// one level) but another chroma.
const GREEN_GREY: [f64; 3] = [0.45, 0.62, 0.53];
const FLOOR_LIGHT: f64 = 0.9;
/// What the shadow keeps of the light: the example, 0.6.
const SHADOW: f64 = 0.6;
/// A lamp turned up a little.
const HIGHLIGHT: f64 = 1.15;
/// Far darker than any cast shadow (ambient >= 0.4 of the light): a dark object.
const DARK: f64 = 0.2;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Region {
    Shadow,
    SameBrightness,
    Dark,
    Highlight,
    White,
    Floor,
}

/// Stripes over the top half; the bottom half is bare floor (so that most of the image is
/// unchanged and the noise estimate sees mostly noise).
fn region(x: u32, y: u32) -> Region {
    if y >= H / 2 {
        return Region::Floor;
    }
    match x {
        0..40 => Region::Shadow,
        50..80 => Region::SameBrightness,
        90..105 => Region::Dark,
        110..125 => Region::Highlight,
        130..145 => Region::White,
        _ => Region::Floor,
    }
}

fn floor_scene(seed: u64) -> (RgbImage, RgbImage) {
    let floor = lit(FLOOR_BEIGE, FLOOR_LIGHT);
    let background = render(seed, NOISE_SIGMA, |_, _| floor);
    let frame = render(seed + 1, NOISE_SIGMA, |x, y| match region(x, y) {
        Region::Shadow => floor.map(|v| v * SHADOW),
        Region::SameBrightness => lit(GREEN_GREY, FLOOR_LIGHT),
        Region::Dark => floor.map(|v| v * DARK),
        Region::Highlight => floor.map(|v| v * HIGHLIGHT),
        Region::White => [245.0; 3],
        Region::Floor => floor,
    });
    (background, frame)
}

/// Share of each region's pixels in the raw (not cleaned) foreground of `metric`.
fn foreground_shares(metric: DistanceMetric) -> Vec<(Region, f64)> {
    let (background, frame) = floor_scene(31);
    let config = SilhouetteConfig {
        mode: SilhouetteMode::Difference,
        difference: DifferenceConfig {
            metric,
            ..DifferenceConfig::default()
        },
        cleanup: CleanupConfig {
            radius_px: 0,
            min_area_px: 0,
        },
        ..SilhouetteConfig::default()
    };
    let Ok(mask) = SilhouetteCutter::new(config, Some(background)).and_then(|c| c.mask(&frame))
    else {
        panic!("{metric:?}: no mask")
    };
    let regions = [
        Region::Shadow,
        Region::SameBrightness,
        Region::Dark,
        Region::Highlight,
        Region::White,
        Region::Floor,
    ];
    regions
        .iter()
        .map(|&r| {
            let (mut on, mut all) = (0usize, 0usize);
            for y in 0..H {
                for x in (0..W).filter(|&x| region(x, y) == r) {
                    on += usize::from(mask.get(x as usize, y as usize));
                    all += 1;
                }
            }
            (r, on as f64 / all as f64)
        })
        .collect()
}

/// Noise alone crosses the automatic threshold at about 1e-6 per pixel (and the shadow's
/// chromaticity distortion has less noise than the difference it is compared with), so a
/// region is "background" with at most a few pixels in 1000 and "foreground" with all but
/// a few.
const FEW: f64 = 1e-3;

#[test]
fn a_shadow_is_background_with_shadow_aware_but_foreground_with_euclidean() {
    let euclidean = foreground_shares(DistanceMetric::Euclidean);
    let shadow_aware = foreground_shares(DistanceMetric::ShadowAware);
    for ((region, e), (_, s)) in euclidean.iter().zip(&shadow_aware) {
        match region {
            Region::Shadow | Region::Highlight => {
                assert!(*e > 1.0 - FEW, "{region:?}: Euclidean {e}");
                assert!(*s < FEW, "{region:?}: shadow-aware {s}");
            }
            Region::SameBrightness | Region::Dark | Region::White => {
                assert!(*e > 1.0 - FEW, "{region:?}: Euclidean {e}");
                assert!(*s > 1.0 - FEW, "{region:?}: shadow-aware {s}");
            }
            Region::Floor => {
                assert!(*e < FEW && *s < FEW, "{region:?}: {e} {s}");
            }
        }
    }
}

#[test]
fn shadow_range_is_checked_and_a_narrow_range_keeps_the_shadow_foreground() {
    let (background, frame) = floor_scene(32);
    let with = |shadow: ShadowConfig| SilhouetteConfig {
        mode: SilhouetteMode::Difference,
        difference: DifferenceConfig {
            metric: DistanceMetric::ShadowAware,
            threshold: Threshold::Auto,
            shadow,
            ..DifferenceConfig::default()
        },
        ..SilhouetteConfig::default()
    };
    for bad in [
        ShadowConfig {
            alpha_low: 0.0,
            alpha_high: 1.25,
        },
        ShadowConfig {
            alpha_low: 0.4,
            alpha_high: 0.9,
        },
        ShadowConfig {
            alpha_low: f64::NAN,
            alpha_high: 1.25,
        },
    ] {
        assert!(matches!(
            with(bad).validate(),
            Err(SilhouetteError::InvalidConfig { .. })
        ));
    }
    // Shadows only down to 0.8 of the light: the 0.6 shadow is foreground again.
    let narrow = with(ShadowConfig {
        alpha_low: 0.8,
        alpha_high: 1.25,
    });
    let Ok(mask) = SilhouetteCutter::new(narrow, Some(background)).and_then(|c| c.mask(&frame))
    else {
        panic!("no mask")
    };
    assert!(mask.get(20, 30) && !mask.get(117, 30) && !mask.get(150, 30));
}
