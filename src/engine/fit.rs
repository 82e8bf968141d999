//! Fitting the body model to a carved volume near a starting pose (paper Fig. 6).
//!
//! Torso first, then the arms (the hierarchy of the classic voxel trackers):
//! - the torso's 6 parameters (position, yaw, forward and sideways lean) by coordinate
//!   descent on the torso's two-sided score, steps halving from `torso_coarse_step_cm` (and
//!   twice as many degrees: a degree of lean moves the head, 70 cm up, by about 1.2 cm) to
//!   `torso_step_cm`; skipped when the model's torso is `fixed`;
//! - per arm, hierarchically along the tree: the upper arm's flexion and abduction by its own
//!   score; then the forearm's twist and elbow by the forearm's; then all 4 together by the
//!   arm's pooled score (a local polish). Each search is coarse-to-fine over quantised
//!   angles (steps halve down to `step_deg`, the paper's quantisation error) within the joint
//!   limits. A *wide* search ([`FitOptions::wide`]) starts at `wide_step_deg` and reaches
//!   `wide_reach` steps each way: a middle ground between the local search and the global
//!   one ([`global`], which the tracker uses to re-acquire a lost arm).
//! - the two arms are fitted in parallel against the voxels the torso leaves unexplained;
//!   with the two-sided criterion each is then polished again with the other arm's voxels
//!   explained too, so two arms never claim the same voxels;
//! - then each shoulder's offset (its clavicle, [`shoulder`]) by its arm's score, and the
//!   arm's angles polished at the moved shoulder (tracked torso only).
//!
//! Among equal scores the pose closest to the start wins, so unobservable parameters (twist
//! of a straight arm) stay put instead of wandering. The criterion is [`super::score`]'s.

use std::sync::{Arc, OnceLock};

use serde::{Deserialize, Serialize};

use super::memo::Memo;
use super::model::{Part, PartPose};
use super::pose::{BodyPose, PARAM_COUNT, Side, TorsoPlacement};
use super::score::{Counts, Criterion, FrameScorer, ScoreWeights, arm_parts};
use super::voxel::VoxelSet;
use crate::engine::body::TorsoMode;

pub mod auto;
pub mod chest;
mod choose;
pub mod global;
mod shoulder;
mod torso;

pub(crate) use choose::best_of;
use torso::refine_torso_with_arms;
pub use torso::{fit_head, fit_torso};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FitConfig {
    /// Final angle step (deg): the quantisation of the search.
    pub step_deg: f64,
    /// First (coarsest) step; each level halves it and searches +-2 steps around the best.
    pub coarse_step_deg: f64,
    /// A part whose ratio (eq. 6) is under this is a low-match part.
    pub threshold: f64,
    /// Rounds of the joint 4-DOF polish per arm.
    pub polish_rounds: usize,
    /// What the search maximises.
    pub criterion: Criterion,
    pub weights: ScoreWeights,
    /// Final and first position step of the torso search (cm); angles step twice as many
    /// degrees.
    pub torso_step_cm: f64,
    pub torso_coarse_step_cm: f64,
    /// Coordinate-descent rounds per level of the torso search.
    pub torso_rounds: usize,
    /// Cost of moving the torso away from where its search started, per squared unit (1 cm,
    /// see `STAY_UNITS` for the angles) in coarse torso samples: where the hull leaves the
    /// trunk room to slide (the model sits inside the body), it stays put. 8: a centimetre
    /// costs 64 voxels of evidence at 1 cm, a third of a percent of the trunk; a torso that
    /// really moved by one uncovers far more. Weaker priors (0 to 4) were measured too: they
    /// lose about as many BAR frames, but the demo's angle RMSE rises over 5 deg (4.3 at 8
    /// on the board route, 5.1 to 5.8 at 1 to 4): a trunk that wobbles makes the arm angles,
    /// taken in its frame, noisy.
    pub torso_stay_samples: f64,
    /// The arms' motion prior in tracking: moving an arm angle one unit (the frame's
    /// acceleration allowance, `filter.arm_accel_deg_s2` times the frame time squared: 6 deg
    /// at 30 fps) away from where its search started (the filter's prediction) costs this
    /// share of the arm's score, growing with the square. 0.01: a joint that really moved
    /// two units beyond its prediction (the clips' 99th percentile) pays 0.04, where the
    /// evidence of a limb gone from the predicted place is several tenths; a forearm that
    /// flips 50 deg of twist onto a phantom for a hundredth more evidence pays 0.7.
    /// Measured on two renders (seeds 1 and 2) of the 8 BAR clips: lost frames 131 with no
    /// prior, 95 at 0.002, 96 at 0.005, 71 at 0.01, 73 at 0.02, 115 at 0.04 (the damped
    /// arms lag the fast ones). 0 turns it off; `voxarm pose` never uses it.
    pub arm_stay: f64,
    /// First step of a wide arm search (deg) and how many steps it reaches each way.
    pub wide_step_deg: f64,
    pub wide_reach: usize,
    /// Step of the global arm search's lattice (deg) and how many of its best distinct poses
    /// are refined ([`global`]).
    pub global_step_deg: f64,
    pub global_candidates: usize,
}

