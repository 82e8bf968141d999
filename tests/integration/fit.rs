//! Fitting the arm model: recovery of known poses from the model's own voxels.

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use voxarm::engine::body::TorsoMode;
use voxarm::engine::fit::{self, FitConfig};
use voxarm::engine::model::{ArmModel, Part};
use voxarm::engine::pose::BodyPose;
use voxarm::engine::pose::TorsoPlacement;
use voxarm::engine::score::FrameScorer;
use voxarm::engine::voxel::{Grid, VoxelSet};

/// The voxels whose centres lie inside the model's parts at a pose.
fn voxelise(
    model: &ArmModel,
    placement: &TorsoPlacement,
    params: &[f64; 8],
    grid: &Grid,
) -> VoxelSet {
    let poses = model.part_poses(placement, params);
    let mut set = VoxelSet::new(grid.len());
    for v in 0..grid.len() {
        let c = grid.center_of_index(v);
        let inside = Part::ALL.iter().any(|&p| {
            let pose = &poses[p as usize];
            let q = pose.rotation.transpose() * (c - pose.origin_cm);
            let [a, b] = model.radii_cm(p);
            -q.z >= 0.0
                && -q.z <= model.length_cm(p)
                && (q.x / a).powi(2) + (q.y / b).powi(2) <= 1.0
        });
        if inside {
            set.insert(v);
        }
    }
    set
}

/// The paper's model with its torso fixed (arms alone are voxelised, so the torso stays
/// where it is), its placement, and a grid holding both arms.
fn arms_only() -> (ArmModel, TorsoPlacement, Grid) {
    let model = ArmModel {
        torso: TorsoMode::Fixed,
        ..ArmModel::default()
    };
    let grid = Grid {
        origin_cm: [-80.0, -80.0, -30.0],
        voxel_cm: 1.0,
        dims: [160, 160, 130],
    };
    (model, TorsoPlacement::default(), grid)
}

/// Both wrists (world cm) of the model at a pose.
fn wrists(model: &ArmModel, placement: &TorsoPlacement, params: &[f64; 8]) -> [DVec3; 2] {
    let poses = model.part_poses(placement, params);
    [1, 3].map(|i| {
        poses[i].origin_cm + poses[i].rotation * DVec3::new(0.0, 0.0, -model.skeleton.forearm_cm)
    })
}

