//! The bad-input corpus: every case of `tests/bad_inputs/cases.toml` goes through the loader
//! a user's file would go through, under `catch_unwind`. A case passes when nothing panics
//! and the loader answers as the manifest says: a typed error (its variant, checked on the
//! error's `Debug`) whose message names the file (or what `names` says) and holds each
//! `contains` phrase (the "what to do" part), or, for `expect = "ok"`, success with the
//! listed pixel values. A case with `cli` also runs the built binary: exit code 1 and, with
//! `--json`, one `{"error": ...}` object saying the same.
//!
//! Adding a case needs no code: put the file under `tests/bad_inputs/` and describe it in
//! `cases.toml`. The binary files were written once by [`regenerate_binary_files`]
//! (`cargo test --test integration bad_inputs -- --ignored`), and are committed.

use std::fmt::Write as _;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};

use image::RgbImage;
use serde::Deserialize;
use voxarm::engine::bvh::Bvh;
use voxarm::engine::calib;
use voxarm::engine::io::pmatrix::{self, PMatrixCamera};
use voxarm::engine::io::{WorldUnit, middlebury};
use voxarm::engine::model::ArmModel;
use voxarm::engine::pipeline::{FramePipeline, load_rgb};
use voxarm::engine::project::Project;
use voxarm::engine::target::Target;

