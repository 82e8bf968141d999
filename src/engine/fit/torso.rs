//! The torso's part of the fit: its own coordinate descent, and the refinement with the arms
//! riding on it (see the [parent module](super)).

use super::{FitConfig, Part, best_of};
use crate::engine::pose::{
    ArmAngles, BodyPose, Side, TORSO_PARAM_COUNT, TorsoPlacement, angles_from_directions,
    arm_in_world,
};
use crate::engine::score::FrameScorer;
use crate::engine::voxel::VoxelSet;

/// What counts as one unit of torso motion for the stay penalty: what moves the body's
/// surface by about 1 cm. Position 1 cm; yaw 4 deg (the shoulder girdle's ends, 14 cm out);
/// lean 1 deg (the head top, 70 cm above the waist).
const STAY_UNITS: [f64; TORSO_PARAM_COUNT] = [1.0, 1.0, 1.0, 4.0, 1.0, 1.0];

/// Coordinate descent of the torso's 6 parameters on its own score (module docs), then the
/// head's tilt on the placed trunk ([`fit_head`]), then the 6 again in fine steps with the
/// head where it is: a head looking down otherwise pulls the whole trunk forward.
pub fn fit_torso(
    scorer: &FrameScorer<'_>,
    start: &TorsoPlacement,
    config: &FitConfig,
) -> TorsoPlacement {
    let score = |p: &TorsoPlacement| scorer.torso_score(p, true);
    let placed = descend_torso(scorer, start, config.torso_coarse_step_cm, config, score);
    let tilted = fit_head(scorer, &placed, config);
    if tilted.head_tilt_deg == placed.head_tilt_deg {
        return placed;
    }
    descend_torso(scorer, &tilted, 2.0 * config.torso_step_cm, config, score)
}

/// The head's tilt (forward, sideways) on a placed trunk: coarse to fine from the start's
/// tilt, `coarse_step_deg` halving to [`HEAD_STEP_DEG`], +-2 steps at the coarsest level and
/// +-1 after, within the model's head limits, on the neck's and head's own score (coarse
/// lattice: the head only has to be out of the trunk's way, not measured).
pub fn fit_head(
    scorer: &FrameScorer<'_>,
    start: &TorsoPlacement,
    config: &FitConfig,
) -> TorsoPlacement {
    let model = scorer.model;
    let mut best = *start;
    model.clamp_torso(&mut best);
    let origin = best.head_tilt_deg;
    let score = |p: &TorsoPlacement, coarse: bool| {
        let moved: f64 = p
            .head_tilt_deg
            .iter()
            .zip(&origin)
            .map(|(a, b)| (a - b).powi(2))
            .sum();
        scorer.head_score(p, coarse) - HEAD_STAY_PENALTY * moved
    };
    let last = HEAD_STEP_DEG.max(config.step_deg);
    let mut step = config.coarse_step_deg.max(last);
    let mut reach = 2i32;
    loop {
        let centre = best;
        let mut candidates: Vec<TorsoPlacement> = Vec::new();
        for i in -reach..=reach {
            for j in -reach..=reach {
                let mut candidate = centre;
                candidate.head_tilt_deg[0] += f64::from(i) * step;
                candidate.head_tilt_deg[1] += f64::from(j) * step;
                model.clamp_torso(&mut candidate);
                candidates.push(candidate);
            }
        }
        best = best_of(centre, candidates, |c| score(c, true));
        if step <= last {
            break;
        }
        step = (step / 2.0).max(last);
        reach = 1;
    }
    best
}

/// The head tilt's final step: 2 deg moves the head's centre, 23 cm above the neck's base,
/// by 0.8 cm, under a voxel.
pub const HEAD_STEP_DEG: f64 = 2.0;

/// Per squared degree of head tilt away from the start: breaks ties (a head seen from
/// one side only), never outweighs a voxel.
const HEAD_STAY_PENALTY: f64 = 1e-6;