impl Default for FitConfig {
    /// 1 deg final step: moves a wrist 56 cm from the shoulder by ~1 cm, the voxel size.
    /// The coarse 8 deg step with 4 levels reaches +-30 deg from the start, more than an arm
    /// moves in one frame at 30 fps (900 deg/s). Threshold 0.75: a part lying in its limb is
    /// carved all through (ratio ~1 minus silhouette noise at the rim); one radius off, half
    /// of it leaves the limb. Torso from 4 cm down to 0.5 cm (half a voxel), 3 rounds a
    /// level (position and lean trade against each other). A wide search steps 20 deg, 4
    /// steps each way: +-80 deg, the swing of a fast arm over 0.3 s, at the spacing where
    /// the coarse levels still see an arm (20 deg moves the elbow 10 cm, about two arm
    /// radii). The global search's lattice steps 15 deg ([`global`]) and refines its 4 best
    /// distinct poses.
    fn default() -> Self {
        Self {
            step_deg: 1.0,
            coarse_step_deg: 8.0,
            threshold: 0.75,
            polish_rounds: 2,
            criterion: Criterion::TwoSided,
            weights: ScoreWeights::default(),
            torso_step_cm: 0.5,
            torso_coarse_step_cm: 4.0,
            torso_rounds: 3,
            torso_stay_samples: 8.0,
            arm_stay: 0.01,
            wide_step_deg: 20.0,
            wide_reach: 4,
            global_step_deg: 15.0,
            global_candidates: 4,
        }
    }
}

/// A fitted pose and how well it matches.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FitResult {
    pub placement: TorsoPlacement,
    pub params_deg: [f64; PARAM_COUNT],
    /// Per-part ratios (eq. 6) in [`Part::ALL`] order.
    pub ratios: [f64; 4],
    /// Matched share of all arm parts' samples (eq. 6 pooled).
    pub combined: f64,
    /// The whole pose's two-sided score ([`FrameScorer::pose_score`]).
    pub score: f64,
    pub low_match: bool,
}

impl FitResult {
    pub fn pose(&self) -> BodyPose {
        BodyPose {
            placement: self.placement,
            params_deg: self.params_deg,
        }
    }
}

/// What to search in one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FitOptions {
    /// Per arm (left, right): search wide instead of near the start (the tracker does not:
    /// it re-acquires a lost arm by the global search).
    pub wide: [bool; 2],
    /// Keep the torso at the start's placement even when the model tracks it.
    pub hold_torso: bool,
    /// The tracker's unit of arm motion from one frame to the next (deg): with it, moving an
    /// arm's angle away from the start costs [`FitConfig::arm_stay`] per squared unit (the
    /// start is the filter's prediction, so this is its prior); `None`: only ties are broken.
    pub arm_unit_deg: Option<f64>,
}

