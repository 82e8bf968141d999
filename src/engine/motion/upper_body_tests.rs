//! Tests of the retargeted upper body: lean, shoulder offsets, head, rest frames (synthetic
//! rigs, and the clips of `../shared/data/mocap/BAR_CLIPS` when present).

use approx::assert_relative_eq;
use glam::DVec3;

use super::joints::{normalized, skeleton_joints};
use super::rest::motion_start;
use super::*;
use crate::engine::bvh::{self, Bvh, tests::shared_data_dir};

/// The clips listed in `../shared/data/mocap/BAR_CLIPS` as (path in `mocap/`, clip). `None`
/// (after printing why) when the data is absent, unless `REQUIRE_DATA_TESTS=1`, which makes
/// that a failure.
pub(crate) fn bar_clips() -> Option<Vec<(String, Bvh)>> {
    let Some(dir) = shared_data_dir() else {
        assert!(
            std::env::var("REQUIRE_DATA_TESTS").as_deref() != Ok("1"),
            "REQUIRE_DATA_TESTS=1 but ../shared/data is absent"
        );
        return None;
    };
    let mocap = dir.join("mocap");
    let list = std::fs::read_to_string(mocap.join("BAR_CLIPS"))
        .unwrap_or_else(|e| panic!("{}: {e}", mocap.display()));
    let clips: Vec<(String, Bvh)> = list
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|name| {
            let bvh = Bvh::load(&mocap.join(name)).unwrap_or_else(|e| panic!("{e}"));
            (name.to_owned(), bvh)
        })
        .collect();
    assert!(!clips.is_empty(), "BAR_CLIPS lists no clip");
    Some(clips)
}

/// A small rig (BVH Y up, facing +Z, left +X; cm): the root turns and leans (channels yaw,
/// forward, minus sideways: `Yrotation Xrotation Zrotation`), the neck nods the head, the
/// left clavicle (`LeftShoulder`) lifts the left shoulder joint (`LeftArm`, 12 cm out).
const HIERARCHY: &str = "HIERARCHY
ROOT Hips
{
OFFSET 0 0 0
CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation
JOINT Spine
{
OFFSET 0 10 0
JOINT Neck
{
OFFSET 0 40 0
CHANNELS 3 Zrotation Xrotation Yrotation
JOINT Head { OFFSET 0 10 0 End Site { OFFSET 0 10 0 } }
}
JOINT LeftShoulder
{
OFFSET 5 35 0
CHANNELS 3 Zrotation Xrotation Yrotation
JOINT LeftArm
{
OFFSET 12 0 0
JOINT LeftForeArm { OFFSET 0 -30 0 JOINT LeftHand { OFFSET 0 -26 0 } }
}
}
JOINT RightShoulder
{
OFFSET -5 35 0
JOINT RightArm
{
OFFSET -12 0 0
JOINT RightForeArm { OFFSET 0 -30 0 JOINT RightHand { OFFSET 0 -26 0 } }
}
}
}
}
";

/// One frame of [`HIERARCHY`]: hips position (cm), yaw, forward and left lean, neck nod
/// forward, left clavicle lift (deg).
#[derive(Clone, Copy, Default)]
struct Pose {
    hips: [f64; 3],
    yaw: f64,
    forward: f64,
    left: f64,
    nod: f64,
    clavicle: f64,
}

fn rig(poses: &[Pose]) -> Bvh {
    let mut text = format!(
        "{HIERARCHY}MOTION\nFrames: {}\nFrame Time: 0.04\n",
        poses.len()
    );
    for p in poses {
        let [x, y, z] = p.hips;
        let (yaw, fwd, left, nod, clav) = (p.yaw, p.forward, p.left, p.nod, p.clavicle);
        // Hips; neck (Z X Y); left clavicle (Z X Y).
        text.push_str(&format!(
            "{x} {y} {z} {yaw} {fwd} {} 0 {nod} 0 {clav} 0 0\n",
            -left
        ));
    }
    bvh::parse(&text).unwrap()
}

