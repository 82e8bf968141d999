//! Fitting the arm model to a carved volume near a starting pose (paper Fig. 6).
//!
//! Hierarchical along the tree, per arm: the upper arm's flexion and abduction by its own
//! ratio; then the forearm's twist and elbow by the forearm's ratio; then all 4 together by the
//! arm's pooled ratio (a local polish). Each search is coarse-to-fine over quantised angles
//! (steps halve down to `step_deg`, the paper's quantisation error) within the joint limits.
//! Among equal scores the pose closest to the start wins, so unobservable parameters (twist of
//! a straight arm) stay put instead of wandering. The two arms are fitted in parallel.

use serde::{Deserialize, Serialize};

use super::model::{MatchScorer, Part};
use super::pose::{PARAM_COUNT, Side};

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
}

impl Default for FitConfig {
    /// 1 deg final step: moves a wrist 56 cm from the shoulder by ~1 cm, the voxel size.
    /// The coarse 8 deg step with 4 levels reaches +-30 deg from the start, more than an arm
    /// moves in one frame at 30 fps (900 deg/s). Threshold 0.75: a part lying in its limb is
    /// carved all through (ratio ~1 minus silhouette noise at the rim); one radius off, half
    /// of it leaves the limb.
    fn default() -> Self {
        Self {
            step_deg: 1.0,
            coarse_step_deg: 8.0,
            threshold: 0.75,
            polish_rounds: 2,
        }
    }
}

/// A fitted pose and how well it matches.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FitResult {
    pub params_deg: [f64; PARAM_COUNT],
    /// Per-part ratios in [`Part::ALL`] order.
    pub ratios: [f64; 4],
    /// Matched share of all parts' samples.
    pub combined: f64,
    pub low_match: bool,
}

/// Penalty per squared degree away from the start: breaks ties, never outweighs a voxel.
const STAY_PENALTY: f64 = 1e-7;

struct ArmSearch<'s, 'a> {
    scorer: &'s MatchScorer<'a>,
    side: Side,
    start: [f64; 4],
    limits: [[f64; 2]; 4],
    base: [f64; PARAM_COUNT],
}

impl ArmSearch<'_, '_> {
    fn full(&self, arm: &[f64; 4]) -> [f64; PARAM_COUNT] {
        let mut p = self.base;
        p[self.side.offset()..self.side.offset() + 4].copy_from_slice(arm);
        p
    }

    /// Matched and total samples of this arm's parts (`which`: upper, forearm).
    fn counts(&self, arm: &[f64; 4], upper: bool, fore: bool, coarse: bool) -> (usize, usize) {
        let poses = self
            .scorer
            .model
            .part_poses(&self.scorer.placement, &self.full(arm));
        let (u, f) = match self.side {
            Side::Left => (Part::LeftUpperArm, Part::LeftForearm),
            Side::Right => (Part::RightUpperArm, Part::RightForearm),
        };
        let mut total = (0, 0);
        for (part, on) in [(u, upper), (f, fore)] {
            if on {
                let pose = &poses[part as usize];
                let (m, n) = if coarse {
                    self.scorer.part_counts_coarse(part, pose)
                } else {
                    self.scorer.part_counts(part, pose)
                };
                total.0 += m;
                total.1 += n;
            }
        }
        total
    }

    fn score(&self, arm: &[f64; 4], upper: bool, fore: bool, coarse: bool) -> f64 {
        let (m, n) = self.counts(arm, upper, fore, coarse);
        let ratio = if n == 0 { 0.0 } else { m as f64 / n as f64 };
        let moved: f64 = arm
            .iter()
            .zip(&self.start)
            .map(|(a, s)| (a - s).powi(2))
            .sum();
        ratio - STAY_PENALTY * moved
    }

    /// Coarse-to-fine search over the parameters `dims` (indices into the arm's 4): +-2
    /// steps at the coarsest level, then +-1 step per halving (the optimum lies within one
    /// finer step of the coarser level's best). Levels coarser than twice the final step
    /// score on the coarse sample lattice.
    fn search(
        &self,
        arm: &mut [f64; 4],
        dims: &[usize],
        upper: bool,
        fore: bool,
        config: &FitConfig,
    ) {
        let mut step = config.coarse_step_deg.max(config.step_deg);
        let mut reach = 2.0;
        loop {
            let coarse = step > 2.0 * config.step_deg;
            let centre = *arm;
            let mut best = self.score(arm, upper, fore, coarse);
            let per_dim = 2 * reach as usize + 1;
            let combos = per_dim.pow(dims.len() as u32);
            for combo in 0..combos {
                let mut candidate = centre;
                let mut c = combo;
                for &d in dims {
                    let o = (c % per_dim) as f64 - reach;
                    c /= per_dim;
                    let [lo, hi] = self.limits[d];
                    candidate[d] = (centre[d] + o * step).clamp(lo, hi);
                }
                let s = self.score(&candidate, upper, fore, coarse);
                if s > best {
                    best = s;
                    *arm = candidate;
                }
            }
            if step <= config.step_deg {
                break;
            }
            step = (step / 2.0).max(config.step_deg);
            reach = 1.0;
        }
    }

    /// Coordinate polish of all 4 at the final step with the pooled ratio.
    fn polish(&self, arm: &mut [f64; 4], config: &FitConfig) {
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

    fn run(&self, config: &FitConfig) -> [f64; 4] {
        let mut arm = self.start;
        self.search(&mut arm, &[0, 1], true, false, config);
        self.search(&mut arm, &[2, 3], false, true, config);
        self.polish(&mut arm, config);
        arm
    }
}

/// Fits both arms near `start` (clamped into the limits first).
pub fn fit(scorer: &MatchScorer<'_>, start: &[f64; PARAM_COUNT], config: &FitConfig) -> FitResult {
    let mut base = *start;
    scorer.model.clamp(&mut base);
    let limits = scorer.model.limits_deg.per_arm();
    let arm_start = |side: Side| {
        let o = side.offset();
        [base[o], base[o + 1], base[o + 2], base[o + 3]]
    };
    let search = |side| ArmSearch {
        scorer,
        side,
        start: arm_start(side),
        limits,
        base,
    };
    let (left, right) = rayon::join(
        || search(Side::Left).run(config),
        || search(Side::Right).run(config),
    );
    let mut params = base;
    params[0..4].copy_from_slice(&left);
    params[4..8].copy_from_slice(&right);
    evaluate(scorer, &params, config)
}

/// The ratios of a given pose, without searching.
pub fn evaluate(
    scorer: &MatchScorer<'_>,
    params: &[f64; PARAM_COUNT],
    config: &FitConfig,
) -> FitResult {
    let ratios = scorer.ratios(params);
    let (mut m, mut n) = (0.0, 0.0);
    for part in Part::ALL {
        let count = scorer.sample_count(part) as f64;
        m += ratios[part as usize] * count;
        n += count;
    }
    FitResult {
        params_deg: *params,
        ratios,
        combined: if n > 0.0 { m / n } else { 0.0 },
        low_match: ratios.iter().any(|&r| r < config.threshold),
    }
}
