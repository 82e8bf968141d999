//! The Track panel: run tracking over the sequence with the Kalman filter on, off, or both
//! (a worker job with progress and Cancel), with the filter and fit settings; plot each
//! parameter (on, off, truth), the match ratio with the threshold and the low-match frames
//! shaded, and with truth the elbow/wrist error of both runs. Frames with a camera left out
//! (a fault: missing, unreadable or black image, empty or full silhouette) are shaded too,
//! in another colour, and counted by kind under the runs. Frames where the tracker
//! re-acquired a lost arm by the global search are marked by a vertical line in the arm's
//! colour and counted beside the low-match frames. Clicking a plot moves the
//! timeline to that frame. The Kalman toggle picks the primary run (drawn solid, the other
//! as a ghost). Exports CSV / JSON / BVH of the primary run.

use std::path::Path;
use std::sync::Arc;

use egui::Color32;

mod plots;

use plots::{fault_tally, track_images_ui};

use super::document::Document;
use super::jobs::Job;
use super::shell::{PanelContext, side_column};
use super::views::PART_COLOURS;
use super::volume::VolumePanel;
use crate::engine::filter::{
    Coefficients, DEFAULT_ARM_ACCEL_DEG_S2, Order, PoseFilterConfig, SigmaV,
};
use crate::engine::fit::FitConfig;
use crate::engine::pipeline::FramePipeline;
use crate::engine::pose::{PARAM_COUNT, TorsoPlacement};
use crate::engine::project::Project;
use crate::engine::track::metrics::RunSummary;
use crate::engine::track::{self, KalmanRuns, TrackRun, export};

/// Width of the settings column, points.
pub const SIDE_WIDTH: f32 = 300.0;
/// Height of one plot, points.
pub const PLOT_HEIGHT: f32 = 118.0;
const ON_COLOUR: Color32 = Color32::from_rgb(80, 170, 255);
const OFF_COLOUR: Color32 = Color32::from_rgb(255, 140, 60);
const TRUTH_COLOUR: Color32 = Color32::from_gray(200);
const LOW_MATCH_FILL: Color32 = Color32::from_rgba_premultiplied(90, 20, 20, 60);
/// Amber, apart from the low-match red: a fault is about the input, not the fit.
const FAULT_FILL: Color32 = Color32::from_rgba_premultiplied(100, 75, 0, 60);
/// The key's swatches of the two shadings, as they look over the plot's dark background.
const LOW_MATCH_KEY: Color32 = Color32::from_rgb(150, 50, 50);
const FAULT_KEY: Color32 = Color32::from_rgb(160, 120, 20);
/// Per arm (left, right), the colour of its re-acquisition marks: its upper arm's colour in
/// the model outline.
const ARM_COLOURS: [Color32; 2] = [PART_COLOURS[0], PART_COLOURS[2]];
/// The name of the re-acquisition marks (shown on hover): one for both arms, the colour
/// tells which.
const REACQUIRED_NAME: &str = "re-acquired";
/// Per arm, where its mark sits off the frame (frames): the two arms re-acquired on the
/// same frame show as two lines side by side instead of one over the other.
const REACQUIRED_OFFSET: [f64; 2] = [-0.1, 0.1];

pub use crate::engine::track::export::Format as ExportFormat;

#[must_use]
#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    None,
    SetFilter(PoseFilterConfig),
    SetFit(FitConfig),
    /// Move the timeline to a frame (a click on a plot).
    GoTo(usize),
    /// Ask for a file name and export the primary run.
    Export(ExportFormat),
    /// Ask for a file name and export the current frame's hull as a PLY mesh.
    ExportHull,
}

/// The outcome of tracking, with the project generation it ran on.
pub struct Tracked {
    pub generation: u64,
    pub runs: Vec<TrackRun>,
    /// The carved volumes the runs fitted, so a run asked for later (the Kalman toggle) fits
    /// the same ones; `None` for a sequence over [`track::CarvedFrames::BUDGET_BYTES`].
    pub carved: Option<Arc<track::CarvedFrames>>,
}

/// What a tracking job brings back.
pub struct TrackJobOutput {
    pub runs: Vec<TrackRun>,
    pub carved: Option<Arc<track::CarvedFrames>>,
}

/// A tracking job and what to do with its runs.
pub struct TrackJob {
    pub job: Job<TrackJobOutput>,
    /// The project generation it runs on.
    pub generation: u64,
    /// Add its runs to the shown ones (a run the Kalman toggle asked for), instead of
    /// replacing them.
    pub adds: bool,
}