#[test]
fn a_clip_with_a_known_lean_gives_that_lean() {
    let poses = [
        Pose::default(),
        Pose {
            forward: 30.0,
            hips: [0.0, 0.0, 50.0],
            ..Pose::default()
        },
        Pose {
            left: 20.0,
            hips: [20.0, -10.0, 0.0],
            ..Pose::default()
        },
        Pose {
            yaw: 40.0,
            forward: 25.0,
            ..Pose::default()
        },
    ];
    let bvh = rig(&poses);
    let fixed = retarget_bvh(&bvh, 25.0, None, RootMode::Fixed).unwrap();
    for mode in [RootMode::Yaw, RootMode::Full] {
        let clip = retarget_bvh(&bvh, 25.0, None, mode).unwrap();
        assert_eq!(clip.frames.len(), poses.len());
        for (f, pose) in clip.frames.iter().zip(&poses) {
            let p = f.placement;
            assert_relative_eq!(p.yaw_deg, pose.yaw, epsilon = 1e-9);
            assert_relative_eq!(p.lean_forward_deg, pose.forward, epsilon = 1e-9);
            assert_relative_eq!(p.lean_side_deg, pose.left, epsilon = 1e-9);
            // The arms hang in the torso frame whatever it does: the angles of the upright
            // first frame.
            for (a, b) in f.params_deg.iter().zip(&clip.frames[0].params_deg) {
                assert_relative_eq!(a, b, epsilon = 1e-9);
            }
        }
    }
    // Full: the hips' path (cm, the rig's unit) with its horizontal range centred: forward
    // 0..50 (studio X), left 0..20 (studio Y); heights relative to the first frame.
    let clip = retarget_bvh(&bvh, 25.0, None, RootMode::Full).unwrap();
    let at = |k: usize| DVec3::from(clip.frames[k].placement.position_cm);
    assert_relative_eq!(at(0), DVec3::new(-25.0, -10.0, 0.0), epsilon = 1e-9);
    assert_relative_eq!(at(1), DVec3::new(25.0, -10.0, 0.0), epsilon = 1e-9);
    assert_relative_eq!(at(2), DVec3::new(-25.0, 10.0, -10.0), epsilon = 1e-9);
    // Fixed: the paper's person.
    for f in &fixed.frames {
        assert_eq!(f.placement, TorsoPlacement::default());
        assert_eq!(f.head_dir_in_torso, HEAD_UPRIGHT);
    }
}

#[test]
fn shoulder_offsets_follow_the_clavicle_are_bounded_and_zero_when_fixed() {
    let lift = |clavicle| Pose {
        clavicle,
        ..Pose::default()
    };
    let bvh = rig(&[lift(0.0), lift(20.0), lift(0.0), lift(20.0)]);
    let clip = retarget_bvh(&bvh, 25.0, None, RootMode::Yaw).unwrap();
    let offset =
        |k: usize, side: usize| DVec3::from(clip.frames[k].placement.shoulder_offset_cm[side]);
    // The 12 cm clavicle turned by 20 deg lifts the shoulder joint by 12 sin 20 and pulls
    // it in by 12 (1 - cos 20); the rig's upper arm is the studio's 30 cm, so no scaling.
    let lifted = offset(1, 0) - offset(0, 0);
    let t = 20f64.to_radians();
    assert_relative_eq!(
        lifted,
        DVec3::new(0.0, -12.0 * (1.0 - t.cos()), 12.0 * t.sin()),
        epsilon = 1e-9
    );
    // Relative to the clip's mean: the two poses sit symmetrically about it.
    assert_relative_eq!(offset(0, 0) + offset(1, 0), DVec3::ZERO, epsilon = 1e-9);
    for k in 0..4 {
        assert_relative_eq!(offset(k, 1), DVec3::ZERO, epsilon = 1e-9);
    }
    // A clavicle turned straight up would lift the shoulder 12 cm: clamped.
    let bvh = rig(&[lift(0.0), lift(0.0), lift(0.0), lift(90.0)]);
    for mode in [RootMode::Yaw, RootMode::Full] {
        let clip = retarget_bvh(&bvh, 25.0, None, mode).unwrap();
        let highest = clip.frames[3].placement.shoulder_offset_cm[0];
        assert_relative_eq!(highest[2], SHOULDER_OFFSET_LIMIT_CM, epsilon = 1e-12);
        for f in &clip.frames {
            for o in f.placement.shoulder_offset_cm.iter().flatten() {
                assert!(o.abs() <= SHOULDER_OFFSET_LIMIT_CM, "{o}");
            }
        }
    }
    let fixed = retarget_bvh(&bvh, 25.0, None, RootMode::Fixed).unwrap();
    for f in &fixed.frames {
        assert_eq!(f.placement.shoulder_offset_cm, [[0.0; 3]; 2]);
    }
}