/// The torso again with the fitted arms on it, each arm keeping its segments' directions in
/// the world (its angles re-solved for every torso candidate, within the limits): the arms'
/// voxels pin the shoulders, which the trunk alone leaves loose where the hull is fat (the
/// back, which no camera of a frontal rig sees), and the yaw, which a twisting trunk barely
/// shows. Returns the torso and the arm angles that go with it.
pub(super) fn refine_torso_with_arms(
    scorer: &FrameScorer<'_>,
    pose: &BodyPose,
    explained: &VoxelSet,
    config: &FitConfig,
) -> BodyPose {
    let model = scorer.model;
    let w = &config.weights;
    let n_body = scorer.body_sample_count(true) as f64;
    let world_dirs = Side::BOTH.map(|side| {
        let a = arm_in_world(&model.skeleton, &pose.placement, &pose.params_deg, side);
        (a.elbow_cm - a.shoulder_cm, a.wrist_cm - a.elbow_cm)
    });
    let arms_for = |p: &TorsoPlacement| {
        let torso_from_world = p.world_from_torso_rotation().transpose();
        let mut params = pose.params_deg;
        for (i, side) in Side::BOTH.into_iter().enumerate() {
            let previous = ArmAngles::from_params(&pose.params_deg, side);
            let (u, v) = world_dirs[i];
            if let Some(a) = angles_from_directions(
                side,
                torso_from_world * u,
                torso_from_world * v,
                previous.twist_deg,
            ) {
                a.write_to(&mut params, side);
            }
        }
        model.clamp(&mut params);
        params
    };
    let score = |p: &TorsoPlacement| {
        let mut total = scorer.torso_score(p, true) * n_body;
        let mut samples = n_body;
        let poses = model.part_poses(p, &arms_for(p));
        for part in Part::ALL {
            // A forearm earns nothing inside its own upper arm.
            let beside = part
                .is_forearm()
                .then(|| (Part::ALL[part as usize - 1], &poses[part as usize - 1]));
            let c = scorer.part_counts_beside(
                part,
                &poses[part as usize],
                beside,
                Some(explained),
                true,
            );
            total += c.explained_new as f64 - w.miss * c.missed as f64;
            samples += c.total as f64;
        }
        total / samples.max(1.0)
    };
    // Small steps only: arms fitted to a wrong torso must not swing it far.
    let first = 2.0 * config.torso_step_cm;
    let placement = descend_torso(scorer, &pose.placement, first, config, score);
    if placement == pose.placement {
        return *pose;
    }
    BodyPose {
        placement,
        params_deg: arms_for(&placement),
    }
}

fn descend_torso(
    scorer: &FrameScorer<'_>,
    start: &TorsoPlacement,
    first_step_cm: f64,
    config: &FitConfig,
    score: impl Fn(&TorsoPlacement) -> f64 + Sync,
) -> TorsoPlacement {
    let model = scorer.model;
    let mut current = *start;
    model.clamp_torso(&mut current);
    let origin = current.params();
    let stay = config.torso_stay_samples / scorer.body_sample_count(true).max(1) as f64;
    let score = |p: &TorsoPlacement| {
        let moved: f64 = p
            .params()
            .iter()
            .zip(&origin)
            .enumerate()
            .map(|(d, (a, b))| ((a - b) / STAY_UNITS[d]).powi(2))
            .sum();
        score(p) - stay * moved
    };
    let mut best = score(&current);
    let mut step_cm = first_step_cm.max(config.torso_step_cm);
    loop {
        for _ in 0..config.torso_rounds {
            let mut improved = false;
            for d in 0..TORSO_PARAM_COUNT {
                // Position in cm, angles in degrees at twice the number.
                let step = if d < 3 { step_cm } else { 2.0 * step_cm };
                let moved = |from: &TorsoPlacement, dir: f64| {
                    let mut p = from.params();
                    p[d] += dir * step;
                    let mut candidate = from.with_params(&p);
                    model.clamp_torso(&mut candidate);
                    candidate
                };
                // A step down, then one up from wherever that left the torso: both scored at
                // once from the same place, and the step up again after a step down taken
                // unless it only leads back (its score is then the one just beaten).
                let (down, up) = (moved(&current, -1.0), moved(&current, 1.0));
                let (s_down, s_up) = rayon::join(|| score(&down), || score(&up));
                if s_down > best {
                    let before = current;
                    best = s_down;
                    current = down;
                    improved = true;
                    let up = moved(&current, 1.0);
                    if up != before {
                        let s = score(&up);
                        if s > best {
                            best = s;
                            current = up;
                        }
                    }
                } else if s_up > best {
                    best = s_up;
                    current = up;
                    improved = true;
                }
            }
            if !improved {
                break;
            }
        }
        if step_cm <= config.torso_step_cm {
            break;
        }
        step_cm = (step_cm / 2.0).max(config.torso_step_cm);
    }
    current
}