#[derive(Default)]
pub struct TrackPanel {
    pub runs_wanted: KalmanRuns,
    /// The primary run is the filter-on run (else the filter-off run): shown solid, exported,
    /// and always among the runs tracked.
    pub kalman_primary: bool,
    /// Parameter shown in the parameter plot.
    pub param: usize,
    pub job: Option<TrackJob>,
    pub result: Option<Tracked>,
    pub error: Option<String>,
    /// Where the parameter plot was last drawn (screen from plot coordinates), so a click's
    /// frame can be checked.
    pub param_plot: Option<egui_plot::PlotTransform>,
}

impl TrackPanel {
    pub fn new() -> Self {
        Self {
            kalman_primary: true,
            ..Default::default()
        }
    }

    /// Starts tracking the project as it is now: the runs asked for, the primary always
    /// among them.
    pub fn start(&mut self, doc: &Document) {
        if !self.runs_wanted.includes(self.kalman_primary) {
            self.runs_wanted = KalmanRuns::Both;
        }
        self.start_runs(doc, self.runs_wanted, None);
    }

    /// Tracks `runs` on a worker; with `reuse`, on those carved volumes, adding the runs to
    /// the shown ones.
    fn start_runs(
        &mut self,
        doc: &Document,
        runs: KalmanRuns,
        reuse: Option<Arc<track::CarvedFrames>>,
    ) {
        let project = doc.project.clone();
        let path = doc.path.clone();
        self.error = None;
        let adds = reuse.is_some();
        let title = match (adds, runs) {
            (true, _) => format!(
                "tracking {} frames with the Kalman filter {} (same volumes)",
                project.frame_count,
                if self.kalman_primary { "on" } else { "off" }
            ),
            _ => format!("tracking {} frames", project.frame_count),
        };
        let job = Job::start(title, move |ctx| {
            run_tracking(project, &path, runs, reuse.as_deref(), ctx)
        });
        self.job = Some(TrackJob {
            job,
            generation: doc.generation,
            adds,
        });
    }

    /// The Kalman toggle's effect: show the run it picks, tracking it when it is missing (on
    /// the same carved volumes while the project is unchanged, else afresh).
    fn primary_changed(&mut self, doc: &Document) {
        if !self.runs_wanted.includes(self.kalman_primary) {
            self.runs_wanted = KalmanRuns::only(self.kalman_primary);
        }
        let Some(result) = &self.result else {
            return;
        };
        if self.job.is_some() || result.runs.iter().any(|r| r.kalman == self.kalman_primary) {
            return;
        }
        let only = KalmanRuns::only(self.kalman_primary);
        match (&result.carved, result.generation == doc.generation) {
            (Some(carved), true) => {
                let carved = Arc::clone(carved);
                self.start_runs(doc, only, Some(carved));
            }
            _ => {
                self.runs_wanted = only;
                self.start_runs(doc, only, None);
            }
        }
    }

    /// Collects a finished job; returns a status line when one finished.
    pub fn poll(&mut self, doc: &Document) -> Option<String> {
        let result = self.job.as_mut()?.job.take_result()?;
        let TrackJob {
            generation, adds, ..
        } = self.job.take()?;
        Some(match result {
            Ok(output) => {
                let mut runs = output.runs;
                let mut carved = output.carved;
                if adds && let Some(shown) = self.result.take() {
                    carved = shown.carved;
                    let mut all = shown.runs;
                    all.retain(|r| runs.iter().all(|n| n.kalman != r.kalman));
                    all.append(&mut runs);
                    // The filter-on run first, as a pass over both gives them.
                    all.sort_by_key(|r| !r.kalman);
                    runs = all;
                }
                let faults = runs.first().map(fault_tally).unwrap_or_default();
                let text = RunSummary::of_runs(&runs, doc.truth.as_ref())
                    .iter()
                    .map(RunSummary::short)
                    .collect::<Vec<_>>()
                    .join("; ");
                self.result = Some(Tracked {
                    generation,
                    runs,
                    carved,
                });
                if faults.is_empty() {
                    format!("tracked: {text}")
                } else {
                    format!("tracked: {text}; {}", faults.summary())
                }
            }
            Err(e) => {
                self.error = Some(e.clone());
                format!("tracking stopped: {e}")
            }
        })
    }

    /// The summary lines of the shown runs (the same as `voxarm track`'s).
    pub fn summaries(&self, doc: &Document) -> Vec<RunSummary> {
        self.result
            .as_ref()
            .map(|r| RunSummary::of_runs(&r.runs, doc.truth.as_ref()))
            .unwrap_or_default()
    }

    /// The run drawn solid: the one the Kalman toggle picks, or the only one there is.
    pub fn primary(&self) -> Option<&TrackRun> {
        let runs = &self.result.as_ref()?.runs;
        runs.iter()
            .find(|r| r.kalman == self.kalman_primary)
            .or_else(|| runs.first())
    }