#[test]
fn the_head_nods_with_the_neck() {
    let nod = |nod| Pose {
        nod,
        ..Pose::default()
    };
    let bvh = rig(&[nod(0.0), nod(30.0), nod(-20.0), nod(80.0)]);
    let clip = retarget_bvh(&bvh, 25.0, None, RootMode::Yaw).unwrap();
    let dir = |k: usize| DVec3::from(clip.frames[k].head_dir_in_torso);
    assert_relative_eq!(dir(0), DVec3::Z, epsilon = 1e-9);
    let t = 30f64.to_radians();
    assert_relative_eq!(dir(1), DVec3::new(t.sin(), 0.0, t.cos()), epsilon = 1e-9);
    assert!(dir(2).x < 0.0, "a nod back tips the head back: {}", dir(2));
    // 80 deg forward is beyond the neck's range: clamped to the largest tilt.
    assert_relative_eq!(
        dir(3).angle_between(DVec3::Z),
        MAX_HEAD_TILT_DEG.to_radians(),
        epsilon = 1e-9
    );
    assert!(dir(3).x > 0.0);
    // No head joint: the head stays upright on the torso.
    let headless = bvh::parse(&format!(
        "{}MOTION\nFrames: 1\nFrame Time: 0.04\n0 0 0 0 0 0 0 30 0 0 0 0\n",
        HIERARCHY.replace("JOINT Head", "JOINT Top")
    ))
    .unwrap();
    let clip = retarget_bvh(&headless, 25.0, None, RootMode::Yaw).unwrap();
    assert_eq!(clip.frames[0].head_dir_in_torso, HEAD_UPRIGHT);
}

#[test]
fn a_rest_frame_before_the_motion_is_skipped() {
    // Frame 0 turned round with the clavicle up (a pose unlike the motion), then a slow
    // lean of 1 deg per frame.
    let mut poses = vec![Pose {
        yaw: 180.0,
        clavicle: 90.0,
        ..Pose::default()
    }];
    poses.extend((0..10).map(|k| Pose {
        forward: f64::from(k),
        ..Pose::default()
    }));
    let bvh = rig(&poses);
    let joints = skeleton_joints(&bvh).unwrap();
    assert_eq!(motion_start(&bvh, &joints), 1);
    let clip = retarget_bvh(&bvh, 25.0, None, RootMode::Yaw).unwrap();
    assert_eq!(clip.frames.len(), 10);
    assert_relative_eq!(
        clip.frames[0].placement.lean_forward_deg,
        0.0,
        epsilon = 1e-9
    );
    assert_relative_eq!(
        clip.frames[9].placement.lean_forward_deg,
        9.0,
        epsilon = 1e-9
    );
    // The same motion without that frame keeps its first frame.
    let bvh = rig(&poses[1..]);
    assert_eq!(motion_start(&bvh, &skeleton_joints(&bvh).unwrap()), 0);
    // The BAR clips: the cgspeed conversions begin with a rest frame, the others do not.
    let Some(clips) = bar_clips() else { return };
    for (name, bvh) in &clips {
        let start = motion_start(bvh, &skeleton_joints(bvh).unwrap());
        let expected = usize::from(name.starts_with("cmu_cgspeed/"));
        assert_eq!(start, expected, "{name}");
    }
}

#[test]
fn names_with_rig_prefixes_are_found() {
    assert_eq!(normalized("CC_Base_L_Upperarm"), "lupperarm");
    assert_eq!(normalized("mixamorig:LeftArm"), "leftarm");
    assert_eq!(normalized("Bip01 L UpperArm"), "lupperarm");
    assert_eq!(normalized("CC_Base"), "ccbase");
    let Some(clips) = bar_clips() else { return };
    for (name, bvh) in &clips {
        let joints = skeleton_joints(bvh).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(joints.head.is_some(), "{name}: no head joint found");
        for mode in [RootMode::Fixed, RootMode::Yaw, RootMode::Full] {
            let clip =
                retarget_bvh(bvh, 30.0, None, mode).unwrap_or_else(|e| panic!("{name}: {e}"));
            for f in &clip.frames {
                for o in f.placement.shoulder_offset_cm.iter().flatten() {
                    assert!(o.abs() <= SHOULDER_OFFSET_LIMIT_CM, "{name}: {o}");
                }
                let tilt = DVec3::from(f.head_dir_in_torso).angle_between(DVec3::Z);
                assert!(tilt <= MAX_HEAD_TILT_DEG.to_radians() + 1e-9, "{name}");
            }
        }
    }
}