/// The corpus must not shrink below this (the brief asked for at least 30 cases).
const MIN_CASES: usize = 30;
/// The corpus folder stays small: it is committed, and read by every test run.
const MAX_CORPUS_BYTES: u64 = 256 * 1024;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    case: Vec<Case>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    name: String,
    /// Relative to `tests/bad_inputs/`.
    file: String,
    loader: Loader,
    #[serde(default)]
    expect: Expect,
    /// The error's variant: the leading name of its `Debug` text, e.g. `Parse`.
    variant: Option<String>,
    /// Text the error's `Debug` must hold, e.g. a nested variant such as `TooLarge`.
    detail: Option<String>,
    /// What the message must name; default: the case file's name.
    names: Option<String>,
    /// Phrases the message must hold (the "what to do" part).
    #[serde(default)]
    contains: Vec<String>,
    /// `image` loader: the camera the image is a frame of, and that camera's size.
    camera: Option<String>,
    size_px: Option<[u32; 2]>,
    /// `frame` and `carve` loaders: the frame to load.
    #[serde(default)]
    frame: usize,
    /// `expect = "ok"` images: pixels the decoded RGB8 image must have.
    #[serde(default)]
    pixels: Vec<Pixel>,
    /// Also run `voxarm` with these arguments (`{file}`: the case file, `{tmp}`: a scratch
    /// folder); it must exit with 1 and print `{"error": ...}` (give `--json`).
    #[serde(default)]
    cli: Vec<String>,
    /// Why the case is there and why its answer is the right one (documentation only).
    #[serde(default)]
    #[allow(dead_code)]
    why: String,
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum Loader {
    /// `pipeline::load_rgb`: an image as a frame of `camera` (`size_px`).
    Image,
    /// `Project::load`.
    Project,
    /// `Target::load`.
    Target,
    /// `ArmModel::load`.
    Model,
    /// `Bvh::load`.
    Bvh,
    /// `middlebury::import_par_file` (images beside the file).
    Middlebury,
    /// `pmatrix::import` of one camera `front` (`size_px`, default 640x480; world in cm).
    Pmatrix,
    /// `Project::load`, its target, then `calib::calibrate` of every camera.
    Calibrate,
    /// `Project::load`, `FramePipeline::new`, then every camera's image of `frame`.
    Frame,
    /// `Project::load`, `FramePipeline::new`, then `process(frame)`: decode, cut, carve.
    Carve,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum Expect {
    #[default]
    Error,
    Ok,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Pixel {
    x: u32,
    y: u32,
    rgb: [u8; 3],
}

/// An error as the tests see it: its `Debug` (for the variant) and its message.
struct Failure {
    debug: String,
    message: String,
}

impl<E: std::error::Error> From<E> for Failure {
    fn from(e: E) -> Self {
        Self {
            debug: format!("{e:?}"),
            message: e.to_string(),
        }
    }
}

/// What a loader gave back when it succeeded.
enum Loaded {
    Image(RgbImage),
    Other,
}

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_inputs")
}

fn manifest() -> Manifest {
    let path = corpus().join("cases.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A fresh scratch folder for one case.
fn scratch(case: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("bad_inputs")
        .join(case);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn load(case: &Case, path: &Path, tmp: &Path) -> Result<Loaded, Failure> {
    match case.loader {
        Loader::Image => {
            let camera = case.camera.as_deref().unwrap_or("front");
            let size = case.size_px.unwrap_or([32, 24]);
            Ok(Loaded::Image(load_rgb(path, camera, size)?))
        }
        Loader::Project => Project::load(path)
            .map(|_| Loaded::Other)
            .map_err(Into::into),
        Loader::Target => Target::load(path)
            .map(|_| Loaded::Other)
            .map_err(Into::into),
        Loader::Model => ArmModel::load(path)
            .map(|_| Loaded::Other)
            .map_err(Into::into),
        Loader::Bvh => Bvh::load(path).map(|_| Loaded::Other).map_err(Into::into),
        Loader::Middlebury => middlebury::import_par_file(path, &tmp.join("project.json"))
            .map(|_| Loaded::Other)
            .map_err(Into::into),
        Loader::Pmatrix => {
            let camera = PMatrixCamera {
                name: "front".into(),
                matrix: path.to_path_buf(),
                footage: None,
            };
            let size = case.size_px.unwrap_or([640, 480]);
            pmatrix::import(
                "bad",
                &[camera],
                Some(size),
                WorldUnit::Centimetre,
                &tmp.join("project.json"),
            )
            .map(|_| Loaded::Other)
            .map_err(Into::into)
        }
        Loader::Calibrate => {
            let project = Project::load(path)?;
            let target = project.load_target(path)?;
            for cam in &project.cameras {
                calib::calibrate(
                    &cam.name,
                    cam.image_size_px,
                    &target,
                    &cam.correspondences,
                    &project.calibration,
                )?;
            }
            Ok(Loaded::Other)
        }
        Loader::Frame => {
            let pipeline = FramePipeline::new(Project::load(path)?, path)?;
            for c in 0..pipeline.project.cameras.len() {
                pipeline.load_image(c, case.frame)?;
            }
            Ok(Loaded::Other)
        }
        Loader::Carve => {
            let pipeline = FramePipeline::new(Project::load(path)?, path)?;
            pipeline.process(case.frame)?;
            Ok(Loaded::Other)
        }
    }
}

/// The leading identifier of a `Debug` text: the variant of a derived enum `Debug`.
fn variant_of(debug: &str) -> &str {
    debug
        .split(|c: char| !(c.is_alphanumeric() || c == '_'))
        .next()
        .unwrap_or("")
}

/// Checks the message of an error (from the loader or the CLI) against the case.
fn check_message(case: &Case, message: &str) -> Result<(), String> {
    let names = case.names.clone().unwrap_or_else(|| {
        Path::new(&case.file)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    });
    if !message.contains(&names) {
        return Err(format!("the message does not name {names:?}: {message}"));
    }
    for phrase in &case.contains {
        if !message.contains(phrase.as_str()) {
            return Err(format!("the message lacks {phrase:?}: {message}"));
        }
    }
    Ok(())
}

fn check(case: &Case, outcome: Result<Loaded, Failure>) -> Result<(), String> {
    match (case.expect, outcome) {
        (Expect::Ok, Err(f)) => Err(format!("expected success, got: {}", f.message)),
        (Expect::Error, Ok(_)) => Err("expected an error, but the file loaded".into()),
        (Expect::Ok, Ok(loaded)) => {
            for p in &case.pixels {
                let Loaded::Image(image) = &loaded else {
                    return Err("`pixels` given for a loader that gives no image".into());
                };
                let Some(got) = image.get_pixel_checked(p.x, p.y) else {
                    return Err(format!("pixel ({}, {}) is outside the image", p.x, p.y));
                };
                if got.0 != p.rgb {
                    return Err(format!(
                        "pixel ({}, {}) is {:?}, expected {:?}",
                        p.x, p.y, got.0, p.rgb
                    ));
                }
            }
            Ok(())
        }
        (Expect::Error, Err(f)) => {
            if let Some(want) = &case.variant
                && variant_of(&f.debug) != want
            {
                return Err(format!(
                    "expected variant {want}, got {}: {}",
                    f.debug, f.message
                ));
            }
            if let Some(detail) = &case.detail
                && !f.debug.contains(detail.as_str())
            {
                return Err(format!("the error is not {detail}: {}", f.debug));
            }
            check_message(case, &f.message)
        }
    }
}

/// Runs the CLI on a case: exit code 1 and one `{"error": ...}` object on stdout.
fn check_cli(case: &Case, path: &Path, tmp: &Path) -> Result<(), String> {
    let args: Vec<String> = case
        .cli
        .iter()
        .map(|a| {
            a.replace("{file}", &path.display().to_string())
                .replace("{tmp}", &tmp.display().to_string())
        })
        .collect();
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_voxarm"))
        .args(&args)
        .output()
        .map_err(|e| format!("cannot run voxarm: {e}"))?;
    let stdout = String::from_utf8_lossy(&output.stdout);
    if output.status.code() != Some(1) {
        return Err(format!(
            "voxarm {args:?} exited with {:?}, expected 1: {stdout}",
            output.status.code()
        ));
    }
    let json: serde_json::Value = serde_json::from_str(stdout.trim())
        .map_err(|e| format!("voxarm {args:?} printed no JSON object ({e}): {stdout}"))?;
    let Some(message) = json.get("error").and_then(|m| m.as_str()) else {
        return Err(format!("voxarm {args:?} printed no \"error\": {json}"));
    };
    check_message(case, message).map_err(|e| format!("CLI: {e}"))
}

fn run(case: &Case) -> Result<(), String> {
    let path = corpus().join(&case.file);
    if !path.exists() {
        return Err(format!("the case file {} does not exist", path.display()));
    }
    let tmp = scratch(&case.name);
    check(case, load(case, &path, &tmp))?;
    if !case.cli.is_empty() {
        check_cli(case, &path, &tmp)?;
    }
    Ok(())
}

fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = panic.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = panic.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".into()
    }
}

#[test]
fn every_bad_input_gives_a_typed_error_that_names_the_file() {
    let manifest = manifest();
    assert!(
        manifest.case.len() >= MIN_CASES,
        "the corpus has {} cases, fewer than {MIN_CASES}",
        manifest.case.len()
    );
    let mut names = std::collections::HashSet::new();
    let mut failures = String::new();
    for case in &manifest.case {
        if !names.insert(case.name.as_str()) {
            let _ = writeln!(failures, "{}: the case name appears twice", case.name);
            continue;
        }
        match std::panic::catch_unwind(AssertUnwindSafe(|| run(case))) {
            Ok(Ok(())) => {}
            Ok(Err(why)) => {
                let _ = writeln!(failures, "{} ({}): {why}", case.name, case.file);
            }
            Err(panic) => {
                let message = panic_message(panic.as_ref());
                let _ = writeln!(failures, "{} ({}): PANIC: {message}", case.name, case.file);
            }
        }
    }
    assert!(failures.is_empty(), "bad-input cases failed:\n{failures}");
}

#[test]
fn the_corpus_stays_small() {
    fn size(dir: &Path) -> u64 {
        std::fs::read_dir(dir)
            .unwrap()
            .filter_map(Result::ok)
            .map(|e| {
                let meta = e.metadata().unwrap();
                if meta.is_dir() {
                    size(&e.path())
                } else {
                    meta.len()
                }
            })
            .sum()
    }
    let bytes = size(&corpus());
    assert!(
        bytes <= MAX_CORPUS_BYTES,
        "tests/bad_inputs holds {bytes} bytes, over {MAX_CORPUS_BYTES}"
    );
}

/// Writes the corpus's binary files (images). Run once after changing it, then commit:
/// `cargo test --no-default-features --test integration bad_inputs -- --ignored`.
#[test]
#[ignore = "writes the committed corpus files"]
fn regenerate_binary_files() {
    generate::all(&corpus());
}

mod generate {
    use std::path::Path;

    use image::{ImageBuffer, Luma, LumaA, Rgb, RgbImage, Rgba};

    /// A smooth colour ramp with some texture, `w` x `h`.
    fn ramp(w: u32, h: u32) -> RgbImage {
        RgbImage::from_fn(w, h, |x, y| {
            Rgb([
                (40 + x * 5) as u8,
                (60 + y * 7) as u8,
                (90 + (x * 3 + y * 11) % 50) as u8,
            ])
        })
    }

    /// `ramp` with a bright block where a person would stand.
    fn ramp_with_person(w: u32, h: u32) -> RgbImage {
        let mut image = ramp(w, h);
        for y in h / 4..3 * h / 4 {
            for x in w / 3..2 * w / 3 {
                image.put_pixel(x, y, Rgb([230, 180, 150]));
            }
        }
        image
    }

    fn png_bytes(image: &RgbImage) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        image.write_to(&mut out, image::ImageFormat::Png).unwrap();
        out.into_inner()
    }

    /// CRC-32 (ISO-HDLC, as PNG chunks use).
    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFFu32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    (crc >> 1) ^ 0xEDB8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }

    /// A PNG whose header claims `w` x `h` (8-bit RGB), with no pixel data.
    fn png_header_only(w: u32, h: u32) -> Vec<u8> {
        let mut ihdr = b"IHDR".to_vec();
        ihdr.extend_from_slice(&w.to_be_bytes());
        ihdr.extend_from_slice(&h.to_be_bytes());
        ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
        let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
        out.extend_from_slice(&13u32.to_be_bytes());
        out.extend_from_slice(&ihdr);
        out.extend_from_slice(&crc32(&ihdr).to_be_bytes());
        let iend = b"IEND";
        out.extend_from_slice(&0u32.to_be_bytes());
        out.extend_from_slice(iend);
        out.extend_from_slice(&crc32(iend).to_be_bytes());
        out
    }

    fn write(path: &Path, bytes: &[u8]) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, bytes).unwrap();
    }

    pub fn all(root: &Path) {
        let images = root.join("images");
        let good = png_bytes(&ramp(32, 24));
        write(&images.join("good_rgb8.png"), &good);
        write(&images.join("truncated.png"), &good[..good.len() / 2]);
        let mut jpeg = std::io::Cursor::new(Vec::new());
        ramp_with_person(32, 24)
            .write_to(&mut jpeg, image::ImageFormat::Jpeg)
            .unwrap();
        let jpeg = jpeg.into_inner();
        write(&images.join("truncated.jpg"), &jpeg[..jpeg.len() / 2]);
        write(&images.join("empty.png"), b"");
        write(&images.join("zero_size.png"), &png_header_only(0, 0));
        write(
            &images.join("huge_dims.png"),
            &png_header_only(60_000, 60_000),
        );
        write(
            &images.join("not_an_image.png"),
            b"this is a text file, not a PNG\n",
        );
        write(&images.join("wrong_size.png"), &png_bytes(&ramp(16, 8)));

        // 4 x 2 images in other pixel formats; the manifest lists the expected RGB8 values.
        let rgb16 = ImageBuffer::<Rgb<u16>, _>::from_fn(4, 2, |x, y| match (x, y) {
            (0, 0) => Rgb([0, 65535, 257 * 100]),
            _ => Rgb([257 * 7, 257 * 8, 257 * 9]),
        });
        rgb16.save(images.join("rgb16.png")).unwrap();
        let grey16 =
            ImageBuffer::<Luma<u16>, _>::from_fn(4, 2, |x, _| Luma([257 * (33 + x as u16)]));
        grey16.save(images.join("grey16.png")).unwrap();
        let grey8 = ImageBuffer::<Luma<u8>, _>::from_fn(4, 2, |x, y| Luma([(77 + x + y) as u8]));
        grey8.save(images.join("grey8.png")).unwrap();
        let grey_alpha = ImageBuffer::<LumaA<u8>, _>::from_fn(4, 2, |x, y| {
            LumaA([(200 - x - y) as u8, if y == 1 { 0 } else { 255 }])
        });
        grey_alpha.save(images.join("grey_alpha.png")).unwrap();
        let rgba = ImageBuffer::<Rgba<u8>, _>::from_fn(4, 2, |_, _| Rgba([10, 20, 30, 128]));
        rgba.save(images.join("rgba.png")).unwrap();

        // The Middlebury cases look their image up beside the par file.
        write(
            &root.join("middlebury/dinoSR0001.png"),
            &png_bytes(&ramp(32, 24)),
        );

        // Scenes: two 32 x 24 cameras (see their project.json).
        let scenes = root.join("scenes");
        let background = png_bytes(&ramp(32, 24));
        let person = png_bytes(&ramp_with_person(32, 24));
        // Frame == background: no pixel differs, every silhouette is empty.
        write(
            &scenes.join("empty_silhouettes/background.png"),
            &background,
        );
        write(&scenes.join("empty_silhouettes/frame_00.png"), &background);
        // Black background, white frame: every pixel differs.
        let black = png_bytes(&RgbImage::from_pixel(32, 24, Rgb([0, 0, 0])));
        let white = png_bytes(&RgbImage::from_pixel(32, 24, Rgb([255, 255, 255])));
        write(&scenes.join("full_silhouettes/background.png"), &black);
        write(&scenes.join("full_silhouettes/frame_00.png"), &white);
        // Frames 0 and 2 of 3; frame 1 is missing.
        write(&scenes.join("missing_frame/background.png"), &background);
        write(&scenes.join("missing_frame/frame_00.png"), &person);
        write(&scenes.join("missing_frame/frame_02.png"), &person);
        write(
            &scenes.join("frame_pattern_too_wide/background.png"),
            &background,
        );
        write(
            &scenes.join("first_frame_overflow/background.png"),
            &background,
        );
        write(&scenes.join("frame_count_huge/frame_00.png"), &person);
    }
}
