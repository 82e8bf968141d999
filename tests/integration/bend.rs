//! A person bending over faster than the torso's local search follows: in CMU 05_02 the dancer
//! bends forward from 6 to 37 deg within half a second (frames 118-134) with her head tilted
//! down. Without the tracker's restarts of a trunk left behind (`track` module docs) the
//! trunk lags 12 to 19 deg behind (on the README's second render the arms follow it off and
//! most of those frames are lost). Needs `../shared/data` (skips without it, see [`shared_data`]).

use std::sync::atomic::AtomicBool;

use voxarm::engine::studio;
use voxarm::engine::studio::truth::Truth;
use voxarm::engine::track::{self, metrics};

use super::identifiability::{clip_config, shared_data};
use super::track::{calibrate, track_runs};

/// The render of the README's second table (another noise seed, the cameras from clicks).
const SEED: u64 = 2;
/// The render ends after the bend.
const FRAMES: usize = 136;
/// The frames of the bend.
const BEND: std::ops::Range<usize> = 118..FRAMES;
/// The trunk's mean forward-lean error through the bend (deg): left behind it lags 14 deg on
/// average (up to 19), followed it lags 5 (the frames before the bend lag up to 6).
const MAX_MEAN_LAG_DEG: f64 = 8.0;
/// Frames of the whole run with a wrist more than 10 cm off (2 with the restarts, 3 without
/// on this render: the arms mostly survive here, the trunk's lean is what tells).
const MAX_LOST: usize = 3;

#[test]
fn a_trunk_bending_over_fast_is_followed() {
    let Some(data) = shared_data() else { return };
    let mut config = clip_config(&data.join("mocap/cmu_cgspeed/05_02.bvh"), FRAMES);
    config.seed = SEED;
    config.board_views = 0;
    let dir = std::env::temp_dir().join(format!("voxarm-test-bend-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    studio::generate(&config, &dir, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    let path = dir.join("project.json");
    let project = calibrate(&path);
    let truth = Truth::load(&dir.join("truth.json")).unwrap();
    let runs = track_runs(project, &path, track::KalmanRuns::On).unwrap();
    let shared = metrics::shared_low_match(&runs);
    let on = metrics::evaluate(&runs[0], &truth, &shared);
    // The trunk's forward lean against the truth's through the bend.
    let lag: Vec<f64> = runs[0]
        .frames
        .iter()
        .filter(|f| BEND.contains(&f.index))
        .map(|f| {
            (f.placement.lean_forward_deg - truth.frames[f.index].placement.lean_forward_deg).abs()
        })
        .collect();
    let mean_lag = lag.iter().sum::<f64>() / lag.len() as f64;
    println!("bend, kalman on: {on:?}\nlean lag through the bend (deg): {lag:.1?}");
    assert_eq!(
        lag.len(),
        BEND.len(),
        "frames of the bend missing from the run"
    );
    assert!(
        mean_lag <= MAX_MEAN_LAG_DEG,
        "the trunk lags the bend by {mean_lag:.1} deg on average"
    );
    assert!(
        on.lost_frames <= MAX_LOST,
        "{} of {} frames lost (wrist {:?})",
        on.lost_frames,
        FRAMES - 1,
        on.wrist_err_cm
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
