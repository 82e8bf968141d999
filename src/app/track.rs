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

use egui::Color32;
use egui_plot::{HLine, Legend, Line, Plot, PlotPoints, Span, VLine};
use glam::DVec3;

use super::document::Document;
use super::jobs::Job;
use super::views::PART_COLOURS;
use crate::engine::fault::FaultTally;
use crate::engine::filter::{Coefficients, Order, PoseFilterConfig, SigmaV};
use crate::engine::fit::FitConfig;
use crate::engine::fsutil;
use crate::engine::pipeline::FramePipeline;
use crate::engine::pose::{PARAM_COUNT, PARAM_NAMES, Side, TorsoPlacement};
use crate::engine::project::Project;
use crate::engine::track::{self, TrackFrame, TrackRun, export};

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
/// Per arm (left, right), the colour of its re-acquisition marks: its upper arm's colour in
/// the model outline.
const ARM_COLOURS: [Color32; 2] = [PART_COLOURS[0], PART_COLOURS[2]];
/// The legend entry of the re-acquisition marks: one for both arms (the colour tells which),
/// so the small plots' legends grow by one line only.
const REACQUIRED_NAME: &str = "re-acquired";
/// Per arm, where its mark sits off the frame (frames): the two arms re-acquired on the
/// same frame show as two lines side by side instead of one over the other.
const REACQUIRED_OFFSET: [f64; 2] = [-0.1, 0.1];

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum KalmanRuns {
    On,
    Off,
    #[default]
    Both,
}

impl KalmanRuns {
    fn modes(self) -> &'static [bool] {
        match self {
            KalmanRuns::On => &[true],
            KalmanRuns::Off => &[false],
            KalmanRuns::Both => &[true, false],
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    Csv,
    Json,
    Bvh,
    SummaryCsv,
}

impl ExportFormat {
    pub fn extension(self) -> &'static str {
        match self {
            ExportFormat::Csv | ExportFormat::SummaryCsv => "csv",
            ExportFormat::Json => "json",
            ExportFormat::Bvh => "bvh",
        }
    }
}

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

/// The outcome of a tracking job, with the project generation it ran on.
pub struct Tracked {
    pub generation: u64,
    pub runs: Vec<TrackRun>,
}

#[derive(Default)]
pub struct TrackPanel {
    pub runs_wanted: KalmanRuns,
    /// The primary run is the filter-on run (else the filter-off run).
    pub kalman_primary: bool,
    /// Parameter shown in the parameter plot.
    pub param: usize,
    pub job: Option<Job<Vec<TrackRun>>>,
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

    /// Starts tracking the project as it is now.
    pub fn start(&mut self, doc: &Document) {
        let project = doc.project.clone();
        let path = doc.path.clone();
        let modes = self.runs_wanted.modes();
        self.error = None;
        self.job = Some(Job::start(
            format!("tracking {} frames", project.frame_count),
            move |ctx| run_tracking(project, &path, modes, ctx),
        ));
    }

