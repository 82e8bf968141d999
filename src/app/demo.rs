//! The built-in demo: rendered by the studio into the user's cache folder on first run (on a
//! worker thread, with progress and Cancel), reused afterwards.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::thread::JoinHandle;

use crate::engine::studio::{self, StudioConfig};

/// Bump when the studio's output changes, so old caches are not reused.
const DEMO_VERSION: u32 = 2;

pub fn demo_dir() -> Option<PathBuf> {
    dirs::cache_dir().map(|d| d.join("voxarm").join(format!("demo-v{DEMO_VERSION}")))
}

pub struct DemoJob {
    done: Arc<AtomicUsize>,
    total: Arc<AtomicUsize>,
    cancel: Arc<AtomicBool>,
    handle: Option<JoinHandle<Result<PathBuf, String>>>,
}

impl DemoJob {
    pub fn start(dir: PathBuf) -> Self {
        let done = Arc::new(AtomicUsize::new(0));
        let total = Arc::new(AtomicUsize::new(1));
        let cancel = Arc::new(AtomicBool::new(false));
        let (d, t, c) = (done.clone(), total.clone(), cancel.clone());
        let handle = std::thread::spawn(move || {
            let progress = |n: usize, of: usize| {
                d.store(n, Ordering::Relaxed);
                t.store(of, Ordering::Relaxed);
            };
            studio::generate(&StudioConfig::default(), &dir, &progress, &c)
                .map(|s| s.out_dir.join("project.json"))
                .map_err(|e| e.to_string())
        });
        Self {
            done,
            total,
            cancel,
            handle: Some(handle),
        }
    }

    /// The outcome once the worker has finished.
    pub fn take_result(&mut self) -> Option<Result<PathBuf, String>> {
        if !self.handle.as_ref()?.is_finished() {
            return None;
        }
        let handle = self.handle.take()?;
        Some(
            handle
                .join()
                .unwrap_or_else(|_| Err("the studio worker crashed".into())),
        )
    }

    pub fn ui(&self, ui: &mut egui::Ui) {
        let done = self.done.load(Ordering::Relaxed);
        let total = self.total.load(Ordering::Relaxed).max(1);
        ui.heading("Rendering the built-in demo");
        ui.label(
            "The synthetic studio films a person with the paper's four cameras (first run only).",
        );
        ui.add(
            egui::ProgressBar::new(done as f32 / total as f32)
                .text(format!("{done} / {total} images"))
                .show_percentage(),
        );
        if ui.button("Cancel").clicked() {
            self.cancel.store(true, Ordering::Relaxed);
        }
        ui.ctx()
            .request_repaint_after(std::time::Duration::from_millis(100));
    }
}
