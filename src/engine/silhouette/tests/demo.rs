//! On the studio demo (`voxarm studio --out /tmp/demo`): reports, never assertions on
//! timings. Run with `--release --ignored --nocapture`.

use std::time::Instant;

use rayon::prelude::*;

use super::*;

const CAMERAS: [&str; 4] = ["front", "above", "right_front", "left_front"];

fn load(camera: &str, name: &str) -> Option<RgbImage> {
    let path = format!("/tmp/demo/images/{camera}/{name}.png");
    image::open(&path).ok().map(|i| i.to_rgb8())
}

/// The frame and a cutter per camera, or None with a notice when the demo is missing.
fn demo(frame: &str, config: SilhouetteConfig) -> Option<Vec<(SilhouetteCutter, RgbImage)>> {
    let mut out = Vec::new();
    for camera in CAMERAS {
        let (Some(background), Some(image)) = (load(camera, "background"), load(camera, frame))
        else {
            println!(
                "no demo images under /tmp/demo: run `voxarm studio --out /tmp/demo`; skipped"
            );
            return None;
        };
        let Ok(cutter) = SilhouetteCutter::new(config, Some(background)) else {
            return None;
        };
        out.push((cutter, image));
    }
    Some(out)
}

fn median_ms(runs: usize, mut f: impl FnMut()) -> f64 {
    f();
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[runs / 2]
}

fn save(mask: &Mask, path: &str) {
    let bytes = mask.bytes().iter().map(|&v| v * 255).collect();
    if let Some(img) = image::GrayImage::from_raw(mask.width() as u32, mask.height() as u32, bytes)
    {
        let _ = img.save(path);
    }
}

#[test]
#[ignore = "report on the demo images: --release --ignored --nocapture"]
fn demo_report() {
    for frame in ["frame_000040", "frame_000070"] {
        let Some(cams) = demo(frame, SilhouetteConfig::default()) else {
            return;
        };
        for (camera, (cutter, image)) in CAMERAS.iter().zip(&cams) {
            let with = |mode, cleanup| {
                let config = SilhouetteConfig {
                    mode,
                    cleanup,
                    ..SilhouetteConfig::default()
                };
                SilhouetteCutter::new(config, cutter.background().cloned())
                    .and_then(|c| c.mask(image))
                    .map(|m| m.count())
            };
            let (Ok(masks), Ok(threshold), Ok(skin), Ok(raw_skin), Ok(raw_fg), Ok(raw_both)) = (
                cutter.masks(image),
                cutter.threshold_levels(image),
                SilhouetteCutter::new(
                    SilhouetteConfig {
                        mode: SilhouetteMode::Skin,
                        ..SilhouetteConfig::default()
                    },
                    None,
                )
                .and_then(|c| c.mask(image)),
                with(SilhouetteMode::Skin, NO_CLEANUP),
                with(SilhouetteMode::Difference, NO_CLEANUP),
                with(SilhouetteMode::SkinAndForeground, NO_CLEANUP),
            ) else {
                panic!("{camera}")
            };
            println!(
                "{frame} {camera:12} threshold {threshold:5.2}: skin key {:6} px, foreground {:6} px, skin AND fg {:6} px (raw: {raw_skin:6}, {raw_fg:6}, {raw_both:6})",
                skin.count(),
                masks.foreground.count(),
                masks.skin.count()
            );
            save(
                &masks.foreground,
                &format!("/tmp/silhouette_{camera}_{frame}_foreground.png"),
            );
            save(
                &masks.skin,
                &format!("/tmp/silhouette_{camera}_{frame}_skin.png"),
            );
            save(
                &skin,
                &format!("/tmp/silhouette_{camera}_{frame}_skin_key.png"),
            );
        }
    }
}

