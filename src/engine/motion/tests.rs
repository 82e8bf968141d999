//! Tests of the procedural gestures and of retargeting (CMU clips when present).

use approx::assert_relative_eq;

use super::joints::skeleton_joints;
use super::rest::motion_start;
use super::retarget::{source_frame, torso_view};
use super::*;
use crate::engine::bvh::{self, tests::cmu_clips};
use crate::engine::pose::{self, ArmAngles, ArmSkeleton, DEFAULT_LIMITS_DEG, Side};

/// Realistic upper bound of arm angular speed.
const MAX_SPEED_DEG_S: f64 = 300.0;

fn at_limit(a: &ArmAngles) -> bool {
    let l = DEFAULT_LIMITS_DEG;
    let values = [a.flexion_deg, a.abduction_deg, a.twist_deg, a.elbow_deg];
    values
        .iter()
        .zip(l)
        .any(|(&v, [lo, hi])| v <= lo || v >= hi)
}

fn within_limits(params: &[f64; PARAM_COUNT]) -> bool {
    Side::BOTH.into_iter().all(|side| {
        let a = ArmAngles::from_params(params, side);
        a.clamped() == a
    })
}

#[test]
fn procedural_clip_is_within_limits_and_smooth() {
    for seed in 0..20 {
        let clip = procedural(DEFAULT_FRAMES, DEFAULT_FPS, seed);
        assert_eq!(clip.frames.len(), DEFAULT_FRAMES);
        for frame in &clip.frames {
            assert!(
                within_limits(&frame.params_deg),
                "seed {seed}: {:?}",
                frame.params_deg
            );
            for side in Side::BOTH {
                let abduction = ArmAngles::from_params(&frame.params_deg, side).abduction_deg;
                assert!(
                    (abduction - 90.0).abs() >= 10.0,
                    "seed {seed}: abduction {abduction}"
                );
            }
            assert_eq!(frame.placement, TorsoPlacement::default());
        }
        // Per-frame change bounded by the realistic speed over one frame interval.
        for pair in clip.frames.windows(2) {
            for i in 0..PARAM_COUNT {
                let step = (pair[1].params_deg[i] - pair[0].params_deg[i]).abs();
                assert!(
                    step <= MAX_SPEED_DEG_S / clip.fps,
                    "seed {seed}, param {i}: {step} deg in one frame"
                );
            }
        }
    }
}

#[test]
fn procedural_clip_is_deterministic_per_seed() {
    assert_eq!(procedural(90, 30.0, 3), procedural(90, 30.0, 3));
    assert_ne!(procedural(90, 30.0, 3), procedural(90, 30.0, 4));
    assert_eq!(procedural(0, 30.0, 3).frames.len(), 0);
    assert_eq!(procedural(10, f64::NAN, 3).fps, DEFAULT_FPS);
    assert_eq!(procedural(10, 1e-300, 3).fps, DEFAULT_FPS);
}

#[test]
fn default_clip_moves_both_arms_bends_elbows_and_crosses() {
    let skeleton = ArmSkeleton::default();
    // Chest half depth (11 cm) plus a forearm radius (3 cm): a wrist beyond this is in
    // front of the torso.
    let in_front_cm = 14.0;
    for seed in 0..20 {
        let clip = procedural(DEFAULT_FRAMES, DEFAULT_FPS, seed);
        for side in Side::BOTH {
            let o = side.offset();
            let flexions = clip.frames.iter().map(|f| f.params_deg[o]);
            let range =
                flexions.clone().fold(f64::MIN, f64::max) - flexions.fold(f64::MAX, f64::min);
            assert!(
                range > 30.0,
                "seed {seed}: the {} arm hardly moves",
                side.name()
            );
            let crossed = clip.frames.iter().any(|f| {
                let arm = pose::arm_in_world(&skeleton, &f.placement, &f.params_deg, side);
                side.mirror() * arm.wrist_cm.y < 0.0 && arm.wrist_cm.x > in_front_cm
            });
            assert!(
                crossed,
                "seed {seed}: the {} forearm never crosses in front",
                side.name()
            );
        }
    }
    // Every gesture has frames with an elbow bent by more than 20 deg (twist is only
    // observable then), in the default clip and in the later cycles of a long one.
    for clip in [
        procedural(DEFAULT_FRAMES, DEFAULT_FPS, 1),
        procedural(600, DEFAULT_FPS, 1),
    ] {
        for gesture in Gesture::SEQUENCE {
            let bent = clip
                .frames
                .iter()
                .filter(|f| f.gesture == gesture.name())
                .any(|f| f.params_deg[3] > 20.0 || f.params_deg[7] > 20.0);
            assert!(bent, "{}", gesture.name());
        }
    }
}

