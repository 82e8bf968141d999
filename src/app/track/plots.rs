//! The Track panel's plots (each parameter, the lowest part ratio, the errors against the
//! truth) with their key, and the cameras' images with both runs' models.

use egui::Color32;
use egui_plot::{HLine, Line, Plot, PlotPoints, Span, VLine};

use super::{
    ARM_COLOURS, Command, FAULT_FILL, FAULT_KEY, LOW_MATCH_FILL, LOW_MATCH_KEY, OFF_COLOUR,
    ON_COLOUR, PLOT_HEIGHT, REACQUIRED_NAME, REACQUIRED_OFFSET, TRUTH_COLOUR, TrackPanel,
};
use crate::app::document::Document;
use crate::app::views;
use crate::engine::fault::FaultTally;
use crate::engine::pose::{PARAM_COUNT, PARAM_NAMES};
use crate::engine::track::metrics;
use crate::engine::track::{TrackFrame, TrackRun};

impl TrackPanel {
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
        // One key for the three plots, above them: a legend inside a plot covers its data.
        ui.horizontal_wrapped(|ui| {
            ui.spacing_mut().item_spacing.x = 6.0;
            for run in runs {
                let name = if run.kalman {
                    "Kalman on"
                } else {
                    "Kalman off"
                };
                key_item(ui, Swatch::Line(run_colour(run)), name);
            }
            if doc.truth.is_some() {
                key_item(ui, Swatch::Line(TRUTH_COLOUR), "truth");
            }
            if !low.is_empty() {
                key_item(ui, Swatch::Fill(LOW_MATCH_KEY), "low match");
            }
            if !faulted.is_empty() {
                key_item(ui, Swatch::Fill(FAULT_KEY), "camera fault");
            }
            if reacquired.iter().any(|f| !f.is_empty()) {
                key_item(ui, Swatch::Mark(ARM_COLOURS[0]), "re-acquired: left arm");
                key_item(ui, Swatch::Mark(ARM_COLOURS[1]), "right arm");
            }
            key_item(ui, Swatch::Mark(Color32::GRAY), "this frame");
            key_item(ui, Swatch::Line(Color32::LIGHT_RED), "match threshold");
            if doc.truth.is_some() {
                key_item(ui, Swatch::Dashed(Color32::GRAY), "elbow error");
                key_item(ui, Swatch::Line(Color32::GRAY), "wrist error");
            }
        });
        let mut plot = |ui: &mut egui::Ui,
                        id: &str,
                        y_label: &str,
                        lines: Vec<Line<'static>>,
                        extra: Option<f64>| {
            let response = Plot::new(id)
                .height(PLOT_HEIGHT)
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
                            Some([f.index as f64, metrics::frame_error_cm(f, truth, joint)?])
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

/// How an entry of the plots' key is drawn.
#[derive(Clone, Copy)]
enum Swatch {
    /// A line (a series).
    Line(Color32),
    Dashed(Color32),
    /// A filled box (a shaded span).
    Fill(Color32),
    /// A short vertical mark (a vertical line).
    Mark(Color32),
}

/// One entry of the plots' key: its swatch, then its name.
fn key_item(ui: &mut egui::Ui, swatch: Swatch, text: &str) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(16.0, 12.0), egui::Sense::hover());
    let painter = ui.painter();
    let mid = rect.center().y;
    match swatch {
        Swatch::Line(c) => {
            painter.hline(rect.x_range(), mid, egui::Stroke::new(2.0, c));
        }
        Swatch::Dashed(c) => {
            for i in 0..3 {
                let x = rect.left() + 6.0 * i as f32;
                painter.hline(x..=x + 3.5, mid, egui::Stroke::new(2.0, c));
            }
        }
        Swatch::Fill(c) => {
            painter.rect_filled(rect.shrink(1.0), 1.0, c);
        }
        Swatch::Mark(c) => {
            painter.vline(rect.center().x, rect.y_range(), egui::Stroke::new(1.5, c));
        }
    }
    ui.label(text);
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

pub(super) fn fault_tally(run: &TrackRun) -> FaultTally {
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

/// The cameras' images with the primary run's model outline and the other run's as a ghost.
pub(super) fn track_images_ui(
    ui: &mut egui::Ui,
    doc: &Document,
    textures: Option<&views::FrameTextures>,
    pose: Option<(crate::engine::pose::TorsoPlacement, [f64; 8])>,
    ghost: Option<[f64; 8]>,
    status: &str,
) {
    let model = &doc.project.model;
    let faint = pose
        .zip(ghost)
        .map(|((pl, _), g)| (views::model_wireframe(model, &pl, &g), 90));
    let solid = pose.map(|(pl, p)| (views::model_wireframe(model, &pl, &p), 240));
    let outlines: Vec<_> = faint.into_iter().chain(solid).collect();
    views::outlined_images_ui(
        ui,
        doc,
        textures,
        views::MaskView::ImageOnly,
        &outlines,
        status,
    );
}