    /// Collects a finished job; returns a status line when one finished.
    pub fn poll(&mut self, generation: u64) -> Option<String> {
        let result = self.job.as_mut()?.take_result()?;
        self.job = None;
        Some(match result {
            Ok(runs) => {
                let text = runs
                    .iter()
                    .map(|r| {
                        format!(
                            "Kalman {}: {} frames, {} low-match, {} re-acquired",
                            if r.kalman { "on" } else { "off" },
                            r.frames.len(),
                            r.frames.iter().filter(|f| f.low_match).count(),
                            r.reacquire_tally().frames
                        )
                    })
                    .collect::<Vec<_>>()
                    .join("; ");
                let faults = runs.first().map(fault_tally).unwrap_or_default();
                self.result = Some(Tracked { generation, runs });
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

    pub fn side_ui(&mut self, ui: &mut egui::Ui, doc: &Document) -> Command {
        ui.heading("Track");
        let mut command = Command::None;
        ui.label("Runs");
        ui.horizontal(|ui| {
            ui.selectable_value(&mut self.runs_wanted, KalmanRuns::Both, "Kalman on + off");
            ui.selectable_value(&mut self.runs_wanted, KalmanRuns::On, "on");
            ui.selectable_value(&mut self.runs_wanted, KalmanRuns::Off, "off");
        });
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
        );
        if fit != doc.project.fit {
            command = Command::SetFit(fit);
        }
        ui.separator();
        match &self.job {
            Some(job) => job.progress_ui(ui, "frames"),
            None => {
                if ui.button("Run tracking").clicked() {
                    self.start(doc);
                }
            }
        }
        if let Some(e) = &self.error {
            ui.colored_label(Color32::LIGHT_RED, e);
        }
        if let Some(r) = &self.result {
            if r.generation != doc.generation {
                ui.weak("The project changed since this run: run again to update.");
            }
            ui.checkbox(&mut self.kalman_primary, "Kalman filter on (primary run)");
            for run in &r.runs {
                ui.label(run_summary(run, doc));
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
        command
    }

    /// The plots; a click on one returns [`Command::GoTo`].
    pub fn plots_ui(&mut self, ui: &mut egui::Ui, doc: &Document, frame: usize) -> Command {
        let Some(result) = &self.result else {
            ui.label("Run tracking to see the motion parameters, match ratios and errors.");
            return Command::None;
        };
        let mut goto = None;
        let mut param_plot = None;
        egui::ComboBox::from_label("Parameter")
            .selected_text(PARAM_NAMES[self.param.min(PARAM_COUNT - 1)])
            .show_ui(ui, |ui| {
                for (i, name) in PARAM_NAMES.iter().enumerate() {
                    ui.selectable_value(&mut self.param, i, *name);
                }
            });
        let p = self.param.min(PARAM_COUNT - 1);
        let runs = &result.runs;
        let low: Vec<usize> = self
            .primary()
            .map(|r| {
                r.frames
                    .iter()
                    .filter(|f| f.low_match)
                    .map(|f| f.index)
                    .collect()
            })
            .unwrap_or_default();
        let faulted: Vec<usize> = runs.first().map(fault_frames).unwrap_or_default();
        let reacquired = self.primary().map(reacquired_frames).unwrap_or_default();
        let mut plot = |ui: &mut egui::Ui,
                        id: &str,
                        y_label: &str,
                        lines: Vec<Line<'static>>,
                        extra: Option<f64>| {
            let response = Plot::new(id)
                .height(PLOT_HEIGHT)
                .legend(Legend::default())
                .x_axis_label("frame")
                .y_axis_label(y_label)
                .allow_scroll(false)
                .show(ui, |plot_ui| {
                    for span in spans(&low) {
                        plot_ui.span(Span::new("low match", span).fill(LOW_MATCH_FILL));
                    }
                    for span in spans(&faulted) {
                        plot_ui.span(Span::new("camera fault", span).fill(FAULT_FILL));
                    }
                    for line in lines {
                        plot_ui.line(line);
                    }
                    for (side, frames) in reacquired.iter().enumerate() {
                        for &f in frames {
                            plot_ui.vline(
                                VLine::new(REACQUIRED_NAME, f as f64 + REACQUIRED_OFFSET[side])
                                    .color(ARM_COLOURS[side])
                                    .style(egui_plot::LineStyle::dashed_dense()),
                            );
                        }
                    }
                    if let Some(t) = extra {
                        plot_ui.hline(HLine::new("threshold", t).color(Color32::LIGHT_RED));
                    }
                    plot_ui.vline(VLine::new("frame", frame as f64).color(Color32::GRAY));
                });
            if id == "param_plot" {
                param_plot = Some(response.transform);
            }
            if response.response.clicked()
                && let Some(pos) = response.response.interact_pointer_pos()
            {
                let x = response.transform.value_from_position(pos).x;
                goto = Some(x.round().max(0.0) as usize);
            }
        };
        let mut lines = Vec::new();
        for run in runs {
            lines.push(series(run, |f| f.params_deg[p]));
        }
        if let Some(truth) = &doc.truth {
            let points: Vec<[f64; 2]> = truth
                .frames
                .iter()
                .map(|f| [f.index as f64, f.params_deg[p]])
                .collect();
            lines.push(Line::new("truth", PlotPoints::new(points)).color(TRUTH_COLOUR));
        }
        plot(ui, "param_plot", "degrees", lines, None);
        let ratio_lines = runs
            .iter()
            .map(|run| {
                series(run, |f| {
                    f.ratios.iter().copied().fold(f64::INFINITY, f64::min)
                })
            })
            .collect();
        plot(
            ui,
            "ratio_plot",
            "lowest part ratio",
            ratio_lines,
            Some(doc.project.fit.threshold),
        );
        if let Some(truth) = &doc.truth {
            let mut error_lines = Vec::new();
            for run in runs {
                for (joint, name) in [(1, "elbow"), (2, "wrist")] {
                    let points: Vec<[f64; 2]> = run
                        .frames
                        .iter()
                        .filter_map(|f| {
                            let t = truth.frames.iter().find(|t| t.index == f.index)?;
                            Some([f.index as f64, joint_error_cm(f, &t.joints_cm, joint)?])
                        })
                        .collect();
                    let label = format!("{name}, Kalman {}", if run.kalman { "on" } else { "off" });
                    let mut line = Line::new(label, PlotPoints::new(points)).color(run_colour(run));
                    if joint == 1 {
                        line = line.style(egui_plot::LineStyle::dashed_loose());
                    }
                    error_lines.push(line);
                }
            }
            plot(ui, "error_plot", "error vs truth (cm)", error_lines, None);
        }
        self.param_plot = param_plot;
        goto.map_or(Command::None, Command::GoTo)
    }
}

/// Per arm (left, right), the frames of a run where the arm was re-acquired.
fn reacquired_frames(run: &TrackRun) -> [Vec<usize>; 2] {
    [0, 1].map(|side| {
        run.frames
            .iter()
            .filter(|f| f.reacquired[side])
            .map(|f| f.index)
            .collect()
    })
}

/// Frames of a run with any fault, in order.
fn fault_frames(run: &TrackRun) -> Vec<usize> {
    run.frames
        .iter()
        .filter(|f| !f.faults.is_empty())
        .map(|f| f.index)
        .collect()
}

fn fault_tally(run: &TrackRun) -> FaultTally {
    FaultTally::of(run.frames.iter().map(|f| f.faults.as_slice()))
}

fn run_colour(run: &TrackRun) -> Color32 {
    if run.kalman { ON_COLOUR } else { OFF_COLOUR }
}

fn series(run: &TrackRun, value: impl Fn(&TrackFrame) -> f64) -> Line<'static> {
    let points: Vec<[f64; 2]> = run
        .frames
        .iter()
        .map(|f| [f.index as f64, value(f)])
        .collect();
    let name = if run.kalman {
        "Kalman on"
    } else {
        "Kalman off"
    };
    Line::new(name, PlotPoints::new(points)).color(run_colour(run))
}

/// Contiguous runs of frames as plot spans (each frame covers index +- 0.5).
fn spans(frames: &[usize]) -> Vec<std::ops::RangeInclusive<f64>> {
    let mut out = Vec::new();
    let mut iter = frames.iter().copied().peekable();
    while let Some(start) = iter.next() {
        let mut end = start;
        while iter.peek() == Some(&(end + 1)) {
            end += 1;
            iter.next();
        }
        out.push(start as f64 - 0.5..=end as f64 + 0.5);
    }
    out
}

/// Mean over both sides of the distance of joint `joint` (1 elbow, 2 wrist) to the truth.
fn joint_error_cm(
    frame: &TrackFrame,
    truth: &std::collections::BTreeMap<String, [f64; 3]>,
    joint: usize,
) -> Option<f64> {
    let name = if joint == 1 { "elbow" } else { "wrist" };
    let mut sum = 0.0;
    for (s, side) in Side::BOTH.iter().enumerate() {
        let t = truth.get(&format!("{}_{name}", side.name()))?;
        sum += DVec3::from(frame.joints_cm[s][joint]).distance(DVec3::from(*t));
    }
    Some(sum / 2.0)
}

fn run_summary(run: &TrackRun, doc: &Document) -> String {
    let low = run.frames.iter().skip(1).filter(|f| f.low_match).count();
    let tally = run.reacquire_tally();
    let reacquired = match tally.per_arm {
        [0, 0] => "0 re-acquired".to_string(),
        [l, r] => format!("{} re-acquired (left arm {l}, right arm {r})", tally.frames),
    };
    let mut text = format!(
        "Kalman {}: {} frames, {low} low-match, {reacquired}, {:.1} ms/frame",
        if run.kalman { "on" } else { "off" },
        run.frames.len(),
        run.ms_per_frame()
    );
    if let Some(truth) = &doc.truth {
        let errors: Vec<[f64; 2]> = run
            .frames
            .iter()
            .filter_map(|f| {
                let t = truth.frames.iter().find(|t| t.index == f.index)?;
                Some([
                    joint_error_cm(f, &t.joints_cm, 1)?,
                    joint_error_cm(f, &t.joints_cm, 2)?,
                ])
            })
            .collect();
        if !errors.is_empty() {
            let n = errors.len() as f64;
            text += &format!(
                "; elbow {:.2} cm, wrist {:.2} cm mean error",
                errors.iter().map(|e| e[0]).sum::<f64>() / n,
                errors.iter().map(|e| e[1]).sum::<f64>() / n
            );
        }
    }
    text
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
            ui.add(
                egui::Slider::new(min_deg, 0.1..=20.0)
                    .text("sigma_v floor (°)")
                    .logarithmic(true),
            );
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
    modes: &[bool],
    ctx: &super::jobs::JobContext,
) -> Result<Vec<TrackRun>, String> {
    let filter = project.filter.clone();
    let pipeline = FramePipeline::new(project, path).map_err(|e| e.to_string())?;
    let progress = |done: usize, total: usize| ctx.progress(done, total);
    track::track(&pipeline, &filter, modes, &progress, ctx.cancel_flag()).map_err(|e| e.to_string())
}

/// Writes the primary run to `path` in `format`.
pub fn export_run(
    run: &TrackRun,
    project: &Project,
    format: ExportFormat,
    path: &Path,
) -> anyhow::Result<()> {
    let text = match format {
        ExportFormat::Csv => export::csv(run),
        ExportFormat::SummaryCsv => export::summary_csv(run),
        ExportFormat::Json => serde_json::to_string_pretty(run)?,
        ExportFormat::Bvh => export::bvh(
            run,
            &project.model,
            project.fps.unwrap_or(crate::engine::track::DEFAULT_FPS),
        )
        .write(),
    };
    fsutil::write_atomic(path, text.as_bytes())?;
    Ok(())
}