/// Penalty per squared degree away from the start: breaks ties, never outweighs a voxel.
const STAY_PENALTY: f64 = 1e-7;

/// Elbows bent more than this (deg) have a twist the forearm shows: at 30 deg the wrist
/// swings on a circle of half the forearm's length as the upper arm twists.
const BENT_ELBOW_DEG: f64 = 30.0;
/// The other twists a bent arm's forearm is searched from: the local search reaches about
/// 23 deg each way (8 + 4 + 2 + 1 deg steps, +-2 steps at the first), so 45 deg apart
/// leaves no twist unreachable within +-112 deg.
const TWIST_OFFSETS_DEG: [f64; 4] = [-90.0, -45.0, 45.0, 90.0];
/// How much better (per sample of the arm) another twist's forearm must score to be taken:
/// a hundredth of the arm, about 25 voxels, above a silhouette rim's noise.
const TWIST_MARGIN: f64 = 0.01;

struct ArmSearch<'s, 'a> {
    scorer: &'s FrameScorer<'a>,
    config: &'s FitConfig,
    side: Side,
    start: [f64; 4],
    limits: [[f64; 2]; 4],
    base: BodyPose,
    /// Voxels already accounted for (two-sided criterion).
    explained: Option<&'s VoxelSet>,
    /// The motion prior: its centre (the frame's start) and cost per squared degree.
    prior: Option<([f64; 4], f64)>,
    /// The parts' counts already taken, by part, lattice and the angles that place the part
    /// (the upper arm's first three; the forearm's four): a search asks again for the
    /// centre of each level, the polish for an upper arm its elbow does not move, the other
    /// twists for their forearms' starts. A search's base, side and explained voxels never
    /// change, so the counts are the same.
    memo: Memo<PartKey, (Counts, f64)>,
    /// The cells the torso and the other arm cover in the cameras' views, when the
    /// criterion weighs view coverage ([`FrameScorer::cover_base`]).
    cover_base: OnceLock<Option<Arc<Vec<u64>>>>,
}

/// [`ArmSearch::memo`]'s key: forearm or not, coarse or not, the angles' bits.
type PartKey = (bool, bool, [u64; 4]);

impl ArmSearch<'_, '_> {
    fn full(&self, arm: &[f64; 4]) -> [f64; PARAM_COUNT] {
        let mut p = self.base.params_deg;
        p[self.side.offset()..self.side.offset() + 4].copy_from_slice(arm);
        p
    }

    /// The counts of the parts asked for, and the view coverage they add
    /// ([`FrameScorer::part_cover_reward`], 0 without it).
    fn counts(&self, arm: &[f64; 4], upper: bool, fore: bool, coarse: bool) -> (Counts, f64) {
        let poses = || {
            self.scorer
                .model
                .part_poses(&self.base.placement, &self.full(arm))
        };
        let [u, f] = arm_parts(self.side);
        let cover = |part: Part, poses: &[PartPose; 4]| {
            let base = self.cover_base.get_or_init(|| {
                (self.config.criterion == Criterion::TwoSided)
                    .then(|| self.explained.and_then(|e| self.scorer.cover_base(e)))
                    .flatten()
            });
            base.as_ref().map_or(0.0, |base| {
                self.scorer
                    .part_cover_reward(part, &poses[part as usize], base, coarse)
            })
        };
        let mut total = Counts::default();
        let mut reward = 0.0;
        if upper {
            // The elbow does not move the upper arm.
            let key = (
                false,
                coarse,
                [arm[0], arm[1], arm[2], 0.0].map(f64::to_bits),
            );
            let (c, r) = self.memo.get_or_compute(key, || {
                let poses = poses();
                (
                    self.scorer
                        .part_counts(u, &poses[u as usize], self.explained, coarse),
                    cover(u, &poses),
                )
            });
            total.add(c);
            reward += r;
        }
        if fore {
            let key = (true, coarse, arm.map(f64::to_bits));
            let (c, r) = self.memo.get_or_compute(key, || {
                let poses = poses();
                (
                    self.scorer.part_counts_beside(
                        f,
                        &poses[f as usize],
                        Some((u, &poses[u as usize])),
                        self.explained,
                        coarse,
                    ),
                    cover(f, &poses),
                )
            });
            total.add(c);
            reward += r;
        }
        (total, reward)
    }