#[test]
fn fit_recovers_a_known_pose_from_the_models_own_voxels_within_one_step() {
    let (model, placement, grid) = arms_only();
    let config = FitConfig {
        step_deg: 2.0,
        ..FitConfig::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for trial in 0..4 {
        // Elbows bent (twist observable), arms away from the singular abduction of 90.
        let truth = [
            rng.random_range(10.0..120.0),
            rng.random_range(10.0..60.0),
            rng.random_range(-40.0..40.0),
            rng.random_range(40.0..110.0),
            rng.random_range(10.0..120.0),
            rng.random_range(10.0..60.0),
            rng.random_range(-40.0..40.0),
            rng.random_range(40.0..110.0),
        ];
        let voxels = voxelise(&model, &placement, &truth, &grid);
        let scorer = FrameScorer::new(&model, grid, &voxels, &voxels);
        let mut start = truth;
        for v in &mut start {
            *v += rng.random_range(-10.0..10.0);
        }
        let start = BodyPose {
            placement,
            params_deg: start,
        };
        let result = fit::fit(&scorer, &start, &config);
        // Compare where the parts end up (joint positions), which is what an angle step
        // quantises: one step at the wrist is 2 deg x 56 cm ~ 2 cm, plus a voxel.
        let joints = |p: &[f64; 8]| wrists(&model, &placement, p);
        let tolerance = config.step_deg.to_radians()
            * (model.skeleton.upper_arm_cm + model.skeleton.forearm_cm)
            + grid.voxel_cm;
        for (w_fit, w_true) in joints(&result.params_deg).iter().zip(joints(&truth)) {
            let err = (*w_fit - w_true).length();
            assert!(
                err < tolerance,
                "trial {trial}: wrist {err:.2} cm off (tolerance {tolerance:.2}); fit {:?} truth {truth:?}",
                result.params_deg
            );
        }
        for (i, (f, t)) in result.params_deg.iter().zip(&truth).enumerate() {
            // Each angle within one step, twice the step for twist (it moves the forearm less).
            let allowed = if i % 4 == 2 { 3.0 } else { 1.5 } * config.step_deg;
            assert!(
                (f - t).abs() <= allowed,
                "trial {trial}: param {i} fit {f:.1} truth {t:.1}"
            );
        }
        assert!(
            !result.low_match,
            "trial {trial}: ratios {:?}",
            result.ratios
        );
    }
}

#[test]
fn a_forearm_started_the_wrong_way_round_is_found_from_the_other_twists() {
    // A bent elbow with its twist 70 deg off: the model forearm lies nowhere near the true
    // one, so the local search alone has nothing to climb; the fit's other twists find it.
    let (model, placement, grid) = arms_only();
    let config = FitConfig::default();
    let truth = [40.0, 30.0, -10.0, 100.0, 50.0, 25.0, 10.0, 90.0];
    let voxels = voxelise(&model, &placement, &truth, &grid);
    let scorer = FrameScorer::new(&model, grid, &voxels, &voxels);
    let mut start = truth;
    start[2] += 70.0;
    start[6] -= 70.0;
    let off = |p: &[f64; 8]| {
        wrists(&model, &placement, p)
            .iter()
            .zip(wrists(&model, &placement, &truth))
            .map(|(a, b)| (*a - b).length())
            .fold(0.0, f64::max)
    };
    assert!(off(&start) > 25.0, "the start's wrists are far off");
    let result = fit::fit(
        &scorer,
        &BodyPose {
            placement,
            params_deg: start,
        },
        &config,
    );
    let err = off(&result.params_deg);
    println!(
        "wrists {err:.2} cm off after the fit (start {:.1})",
        off(&start)
    );
    assert!(err < 2.0, "{err}: {:?}", result.params_deg);
}

#[test]
fn the_arm_motion_prior_keeps_a_forearm_from_flipping_onto_a_phantom() {
    // The hull holds the true left forearm with its hand cut off (a silhouette error) and, 50
    // deg of twist away, a phantom forearm whole. From the true pose (the prediction), the
    // fit without the prior takes the phantom, which explains more; with the tracker's prior
    // (a unit of 6 deg: 30 fps) the flip costs far more than the phantom's gain.
    let (model, placement, grid) = arms_only();
    let config = FitConfig::default();
    let truth = [40.0, 30.0, -10.0, 100.0, 50.0, 25.0, 10.0, 90.0];
    let mut phantom = truth;
    phantom[2] += 50.0;
    let hand = wrists(&model, &placement, &truth)[0];
    let mut voxels = voxelise(&model, &placement, &phantom, &grid);
    for v in voxelise(&model, &placement, &truth, &grid).indices() {
        if grid.center_of_index(v).distance(hand) > 8.0 {
            voxels.insert(v);
        }
    }
    let scorer = FrameScorer::new(&model, grid, &voxels, &voxels);
    let start = BodyPose {
        placement,
        params_deg: truth,
    };
    let twist = |unit: Option<f64>| {
        let options = fit::FitOptions {
            arm_unit_deg: unit,
            ..fit::FitOptions::default()
        };
        fit::fit_with(&scorer, &start, &config, options).params_deg[2]
    };
    let (free, held) = (twist(None), twist(Some(6.0)));
    println!(
        "left twist: {free:.0} deg without the prior, {held:.0} with it (truth -10, phantom 40)"
    );
    assert!(
        (free - phantom[2]).abs() < 10.0,
        "without the prior: {free}"
    );
    assert!((held - truth[2]).abs() < 10.0, "with the prior: {held}");
}

#[test]
fn the_torso_voxels_a_scorer_keeps_are_those_of_the_placement_asked_for() {
    // The scorer keeps the last placements' torso voxels: every answer, kept or not, must be
    // what a fresh scorer rasterises for that placement, also once a placement has been
    // pushed out by newer ones. A hull filling a grid around the torso explains a different
    // set for every placement.
    let model = ArmModel::default();
    let grid = Grid {
        origin_cm: [-45.0, -45.0, -15.0],
        voxel_cm: 1.0,
        dims: [90, 90, 95],
    };
    let mut hull = VoxelSet::new(grid.len());
    for v in 0..grid.len() {
        hull.insert(v);
    }
    let placements: Vec<TorsoPlacement> = [0.0, 20.0, 40.0, 60.0]
        .iter()
        .map(|&yaw_deg| TorsoPlacement {
            yaw_deg,
            lean_forward_deg: yaw_deg / 4.0,
            ..TorsoPlacement::default()
        })
        .collect();
    // Four placements asked once each of a scorer that keeps three: all rasterised afresh.
    let fresh = FrameScorer::new(&model, grid, &hull, &hull);
    let expected: Vec<VoxelSet> = placements
        .iter()
        .map(|p| fresh.torso_explained(p))
        .collect();
    for i in 0..expected.len() {
        for j in i + 1..expected.len() {
            assert!(
                expected[i] != expected[j],
                "placements {i} and {j} explain the same voxels: the test could not tell them apart"
            );
        }
    }
    let kept = FrameScorer::new(&model, grid, &hull, &hull);
    for round in 0..2 {
        for order in [[0, 1, 0, 2], [3, 0, 3, 1]] {
            for i in order {
                assert!(
                    kept.torso_explained(&placements[i]) == expected[i],
                    "round {round}: placement {i} answered with another placement's voxels"
                );
            }
        }
    }
}