/// Frame ranges `(gesture, first, last)` in the order they play.
fn gesture_runs(clip: &MotionClip) -> Vec<(&str, usize, usize)> {
    let mut runs: Vec<(&str, usize, usize)> = Vec::new();
    for (k, frame) in clip.frames.iter().enumerate() {
        match runs.last_mut() {
            Some((name, _, last)) if *name == frame.gesture => *last = k,
            _ => runs.push((&frame.gesture, k, k)),
        }
    }
    runs
}

#[test]
fn default_clip_plays_all_five_gestures_in_turn() {
    // A third of a second (10 frames at 30 fps): about the shortest a deliberate gesture
    // lasts; less would be a glimpse of one at the clip's end.
    let min_frames = (DEFAULT_FPS / 3.0) as usize;
    for seed in 0..20 {
        let clip = procedural(DEFAULT_FRAMES, DEFAULT_FPS, seed);
        let runs = gesture_runs(&clip);
        if seed == 0 {
            println!("seed 0: {runs:?}");
        }
        // The whole cycle, then perhaps the start of the next one.
        let names: Vec<&str> = runs.iter().map(|r| r.0).collect();
        let expected: Vec<&str> = Gesture::SEQUENCE.iter().map(|g| g.name()).collect();
        assert!(names.len() >= expected.len(), "seed {seed}: {names:?}");
        assert_eq!(names[..expected.len()], expected, "seed {seed}");
        for &(name, first, last) in &runs[..expected.len()] {
            assert!(
                last + 1 - first >= min_frames,
                "seed {seed}: {name} only in frames {first}..={last}"
            );
        }
    }
    // Longer clips cycle: the second cycle starts with the first gesture again.
    let long = procedural(2 * DEFAULT_FRAMES, DEFAULT_FPS, 0);
    let names: Vec<&str> = gesture_runs(&long).iter().map(|r| r.0).collect();
    assert!(names.len() > Gesture::SEQUENCE.len(), "{names:?}");
    assert_eq!(names[Gesture::SEQUENCE.len()], Gesture::SEQUENCE[0].name());
}

#[test]
fn procedural_arms_never_pass_through_the_torso() {
    let skeleton = ArmSkeleton::default();
    // The chest as a box about the torso axis: 11 cm half depth, 15 cm half width (the
    // shoulder joints are 19 cm out), from the waist to the shoulders.
    let inside =
        |p: glam::DVec3| p.x.abs() < 11.0 && p.y.abs() < 15.0 && (0.0..46.0).contains(&p.z);
    for seed in 0..10 {
        let clip = procedural(4 * DEFAULT_FRAMES, DEFAULT_FPS, seed);
        for (k, f) in clip.frames.iter().enumerate() {
            for side in Side::BOTH {
                let arm = pose::arm_in_world(&skeleton, &f.placement, &f.params_deg, side);
                let mid_forearm = (arm.elbow_cm + arm.wrist_cm) * 0.5;
                assert!(
                    ![arm.elbow_cm, mid_forearm, arm.wrist_cm]
                        .into_iter()
                        .any(inside),
                    "seed {seed} frame {k} ({}): the {} arm is inside the chest",
                    f.gesture,
                    side.name()
                );
            }
        }
    }
}