    fn score(&self, arm: &[f64; 4], upper: bool, fore: bool, coarse: bool) -> f64 {
        let (c, cover) = self.counts(arm, upper, fore, coarse);
        let value = match self.config.criterion {
            Criterion::Paper => c.ratio(),
            Criterion::TwoSided => {
                c.two_sided(&self.config.weights) + cover / c.total.max(1) as f64
            }
        };
        let prior = self.prior.map_or(0.0, |(centre, per_deg2)| {
            per_deg2 * squared_deg2(arm, &centre)
        });
        value - STAY_PENALTY * squared_deg2(arm, &self.start) - prior
    }

    /// Coarse-to-fine search over the parameters `dims` (indices into the arm's 4): `reach`
    /// steps at the coarsest level, then +-1 step per halving (the optimum lies within one
    /// finer step of the coarser level's best). Levels coarser than twice the final step
    /// score on the coarse sample lattice.
    fn search(&self, arm: &mut [f64; 4], dims: &[usize], parts: (bool, bool), wide: bool) {
        let config = self.config;
        let (upper, fore) = parts;
        let (mut step, mut reach) = if wide {
            (config.wide_step_deg, config.wide_reach as f64)
        } else {
            (config.coarse_step_deg, 2.0)
        };
        step = step.max(config.step_deg);
        loop {
            let coarse = step > 2.0 * config.step_deg;
            let centre = *arm;
            let per_dim = 2 * reach as usize + 1;
            let combos = per_dim.pow(dims.len() as u32);
            let candidates = (0..combos).map(|combo| {
                let mut candidate = centre;
                let mut c = combo;
                for &d in dims {
                    let o = (c % per_dim) as f64 - reach;
                    c /= per_dim;
                    let [lo, hi] = self.limits[d];
                    candidate[d] = (centre[d] + o * step).clamp(lo, hi);
                }
                candidate
            });
            *arm = best_of(centre, candidates, |c| self.score(c, upper, fore, coarse));
            if step <= config.step_deg {
                break;
            }
            step = (step / 2.0).max(config.step_deg);
            reach = 1.0;
        }
    }

    /// Coordinate polish of all 4 at the final step with the pooled score.
    fn polish(&self, arm: &mut [f64; 4]) {
        let config = self.config;
        let mut best = self.score(arm, true, true, false);
        for _ in 0..config.polish_rounds {
            let mut improved = false;
            for d in 0..4 {
                for dir in [-1.0, 1.0] {
                    let mut candidate = *arm;
                    let [lo, hi] = self.limits[d];
                    candidate[d] = (arm[d] + dir * config.step_deg).clamp(lo, hi);
                    let s = self.score(&candidate, true, true, false);
                    if s > best {
                        best = s;
                        *arm = candidate;
                        improved = true;
                    }
                }
            }
            if !improved {
                break;
            }
        }
    }

    fn run(&self, wide: bool) -> [f64; 4] {
        let mut arm = self.start;
        self.search(&mut arm, &[0, 1], (true, false), wide);
        let upper = arm;
        self.search(&mut arm, &[2, 3], (false, true), wide);
        self.polish(&mut arm);
        if wide {
            arm
        } else {
            self.other_twists(upper, arm)
        }
    }

