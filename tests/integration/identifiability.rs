//! The criterion tells right from wrong: over real-motion studio clips (every clip of
//! `../shared/data/mocap/BAR_CLIPS`, the person followed in place, lean, shoulders and head),
//! the true pose must score higher than every perturbed pose whose wrist lies 10 cm or more
//! away, in at least 99 % of the frames.
//!
//! Each frame gets [`PERTURBATIONS`] perturbations of three kinds: the torso alone (moved,
//! turned, leaned), one arm alone (its 4 angles), and both a little torso and one arm.
//! Needs `../shared/data`; skips with a message without it, fails when `REQUIRE_DATA_TESTS=1`.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use voxarm::engine::motion::RootMode;
use voxarm::engine::pipeline::FramePipeline;
use voxarm::engine::pose::{PARAM_COUNT, Side, TorsoPlacement, arm_in_world};
use voxarm::engine::score::FrameScorer;
use voxarm::engine::studio::disturb::DisturbanceConfig;
use voxarm::engine::studio::truth::Truth;
use voxarm::engine::studio::{self, StudioConfig};

use super::track::calibrate;

/// Perturbed poses per frame (the issue asks for at least 50).
const PERTURBATIONS: usize = 50;
/// A perturbation counts when a wrist moved at least this far (cm).
const WRIST_AWAY_CM: f64 = 10.0;
/// Frames rendered per clip: 8 clips make more than the 300 frames asked for.
const FRAMES_PER_CLIP: usize = 38;

/// The shared data (`VOXARM_DATA_DIR`, else `../shared/data` beside the crate), or `None`
/// (with a message) when it is absent; fails then when `REQUIRE_DATA_TESTS=1` (`.ci/run`
/// sets it whenever the data is there, so no data test passes without running).
pub(crate) fn shared_data() -> Option<PathBuf> {
    let dir = std::env::var_os("VOXARM_DATA_DIR").map_or_else(
        || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"),
        PathBuf::from,
    );
    if dir.join("mocap/BAR_CLIPS").is_file() {
        return Some(dir);
    }
    assert!(
        std::env::var("REQUIRE_DATA_TESTS").as_deref() != Ok("1"),
        "REQUIRE_DATA_TESTS=1 but {} is absent",
        dir.display()
    );
    println!("SKIPPED: {} is absent", dir.display());
    None
}

/// The studio rendering a real-motion clip with the person followed, undisturbed.
pub(crate) fn clip_config(bvh: &std::path::Path, frames: usize) -> StudioConfig {
    StudioConfig {
        frames,
        bvh: Some(bvh.to_path_buf()),
        bvh_root: RootMode::Full,
        disturbances: DisturbanceConfig {
            occlusion: false,
            dropped_frames: 0,
            lighting_change: false,
            noise_burst: false,
        },
        ..StudioConfig::default()
    }
}

fn wrists(placement: &TorsoPlacement, params: &[f64; PARAM_COUNT]) -> [DVec3; 2] {
    let skeleton = voxarm::engine::model::ArmModel::default().skeleton;
    Side::BOTH.map(|side| arm_in_world(&skeleton, placement, params, side).wrist_cm)
}

/// A random pose away from the truth: torso, one arm, or both.
fn perturb(
    rng: &mut ChaCha8Rng,
    placement: &TorsoPlacement,
    params: &[f64; PARAM_COUNT],
) -> (TorsoPlacement, [f64; PARAM_COUNT]) {
    let mut p = *placement;
    let mut a = *params;
    let kind = rng.random_range(0..3);
    if kind != 1 {
        let scale = if kind == 0 { 1.0 } else { 0.4 };
        let mut t = p.params();
        for v in &mut t[0..3] {
            *v += scale * rng.random_range(-12.0..12.0);
        }
        t[3] += scale * rng.random_range(-40.0..40.0);
        t[4] += scale * rng.random_range(-25.0..25.0);
        t[5] += scale * rng.random_range(-20.0..20.0);
        p = p.with_params(&t);
    }
    if kind != 0 {
        let o = if rng.random_bool(0.5) { 0 } else { 4 };
        let model = voxarm::engine::model::ArmModel::default();
        for v in &mut a[o..o + 4] {
            *v += rng.random_range(-90.0..90.0);
        }
        model.clamp(&mut a);
    }
    (p, a)
}

#[test]
fn the_true_pose_outscores_every_pose_with_a_wrist_ten_cm_away() {
    let Some(data) = shared_data() else { return };
    let mocap = data.join("mocap");
    let clips = std::fs::read_to_string(mocap.join("BAR_CLIPS")).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let (mut frames, mut won) = (0usize, 0usize);
    let mut worst: Vec<String> = Vec::new();
    for clip in clips.lines().map(str::trim).filter(|l| !l.is_empty()) {
        let dir = std::env::temp_dir().join(format!(
            "voxarm-test-ident-{}-{}",
            std::process::id(),
            clip.replace('/', "_")
        ));
        let _ = std::fs::remove_dir_all(&dir);
        let config = clip_config(&mocap.join(clip), FRAMES_PER_CLIP);
        studio::generate(&config, &dir, &|_, _| {}, &AtomicBool::new(false)).unwrap();
        let path = dir.join("project.json");
        let project = calibrate(&path);
        let truth = Truth::load(&dir.join("truth.json")).unwrap();
        let pipeline = FramePipeline::new(project, &path).unwrap();
        let model = &pipeline.project.model;
        for t in &truth.frames {
            let (_, hull) = pipeline.process(t.index).unwrap();
            let target = hull.arm_voxels();
            let scorer = FrameScorer::new(model, hull.grid, &hull.set, target)
                .with_weights(pipeline.project.fit.weights);
            let true_score = scorer.pose_score(&t.placement, &t.params_deg);
            let true_wrists = wrists(&t.placement, &t.params_deg);
            let mut best_wrong = f64::NEG_INFINITY;
            let mut accepted = 0;
            for _ in 0..100 * PERTURBATIONS {
                if accepted == PERTURBATIONS {
                    break;
                }
                let (p, a) = perturb(&mut rng, &t.placement, &t.params_deg);
                let moved = wrists(&p, &a)
                    .iter()
                    .zip(&true_wrists)
                    .map(|(w, v)| (*w - *v).length())
                    .fold(0.0, f64::max);
                if moved < WRIST_AWAY_CM {
                    continue;
                }
                accepted += 1;
                best_wrong = best_wrong.max(scorer.pose_score(&p, &a));
            }
            assert_eq!(accepted, PERTURBATIONS, "{clip} frame {}", t.index);
            frames += 1;
            if true_score > best_wrong {
                won += 1;
            } else {
                worst.push(format!(
                    "{clip} frame {}: truth {true_score:.4}, best wrong {best_wrong:.4}",
                    t.index
                ));
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    let share = won as f64 / frames.max(1) as f64;
    println!(
        "identifiability: the true pose won in {won} of {frames} frames ({:.1} %)",
        100.0 * share
    );
    for w in &worst {
        println!("  lost: {w}");
    }
    assert!(frames >= 300, "only {frames} frames");
    assert!(
        share >= 0.99,
        "the truth won in {:.1} % of frames",
        100.0 * share
    );
}