#[test]
fn retargeted_cmu_clips_reproduce_the_arm_directions() {
    let Some(clips) = cmu_clips() else { return };
    let skeleton = ArmSkeleton::default();
    for (name, bvh) in &clips {
        let fps = 30.0;
        let clip = retarget_bvh(bvh, fps, None, RootMode::Fixed).unwrap();
        // Whole frames of the clip's duration: within rounding.
        let expected = bvh.duration_secs() * fps;
        assert!(
            (clip.frames.len() as f64 - expected).abs() <= 0.5,
            "{name}: {} vs {expected}",
            clip.frames.len()
        );
        let joints = skeleton_joints(bvh).unwrap();
        let start = motion_start(bvh, &joints);
        let (mut checked, mut total) = (0, 0);
        for (k, frame) in clip.frames.iter().enumerate() {
            assert!(within_limits(&frame.params_deg), "{name} frame {k}");
            let view = torso_view(bvh, &joints, source_frame(bvh, start, k, fps)).unwrap();
            for (i, side) in Side::BOTH.into_iter().enumerate() {
                let angles = ArmAngles::from_params(&frame.params_deg, side);
                assert!((0.0..=150.0).contains(&angles.elbow_deg));
                total += 1;
                if at_limit(&angles) {
                    continue;
                }
                checked += 1;
                let arm = pose::arm_in_world(&skeleton, &frame.placement, &frame.params_deg, side);
                let (upper, fore) = view.arm_dirs[i];
                // The inverse is exact (rounding only), except that with the elbow within
                // 5 deg of straight the twist is carried over, which moves the forearm by at
                // most twice the elbow angle.
                let tolerance = if angles.elbow_deg >= 5.0 {
                    1e-6
                } else {
                    2.0 * angles.elbow_deg.to_radians() + 1e-6
                };
                let upper_err = (arm.elbow_cm - arm.shoulder_cm).angle_between(upper);
                let fore_err = (arm.wrist_cm - arm.elbow_cm).angle_between(fore);
                assert!(
                    upper_err < 1e-6,
                    "{name} frame {k} {}: upper arm off by {upper_err} rad",
                    side.name()
                );
                assert!(
                    fore_err < tolerance,
                    "{name} frame {k} {}: forearm off by {fore_err} rad",
                    side.name()
                );
            }
        }
        println!(
            "{name}: {} frames, {checked} of {total} arm poses within the limits",
            clip.frames.len()
        );
        assert!(
            checked * 2 > total,
            "{name}: most poses should be within the limits"
        );
    }
}

#[test]
fn cmu_torso_faces_where_the_feet_point() {
    let Some(clips) = cmu_clips() else { return };
    for (name, bvh) in &clips {
        let joints = skeleton_joints(bvh).unwrap();
        let p = bvh.global_positions(0);
        let (ankle, toe) = (
            bvh.joint_index("LeftAnkle").unwrap(),
            bvh.joint_index("LeftToe").unwrap(),
        );
        let view = torso_view(bvh, &joints, 0).unwrap();
        let foot = (p[toe] - p[ankle]).try_normalize().unwrap();
        // Feet point forward give or take the toe-out angle (about 10-20 deg).
        assert!(
            view.bvh_from_torso.x_axis.dot(foot) > 45f64.to_radians().cos(),
            "{name}"
        );
        let m = view.bvh_from_torso;
        assert_relative_eq!(m.determinant(), 1.0, epsilon = 1e-12);
    }
}

