//! Pixels of unknown background (`SilhouetteCutter::with_unknown`): foreground whatever the
//! difference says, skin from the key alone.

use image::{Rgb, RgbImage};

use super::super::*;

#[test]
fn unknown_pixels_are_foreground_and_keep_their_skin_label() {
    // A grey room; the background estimate got the person's colour (a ghost) in the left half
    // of the image, which the frame shows again: no difference there.
    let skin = Rgb([200, 140, 110]);
    let mut background = RgbImage::from_pixel(40, 20, Rgb([90, 90, 90]));
    let mut frame = background.clone();
    for y in 0..20 {
        for x in 0..20 {
            background.put_pixel(x, y, skin);
            frame.put_pixel(x, y, skin);
        }
    }
    let config = SilhouetteConfig {
        cleanup: CleanupConfig {
            radius_px: 0,
            min_area_px: 0,
        },
        difference: DifferenceConfig {
            threshold: Threshold::Levels(20.0),
            // The ghost here is skin-coloured: without this the skin key alone would find
            // the person (tests/skin_on_skin.rs), and the test is about the unknown pixels.
            skin_on_skin: false,
            ..DifferenceConfig::default()
        },
        ..SilhouetteConfig::default()
    };
    let plain = SilhouetteCutter::new(config, Some(background.clone())).unwrap();
    assert_eq!(
        plain.masks(&frame).unwrap().foreground.count(),
        0,
        "the ghost hides the person"
    );
    let unknown = Mask::from_fn(40, 20, |x, _| x < 20);
    let cutter = SilhouetteCutter::new(config, Some(background))
        .unwrap()
        .with_unknown(Some(&unknown))
        .unwrap();
    let masks = cutter.masks(&frame).unwrap();
    assert_eq!(masks.foreground.count(), 400);
    assert_eq!(
        masks.skin.count(),
        400,
        "skin by the key alone where the background is unknown"
    );
    let difference = SilhouetteConfig {
        mode: SilhouetteMode::Difference,
        ..config
    };
    let mask = SilhouetteCutter::new(difference, Some(frame.clone()))
        .unwrap()
        .with_unknown(Some(&unknown))
        .unwrap()
        .mask(&frame)
        .unwrap();
    assert_eq!(mask.count(), 400);
    // A mask of another size is refused.
    let wrong = Mask::empty(10, 10);
    assert!(matches!(
        SilhouetteCutter::new(config, Some(frame))
            .unwrap()
            .with_unknown(Some(&wrong)),
        Err(SilhouetteError::SizeMismatch { .. })
    ));
}
