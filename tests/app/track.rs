//! The Track panel: tracking runs on a worker, the Kalman toggle picks the primary run (and
//! tracks it when it is missing), and the panel, the status bar and `voxarm track --json`
//! report the same numbers.

use egui_kittest::kittest::Queryable;
use voxarm::app::{Panel, WorkbenchApp};
use voxarm::engine::fault::{Fault, FaultKind};

use std::sync::atomic::AtomicBool;

use voxarm::engine::pipeline::FramePipeline;
use voxarm::engine::track::{self, KalmanRuns, TrackRun};

use super::common::{STUDIO_FRAMES, harness, show_panel, studio_dir, wait_until};

fn wait_for_tracking(harness: &mut egui_kittest::Harness<'static, WorkbenchApp>) {
    wait_until(harness, "tracking", |app: &WorkbenchApp| {
        app.track.job.is_none() && (app.track.result.is_some() || app.track.error.is_some())
    });
}

fn arm_series(run: &TrackRun) -> Vec<[f64; 8]> {
    run.frames.iter().map(|f| f.params_deg).collect()
}

/// The Track panel on the shared studio project, after "Run tracking" has finished.
fn tracked() -> egui_kittest::Harness<'static, WorkbenchApp> {
    let mut harness = harness(&studio_dir().join("project.json"));
    show_panel(&mut harness, Panel::Track);
    harness.get_by_label("Run tracking").click();
    harness.run();
    wait_until(&mut harness, "tracking", |app: &WorkbenchApp| {
        app.track.job.is_none() && (app.track.result.is_some() || app.track.error.is_some())
    });
    harness
}

#[test]
fn tracking_runs_both_ways_and_the_kalman_toggle_switches_the_primary_run() {
    let mut harness = tracked();
    let app = harness.state();
    assert!(app.track.error.is_none(), "{:?}", app.track.error);
    let runs = &app.track.result.as_ref().expect("tracked").runs;
    assert_eq!(runs.len(), 2);
    assert!(runs.iter().all(|r| r.frames.len() == STUDIO_FRAMES));
    let primary = app.track.primary().expect("a primary run");
    assert!(primary.kalman);
    let on_series: Vec<[f64; 8]> = primary.frames.iter().map(|f| f.params_deg).collect();

    harness
        .get_by_label("Kalman filter on (primary run)")
        .click();
    harness.run();
    let app = harness.state();
    let primary = app.track.primary().expect("a primary run");
    assert!(!primary.kalman);
    let off_series: Vec<[f64; 8]> = primary.frames.iter().map(|f| f.params_deg).collect();
    assert_ne!(on_series, off_series, "the two runs differ somewhere");
    assert_eq!(app.track.secondary().map(|r| r.kalman), Some(true));
}

#[test]
fn clicking_a_plot_jumps_the_timeline_to_that_frame() {
    let mut harness = tracked();
    assert_eq!(harness.state().timeline.frame, 0);
    let target = STUDIO_FRAMES - 3;
    let transform = harness
        .state()
        .track
        .param_plot
        .expect("the parameter plot is drawn");
    let y = transform.bounds().center().y;
    let pos = transform.position_from_point(&egui_plot::PlotPoint::new(target as f64, y));
    super::common::click_at(&mut harness, pos);
    assert_eq!(harness.state().timeline.frame, target);
}

#[test]
fn fault_frames_are_counted_under_the_runs() {
    let mut harness = tracked();
    assert!(
        harness.query_by_label_contains("with faults").is_none(),
        "a clean studio has none"
    );
    // Faults as the tracker records them, on two frames of every run.
    let name = harness.state().doc.as_ref().expect("open").project.cameras[0]
        .name
        .clone();
    if let Some(result) = harness.state_mut().track.result.as_mut() {
        for run in &mut result.runs {
            run.frames[2].faults = vec![Fault::new(name.clone(), FaultKind::Black)];
            run.frames[3].faults = vec![
                Fault::new(name.clone(), FaultKind::Missing),
                Fault::too_few_views(),
            ];
        }
    }
    harness.run();
    let label = "2 frames with faults (1 missing, 1 black, 1 too few views)";
    assert!(
        harness.query_by_label_contains(label).is_some(),
        "the summary counts the frames and each kind"
    );
}

