//! The built-in demo: rendered by the studio into the user's cache folder on first run (on a
//! worker thread, with progress and Cancel), reused afterwards. The same job renders a new
//! studio project into a folder the user picks (File > New studio project).

use std::path::PathBuf;

use super::jobs::Job;
use crate::engine::lens;
use crate::engine::studio::{self, StudioConfig};

/// Bump when the studio's output changes, so old caches are not reused.
const DEMO_VERSION: u32 = 3;

pub fn demo_dir() -> Option<PathBuf> {
    dirs::cache_dir().map(|d| d.join("voxarm").join(format!("demo-v{DEMO_VERSION}")))
}

/// Renders the default studio scene into `dir`, then solves its lenses from the board
/// pictures and snaps its clicks (what a user does first); the result is its project file.
pub fn start(dir: PathBuf) -> Job<PathBuf> {
    let title = format!("rendering the studio into {}", dir.display());
    Job::start(title, move |ctx| {
        let progress = |n: usize, of: usize| ctx.progress(n, of);
        let path = studio::generate(&StudioConfig::default(), &dir, &progress, ctx.cancel_flag())
            .map(|s| s.out_dir.join("project.json"))
            .map_err(|e| e.to_string())?;
        lens::solve_lenses_and_snap(&path)?;
        Ok(path)
    })
}

pub fn ui(job: &Job<PathBuf>, ui: &mut egui::Ui) {
    ui.heading("Rendering the studio scene");
    ui.label(
        "The synthetic studio films a person with the paper's four cameras (the demo renders on first run only).",
    );
    job.progress_ui(ui, "images");
}
