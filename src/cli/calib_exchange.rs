//! `voxarm calib import|export`: exchange calibrations with OpenCV, Anipose / Pose2Sim,
//! Middlebury, Qualisys (import) and plain-matrix tools (formats and conventions in
//! [`crate::engine::io::calib_format`]).
//!
//! - `voxarm calib import PROJECT --format F FILE_OR_DIR [--unit m|cm|mm] [--lossy]`: sets the
//!   calibration of the project's cameras named in the file and saves the project atomically
//!   (the previous version kept as `.bak`).
//! - `voxarm calib export PROJECT --format F --out PATH [--unit m|cm|mm] [--lossy]`: writes
//!   the project's calibrated cameras.
//!
//! `--unit` defaults to the format's usual unit (mm for the OpenCV family and Anipose, m for
//! Middlebury, cm for plain matrices; Pose2Sim files need `--unit m`). Exit code 2 when some
//! cameras were left out (unmatched names, uncalibrated cameras). With `--json`, import
//! prints `{"project", "source", "format", "unit", "updated", "not_in_project",
//! "not_in_file", "warnings"}` and export `{"project", "format", "unit", "files", "cameras",
//! "skipped", "warnings"}`.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;
use serde_json::json;

use super::Outcome;
use crate::engine::io::WorldUnit;
use crate::engine::io::calib_format::{self, CalibFormat, CalibOptions};
use crate::engine::project::Project;

#[derive(Debug, clap::Args)]
#[command(
    about = "Import or export a calibration as OpenCV YAML/JSON, Anipose TOML, Middlebury or 3x4 matrices"
)]
pub struct Args {
    #[command(subcommand)]
    pub action: Action,
    /// Print one JSON object instead of text.
    #[arg(long, global = true)]
    pub json: bool,
}

#[derive(Debug, clap::Subcommand)]
pub enum Action {
    /// Set the calibration of the project's cameras from a file (matched by camera name).
    Import(ImportArgs),
    /// Write the project's calibrated cameras to a file (a folder for pmatrix).
    Export(ExportArgs),
}

#[derive(Debug, clap::Args)]
pub struct ImportArgs {
    /// The project file to update.
    pub project: PathBuf,
    #[arg(long, value_enum)]
    pub format: FormatArg,
    /// The calibration file (for middlebury and pmatrix also a folder).
    pub source: PathBuf,
    #[command(flatten)]
    pub common: Common,
}

#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// The project file to read.
    pub project: PathBuf,
    #[arg(long, value_enum)]
    pub format: FormatArg,
    /// The file to write (pmatrix: a folder; middlebury: a file or a folder).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub common: Common,
}

#[derive(Debug, clap::Args)]
pub struct Common {
    /// Length unit of the file's world: m, cm or mm (default: the format's usual unit).
    #[arg(long, value_parser = parse_unit)]
    pub unit: Option<WorldUnit>,
    /// Drop what the target model cannot hold (tangential or higher distortion terms on
    /// import; skew or distortion on export) with a warning, instead of refusing.
    #[arg(long)]
    pub lossy: bool,
}

/// The formats, named as on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FormatArg {
    /// cv::FileStorage YAML (%YAML:1.0, !!opencv-matrix), one mapping per camera.
    OpencvYaml,
    /// The same layout in JSON.
    OpencvJson,
    /// Anipose / Pose2Sim calibration TOML ([cam_N] tables).
    Anipose,
    /// Middlebury *_par.txt (K, R, t per image line).
    Middlebury,
    /// One NAME.txt 3x4 projection matrix per camera.
    Pmatrix,
    /// Qualisys QTM calibration (.qca.txt XML, import only).
    Qualisys,
}

impl FormatArg {
    fn format(self) -> CalibFormat {
        match self {
            FormatArg::OpencvYaml => CalibFormat::OpencvYaml,
            FormatArg::OpencvJson => CalibFormat::OpencvJson,
            FormatArg::Anipose => CalibFormat::Anipose,
            FormatArg::Middlebury => CalibFormat::Middlebury,
            FormatArg::Pmatrix => CalibFormat::Pmatrix,
            FormatArg::Qualisys => CalibFormat::Qualisys,
        }
    }
}

fn parse_unit(s: &str) -> Result<WorldUnit, String> {
    WorldUnit::from_symbol(s).ok_or_else(|| format!("unknown unit '{s}': use m, cm or mm"))
}

fn options(format: CalibFormat, common: &Common) -> CalibOptions {
    CalibOptions {
        unit: common.unit.unwrap_or(format.default_unit()),
        lossy: common.lossy,
    }
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    match &args.action {
        Action::Import(a) => import(a),
        Action::Export(a) => export(a),
    }
}

fn warnings_text(text: &mut String, warnings: &[String]) {
    for w in warnings {
        let _ = writeln!(text, "warning: {w}");
    }
}

fn import(a: &ImportArgs) -> anyhow::Result<Outcome> {
    let format = a.format.format();
    let options = options(format, &a.common);
    let mut project = Project::load(&a.project)?;
    let report = calib_format::import_into(&mut project, &a.source, format, &options)
        .with_context(|| format!("importing {} as {}", a.source.display(), format.name()))?;
    project
        .save(&a.project)
        .with_context(|| format!("saving the project to {}", a.project.display()))?;
    let mut text = String::new();
    for name in &report.updated {
        let center = project
            .camera(name)
            .and_then(|pc| pc.camera().ok())
            .map(|c| c.center_in_world());
        let _ = write!(text, "{name}: calibrated");
        if let Some(c) = center {
            let _ = write!(text, ", centre ({:.2}, {:.2}, {:.2}) cm", c.x, c.y, c.z);
        }
        text.push('\n');
    }
    warnings_text(&mut text, &report.warnings);
    let _ = writeln!(
        text,
        "saved {} ({} of {} cameras from {}, world unit {})",
        a.project.display(),
        report.updated.len(),
        project.cameras.len(),
        a.source.display(),
        options.unit.symbol()
    );
    let partial = !(report.not_in_file.is_empty() && report.not_in_project.is_empty());
    Ok(Outcome {
        json: json!({
            "project": a.project.display().to_string(),
            "source": a.source.display().to_string(),
            "format": format.name(),
            "unit": options.unit.symbol(),
            "updated": report.updated,
            "not_in_project": report.not_in_project,
            "not_in_file": report.not_in_file,
            "warnings": report.warnings,
        }),
        text,
        exit_code: if partial { 2 } else { 0 },
    })
}

fn export(a: &ExportArgs) -> anyhow::Result<Outcome> {
    let format = a.format.format();
    let options = options(format, &a.common);
    let project = Project::load(&a.project)?;
    let report = calib_format::export(&project, &a.out, format, &options)
        .with_context(|| format!("exporting to {} as {}", a.out.display(), format.name()))?;
    let mut text = String::new();
    for file in &report.files {
        let _ = writeln!(text, "wrote {}", file.display());
    }
    warnings_text(&mut text, &report.warnings);
    let _ = writeln!(
        text,
        "exported {} cameras as {} (world unit {})",
        report.cameras.len(),
        format.name(),
        options.unit.symbol()
    );
    let files: Vec<String> = report
        .files
        .iter()
        .map(|f| f.display().to_string())
        .collect();
    Ok(Outcome {
        json: json!({
            "project": a.project.display().to_string(),
            "format": format.name(),
            "unit": options.unit.symbol(),
            "files": files,
            "cameras": report.cameras,
            "skipped": report.skipped,
            "warnings": report.warnings,
        }),
        text,
        exit_code: if report.skipped.is_empty() { 0 } else { 2 },
    })
}
