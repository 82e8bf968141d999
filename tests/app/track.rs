//! The Track panel: tracking runs on a worker, and the Kalman toggle picks the primary run.

use egui_kittest::kittest::Queryable;
use voxarm::app::{Panel, WorkbenchApp};
use voxarm::engine::fault::{Fault, FaultKind};

use super::common::{STUDIO_FRAMES, harness, show_panel, studio_dir, wait_until};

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
    assert!(
        harness.query_by_label_contains("re-acquired (").is_none(),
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
    let label = "2 re-acquired (left arm 2, right arm 1)";
    assert_eq!(
        harness.query_all_by_label_contains(label).count(),
        2,
        "each run's summary counts the frames and each arm"
    );
}