    /// The other run, drawn as a ghost.
    pub fn secondary(&self) -> Option<&TrackRun> {
        let primary = self.primary()?.kalman;
        self.result
            .as_ref()?
            .runs
            .iter()
            .find(|r| r.kalman != primary)
    }

    /// The pose of a run at a frame.
    /// The run's torso and arm angles at `frame`.
    pub fn pose_at(run: &TrackRun, frame: usize) -> Option<(TorsoPlacement, [f64; PARAM_COUNT])> {
        run.frames
            .iter()
            .find(|f| f.index == frame)
            .map(|f| (f.placement, f.params_deg))
    }

    /// The whole panel: the settings and runs on the left, the plots on top, the 3D view
    /// on the right and the cameras' images with both runs' models; returns what was asked.
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        ctx: &PanelContext<'_>,
        view: &mut VolumePanel,
    ) -> Command {
        let (doc, frame) = (ctx.doc, ctx.frame);
        let mut command = side_column(ui, "track_side", SIDE_WIDTH, |ui| self.side_ui(ui, doc));
        // At least the share the plots need; the panel is sized on the first frame,
        // before tracking ran, so a default alone would shrink it to the hint text.
        let plots_height = ui.available_height() * 0.55;
        egui::Panel::top("track_plots")
            .default_size(plots_height)
            .min_size(plots_height)
            .resizable(true)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    let c = self.plots_ui(ui, doc, frame);
                    if c != Command::None {
                        command = c;
                    }
                });
            });
        let pose = self.primary().and_then(|r| Self::pose_at(r, frame));
        // The other run is drawn on the primary's torso.
        let ghost = self
            .secondary()
            .and_then(|r| Self::pose_at(r, frame))
            .map(|(_, params)| params);
        egui::Panel::right("track_view")
            .default_size(ui.available_width() * 0.5)
            .show(ui, |ui| view.view_ui(ui, doc, ctx.data, pose, ghost));
        track_images_ui(ui, doc, ctx.textures, pose, ghost, ctx.status);
        command
    }

    pub fn side_ui(&mut self, ui: &mut egui::Ui, doc: &Document) -> Command {
        ui.heading("Track");
        let mut command = Command::None;
        ui.label("Runs");
        ui.horizontal(|ui| {
            ui.selectable_value(&mut self.runs_wanted, KalmanRuns::Both, "Kalman on + off");
            ui.selectable_value(&mut self.runs_wanted, KalmanRuns::On, "on");
            ui.selectable_value(&mut self.runs_wanted, KalmanRuns::Off, "off");
        });
        if !self.runs_wanted.includes(self.kalman_primary) {
            // One run asked for: it is the one shown.
            self.kalman_primary = !self.kalman_primary;
        }
        let mut filter = doc.project.filter.clone();
        filter_ui(ui, &mut filter);
        if filter != doc.project.filter {
            command = Command::SetFilter(filter);
        }
        let mut fit = doc.project.fit;
        ui.add(egui::Slider::new(&mut fit.threshold, 0.3..=0.95).text("Match threshold"));
        ui.add(
            egui::Slider::new(&mut fit.step_deg, 0.25..=4.0)
                .text("Angle step (°)")
                .logarithmic(true),
        )
        .on_hover_text("The search's final step: the quantisation of the fitted angles.");
        ui.add(egui::Slider::new(&mut fit.arm_stay, 0.0..=0.05).text("Arm motion prior"))
            .on_hover_text(
                "Share of an arm's score that moving an angle one frame's acceleration \
                 allowance away from the prediction costs (0: off).",
            );
        if fit != doc.project.fit {
            command = Command::SetFit(fit);
        }
        ui.separator();
        match &self.job {
            Some(job) => job.job.progress_ui(ui, "frames"),
            None => {
                if ui.button("Run tracking").clicked() {
                    self.start(doc);
                }
            }
        }
        if let Some(e) = &self.error {
            ui.colored_label(Color32::LIGHT_RED, e);
        }
        let mut toggled = false;
        if let Some(r) = &self.result {
            if r.generation != doc.generation {
                ui.weak("The project changed since this run: run again to update.");
            }
            let toggle = ui
                .checkbox(&mut self.kalman_primary, "Kalman filter on (primary run)")
                .on_hover_text(
                    "The run shown solid and exported; a run not tracked yet is tracked on the same carved volumes",
                );
            for summary in RunSummary::of_runs(&r.runs, doc.truth.as_ref()) {
                ui.label(summary.line());
                if let Some(line) = summary.truth_line() {
                    ui.weak(line);
                }
            }
            if !r.runs.iter().any(|run| run.kalman == self.kalman_primary) {
                ui.weak(format!(
                    "The Kalman-{} run is not tracked yet: it is tracked when you pick it.",
                    if self.kalman_primary { "on" } else { "off" }
                ));
            }
            // Every run carves the same volumes: the faults are the same in each. (Nothing
            // when there are none.)
            if let Some(run) = r.runs.first() {
                let faults = fault_tally(run);
                if !faults.is_empty() {
                    ui.colored_label(
                        ui.visuals().warn_fg_color,
                        format!("{}: those cameras were left out", faults.summary()),
                    )
                    .on_hover_text("Shaded amber in the plots; listed per frame in the exports");
                }
            }
            toggled = toggle.changed();
            ui.separator();
            ui.label("Export the primary run");
            ui.horizontal(|ui| {
                for (format, name) in [
                    (ExportFormat::Csv, "CSV"),
                    (ExportFormat::Json, "JSON"),
                    (ExportFormat::Bvh, "BVH"),
                    (ExportFormat::SummaryCsv, "Summary CSV"),
                ] {
                    if ui.button(name).clicked() {
                        command = Command::Export(format);
                    }
                }
                if ui
                    .button("Hull PLY")
                    .on_hover_text("The current frame's carved volume")
                    .clicked()
                {
                    command = Command::ExportHull;
                }
            });
        }
        if toggled {
            self.primary_changed(doc);
        }
        command
    }
}

