//! The automatic pose: the whole body from one frame's hull, with no prior pose.
//!
//! 1. **Where the trunk is**: the hull is eroded until nothing is left; the trunk is the
//!    thickest part of a person, so around the deepest voxel the centroid of the deep ones
//!    (those surviving at least [`DEEP_SHARE`] of its erosions) gives a column (x, y). The
//!    next deepest voxels a trunk's width away give up to two more columns: a second person
//!    or a ghost volume beside the body then gets its own column instead of pulling one
//!    centroid between them.
//! 2. **Torso hypotheses**: in each column, the waist height over the whole grid (every
//!    `AUTO_Z_STEP_VOXELS` voxels), the yaw all round (every [`YAW_STEP_DEG`]) and a few
//!    forward leans are scored by the torso's two-sided score (the head's shell tells the
//!    height; the trunk's width against its depth tells the yaw up to a half turn); the best
//!    distinct ones are fitted by the torso's coordinate descent with no stay prior.
//! 3. **Arms**: per torso hypothesis, each arm by the global search ([`super::global`])
//!    against the voxels the torso leaves unexplained, the right one with the left's voxels
//!    explained, then the left again with the right's; then the whole fit polishes it.
//! 4. The hypothesis with the best whole-pose score wins. Poses within [`TIE_SHARE`] of each
//!    other are told apart by the person's facing (`AutoOptions::facing_deg`): a trunk is
//!    nearly the same seen from the front and from the back, and hanging arms are too, so
//!    which way the person faces is an assumption the user gives (default: the direction the
//!    project's rest pose faces, +X, the way the studio's people and a frontal rig face).
//!
//! The search always uses the two-sided criterion (eq. 6 cannot tell an arm in the trunk from
//! one in the air); the result is evaluated with the project's.
//! When the hull cannot show the torso (a skin-only carve), the torso stays at
//! `AutoOptions::placement` and only the arms are searched.

use rayon::prelude::*;
use serde::Serialize;

use super::global::search_arm;
use super::{FitConfig, FitOptions, FitResult, evaluate, fit_torso, fit_with};
use crate::engine::pose::{BodyPose, PARAM_COUNT, Side, TorsoPlacement};
use crate::engine::score::{Criterion, FrameScorer, arm_parts};
use crate::engine::voxel::VoxelSet;

/// Voxels at least this share of the deepest one's depth make the trunk's core.
pub const DEEP_SHARE: f64 = 0.6;
/// Yaw lattice of the torso hypotheses (deg): a quarter of the angle over which the trunk's
/// outline turns from its width to its depth.
pub const YAW_STEP_DEG: f64 = 22.5;
/// Forward leans tried (deg): upright, leaning in, bending over.
const LEANS_DEG: [f64; 3] = [0.0, 25.0, 50.0];
/// Waist heights are tried every this many voxels.
const AUTO_Z_STEP_VOXELS: f64 = 3.0;
/// Torso hypotheses fitted, and kept for the arms.
const TORSO_FITS: usize = 6;
const TORSO_KEEP: usize = 4;
/// Fitted torsos within this of the best torso score go on to the arms.
const TORSO_MARGIN: f64 = 0.08;
/// Whole-pose scores within this share of the best tie, and the facing decides.
pub const TIE_SHARE: f64 = 0.01;
/// Trunk columns tried (a person and, say, a second one or a ghost beside them).
const TRUNK_COLUMNS: usize = 3;
/// Two trunk columns are at least this far apart (cm): an adult trunk's width, so one body
/// gives one column.
const COLUMN_SPACING_CM: f64 = 35.0;
/// A trunk column's core voxels lie within this of its deepest voxel (cm): half a trunk's
/// width.
const COLUMN_RADIUS_CM: f64 = 17.0;
/// A torso whose samples are less than this share in the hull is no person.
pub const MIN_TORSO_HITS: f64 = 0.6;

/// What the automatic pose assumes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoOptions {
    /// The direction the person faces, as a torso yaw (deg): breaks the front/back tie.
    pub facing_deg: f64,
    /// Whether the hull shows the whole person (else the torso stays at `placement`).
    pub torso_observable: bool,
    /// The torso when it is not observable.
    pub placement: TorsoPlacement,
}

