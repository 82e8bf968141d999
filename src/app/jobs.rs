//! Long work off the UI thread: a [`Job`] runs a closure on a worker thread with a progress
//! counter and a cancel flag; the UI polls it every frame and keeps drawing.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

/// How often a running job's progress bar is redrawn.
pub const PROGRESS_REPAINT: Duration = Duration::from_millis(100);

/// What the worker closure gets: report progress, look at the cancel flag.
#[derive(Clone)]
pub struct JobContext {
    done: Arc<AtomicUsize>,
    total: Arc<AtomicUsize>,
    cancel: Arc<AtomicBool>,
}

impl JobContext {
    pub fn progress(&self, done: usize, total: usize) {
        self.done.store(done, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
    }

    pub fn cancel_flag(&self) -> &AtomicBool {
        &self.cancel
    }
}

pub struct Job<T> {
    /// What the job does, in words ("tracking 150 frames").
    pub title: String,
    context: JobContext,
    handle: Option<JoinHandle<Result<T, String>>>,
}

impl<T: Send + 'static> Job<T> {
    pub fn start(
        title: impl Into<String>,
        work: impl FnOnce(&JobContext) -> Result<T, String> + Send + 'static,
    ) -> Self {
        let context = JobContext {
            done: Arc::new(AtomicUsize::new(0)),
            total: Arc::new(AtomicUsize::new(1)),
            cancel: Arc::new(AtomicBool::new(false)),
        };
        let worker = context.clone();
        let handle = std::thread::spawn(move || work(&worker));
        Self {
            title: title.into(),
            context,
            handle: Some(handle),
        }
    }

    /// `(done, total)` as the worker last reported it.
    pub fn progress(&self) -> (usize, usize) {
        (
            self.context.done.load(Ordering::Relaxed),
            self.context.total.load(Ordering::Relaxed).max(1),
        )
    }

    pub fn cancel(&self) {
        self.context.cancel.store(true, Ordering::Relaxed);
    }

    /// Cancel was asked for (the worker may still finish; its result is then dropped).
    pub fn is_cancelled(&self) -> bool {
        self.context.cancel.load(Ordering::Relaxed)
    }

    pub fn is_running(&self) -> bool {
        self.handle.as_ref().is_some_and(|h| !h.is_finished())
    }

    /// The outcome once the worker has finished (once).
    pub fn take_result(&mut self) -> Option<Result<T, String>> {
        if !self.handle.as_ref()?.is_finished() {
            return None;
        }
        let handle = self.handle.take()?;
        Some(
            handle
                .join()
                .unwrap_or_else(|_| Err(format!("{}: the worker crashed", self.title))),
        )
    }

    /// A progress bar with Cancel; asks for the next repaint while running.
    pub fn progress_ui(&self, ui: &mut egui::Ui, unit: &str) {
        let (done, total) = self.progress();
        ui.horizontal(|ui| {
            ui.add(
                egui::ProgressBar::new(done as f32 / total as f32)
                    .text(format!("{}: {done} / {total} {unit}", self.title))
                    .show_percentage()
                    .desired_width(320.0),
            );
            if ui.button("Cancel").clicked() {
                self.cancel();
            }
        });
        ui.ctx().request_repaint_after(PROGRESS_REPAINT);
    }
}
