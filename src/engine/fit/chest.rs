//! The trunk's yaw measured from the hull's shape: a chest is about 1.6 times wider than deep,
//! so the principal axes of its cross-section give the shoulder line (up to a half turn),
//! where the model's trunk, which sits inside the body with room to turn, barely feels a
//! turn of 10 or 20 degrees. Only the trunk's *core* counts (voxels deeper in the hull than
//! an arm is thick), so arms beside or in front of the chest do not pull the axes.

use glam::DVec3;

use crate::engine::pose::TorsoPlacement;
use crate::engine::score::FrameScorer;

/// The model sits about this far inside the body ([`crate::engine::score`]); an arm's
/// cross-section in the hull is its model radius plus this.
const MODEL_INSIDE_CM: f64 = 2.0;
/// The chest band the axes are measured in, in the torso frame: from below the ribs to the
/// top of the trunk (cm above the waist).
const BAND_Z_CM: [f64; 2] = [10.0, 38.0];
/// How far from the trunk's outline (in the torso frame) core voxels still count: the torso
/// may be this far from where the search starts.
const BAND_MARGIN_CM: f64 = 10.0;
/// Core cross-sections rounder than this (the ratio of their principal axes) give no yaw: a
/// chest's core is 2 to 3 times wider than deep, arms crossed in front of it make it rounder.
pub const MIN_ELONGATION: f64 = 1.5;
/// Fewest core voxels the axes need.
const MIN_CORE_VOXELS: usize = 30;

/// The chest's axes near a placement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChestAxis {
    /// The placement turned about its own up axis until the model's shoulder line lies along
    /// the chest's long axis (the smaller of the two turns that do).
    pub placement: TorsoPlacement,
    /// That turn (deg, within +-90).
    pub turn_deg: f64,
    /// Long axis over short axis of the core's cross-section.
    pub elongation: f64,
    pub voxels: usize,
}

/// The erosions a voxel must survive to be deeper in the hull than any arm is thick.
pub fn core_depth(scorer: &FrameScorer<'_>) -> u16 {
    let m = scorer.model;
    let radius = m
        .upper_arm_radii_cm
        .iter()
        .chain(&m.forearm_radii_cm)
        .fold(0.0f64, |a, &b| a.max(b))
        + MODEL_INSIDE_CM;
    (radius / scorer.grid.voxel_cm).ceil() as u16 + 1
}

/// The chest's axes around `near` (its yaw and lean frame the band), from the hull's depths
/// ([`FrameScorer::depths_up_to`] with at least [`core_depth`]). `None` when the core there is
/// too small or too round to tell.
pub fn chest_axis(
    scorer: &FrameScorer<'_>,
    depths: &[u16],
    near: &TorsoPlacement,
) -> Option<ChestAxis> {
    let min_depth = core_depth(scorer);
    let trunk = &scorer.model.body.trunk;
    let torso_from_world = near.world_from_torso_rotation().transpose();
    let origin = DVec3::from(near.position_cm);
    let [rx, ry] = trunk.radii_cm;
    let [cx, cy] = trunk.center_xy_cm;
    let (mut n, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0usize, 0.0, 0.0, 0.0, 0.0, 0.0);
    for (&v, &d) in scorer.occupied().iter().zip(depths) {
        if d < min_depth {
            continue;
        }
        let p = torso_from_world * (scorer.grid.center_of_index(v as usize) - origin);
        if p.z < BAND_Z_CM[0]
            || p.z > BAND_Z_CM[1]
            || (p.x - cx).abs() > rx + BAND_MARGIN_CM
            || (p.y - cy).abs() > ry + BAND_MARGIN_CM
        {
            continue;
        }
        n += 1;
        sx += p.x;
        sy += p.y;
        sxx += p.x * p.x;
        syy += p.y * p.y;
        sxy += p.x * p.y;
    }
    if n < MIN_CORE_VOXELS {
        return None;
    }
    let k = n as f64;
    let (mx, my) = (sx / k, sy / k);
    let (cxx, cyy, cxy) = (sxx / k - mx * mx, syy / k - my * my, sxy / k - mx * my);
    let half_trace = 0.5 * (cxx + cyy);
    let det = cxx * cyy - cxy * cxy;
    let root = (half_trace * half_trace - det).max(0.0).sqrt();
    let (major, minor) = (half_trace + root, (half_trace - root).max(1e-12));
    let elongation = (major / minor).sqrt();
    if elongation < MIN_ELONGATION {
        return None;
    }
    // The long axis's angle from the torso's +X; the shoulder line is the torso's +Y.
    let angle = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
    let mut turn = angle.to_degrees() - 90.0;
    // The long axis has no sign: the turn within a quarter turn of 0.
    turn -= 180.0 * (turn / 180.0).round();
    // About the torso's own up axis: for a torso bent over, a turn of the world yaw would
    // also tip it sideways.
    let rotation =
        near.world_from_torso_rotation() * glam::DMat3::from_rotation_z(turn.to_radians());
    let placement = TorsoPlacement {
        shoulder_offset_cm: near.shoulder_offset_cm,
        ..TorsoPlacement::from_rotation(near.position_cm, rotation, near.yaw_deg)
    };
    Some(ChestAxis {
        placement,
        turn_deg: turn,
        elongation,
        voxels: n,
    })
}
