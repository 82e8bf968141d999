//! The global search of one arm: every pose of a coarse lattice over the whole range of the
//! joint limits, scored on the voxels nothing else explains, the best few distinct ones
//! refined by the local search. Used for the automatic first pose and to re-acquire an arm
//! the tracker has lost (see the [parent module](super)).
//!
//! The lattice steps `global_step_deg` (15 deg: the elbow moves 8 cm, the wrist up to 15 cm,
//! so a lattice pose half a step off still overlaps the true limb, forearm included, and the
//! local search takes over) over flexion, abduction and the elbow, and 1.5 times that over the twist
//! (which moves only the forearm, and only when the elbow is bent); a straight elbow has one
//! twist. That is about 30 000 poses per arm on the coarse sample lattice, most of them skipped
//! with their upper arm (`PRUNE_UPPER_SCORE`).

use glam::DVec3;

use super::{ArmSearch, FitConfig, arm_search};
use crate::engine::pose::{BodyPose, Side, arm_in_world};
use crate::engine::score::FrameScorer;
use crate::engine::voxel::VoxelSet;

/// Lattice poses whose elbow and wrist both lie within this of a better one's are the same
/// candidate (cm): a quarter of the upper arm.
const DISTINCT_CM: f64 = 8.0;

/// Upper-arm lattice poses scoring under this (per sample) are not searched further: more
/// of the upper arm lies outside the hull than in voxels nothing else explains. A true arm's
/// upper arm half a lattice step off still lies mostly in its limb (its elbow end a few
/// centimetres out), well above this.
const PRUNE_UPPER_SCORE: f64 = -0.25;

/// One arm pose the global search found, with its score (the two-sided arm score per
/// sample, fine lattice).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmCandidate {
    pub arm_deg: [f64; 4],
    pub score: f64,
}

/// Values from `lo` to `hi` (both included) about `step` apart.
fn lattice(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    if hi <= lo {
        return vec![lo];
    }
    let n = ((hi - lo) / step).ceil().max(1.0) as usize;
    (0..=n)
        .map(|i| lo + (hi - lo) * i as f64 / n as f64)
        .collect()
}

impl ArmSearch<'_, '_> {
    /// Elbow and wrist of an arm pose (world cm).
    fn joints(&self, arm: &[f64; 4]) -> (DVec3, DVec3) {
        let a = arm_in_world(
            &self.scorer.model.skeleton,
            &self.base.placement,
            &self.full(arm),
            self.side,
        );
        (a.elbow_cm, a.wrist_cm)
    }

    /// The `keep` best distinct poses of the coarse lattice, best first.
    fn lattice_best(&self, keep: usize) -> Vec<([f64; 4], f64)> {
        let step = self.config.global_step_deg.max(self.config.step_deg);
        let [flex, abd, twist, elbow] = self.limits;
        let flexions = lattice(flex[0], flex[1], step);
        let abductions = lattice(abd[0], abd[1], step);
        let twists = lattice(twist[0], twist[1], 1.5 * step);
        let elbows = lattice(elbow[0], elbow[1], step);
        let mut scored: Vec<([f64; 4], f64)> = Vec::new();
        for &f in &flexions {
            for &a in &abductions {
                // An upper arm mostly in the air cannot be the arm: skip its forearms.
                if self.score(&[f, a, 0.0, 0.0], true, false, true) < PRUNE_UPPER_SCORE {
                    continue;
                }
                for &e in &elbows {
                    let straight = e.abs() < 0.5 * step;
                    for &t in &twists {
                        let arm = [f, a, if straight { 0.0 } else { t }, e];
                        scored.push((arm, self.score(&arm, true, true, true)));
                        if straight {
                            break;
                        }
                    }
                }
            }
        }
        scored.sort_by(|x, y| y.1.total_cmp(&x.1));
        let mut best: Vec<([f64; 4], f64, (DVec3, DVec3))> = Vec::new();
        for (arm, score) in scored {
            let joints = self.joints(&arm);
            let same = best.iter().any(|(_, _, (e, w))| {
                e.distance(joints.0) < DISTINCT_CM && w.distance(joints.1) < DISTINCT_CM
            });
            if !same {
                best.push((arm, score, joints));
                if best.len() >= keep {
                    break;
                }
            }
        }
        best.into_iter().map(|(a, s, _)| (a, s)).collect()
    }
}

/// The global search of one arm of `base` against the target voxels `explained` leaves
/// unexplained: the best `config.global_candidates` distinct lattice poses, each refined
/// locally, best first (by the fine two-sided arm score).
pub fn search_arm(
    scorer: &FrameScorer<'_>,
    config: &FitConfig,
    side: Side,
    base: &BodyPose,
    explained: Option<&VoxelSet>,
) -> Vec<ArmCandidate> {
    let s = arm_search(scorer, config, side, *base, explained);
    let mut found: Vec<ArmCandidate> = s
        .lattice_best(config.global_candidates.max(1))
        .into_iter()
        .map(|(start, _)| {
            let mut local = arm_search(scorer, config, side, *base, explained);
            local.start = start;
            let arm = local.run(false);
            ArmCandidate {
                arm_deg: arm,
                score: local.score(&arm, true, true, false),
            }
        })
        .collect();
    found.sort_by(|x, y| y.score.total_cmp(&x.score));
    found
}

/// One arm's fine two-sided scores (per sample, in `[-miss_weight, 1]`) against the target
/// voxels `explained` leaves unexplained: each part's, the forearm's without its upper arm's
/// volume, and the pooled one the search maximises.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmScores {
    pub upper: f64,
    pub fore: f64,
    pub pooled: f64,
}

impl ArmScores {
    /// The arm's confidence: its worse part (each part must lie in its own limb).
    pub fn confidence(&self) -> f64 {
        self.upper.min(self.fore)
    }
}

/// [`ArmScores`] of one arm of `pose`.
pub fn arm_scores(
    scorer: &FrameScorer<'_>,
    config: &FitConfig,
    side: Side,
    pose: &BodyPose,
    explained: Option<&VoxelSet>,
) -> ArmScores {
    let s = arm_search(scorer, config, side, *pose, explained);
    let upper = s.counts(&s.start, true, false, false).0;
    let fore = s.counts(&s.start, false, true, false).0;
    let mut both = upper;
    both.add(fore);
    let w = &config.weights;
    ArmScores {
        upper: upper.two_sided(w),
        fore: fore.two_sided(w),
        pooled: both.two_sided(w),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lattice_spans_the_range_with_both_ends() {
        let l = lattice(-60.0, 100.0, 20.0);
        assert_eq!(l.len(), 9);
        assert_eq!(l[0], -60.0);
        assert_eq!(*l.last().unwrap(), 100.0);
        assert_eq!(lattice(0.0, 150.0, 20.0).len(), 9);
        assert_eq!(lattice(5.0, 5.0, 20.0), vec![5.0]);
    }
}