#[test]
fn reacquired_frames_are_counted_beside_the_low_match_frames() {
    let mut harness = tracked();
    assert_eq!(
        harness
            .query_all_by_label_contains("0 re-acquired (left arm 0, right arm 0;")
            .count(),
        2,
        "none are re-acquired on the clean studio"
    );
    // Re-acquisitions as the tracker records them: the left arm on two frames, the right
    // arm on one of those.
    if let Some(result) = harness.state_mut().track.result.as_mut() {
        for run in &mut result.runs {
            run.frames[4].reacquired = [true, false];
            run.frames[7].reacquired = [true, true];
        }
    }
    harness.run();
    let label = "2 re-acquired (left arm 2, right arm 1;";
    assert_eq!(
        harness.query_all_by_label_contains(label).count(),
        2,
        "each run's summary counts the frames and each arm"
    );
}

#[test]
fn the_kalman_toggle_tracks_the_run_it_picks_when_it_is_missing() {
    let path = studio_dir().join("project.json");
    let mut harness = harness(&path);
    show_panel(&mut harness, Panel::Track);
    harness.get_by_label("on").click();
    harness.run();
    harness.get_by_label("Run tracking").click();
    harness.run();
    wait_for_tracking(&mut harness);
    let runs = &harness.state().track.result.as_ref().expect("tracked").runs;
    assert_eq!(runs.iter().map(|r| r.kalman).collect::<Vec<_>>(), [true]);

    // Unticking shows the filter-off run: it was not tracked, so it is, on the same volumes.
    harness
        .get_by_label("Kalman filter on (primary run)")
        .click();
    harness.run();
    assert!(
        harness.state().track.job.is_some(),
        "the missing run is tracked on a worker"
    );
    wait_for_tracking(&mut harness);
    let app = harness.state();
    assert!(app.track.error.is_none(), "{:?}", app.track.error);
    let primary = app.track.primary().expect("a primary run");
    assert!(!primary.kalman, "the toggle's run is shown");
    assert_eq!(app.track.secondary().map(|r| r.kalman), Some(true));
    assert!(
        app.status.text.contains("Kalman off: "),
        "the status line reports the new run: {}",
        app.status.text
    );

    // The same runs as one pass over both (the volumes are the same ones), on the project
    // as the workbench holds it (calibrated on opening).
    let project = app.doc.as_ref().expect("open").project.clone();
    let filter = project.filter.clone();
    let pipeline = FramePipeline::new(project, &path).expect("a pipeline");
    let both = track::track(
        &pipeline,
        &filter,
        KalmanRuns::Both,
        &|_, _| {},
        &AtomicBool::new(false),
    )
    .expect("tracked");
    assert_eq!(arm_series(primary), arm_series(&both[1]), "filter off");
    let on = app.track.secondary().expect("the on run");
    assert_eq!(arm_series(on), arm_series(&both[0]), "filter on");
}

#[test]
fn the_panel_the_status_bar_and_the_cli_report_the_same_numbers() {
    let mut harness = tracked();
    // The CLI on the project as the workbench holds it (calibrated on opening).
    let path = studio_dir().join("same_numbers.json");
    let doc = harness.state().doc.as_ref().expect("open");
    doc.project.save(&path).expect("saved");
    let cli = voxarm::cli::track::run(&voxarm::cli::track::Args {
        project: path,
        kalman: KalmanRuns::Both,
        out: None,
        summary: None,
        json: true,
    })
    .expect("voxarm track --json");
    let app = harness.state();
    let summaries = app.track.summaries(app.doc.as_ref().expect("open"));
    assert_eq!(summaries.len(), 2);
    for (summary, json) in summaries
        .iter()
        .zip(cli.json["runs"].as_array().expect("runs"))
    {
        assert_eq!(json["kalman"], summary.kalman);
        assert_eq!(json["frames"], summary.frames);
        assert_eq!(json["low_match_frames"], summary.low_match_frames);
        assert_eq!(json["reacquired_frames"], summary.reacquired.frames);
        let truth = summary.truth.as_ref().expect("the studio has truth");
        assert_eq!(json["lost_frames"], truth.lost_frames);
        let mean = |key: &str| json[key]["mean"].as_f64().expect("a mean");
        assert_eq!(mean("elbow_err_cm"), truth.elbow_err_cm.mean);
        assert_eq!(mean("wrist_err_cm"), truth.wrist_err_cm.mean);
        // What the panel and the status bar show of it.
        assert!(
            harness.query_by_label(&summary.line()).is_some(),
            "the panel shows the run's summary"
        );
        assert!(
            app.status.text.contains(&summary.short()),
            "the status line ({}) has {}",
            app.status.text,
            summary.short()
        );
        let line = summary.truth_line().expect("truth");
        assert!(
            harness.query_by_label_contains(&line).is_some(),
            "the panel shows {line}"
        );
    }
    harness.run();
}