#[test]
fn full_root_mode_follows_the_walk_in_centimetres() {
    let Some(clips) = cmu_clips() else { return };
    let (name, walk) = &clips[0];
    let clip = retarget_bvh(walk, 30.0, None, RootMode::Full).unwrap();
    let first = clip.frames[0].placement.position_cm;
    let last = clip.frames[clip.frames.len() - 1].placement.position_cm;
    let walked = [last[0] - first[0], last[1] - first[1], last[2] - first[2]];
    // A walk of several steps (each about 60-80 cm) mostly straight ahead moves the hips
    // forward by metres and sideways by far less; the path is centred on the origin.
    assert!(walked[0] > 100.0, "{name}: walked {walked:?} cm");
    assert!(
        walked[1].abs() < 0.5 * walked[0],
        "{name}: walked {walked:?} cm"
    );
    for axis in 0..2 {
        let values = clip.frames.iter().map(|f| f.placement.position_cm[axis]);
        let lo = values.clone().fold(f64::INFINITY, f64::min);
        let hi = values.fold(f64::NEG_INFINITY, f64::max);
        assert_relative_eq!(lo + hi, 0.0, epsilon = 1e-9);
    }
    // A dip lowers the hips by less than a leg length; once stopped they stand as high as
    // at the start, give or take the few centimetres of a stance.
    assert_eq!(first[2], 0.0);
    for f in &clip.frames {
        let p = f.placement.position_cm;
        assert!(p[2] > -60.0 && p[2] < 20.0, "{name}: hips moved {p:?} cm");
    }
    assert!(
        walked[2].abs() < 10.0,
        "{name}: hips end {walked:?} cm from the start"
    );
    for mode in [RootMode::Yaw, RootMode::Full] {
        for (name, bvh) in &clips {
            let clip = retarget_bvh(bvh, 30.0, Some(100), mode).unwrap();
            assert_eq!(clip.frames.len(), 100);
            assert_relative_eq!(clip.frames[0].placement.yaw_deg, 0.0, epsilon = 1e-9);
            // No 360 jumps: no person turns by 90 deg within a thirtieth of a second.
            for pair in clip.frames.windows(2) {
                let turn = pair[1].placement.yaw_deg - pair[0].placement.yaw_deg;
                assert!(turn.abs() < 90.0, "{name}: yaw jumps by {turn}");
            }
        }
    }
}

/// A T-less rig with Mixamo names: `LeftShoulder` is the clavicle, the left forearm is
/// turned -90 about X (the BVH's X is the person's left, Z the front, Y up).
const MIXAMO_LIKE: &str = "HIERARCHY
ROOT mixamorig:Hips
{
OFFSET 0 0 0
CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
JOINT mixamorig:Spine
{
OFFSET 0 10 0
JOINT mixamorig:Neck { OFFSET 0 40 0 End Site { OFFSET 0 10 0 } }
JOINT mixamorig:LeftShoulder
{
OFFSET 5 35 0
JOINT mixamorig:LeftArm
{
OFFSET 12 0 0
JOINT mixamorig:LeftForeArm
{
OFFSET 0 -30 0
CHANNELS 3 Zrotation Xrotation Yrotation
JOINT mixamorig:LeftHand { OFFSET 0 -26 0 }
}
}
}
JOINT mixamorig:RightShoulder
{
OFFSET -5 35 0
JOINT mixamorig:RightArm
{
OFFSET -12 0 0
JOINT mixamorig:RightForeArm
{
OFFSET 0 -30 0
JOINT mixamorig:RightHand { OFFSET 0 -26 0 }
}
}
}
}
}
MOTION
Frames: 1
Frame Time: 0.04
0 100 0 0 0 0 0 -90 0
";

#[test]
fn other_rigs_are_found_by_name_and_give_the_pose() {
    let bvh = bvh::parse(MIXAMO_LIKE).unwrap();
    let clip = retarget_bvh(&bvh, 25.0, None, RootMode::Full).unwrap();
    assert_eq!(clip.frames.len(), 1);
    // Arms hanging, left forearm forward: elbow 90, everything else 0.
    let expected = [0.0, 0.0, 0.0, 90.0, 0.0, 0.0, 0.0, 0.0];
    for (got, want) in clip.frames[0].params_deg.iter().zip(expected) {
        assert_relative_eq!(*got, want, epsilon = 1e-9);
    }
    let no_arms = MIXAMO_LIKE.replace("LeftForeArm", "LeftThing");
    let err =
        retarget_bvh(&bvh::parse(&no_arms).unwrap(), 25.0, None, RootMode::Fixed).unwrap_err();
    assert!(
        matches!(&err, MotionError::MissingJoint { role, .. } if role == "left elbow"),
        "{err}"
    );
    assert!(err.to_string().contains("leftforearm"));
    assert!(matches!(
        retarget_bvh(&bvh, 0.0, None, RootMode::Fixed),
        Err(MotionError::BadFps { .. })
    ));
    assert!(matches!(
        retarget_bvh(&bvh, 25.0, Some(0), RootMode::Fixed),
        Err(MotionError::NoFrames)
    ));
}