#[test]
#[ignore = "timing report on the demo images: --release --ignored --nocapture"]
fn timing_report() {
    const RUNS: usize = 50;
    let Some(cams) = demo("frame_000040", SilhouetteConfig::default()) else {
        return;
    };
    let Some(raw) = demo(
        "frame_000040",
        SilhouetteConfig {
            cleanup: NO_CLEANUP,
            ..SilhouetteConfig::default()
        },
    ) else {
        return;
    };
    let imageproc_r1 = SilhouetteConfig {
        cleanup: CleanupConfig {
            radius_px: 1,
            min_area_px: 0,
        },
        ..SilhouetteConfig::default()
    };
    println!(
        "{} threads; median of {RUNS} runs, 4 images of 640 x 480:",
        rayon::current_num_threads()
    );
    let report = |name: &str, cams: &[(SilhouetteCutter, RgbImage)], both: bool| {
        let seq = median_ms(RUNS, || {
            for (c, i) in cams {
                let _ = if both {
                    c.masks(i).map(|m| m.skin)
                } else {
                    c.mask(i)
                };
            }
        });
        let par = median_ms(RUNS, || {
            cams.par_iter().for_each(|(c, i)| {
                let _ = if both {
                    c.masks(i).map(|m| m.skin)
                } else {
                    c.mask(i)
                };
            });
        });
        println!("  {name:56} {seq:6.2} ms (images in turn)  {par:6.2} ms (images in parallel)");
    };
    report("masks() fg + skin, no clean-up", &raw, true);
    report(
        "masks() fg + skin, default clean-up (r 1, area 50)",
        &cams,
        true,
    );
    report("mask() skin AND fg, no clean-up", &raw, false);
    report("mask() skin AND fg, default clean-up", &cams, false);
    let Some(r1) = demo("frame_000040", imageproc_r1) else {
        return;
    };
    report("mask() skin AND fg, radius 1 only (fast 3x3)", &r1, false);
    let r1_area = SilhouetteConfig {
        cleanup: CleanupConfig {
            radius_px: 0,
            min_area_px: 50,
        },
        ..SilhouetteConfig::default()
    };
    let Some(area) = demo("frame_000040", r1_area) else {
        return;
    };
    report(
        "mask() skin AND fg, area 50 only (run labelling)",
        &area,
        false,
    );

    // Pieces, one mask of the front camera.
    let (cutter, image) = &cams[0];
    let Ok(masks) = cutter.masks(image) else {
        return;
    };
    let fg = masks.foreground;
    let one = |name: &str, f: &dyn Fn()| println!("  {name:56} {:6.3} ms", median_ms(RUNS, f));
    let Some(background) = cutter.background() else {
        return;
    };
    let diff = pass::DiffTest::new(DistanceMetric::Euclidean, 16.0);
    let key = pass::SkinTest::new(&SkinKey::default());
    one("masks() default, 1 image", &|| {
        let _ = cutter.masks(image);
    });
    one("mask() default, 1 image", &|| {
        let _ = cutter.mask(image);
    });
    one("per-pixel pass, fg + skin, 1 image", &|| {
        let _ = pass::both(image.as_raw(), background.as_raw(), 640, 480, diff, key);
    });
    one("per-pixel pass, fg only, 1 image", &|| {
        let _ = pass::difference(image.as_raw(), background.as_raw(), 640, 480, diff);
    });
    one("per-pixel pass, skin key only, 1 image", &|| {
        let _ = pass::skin(image.as_raw(), 640, 480, key);
    });
    one("noise estimate (Auto threshold), 1 image", &|| {
        let _ = cutter.threshold_levels(image);
    });
    one(
        "clean_up r 1 (fast 3x3) + Mask::from_bytes, 1 mask",
        &|| {
            let _ = clean_up(
                &fg,
                &CleanupConfig {
                    radius_px: 1,
                    min_area_px: 0,
                },
            );
        },
    );
    one(
        "imageproc open + close r 1 (LInf, whole image), 1 mask",
        &|| {
            if let Some(g) = image::GrayImage::from_raw(640, 480, fg.bytes().to_vec()) {
                use imageproc::distance_transform::Norm;
                let _ = imageproc::morphology::close(
                    &imageproc::morphology::open(&g, Norm::LInf, 1),
                    Norm::LInf,
                    1,
                );
            }
        },
    );
    one(
        "imageproc connected_components (whole image), 1 mask",
        &|| {
            if let Some(g) = image::GrayImage::from_raw(640, 480, fg.bytes().to_vec()) {
                use imageproc::region_labelling::{Connectivity, connected_components};
                let _ = connected_components(&g, Connectivity::Eight, image::Luma([0u8]));
            }
        },
    );
    one(
        "clean_up r 2 (imageproc, cropped) + from_bytes, 1 mask",
        &|| {
            let _ = clean_up(
                &fg,
                &CleanupConfig {
                    radius_px: 2,
                    min_area_px: 0,
                },
            );
        },
    );
    one(
        "clean_up area 50 (run labelling) + from_bytes, 1 mask",
        &|| {
            let _ = clean_up(
                &fg,
                &CleanupConfig {
                    radius_px: 0,
                    min_area_px: 50,
                },
            );
        },
    );
    one("Mask::from_bytes (tile map), 1 mask", &|| {
        let _ = Mask::from_bytes(640, 480, fg.bytes().to_vec());
    });
}
