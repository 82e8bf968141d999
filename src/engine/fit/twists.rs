//! The other twists of a bent arm ([`ArmSearch::other_twists`]): the forearm searched again
//! from twists far from the one found, without the motion prior, and the arms compared with
//! the prior measured in how far the elbow and wrist move ([`joint_prior`]).

use super::ArmSearch;
use crate::engine::memo::Memo;
use crate::engine::pose::{ArmInWorld, ArmSkeleton, arm_in_world};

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

impl ArmSearch<'_, '_> {
    /// With the elbow bent, the twist swings the forearm round the upper arm's axis: a
    /// forearm that went the wrong way round (across the belly instead of beside it, both in
    /// the hull) sits in an optimum of its own that the local search cannot leave, since the
    /// score drops in between. So the forearm is also searched from the twists
    /// [`TWIST_OFFSETS_DEG`] away, and one of those kept when its whole-arm score is
    /// [`TWIST_MARGIN`] higher. Those searches run without the motion prior (their starts
    /// lie 45 deg and more from its centre, which it would pull them back to), and the arms
    /// are compared with the prior measured in how far the elbow and wrist move
    /// ([`Self::score_by_joints`]): where the upper arm's three angles come close to their
    /// convention's singular pose, the twist the arm turns to can lie 50-80 deg from the
    /// prediction while the wrist has moved a few centimetres (the walk 131_01's swinging
    /// right arm with the elbow bent past 100 deg), and the angle prior there held the arm
    /// on the prediction although the true forearm scored higher.
    pub(super) fn other_twists(&self, upper: [f64; 4], found: [f64; 4]) -> [f64; 4] {
        if found[3] < BENT_ELBOW_DEG {
            return found;
        }
        let [lo, hi] = self.limits[2];
        let mut best = found;
        let mut best_score = self.score_by_joints(&found) + TWIST_MARGIN;
        let free = self.without_prior();
        for offset in TWIST_OFFSETS_DEG {
            let twist = (found[2] + offset).clamp(lo, hi);
            if (twist - found[2]).abs() < 0.5 * offset.abs() {
                continue;
            }
            let mut arm = [upper[0], upper[1], twist, found[3]];
            free.search(&mut arm, &[2, 3], (false, true), false);
            free.polish(&mut arm);
            let s = self.score_by_joints(&arm);
            if s > best_score {
                best_score = s;
                best = arm;
            }
        }
        best
    }

    /// The whole arm's score with the motion prior measured in how far the elbow and the
    /// wrist move from where the prior's centre puts them ([`joint_prior`]) instead of in
    /// angles: how the found arm and the other twists' arms are compared.
    fn score_by_joints(&self, arm: &[f64; 4]) -> f64 {
        let prior = self.prior.map_or(0.0, |(centre, per_deg2)| {
            let unit_deg = (self.config.arm_stay / per_deg2).sqrt();
            let at = |a: &[f64; 4]| {
                arm_in_world(
                    &self.scorer.model.skeleton,
                    &self.base.placement,
                    &self.full(a),
                    self.side,
                )
            };
            joint_prior(
                &self.scorer.model.skeleton,
                &at(arm),
                &at(&centre),
                unit_deg,
                self.config.arm_stay,
            )
        });
        self.evidence(arm, true, true, false) - prior
    }

    /// This search with no motion prior, for searching from far starts (its own memo: the
    /// counts do not depend on the prior, but the memo is not shared across searches).
    fn without_prior(&self) -> Self {
        Self {
            prior: None,
            memo: Memo::default(),
            cover_base: self.cover_base.clone(),
            ..*self
        }
    }
}

/// The motion prior of an arm that moved from `centre` to `arm`, measured in how far its
/// elbow and wrist moved: each in units of the angle unit (`unit_deg`, as a rotation about
/// the shoulder) times its reach from the shoulder (upper arm; upper arm and forearm), each
/// costing `arm_stay` per squared unit as an angle does, so that a twist that leaves the
/// joints in place costs nothing. (Half of that, a rigid swing of the arm by one unit
/// costing one unit's worth, lost 87 BAR frames over three renders against 79.)
fn joint_prior(
    skeleton: &ArmSkeleton,
    arm: &ArmInWorld,
    centre: &ArmInWorld,
    unit_deg: f64,
    arm_stay: f64,
) -> f64 {
    let unit = unit_deg.to_radians();
    let reach = [
        skeleton.upper_arm_cm,
        skeleton.upper_arm_cm + skeleton.forearm_cm,
    ];
    let moved = [
        arm.elbow_cm.distance(centre.elbow_cm),
        arm.wrist_cm.distance(centre.wrist_cm),
    ];
    let units2: f64 = moved
        .iter()
        .zip(reach)
        .map(|(d, r)| (d / (unit * r.max(1e-9))).powi(2))
        .sum();
    arm_stay * units2
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::pose::{ArmAngles, PARAM_COUNT, Side, TorsoPlacement};

    fn arm(params: [f64; 4]) -> ArmInWorld {
        let mut all = [0.0; PARAM_COUNT];
        ArmAngles {
            flexion_deg: params[0],
            abduction_deg: params[1],
            twist_deg: params[2],
            elbow_deg: params[3],
        }
        .write_to(&mut all, Side::Left);
        arm_in_world(
            &ArmSkeleton::default(),
            &TorsoPlacement::default(),
            &all,
            Side::Left,
        )
    }

    #[test]
    fn the_joint_prior_charges_the_joints_moves_not_the_angles() {
        let sk = ArmSkeleton::default();
        let (unit, stay) = (6.0, 0.01);
        let centre = arm([20.0, 10.0, 0.0, 90.0]);
        assert_eq!(joint_prior(&sk, &centre, &centre, unit, stay), 0.0);
        // A straight arm's twist moves no joint: free, where the angle prior charges
        // (60 / 6)^2 units.
        let straight = arm([20.0, 10.0, 0.0, 0.0]);
        let twisted = arm([20.0, 10.0, 60.0, 0.0]);
        assert!(joint_prior(&sk, &twisted, &straight, unit, stay) < 1e-12);
        // With the elbow bent the same twist swings the wrist: it costs.
        let bent = arm([20.0, 10.0, 60.0, 90.0]);
        let cost = joint_prior(&sk, &bent, &centre, unit, stay);
        let swing = bent.wrist_cm.distance(centre.wrist_cm);
        let expected =
            stay * (swing / (unit.to_radians() * (sk.upper_arm_cm + sk.forearm_cm))).powi(2);
        assert!((cost - expected).abs() < 1e-9, "{cost} vs {expected}");
        assert!(swing > 20.0, "{swing}");
        // A rigid swing of the whole arm by one unit about the shoulder costs one unit for
        // each joint.
        let straight_down = arm([0.0, 0.0, 0.0, 0.0]);
        let swung = arm([unit, 0.0, 0.0, 0.0]);
        let cost = joint_prior(&sk, &swung, &straight_down, unit, stay);
        // The chord of a one-unit arc (6 deg) is shorter than the arc by theta^2 / 24 of it.
        assert!((cost - 2.0 * stay).abs() < 2e-3 * stay, "{cost}");
    }
}
