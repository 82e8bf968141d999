//! `voxarm import FORMAT ...`: make a calibrated project from a calibration made elsewhere.
//!
//! - `voxarm import middlebury DIR --out PROJECT`: a Middlebury data set folder (`*_par.txt`).
//! - `voxarm import pmatrix --camera NAME=MATRIX.txt[:FOOTAGE] ... --out PROJECT [--size WxH]`:
//!   one plain 3x4 matrix file per camera; FOOTAGE is what `voxarm new` takes (a folder of
//!   numbered frames, a video or one image).
//!
//! `--out`'s folder is made when missing. An existing project is only replaced with `--force`
//! (its previous version is kept as `.bak`). With `--json`: `{"project": path, "frame_count",
//! "cameras": [{"name", "image_size_px", "center_cm", "frames"}]}`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde_json::json;

use super::Outcome;
use crate::engine::io::pmatrix::{self, PMatrixCamera};
use crate::engine::io::{WorldUnit, middlebury};
use crate::engine::project::Project;

#[derive(Debug, clap::Args)]
#[command(about = "Make a calibrated project from a Middlebury data set or plain 3x4 matrices")]
pub struct Args {
    #[command(subcommand)]
    pub format: Format,
    /// Print one JSON object instead of text.
    #[arg(long, global = true)]
    pub json: bool,
}

#[derive(Debug, clap::Subcommand)]
pub enum Format {
    /// A Middlebury multi-view stereo folder: `*_par.txt` (P = K [R | t], metres) and its PNGs.
    Middlebury(MiddleburyArgs),
    /// One text file per camera with the 12 numbers of its 3x4 projection matrix.
    Pmatrix(PmatrixArgs),
}

#[derive(Debug, clap::Args)]
pub struct MiddleburyArgs {
    /// The data set folder.
    pub dir: PathBuf,
    /// The project file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace an existing project file.
    #[arg(long)]
    pub force: bool,
}

#[derive(Debug, clap::Args)]
pub struct PmatrixArgs {
    /// A camera: NAME=MATRIX.txt, or NAME=MATRIX.txt:FOOTAGE with FOOTAGE a folder of
    /// numbered frames, a video or one image: the camera's frames, which give its size.
    /// Repeat for every camera.
    #[arg(long = "camera", value_parser = parse_camera, required = true)]
    pub cameras: Vec<PMatrixCamera>,
    /// The project file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Image size WxH in pixels, for cameras without footage.
    #[arg(long, value_parser = parse_size)]
    pub size: Option<[u32; 2]>,
    /// Length unit of the matrices' world: m, cm or mm.
    #[arg(long, default_value = "cm", value_parser = parse_unit)]
    pub unit: WorldUnit,
    /// Project name (default: the project file's stem).
    #[arg(long)]
    pub name: Option<String>,
    /// Replace an existing project file.
    #[arg(long)]
    pub force: bool,
}

fn parse_camera(s: &str) -> Result<PMatrixCamera, String> {
    let Some((name, rest)) = s.split_once('=') else {
        return Err(format!("'{s}' is not NAME=MATRIX.txt[:FOOTAGE]"));
    };
    if name.is_empty() || rest.is_empty() {
        return Err(format!("'{s}' needs both a camera name and a matrix file"));
    }
    let (matrix, footage) = match rest.split_once(':') {
        Some((m, f)) if !f.is_empty() => (m, Some(PathBuf::from(f))),
        _ => (rest, None),
    };
    Ok(PMatrixCamera {
        name: name.to_string(),
        matrix: PathBuf::from(matrix),
        footage,
    })
}

fn parse_size(s: &str) -> Result<[u32; 2], String> {
    let parsed = s
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some([w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?]));
    match parsed {
        Some([w, h]) if w > 0 && h > 0 => Ok([w, h]),
        _ => Err(format!("'{s}' is not a size like 640x480")),
    }
}

fn parse_unit(s: &str) -> Result<WorldUnit, String> {
    WorldUnit::from_symbol(s).ok_or_else(|| format!("unknown unit '{s}': use m, cm or mm"))
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    let (out, force) = match &args.format {
        Format::Middlebury(a) => (&a.out, a.force),
        Format::Pmatrix(a) => (&a.out, a.force),
    };
    if out.exists() && !force {
        anyhow::bail!(
            "{} already exists; pass --force to replace it (the old file is kept as .bak)",
            out.display()
        );
    }
    // Made first: image paths are stored relative to it, and videos decode into it.
    if let Some(folder) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(folder)
            .with_context(|| format!("cannot make the project's folder {}", folder.display()))?;
    }
    let project = match &args.format {
        Format::Middlebury(a) => middlebury::import_dir(&a.dir, &a.out)
            .with_context(|| format!("importing the Middlebury folder {}", a.dir.display()))?,
        Format::Pmatrix(a) => {
            let name = a.name.clone().unwrap_or_else(|| stem(&a.out));
            pmatrix::import(&name, &a.cameras, a.size, a.unit, &a.out)
                .context("importing the projection matrices")?
        }
    };
    project
        .save(out)
        .with_context(|| format!("saving the project to {}", out.display()))?;
    Ok(outcome(&project, out))
}

fn stem(path: &Path) -> String {
    path.file_stem().map_or_else(
        || "imported".to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}

fn outcome(project: &Project, out: &Path) -> Outcome {
    let mut text = String::new();
    let mut cameras = Vec::new();
    for pc in &project.cameras {
        // Imported cameras were validated, so they all have a usable matrix.
        let center = pc.camera().ok().map(|c| c.center_in_world().to_array());
        let [w, h] = pc.image_size_px;
        let _ = write!(text, "{}: {w}x{h} px", pc.name);
        if let Some([x, y, z]) = center {
            let _ = write!(text, ", centre ({x:.2}, {y:.2}, {z:.2}) cm");
        }
        if let Some(frames) = &pc.images.frames {
            let _ = write!(text, ", frames {frames}");
        }
        text.push('\n');
        cameras.push(json!({
            "name": pc.name,
            "image_size_px": pc.image_size_px,
            "center_cm": center,
            "frames": pc.images.frames,
        }));
    }
    let _ = writeln!(
        text,
        "wrote {} ({} calibrated cameras, {} frames)",
        out.display(),
        project.cameras.len(),
        project.frame_count
    );
    Outcome {
        json: json!({
            "project": out.display().to_string(),
            "frame_count": project.frame_count,
            "cameras": cameras,
        }),
        text,
        exit_code: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_specs_and_sizes_parse() {
        let c = parse_camera("front=m/front.txt:img/front.png").unwrap();
        assert_eq!(c.name, "front");
        assert_eq!(c.matrix, Path::new("m/front.txt"));
        assert_eq!(c.footage.as_deref(), Some(Path::new("img/front.png")));
        assert_eq!(parse_camera("side=side.txt").unwrap().footage, None);
        assert!(parse_camera("side.txt").is_err());
        assert!(parse_camera("=side.txt").is_err());
        assert_eq!(parse_size("640x480"), Ok([640, 480]));
        assert!(parse_size("640x0").is_err());
        assert!(parse_size("640").is_err());
        assert_eq!(parse_unit("mm"), Ok(WorldUnit::Millimetre));
        assert!(parse_unit("in").is_err());
    }
}
