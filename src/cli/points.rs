//! `voxarm points import|export`: the clicked calibration correspondences as CSV
//! (`camera,point,u,v`, see `engine::io::points`).
//!
//! - `voxarm points import PROJECT FILE.csv [--replace]`: sets the clicks (a row replaces
//!   that camera's click of the same point; `--replace` first clears the clicks of every
//!   camera the file names) and saves the project atomically. Run `voxarm calibrate` next.
//! - `voxarm points export PROJECT --out FILE.csv`.

use std::path::PathBuf;

use anyhow::Context;
use serde_json::json;

use super::Outcome;
use crate::engine::fsutil;
use crate::engine::io::points;
use crate::engine::project::Project;

#[derive(Debug, clap::Args)]
#[command(about = "Import or export the clicked calibration points as CSV (camera,point,u,v)")]
pub struct Args {
    #[command(subcommand)]
    pub action: Action,
    /// Print one JSON object instead of text.
    #[arg(long, global = true)]
    pub json: bool,
}

#[derive(Debug, clap::Subcommand)]
pub enum Action {
    /// Read clicks from a CSV file into the project.
    Import {
        project: PathBuf,
        csv: PathBuf,
        /// Drop the other clicks of every camera the file names.
        #[arg(long)]
        replace: bool,
    },
    /// Write every camera's clicks to a CSV file.
    Export {
        project: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    match &args.action {
        Action::Import {
            project: path,
            csv,
            replace,
        } => {
            let mut project = Project::load(path)?;
            let target = project.load_target(path)?;
            let text = fsutil::read_to_string(csv)?;
            let rows = points::parse_csv(&text, csv, &project, &target)?;
            let count = points::apply(&mut project, &rows, *replace);
            project
                .save(path)
                .with_context(|| format!("saving {}", path.display()))?;
            let per_camera: Vec<_> = project
                .cameras
                .iter()
                .map(|c| json!({"name": c.name, "points": c.correspondences.len()}))
                .collect();
            Ok(Outcome {
                json: json!({"project": path.display().to_string(), "imported": count, "cameras": per_camera}),
                text: format!(
                    "imported {count} clicks from {} into {}; next: voxarm calibrate {}\n",
                    csv.display(),
                    path.display(),
                    path.display()
                ),
                exit_code: 0,
            })
        }
        Action::Export { project: path, out } => {
            let project = Project::load(path)?;
            let csv = points::to_csv(&project);
            let count = csv.lines().count() - 1;
            fsutil::write_atomic(out, csv.as_bytes())?;
            Ok(Outcome {
                json: json!({"csv": out.display().to_string(), "exported": count}),
                text: format!("wrote {count} clicks to {}\n", out.display()),
                exit_code: 0,
            })
        }
    }
}