/// One hypothesis the automatic pose weighed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Hypothesis {
    pub placement: TorsoPlacement,
    pub params_deg: [f64; PARAM_COUNT],
    pub score: f64,
}

/// The automatic pose and every hypothesis it weighed (best first).
#[derive(Clone, Debug, PartialEq)]
pub struct AutoPose {
    pub result: FitResult,
    pub hypotheses: Vec<Hypothesis>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AutoError {
    #[error(
        "no person in the hull: {voxels} voxels carved where a body needs about {needed}; check this frame's silhouettes (`voxarm carve --masks`) or pick a frame the person is in"
    )]
    NoPerson { voxels: usize, needed: usize },
    #[error(
        "no body shape in the hull: the best torso has only {share:.0} % of its volume carved; check this frame's silhouettes (`voxarm carve --masks`) and the grid (is the person inside it?)",
        share = 100.0 * hit_share
    )]
    NoBody { hit_share: f64 },
}

/// The whole pose from one frame's hull (module docs).
pub fn auto_pose(
    scorer: &FrameScorer<'_>,
    config: &FitConfig,
    options: &AutoOptions,
) -> Result<AutoPose, AutoError> {
    let model = scorer.model;
    let voxel = scorer.grid.voxel_cm;
    let voxels = scorer.occupied().len();
    let cell = voxel.powi(3);
    let needed = if options.torso_observable {
        (model.body.samples(1.0).len() as f64 / cell) as usize
    } else {
        // Arms alone: one forearm's volume.
        scorer.sample_count(arm_parts(Side::Left)[1])
    };
    if voxels < needed / 2 {
        return Err(AutoError::NoPerson { voxels, needed });
    }
    let search = FitConfig {
        criterion: Criterion::TwoSided,
        torso_stay_samples: 0.0,
        ..*config
    };
    let torsos = if options.torso_observable {
        torso_hypotheses(scorer, &search, options.facing_deg)?
    } else {
        vec![options.placement]
    };
    let mut hypotheses: Vec<Hypothesis> = torsos
        .par_iter()
        .map(|placement| {
            let options = FitOptions {
                wide: [false; 2],
                hold_torso: !options.torso_observable,
                arm_unit_deg: None,
            };
            // Twice: the torso's refinement with the arms riding on it moves it in small
            // steps, and the second pass starts where the first one stopped.
            let pose = arms_for(scorer, &search, placement);
            let first = fit_with(scorer, &pose, &search, options);
            let second = fit_with(scorer, &first.pose(), &search, options);
            let fitted = if second.score > first.score {
                second
            } else {
                first
            };
            Hypothesis {
                placement: fitted.placement,
                params_deg: fitted.params_deg,
                score: fitted.score,
            }
        })
        .collect();
    hypotheses.sort_by(|a, b| b.score.total_cmp(&a.score));
    let best_score = hypotheses[0].score;
    let tie = TIE_SHARE * best_score.abs().max(1e-9);
    let chosen = *hypotheses
        .iter()
        .filter(|h| h.score >= best_score - tie)
        .min_by(|a, b| {
            yaw_distance(a.placement.yaw_deg, options.facing_deg)
                .total_cmp(&yaw_distance(b.placement.yaw_deg, options.facing_deg))
        })
        .unwrap_or(&hypotheses[0]);
    let mut placement = chosen.placement;
    placement.yaw_deg = nearest_turn(placement.yaw_deg, options.facing_deg);
    let pose = BodyPose {
        placement,
        params_deg: chosen.params_deg,
    };
    Ok(AutoPose {
        result: evaluate(scorer, &pose, config),
        hypotheses,
    })
}