    /// With the elbow bent, the twist swings the forearm round the upper arm's axis: a
    /// forearm that went the wrong way round (across the belly instead of beside it, both in
    /// the hull) sits in an optimum of its own that the local search cannot leave, since the
    /// score drops in between. So the forearm is also searched from the twists
    /// [`TWIST_OFFSETS_DEG`] away, and one of those kept when its whole-arm score is
    /// [`TWIST_MARGIN`] higher.
    fn other_twists(&self, upper: [f64; 4], found: [f64; 4]) -> [f64; 4] {
        if found[3] < BENT_ELBOW_DEG {
            return found;
        }
        let [lo, hi] = self.limits[2];
        let mut best = found;
        let mut best_score = self.score(&found, true, true, false) + TWIST_MARGIN;
        for offset in TWIST_OFFSETS_DEG {
            let twist = (found[2] + offset).clamp(lo, hi);
            if (twist - found[2]).abs() < 0.5 * offset.abs() {
                continue;
            }
            let mut arm = [upper[0], upper[1], twist, found[3]];
            self.search(&mut arm, &[2, 3], (false, true), false);
            self.polish(&mut arm);
            let s = self.score(&arm, true, true, false);
            if s > best_score {
                best_score = s;
                best = arm;
            }
        }
        best
    }
}

fn arm_search<'s, 'a>(
    scorer: &'s FrameScorer<'a>,
    config: &'s FitConfig,
    side: Side,
    base: BodyPose,
    explained: Option<&'s VoxelSet>,
) -> ArmSearch<'s, 'a> {
    ArmSearch {
        scorer,
        config,
        side,
        start: arm_of(&base.params_deg, side),
        limits: scorer.model.limits_deg.per_arm(),
        base,
        explained,
        prior: None,
        memo: Memo::default(),
        cover_base: OnceLock::new(),
    }
}

/// Squared distance between two arms' angles (deg^2).
fn squared_deg2(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum()
}

fn arm_of(params: &[f64; PARAM_COUNT], side: Side) -> [f64; 4] {
    let o = side.offset();
    [params[o], params[o + 1], params[o + 2], params[o + 3]]
}

/// Fits the body near `start` (clamped into the limits first).
pub fn fit(scorer: &FrameScorer<'_>, start: &BodyPose, config: &FitConfig) -> FitResult {
    fit_with(scorer, start, config, FitOptions::default())
}

/// [`fit`] with per-frame options (wide arm searches, a held torso).
pub fn fit_with(
    scorer: &FrameScorer<'_>,
    start: &BodyPose,
    config: &FitConfig,
    options: FitOptions,
) -> FitResult {
    let model = scorer.model;
    let mut base = *start;
    model.clamp(&mut base.params_deg);
    let torso_free = model.torso == TorsoMode::Tracked && !options.hold_torso;
    if torso_free {
        base.placement = fit_torso(scorer, &base.placement, config);
    }
    let two_sided = config.criterion == Criterion::TwoSided;
    let torso_explained = two_sided.then(|| scorer.torso_explained(&base.placement));
    let centre = base.params_deg;
    let prior = |side: Side| {
        options
            .arm_unit_deg
            .filter(|&u| u > 0.0)
            .map(|u| (arm_of(&centre, side), config.arm_stay / (u * u)))
    };
    let search = |side: Side, base: BodyPose, explained| {
        let mut s = arm_search(scorer, config, side, base, explained);
        s.prior = prior(side);
        s
    };
    let wide = |side: Side| options.wide[usize::from(side == Side::Right)];
    let (left, right) = rayon::join(
        || search(Side::Left, base, torso_explained.as_ref()).run(wide(Side::Left)),
        || search(Side::Right, base, torso_explained.as_ref()).run(wide(Side::Right)),
    );
    let mut params = base.params_deg;
    params[0..4].copy_from_slice(&left);
    params[4..8].copy_from_slice(&right);
    let mut torso_explained = torso_explained;
    if let (Some(explained), true) = (&torso_explained, torso_free) {
        let pose = BodyPose {
            placement: base.placement,
            params_deg: params,
        };
        let refined = refine_torso_with_arms(scorer, &pose, explained, config);
        if refined != pose {
            base.placement = refined.placement;
            params = refined.params_deg;
            torso_explained = Some(scorer.torso_explained(&base.placement));
        }
    }
    if let Some(torso) = &torso_explained {
        // Each arm again, with the other arm's voxels explained too.
        for side in Side::BOTH {
            let explained = scorer.explained_for_arm(torso, side, &base.placement, &params);
            let current = BodyPose {
                placement: base.placement,
                params_deg: params,
            };
            let mut s = arm_search(scorer, config, side, current, Some(&explained));
            s.prior = prior(side);
            let mut arm = s.start;
            s.polish(&mut arm);
            params[side.offset()..side.offset() + 4].copy_from_slice(&arm);
        }
        if torso_free {
            let fitted = shoulder::fit_shoulders(
                scorer,
                config,
                BodyPose {
                    placement: base.placement,
                    params_deg: params,
                },
                torso,
            );
            base.placement = fitted.placement;
            params = fitted.params_deg;
        }
    }
    evaluate_with(
        scorer,
        &BodyPose {
            placement: base.placement,
            params_deg: params,
        },
        config,
        torso_explained,
    )
}

