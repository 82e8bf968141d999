//! `voxarm new --out PROJECT --camera NAME=PATH ...`: a project from someone's own footage.
//!
//! PATH is a folder of numbered frames, a video file (decoded by `ffmpeg` into
//! `cache/NAME/` beside the project) or one image. Quad-split footage: `--quad FILE_OR_DIR
//! --quad-cameras TL,TR,BL,BR` (`-` for an unused quadrant) `[--quad-border PX]`; then
//! `--background FILE` and `--calibration FILE` are quad images too. `--out` is the project
//! file, or a folder to put `project.json` in. With `--json`: `{"project", "frames",
//! "first_number", "fps", "cameras": [{"name", "image_size_px", "frames", "region_px"}],
//! "notes"}`.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use anyhow::Context;
use serde_json::json;

use super::Outcome;
use crate::engine::footage::{self, CameraSource, NewProject, QuadLayout, project_file};

#[derive(Debug, clap::Args)]
#[command(about = "Make a project from folders of frames, videos or quad-split footage")]
pub struct Args {
    /// The project file to write (or a folder: PROJECT/project.json).
    #[arg(long)]
    pub out: PathBuf,
    /// A camera: NAME=PATH, PATH a folder of numbered frames, a video file or an image.
    #[arg(long = "camera", value_parser = parse_named)]
    pub cameras: Vec<(String, PathBuf)>,
    /// A camera's background (empty scene): NAME=FILE; with --quad just FILE.
    #[arg(long = "background")]
    pub backgrounds: Vec<String>,
    /// A camera's image of the calibration cube: NAME=FILE; with --quad just FILE.
    #[arg(long = "calibration")]
    pub calibrations: Vec<String>,
    /// A camera's chessboard pictures for its lens (`voxarm intrinsics`): NAME=DIR.
    #[arg(long = "board", value_parser = parse_named)]
    pub boards: Vec<(String, PathBuf)>,
    /// Quad-split footage (4 cameras in one frame): a folder of frames or a video.
    #[arg(long)]
    pub quad: Option<PathBuf>,
    /// The cameras in the quadrants: top-left,top-right,bottom-left,bottom-right ('-' = none).
    #[arg(long, value_parser = parse_quad_cameras)]
    pub quad_cameras: Option<QuadCameras>,
    /// Pixels cut from every side of each quadrant (switcher borders, labels).
    #[arg(long, default_value_t = 0)]
    pub quad_border: u32,
    /// The calibration target file (default: the built-in 50 cm cube).
    #[arg(long)]
    pub target: Option<PathBuf>,
    /// Frames per second (default: the video's, when there is one).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Project name (default: the project folder's name).
    #[arg(long)]
    pub name: Option<String>,
    /// Replace an existing project file (the old one is kept as .bak).
    #[arg(long)]
    pub force: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The 4 quadrants' camera names.
#[derive(Clone, Debug)]
pub struct QuadCameras(pub [Option<String>; 4]);

fn parse_named(s: &str) -> Result<(String, PathBuf), String> {
    match s.split_once('=') {
        Some((name, path)) if !name.is_empty() && !path.is_empty() => {
            Ok((name.to_string(), PathBuf::from(path)))
        }
        _ => Err(format!("'{s}' is not NAME=PATH")),
    }
}

fn parse_quad_cameras(s: &str) -> Result<QuadCameras, String> {
    let names: Vec<&str> = s.split(',').map(str::trim).collect();
    if names.len() != 4 {
        return Err(format!(
            "'{s}' names {} quadrants; give 4, top-left,top-right,bottom-left,bottom-right ('-' for none)",
            names.len()
        ));
    }
    let mut out: [Option<String>; 4] = Default::default();
    for (slot, name) in out.iter_mut().zip(names) {
        if name != "-" && !name.is_empty() {
            *slot = Some(name.to_string());
        }
    }
    Ok(QuadCameras(out))
}

/// `--background`/`--calibration` values: per camera files, or the one quad file.
type Stills = (Vec<(String, PathBuf)>, Option<PathBuf>);

/// Splits `--background`/`--calibration` values into per-camera files (or the one quad file).
fn stills(values: &[String], what: &str, quad: bool) -> anyhow::Result<Stills> {
    let mut named = Vec::new();
    let mut single = None;
    for v in values {
        match (quad, v.split_once('=')) {
            (true, _) if single.is_none() => single = Some(PathBuf::from(v)),
            (true, _) => anyhow::bail!("--{what} given twice: quad footage has one {what} image"),
            (false, Some((name, path))) if !name.is_empty() && !path.is_empty() => {
                named.push((name.to_string(), PathBuf::from(path)));
            }
            (false, _) => anyhow::bail!("--{what} '{v}' is not NAME=FILE"),
        }
    }
    Ok((named, single))
}

pub fn spec(args: &Args) -> anyhow::Result<NewProject> {
    let quad_mode = args.quad.is_some();
    let (backgrounds, quad_background) = stills(&args.backgrounds, "background", quad_mode)?;
    let (calibrations, quad_calibration) = stills(&args.calibrations, "calibration", quad_mode)?;
    for (name, _) in backgrounds.iter().chain(&calibrations).chain(&args.boards) {
        if !args.cameras.iter().any(|(c, _)| c == name) {
            anyhow::bail!(
                "--background/--calibration/--board name camera '{name}', which no --camera gives"
            );
        }
    }
    for (name, dir) in &args.boards {
        if !dir.is_dir() {
            anyhow::bail!(
                "--board {name}={}: not a folder; give the folder of that camera's chessboard pictures",
                dir.display()
            );
        }
    }
    let find = |list: &[(String, PathBuf)], name: &str| {
        list.iter().find(|(n, _)| n == name).map(|(_, p)| p.clone())
    };
    let quad = match (&args.quad, &args.quad_cameras) {
        (Some(source), Some(QuadCameras(cameras))) => Some(QuadLayout {
            source: source.clone(),
            cameras: cameras.clone(),
            border_px: args.quad_border,
            background: quad_background,
            calibration: quad_calibration,
        }),
        (Some(_), None) => anyhow::bail!(
            "--quad needs --quad-cameras TL,TR,BL,BR: the camera in each quadrant ('-' for none)"
        ),
        (None, Some(_)) => anyhow::bail!("--quad-cameras needs --quad FILE_OR_DIR"),
        (None, None) => None,
    };
    if let Some(fps) = args.fps
        && !(fps.is_finite() && fps > 0.0)
    {
        anyhow::bail!("--fps {fps} must be a positive number of frames per second");
    }
    Ok(NewProject {
        project_path: project_file(&args.out),
        name: args.name.clone(),
        cameras: args
            .cameras
            .iter()
            .map(|(name, path)| CameraSource {
                name: name.clone(),
                path: path.clone(),
                background: find(&backgrounds, name),
                calibration: find(&calibrations, name),
                board: find(&args.boards, name),
            })
            .collect(),
        quad,
        target: args.target.clone(),
        fps: args.fps,
    })
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    let spec = spec(args)?;
    let path = &spec.project_path;
    if path.exists() && !args.force {
        anyhow::bail!(
            "{} already exists; pass --force to replace it (the old file is kept as .bak)",
            path.display()
        );
    }
    let quiet = args.json;
    let report = footage::create(
        &spec,
        &|what, _| {
            if !quiet {
                eprintln!("{what}");
            }
        },
        &AtomicBool::new(false),
    )
    .context("making the project")?;
    let project = &report.project;
    project
        .save(path)
        .with_context(|| format!("saving the project to {}", path.display()))?;
    let mut text = String::new();
    let mut cameras = Vec::new();
    for cam in &project.cameras {
        let [w, h] = cam.image_size_px;
        let frames = cam.images.frames.clone().unwrap_or_default();
        let _ = write!(text, "{}: {w}x{h} px, frames {frames}", cam.name);
        if let Some(r) = cam.images.region_px {
            let _ = write!(text, " (quadrant at {}, {})", r[0], r[1]);
        }
        text.push('\n');
        cameras.push(json!({
            "name": cam.name,
            "image_size_px": cam.image_size_px,
            "frames": cam.images.frames,
            "region_px": cam.images.region_px,
        }));
    }
    for note in &report.notes {
        let _ = writeln!(text, "note: {note}");
    }
    let _ = writeln!(
        text,
        "wrote {} ({} cameras, {} frames from number {}); next: click the cube in each camera (workbench Calibrate panel, or `voxarm points import`), then `voxarm calibrate`",
        path.display(),
        project.cameras.len(),
        project.frame_count,
        report.first_number
    );
    Ok(Outcome {
        json: json!({
            "project": path.display().to_string(),
            "frames": project.frame_count,
            "first_number": report.first_number,
            "fps": project.fps,
            "cameras": cameras,
            "notes": report.notes,
        }),
        text,
        exit_code: 0,
    })
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    #[test]
    fn camera_and_quad_arguments_parse() {
        assert_eq!(
            parse_named("front=/data/cam1").unwrap(),
            ("front".into(), PathBuf::from("/data/cam1"))
        );
        assert!(parse_named("front").is_err());
        let q = parse_quad_cameras("front, left,-,back").unwrap();
        assert_eq!(q.0[1].as_deref(), Some("left"));
        assert_eq!(q.0[2], None);
        assert!(parse_quad_cameras("a,b,c").is_err());
        assert_eq!(project_file(Path::new("x/p.json")), Path::new("x/p.json"));
        assert_eq!(project_file(Path::new("x")), Path::new("x/project.json"));
    }
}