/// Angle between two yaws (deg, 0..180).
fn yaw_distance(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// `yaw` turned by whole turns to lie within half a turn of `reference`.
fn nearest_turn(yaw: f64, reference: f64) -> f64 {
    yaw + 360.0 * ((reference - yaw) / 360.0).round()
}

/// The columns a trunk may stand in: around each of the deepest voxels that lie at least
/// [`COLUMN_SPACING_CM`] apart (in x, y) from a deeper one, the depth-weighted centroid of the
/// core voxels (depth >= [`DEEP_SHARE`] of that voxel's) within [`COLUMN_RADIUS_CM`]; at most
/// [`TRUNK_COLUMNS`], deepest first. One person gives one column; a second person, or a ghost
/// volume beside the body, gives its own instead of pulling one centroid between them.
fn trunk_columns(scorer: &FrameScorer<'_>) -> Vec<[f64; 2]> {
    let depths = scorer.depths();
    let mut order: Vec<usize> = (0..depths.len()).collect();
    order.sort_by(|&a, &b| depths[b].cmp(&depths[a]));
    let xy = |i: usize| {
        let c = scorer.grid.center_of_index(scorer.occupied()[i] as usize);
        [c.x, c.y]
    };
    let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let mut peaks: Vec<(usize, [f64; 2])> = Vec::new();
    for &i in &order {
        if peaks.len() == TRUNK_COLUMNS || depths[i] == 0 {
            break;
        }
        let p = xy(i);
        if peaks.iter().all(|&(_, q)| dist(p, q) >= COLUMN_SPACING_CM) {
            peaks.push((i, p));
        }
    }
    peaks
        .iter()
        .map(|&(i, centre)| {
            let floor = (DEEP_SHARE * f64::from(depths[i])).ceil() as u16;
            let (mut sum, mut weight) = ([0.0; 2], 0.0);
            for (j, &d) in depths.iter().enumerate() {
                let p = xy(j);
                if d >= floor && dist(p, centre) <= COLUMN_RADIUS_CM {
                    let w = f64::from(d) + 1.0;
                    sum[0] += w * p[0];
                    sum[1] += w * p[1];
                    weight += w;
                }
            }
            [sum[0] / weight.max(1e-9), sum[1] / weight.max(1e-9)]
        })
        .collect()
}

/// The best distinct torso placements, fitted, within [`TORSO_MARGIN`] of the best.
fn torso_hypotheses(
    scorer: &FrameScorer<'_>,
    config: &FitConfig,
    facing_deg: f64,
) -> Result<Vec<TorsoPlacement>, AutoError> {
    let model = scorer.model;
    let grid = &scorer.grid;
    let columns = trunk_columns(scorer);
    let z_step = AUTO_Z_STEP_VOXELS * grid.voxel_cm;
    let z_lo = grid.origin_cm[2] - model.body.head.z_cm[1];
    let z_hi = grid.max_cm().z;
    let heights: Vec<f64> = (0..)
        .map(|i| z_lo + f64::from(i) * z_step)
        .take_while(|&z| z <= z_hi)
        .collect();
    let yaws: Vec<f64> = (0..(360.0 / YAW_STEP_DEG).round() as usize)
        .map(|i| facing_deg + i as f64 * YAW_STEP_DEG)
        .collect();
    let starts: Vec<([f64; 2], f64)> = columns
        .iter()
        .flat_map(|&c| heights.iter().map(move |&z| (c, z)))
        .collect();
    let mut scan: Vec<(f64, TorsoPlacement)> = starts
        .par_iter()
        .flat_map_iter(|&([x, y], z)| {
            let yaws = &yaws;
            yaws.iter().flat_map(move |&yaw| {
                LEANS_DEG.iter().map(move |&lean| {
                    let mut p = TorsoPlacement::upright([x, y, z], yaw);
                    p.lean_forward_deg = lean;
                    (scorer.torso_score(&p, true), p)
                })
            })
        })
        .collect();
    scan.sort_by(|a, b| b.0.total_cmp(&a.0));
    let starts = distinct(scan.into_iter().map(|(_, p)| p), TORSO_FITS);
    let mut fitted: Vec<(f64, TorsoPlacement)> = starts
        .par_iter()
        .map(|start| {
            let p = fit_torso(scorer, start, config);
            (scorer.torso_score(&p, true), p)
        })
        .collect();
    fitted.sort_by(|a, b| b.0.total_cmp(&a.0));
    let (best, best_placement) = fitted[0];
    let counts = scorer.torso_counts(&best_placement, true);
    let hit_share = counts.hit as f64 / counts.body.max(1) as f64;
    if hit_share < MIN_TORSO_HITS {
        return Err(AutoError::NoBody { hit_share });
    }
    let kept = fitted
        .into_iter()
        .filter(|(s, _)| *s >= best - TORSO_MARGIN * best.abs().max(1e-9))
        .map(|(_, p)| p);
    Ok(distinct(kept, TORSO_KEEP))
}

/// The first `keep` placements that differ from every earlier one by 8 cm, 30 deg of yaw or
/// 15 deg of lean.
fn distinct(placements: impl Iterator<Item = TorsoPlacement>, keep: usize) -> Vec<TorsoPlacement> {
    let mut out: Vec<TorsoPlacement> = Vec::new();
    for p in placements {
        let same = out.iter().any(|q| {
            let d: f64 = (0..3)
                .map(|i| (p.position_cm[i] - q.position_cm[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            d < 8.0
                && yaw_distance(p.yaw_deg, q.yaw_deg) < 30.0
                && (p.lean_forward_deg - q.lean_forward_deg).abs() < 15.0
                && (p.lean_side_deg - q.lean_side_deg).abs() < 15.0
        });
        if !same {
            out.push(p);
            if out.len() >= keep {
                break;
            }
        }
    }
    out
}

/// Both arms on a torso by the global search: left, right with the left explained, left
/// again with the right explained.
fn arms_for(scorer: &FrameScorer<'_>, config: &FitConfig, placement: &TorsoPlacement) -> BodyPose {
    let model = scorer.model;
    let mut params = [0.0; PARAM_COUNT];
    model.clamp(&mut params);
    let mut pose = BodyPose {
        placement: *placement,
        params_deg: params,
    };
    let torso = scorer.torso_explained(placement);
    let place = |pose: &mut BodyPose, side: Side, explained: &VoxelSet| {
        if let Some(best) = search_arm(scorer, config, side, pose, Some(explained)).first() {
            let o = side.offset();
            pose.params_deg[o..o + 4].copy_from_slice(&best.arm_deg);
        }
    };
    place(&mut pose, Side::Left, &torso);
    for side in [Side::Right, Side::Left] {
        let explained = scorer.explained_for_arm(&torso, side, &pose.placement, &pose.params_deg);
        place(&mut pose, side, &explained);
    }
    pose
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::model::ArmModel;
    use crate::engine::voxel::Grid;

    #[test]
    fn an_empty_or_shapeless_hull_is_no_person() {
        let model = ArmModel::default();
        let grid = Grid {
            origin_cm: [-50.0, -50.0, -60.0],
            voxel_cm: 1.0,
            dims: [100, 100, 140],
        };
        let options = AutoOptions {
            facing_deg: 0.0,
            torso_observable: true,
            placement: TorsoPlacement::default(),
        };
        let empty = VoxelSet::new(grid.len());
        let scorer = FrameScorer::new(&model, grid, &empty, &empty);
        let err = auto_pose(&scorer, &FitConfig::default(), &options).unwrap_err();
        assert!(
            matches!(err, AutoError::NoPerson { voxels: 0, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("no person in the hull"));
        // A flat slab as big as a body: carved, but nothing a torso fits in.
        let mut slab = VoxelSet::new(grid.len());
        for i in 0..100 {
            for j in 0..100 {
                for k in 0..3 {
                    slab.insert(grid.index(i, j, k));
                }
            }
        }
        let scorer = FrameScorer::new(&model, grid, &slab, &slab);
        let err = auto_pose(&scorer, &FitConfig::default(), &options).unwrap_err();
        assert!(matches!(err, AutoError::NoBody { .. }), "{err}");
    }

    #[test]
    fn yaws_compare_modulo_a_turn() {
        assert_eq!(yaw_distance(10.0, 350.0), 20.0);
        assert_eq!(yaw_distance(180.0, 0.0), 180.0);
        assert_eq!(nearest_turn(350.0, 0.0), -10.0);
        assert_eq!(nearest_turn(-170.0, 180.0), 190.0);
    }
}