/// The ratios and score of a given pose, without searching.
pub fn evaluate(scorer: &FrameScorer<'_>, pose: &BodyPose, config: &FitConfig) -> FitResult {
    let explained =
        (config.criterion == Criterion::TwoSided).then(|| scorer.torso_explained(&pose.placement));
    evaluate_with(scorer, pose, config, explained)
}

/// [`evaluate`] with the torso's voxels at the pose's placement already rasterised
/// ([`FrameScorer::torso_explained`], two-sided criterion only).
fn evaluate_with(
    scorer: &FrameScorer<'_>,
    pose: &BodyPose,
    config: &FitConfig,
    explained: Option<VoxelSet>,
) -> FitResult {
    let ratios = scorer.ratios(&pose.placement, &pose.params_deg);
    let (mut m, mut n) = (0.0, 0.0);
    for part in Part::ALL {
        let count = scorer.sample_count(part) as f64;
        m += ratios[part as usize] * count;
        n += count;
    }
    FitResult {
        placement: pose.placement,
        params_deg: pose.params_deg,
        ratios,
        combined: if n > 0.0 { m / n } else { 0.0 },
        score: match explained {
            Some(e) => scorer.pose_score_with(&pose.placement, &pose.params_deg, e),
            None => scorer.pose_score(&pose.placement, &pose.params_deg),
        },
        low_match: ratios.iter().any(|&r| r < config.threshold),
    }
}

/// The best place to start a frame's search among `candidates` (the prediction, the previous
/// pose, the last good fit...): the torso whose score is highest, then per arm the candidate
/// whose arm scores highest on the voxels that torso leaves unexplained. `None` when
/// `candidates` is empty.
pub fn best_start(
    scorer: &FrameScorer<'_>,
    candidates: &[BodyPose],
    config: &FitConfig,
) -> Option<BodyPose> {
    let first = *candidates.first()?;
    let placement = if scorer.model.torso == TorsoMode::Tracked {
        candidates
            .iter()
            .map(|c| (scorer.torso_score(&c.placement, true), c.placement))
            .fold((f64::NEG_INFINITY, first.placement), |best, c| {
                if c.0 > best.0 { c } else { best }
            })
            .1
    } else {
        first.placement
    };
    let explained =
        (config.criterion == Criterion::TwoSided).then(|| scorer.torso_explained(&placement));
    let mut params = first.params_deg;
    for side in Side::BOTH {
        let o = side.offset();
        let mut best = f64::NEG_INFINITY;
        for c in candidates {
            let base = BodyPose {
                placement,
                params_deg: c.params_deg,
            };
            let s = arm_search(scorer, config, side, base, explained.as_ref());
            let value = s.score(&s.start, true, true, true);
            if value > best {
                best = value;
                params[o..o + 4].copy_from_slice(&c.params_deg[o..o + 4]);
            }
        }
    }
    Some(BodyPose {
        placement,
        params_deg: params,
    })
}
