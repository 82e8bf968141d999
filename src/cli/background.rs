//! `voxarm background PROJECT`: estimates each camera's background (the empty scene) from the
//! sequence itself, for footage without a shot of the empty room
//! ([`crate::engine::pipeline::clean_plate`]), writes it as `backgrounds/CAMERA.png` beside
//! the project file and makes it the camera's background image (project saved atomically).
//! Pixels never seen free of the person are transparent (alpha 0) in that PNG: the silhouette
//! cutter takes them as foreground (the person stood there in every frame sampled) and their
//! colour is only the plain median. It also turns on `silhouette.difference.skin_on_skin`:
//! where the plate took the person's own colour, their bare skin is found by the key alone.
//!
//! Prints per camera the share of pixels never seen free and the fewest free frames of the
//! others. `--json`: `{"project", "frames",
//! "skipped_frames", "cameras": [{"name", "file", "never_free_px", "never_free_share",
//! "min_free_frames"}]}`.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde_json::json;

use super::Outcome;
use crate::engine::fsutil;
use crate::engine::pipeline::FramePipeline;
use crate::engine::pipeline::clean_plate::{
    CLEAN_PLATE_FRAMES, CLEAN_PLATE_ITERATIONS, CLEAN_PLATE_MARGIN_PX, CleanPlateOptions,
};
use crate::engine::project::Project;

/// The folder, beside the project file, the backgrounds are written to.
pub const BACKGROUND_DIR: &str = "backgrounds";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The project file (calibrated: the estimate carves the person to exclude it).
    pub project: PathBuf,
    /// Frames sampled over the sequence.
    #[arg(long, default_value_t = CLEAN_PLATE_FRAMES)]
    pub frames: usize,
    /// Rounds of carve, exclude the person, re-estimate.
    #[arg(long, default_value_t = CLEAN_PLATE_ITERATIONS)]
    pub iterations: usize,
    /// Pixels added around the person's projected region.
    #[arg(long, default_value_t = CLEAN_PLATE_MARGIN_PX)]
    pub margin: usize,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    if args.frames < 3 {
        anyhow::bail!(
            "--frames {} is too few for a median; give 3 or more (default {CLEAN_PLATE_FRAMES})",
            args.frames
        );
    }
    let mut project = Project::load(&args.project)?;
    // The plate replaces the backgrounds: one deleted or moved (the user starting over)
    // must not stop the command that makes it again.
    let mut without_lost = project.clone();
    for camera in &mut without_lost.cameras {
        if camera
            .images
            .background
            .as_deref()
            .is_some_and(|b| !Project::resolve(&args.project, b).is_file())
        {
            camera.images.background = None;
        }
    }
    let pipeline = FramePipeline::new(without_lost, &args.project)?;
    let options = CleanPlateOptions {
        frames: args.frames,
        iterations: args.iterations,
        margin_px: args.margin,
    };
    let quiet = args.json;
    let plates = pipeline.clean_plate(&options, |round, rounds| {
        if !quiet {
            eprintln!(
                "round {} of {rounds}: carving the sampled frames",
                round + 1
            );
        }
    })?;
    let dir = project_dir(&args.project).join(BACKGROUND_DIR);
    std::fs::create_dir_all(&dir).with_context(|| {
        format!(
            "creating {}; check that the project folder is writable",
            dir.display()
        )
    })?;
    let mut rows = Vec::new();
    let mut text = format!(
        "estimated from {} frames ({} rounds)\n",
        plates.frames.len(),
        args.iterations
    );
    for plate in &plates.cameras {
        let file = dir.join(format!("{}.png", safe_name(&plate.camera)));
        let m = &plate.never_free;
        let rgba = image::RgbaImage::from_fn(plate.image.width(), plate.image.height(), |x, y| {
            let [r, g, b] = plate.image.get_pixel(x, y).0;
            let alpha = if m.get(x as usize, y as usize) {
                0
            } else {
                255
            };
            image::Rgba([r, g, b, alpha])
        });
        let mut png = Vec::new();
        rgba.write_to(&mut Cursor::new(&mut png), image::ImageFormat::Png)
            .with_context(|| format!("encoding the background of camera '{}'", plate.camera))?;
        fsutil::write_atomic(&file, &png)?;
        let stored = PathBuf::from(BACKGROUND_DIR).join(file.file_name().unwrap_or_default());
        if let Some(cam) = project.cameras.iter_mut().find(|c| c.name == plate.camera) {
            cam.images.background = Some(stored.clone());
        }
        text += &format!(
            "  {:<12} {}: {:.2}% of the pixels never seen free, the others free in >= {} frames\n",
            plate.camera,
            stored.display(),
            plate.never_free_share * 100.0,
            plate.min_free_frames
        );
        rows.push(json!({
            "name": plate.camera,
            "file": stored,
            "never_free_px": plate.never_free_px,
            "never_free_share": plate.never_free_share,
            "min_free_frames": plate.min_free_frames,
        }));
    }
    // The plate holds the person's own colour where they stood: skin in front of it is
    // found by the key alone (DifferenceConfig::skin_on_skin).
    project.silhouette.difference.skin_on_skin = true;
    text += "silhouette.difference.skin_on_skin on: skin in front of a skin-coloured plate is foreground\n";
    if !plates.skipped_frames.is_empty() {
        text += &format!(
            "frames left out (nothing could be carved): {:?}\n",
            plates.skipped_frames
        );
    }
    project
        .save(&args.project)
        .with_context(|| format!("saving the project to {}", args.project.display()))?;
    text += &format!(
        "saved {}: every camera's background is its estimated plate\n",
        args.project.display()
    );
    Ok(Outcome {
        json: json!({
            "project": args.project,
            "frames": plates.frames,
            "skipped_frames": plates.skipped_frames,
            "cameras": rows,
        }),
        text,
        exit_code: 0,
    })
}

fn project_dir(project: &Path) -> PathBuf {
    match project.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// A camera name as a file name: path separators and odd characters become '_'.
fn safe_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect()
}