fn filter_ui(ui: &mut egui::Ui, filter: &mut PoseFilterConfig) {
    ui.label("AR Kalman filter");
    let f = &mut filter.filter;
    if let Coefficients::Fitted(fit) = &mut f.coefficients {
        let (mut auto, mut order) = match fit.order {
            Order::Aic { max } => (true, max),
            Order::Fixed(n) => (false, n),
        };
        ui.horizontal(|ui| {
            let label = ui.checkbox(&mut auto, "AR order by AIC, up to");
            ui.add(egui::DragValue::new(&mut order).range(1..=8))
                .labelled_by(label.id);
        });
        fit.order = if auto {
            Order::Aic { max: order }
        } else {
            Order::Fixed(order)
        };
    } else {
        ui.weak("Fixed AR coefficients (from the project file)");
    }
    match &mut f.sigma_v {
        SigmaV::Fixed(v) => {
            ui.add(
                egui::Slider::new(v, 0.1..=20.0)
                    .text("sigma_v (°)")
                    .logarithmic(true),
            );
        }
        SigmaV::FromResiduals { min_deg, .. } => {
            let mut from_motion = filter.arm_accel_deg_s2.is_some();
            ui.checkbox(
                &mut from_motion,
                "sigma_v floor from the motion's acceleration",
            )
            .on_hover_text(
                "The floor is this acceleration times the frame time squared, so it \
                     follows the frame rate (5400 °/s² is 6° a frame at 30 fps)",
            );
            match (from_motion, &mut filter.arm_accel_deg_s2) {
                (true, Some(accel)) => {
                    ui.add(
                        egui::Slider::new(accel, 100.0..=50_000.0)
                            .text("floor (°/s²)")
                            .logarithmic(true),
                    );
                }
                (true, accel @ None) => *accel = Some(DEFAULT_ARM_ACCEL_DEG_S2),
                (false, accel) => {
                    *accel = None;
                    ui.add(
                        egui::Slider::new(min_deg, 0.1..=20.0)
                            .text("sigma_v floor (°)")
                            .logarithmic(true),
                    );
                }
            }
        }
    }
    ui.add(
        egui::Slider::new(&mut f.sigma_w_deg, 0.1..=10.0)
            .text("sigma_w (°)")
            .logarithmic(true),
    );
}

fn run_tracking(
    project: Project,
    path: &Path,
    runs: KalmanRuns,
    reuse: Option<&track::CarvedFrames>,
    ctx: &super::jobs::JobContext,
) -> Result<TrackJobOutput, String> {
    let filter = project.filter.clone();
    let pipeline = FramePipeline::new(project, path).map_err(|e| e.to_string())?;
    let progress = |done: usize, total: usize| ctx.progress(done, total);
    let volumes = match reuse {
        Some(carved) => track::Volumes::Reuse(carved),
        None => track::Volumes::CarveAndKeep,
    };
    let tracked = track::track_with(
        &pipeline,
        &filter,
        runs,
        volumes,
        &progress,
        ctx.cancel_flag(),
    )
    .map_err(|e| e.to_string())?;
    Ok(TrackJobOutput {
        runs: tracked.runs,
        carved: tracked.carved.map(Arc::new),
    })
}

/// Writes the primary run to `path` in `format`.
pub fn export_run(
    run: &TrackRun,
    project: &Project,
    format: ExportFormat,
    path: &Path,
) -> anyhow::Result<()> {
    export::write(std::slice::from_ref(run), project, format, path)?;
    Ok(())
}
