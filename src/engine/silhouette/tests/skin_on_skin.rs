//! Skin in front of a skin-coloured background ([`DifferenceConfig::skin_on_skin`]): the
//! difference cannot see it, the key can.

use image::{Rgb, RgbImage};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::super::*;

const W: u32 = 40;
const H: u32 = 20;

/// A grey room whose background estimate took the person's colour in the left half (where
/// they stood for most of the take); the frame shows the person's skin there again, a few
/// levels lighter, and a dark sleeve over the right half of that ghost.
fn ghost_scene() -> (RgbImage, RgbImage) {
    let mut background = RgbImage::from_pixel(W, H, Rgb([90, 90, 90]));
    let mut frame = background.clone();
    for y in 0..H {
        for x in 0..W / 2 {
            background.put_pixel(x, y, Rgb([200, 140, 110]));
            let shown = if x < W / 4 {
                [204, 143, 112]
            } else {
                [40, 40, 45]
            };
            frame.put_pixel(x, y, Rgb(shown));
        }
    }
    (background, frame)
}

fn config(skin_on_skin: bool, mode: SilhouetteMode) -> SilhouetteConfig {
    SilhouetteConfig {
        mode,
        cleanup: CleanupConfig {
            radius_px: 0,
            min_area_px: 0,
        },
        difference: DifferenceConfig {
            threshold: Threshold::Levels(20.0),
            skin_on_skin,
            ..DifferenceConfig::default()
        },
        ..SilhouetteConfig::default()
    }
}

#[test]
fn skin_over_a_skin_coloured_background_is_foreground_and_skin() {
    let (background, frame) = ghost_scene();
    let quarter = (W / 4 * H) as usize;
    let mode = SilhouetteMode::SkinAndForeground;
    let off = SilhouetteCutter::new(config(false, mode), Some(background.clone())).unwrap();
    let masks = off.masks(&frame).unwrap();
    assert_eq!(
        masks.foreground.count(),
        quarter,
        "without it only the sleeve differs from the ghost"
    );
    assert_eq!(masks.skin.count(), 0);
    let on = SilhouetteCutter::new(config(true, mode), Some(background.clone())).unwrap();
    let masks = on.masks(&frame).unwrap();
    assert_eq!(
        masks.foreground.count(),
        2 * quarter,
        "the skin and the sleeve"
    );
    assert_eq!(masks.skin.count(), quarter);
    assert!(masks.skin.get(0, 0) && !masks.skin.get(W as usize / 2 - 1, 0));
    assert!(
        !masks.foreground.get(W as usize - 1, 0),
        "the grey room stays out"
    );
    // The same for the modes' single mask.
    assert_eq!(on.mask(&frame).unwrap().count(), quarter);
    let difference = SilhouetteConfig {
        mode: SilhouetteMode::Difference,
        ..config(true, mode)
    };
    let mut cutter = SilhouetteCutter::new(difference, Some(background)).unwrap();
    assert_eq!(cutter.mask(&frame).unwrap().count(), 2 * quarter);
    // Switching it off again takes effect without a new background.
    cutter
        .reconfigure(SilhouetteConfig {
            mode: SilhouetteMode::Difference,
            ..config(false, mode)
        })
        .unwrap();
    assert_eq!(cutter.mask(&frame).unwrap().count(), quarter);
}

#[test]
fn a_background_with_no_skin_colour_gives_the_same_masks_either_way() {
    // A noisy blue backdrop with a skin-coloured person in front of it, as the studio films.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let noise = Normal::new(0.0, 3.0).unwrap();
    let mut level = |v: f64| (v + noise.sample(&mut rng)).round().clamp(0.0, 255.0) as u8;
    let background =
        RgbImage::from_fn(64, 48, |_, _| Rgb([level(40.0), level(60.0), level(170.0)]));
    let frame = RgbImage::from_fn(64, 48, |x, y| {
        if (20..44).contains(&x) && (10..40).contains(&y) {
            Rgb([level(200.0), level(140.0), level(110.0)])
        } else {
            *background.get_pixel(x, y)
        }
    });
    for mode in [
        SilhouetteMode::SkinAndForeground,
        SilhouetteMode::Difference,
    ] {
        let masks = |on: bool| {
            let cutter = SilhouetteCutter::new(config(on, mode), Some(background.clone())).unwrap();
            (cutter.masks(&frame).unwrap(), cutter.mask(&frame).unwrap())
        };
        let (with, without) = (masks(true), masks(false));
        assert!(with.0.skin.count() > 600, "the person is found");
        assert_eq!(with, without, "{mode:?}");
    }
}
