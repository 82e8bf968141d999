//! Procedural gestures: a cycle of five keyframed gestures joined by minimum-jerk blends.
//!
//! Within a cycle each gesture blends straight from the previous one's last keyframe into its
//! own first (the order of [`Gesture::SEQUENCE`] is chosen so that each step is a natural
//! continuation); only after the last gesture do the arms go back to the relaxed pose, from
//! which the next cycle starts. A blend belongs to the gesture it leads into. Every blend is
//! stretched when needed so that no angle turns faster than [`PROCEDURAL_PEAK_SPEED_DEG_S`].

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{MotionClip, MotionFrame};
use crate::engine::pose::{ArmAngles, PARAM_COUNT, Side, TorsoPlacement};

/// Length of the default procedural clip: 5 s at the studio's frame rate, long enough for one
/// whole cycle of [`Gesture::SEQUENCE`].
pub const DEFAULT_FRAMES: usize = 150;
pub const DEFAULT_FPS: f64 = 30.0;
/// Fastest angular speed of the procedural gestures: brisk everyday gestures (fast reaches
/// peak at 300-400 deg/s at the shoulder), kept a little under the 300 deg/s of realistic
/// motion so that bound is never met exactly, yet quick enough for all five gestures to fit
/// in [`DEFAULT_FRAMES`].
pub const PROCEDURAL_PEAK_SPEED_DEG_S: f64 = 280.0;
/// Procedural abduction stays below this: 10 deg short of the convention's singular 90.
pub const PROCEDURAL_MAX_ABDUCTION_DEG: f64 = 80.0;
/// Slowest frame rate [`procedural()`] accepts: slower is no motion clip, and a near-zero rate
/// would need a timeline of absurd length.
pub const MIN_PROCEDURAL_FPS: f64 = 1.0;
/// Peak speed of a minimum-jerk blend over an angle change `d` in time `t` is `1.875 d / t`.
const MIN_JERK_PEAK_FACTOR: f64 = 1.875;

/// The procedural gestures, in the order [`procedural()`] plays them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gesture {
    /// Right hand waving beside the head (the elbow swings the forearm in the frontal plane).
    Wave,
    /// The left arm points forward and out while the right one comes down.
    Point,
    /// Both arms raised overhead.
    RaiseArms,
    /// Both arms come down to the front, elbows bent, and reach forward.
    ReachForward,
    /// Both forearms across the chest, in front of the torso.
    CrossArms,
}

/// Keyframe: both arms' `[flexion, abduction, twist, elbow]` and the nominal seconds to reach
/// it from the keyframe before.
type Key = ([f64; 4], [f64; 4], f64);

impl Gesture {
    /// One cycle: each gesture starts where the one before ends (waving hand down while the
    /// other arm points, both up, down to the front, folded across the chest).
    pub const SEQUENCE: [Gesture; 5] = [
        Gesture::Wave,
        Gesture::Point,
        Gesture::RaiseArms,
        Gesture::ReachForward,
        Gesture::CrossArms,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Gesture::Wave => "wave",
            Gesture::Point => "point",
            Gesture::RaiseArms => "raise_arms",
            Gesture::ReachForward => "reach_forward",
            Gesture::CrossArms => "cross_arms",
        }
    }

    /// Keyframes; the first is blended to from the previous gesture's last (or the relaxed
    /// pose at the start of a cycle).
    fn keys(self) -> &'static [Key] {
        match self {
            // Up beside the head, then quick swings of a 2.5 Hz wave: 30 deg of elbow in a
            // fifth of a second.
            Gesture::Wave => &[
                ([10.0, 20.0, -10.0, 35.0], [20.0, 65.0, 70.0, 110.0], 0.55),
                ([11.0, 20.0, -10.0, 38.0], [20.0, 65.0, 70.0, 80.0], 0.2),
                ([12.0, 20.0, -10.0, 40.0], [20.0, 65.0, 70.0, 110.0], 0.2),
            ],
            // The right arm comes down from the wave, elbow still bent, as the left points.
            Gesture::Point => &[
                ([85.0, 40.0, 0.0, 5.0], [15.0, 20.0, 0.0, 30.0], 0.55),
                ([86.0, 42.0, 0.0, 5.0], [15.0, 20.0, 0.0, 32.0], 0.15),
            ],
            // Overhead, short of straight up, the elbows a little bent.
            Gesture::RaiseArms => &[
                ([140.0, 25.0, 15.0, 30.0], [135.0, 25.0, 15.0, 35.0], 0.75),
                ([150.0, 18.0, 5.0, 22.0], [148.0, 18.0, 5.0, 25.0], 0.25),
            ],
            // Down to the front, hands before the chest with the elbows bent, then out to
            // arm's length.
            Gesture::ReachForward => &[
                ([70.0, 12.0, 10.0, 55.0], [65.0, 12.0, 10.0, 60.0], 0.55),
                ([92.0, 8.0, 0.0, 8.0], [88.0, 8.0, 0.0, 10.0], 0.35),
            ],
            // Upper arms forward and a little out, forearms turned inward across the chest;
            // the right arm higher so the forearms pass each other.
            Gesture::CrossArms => &[
                ([40.0, 5.0, -75.0, 95.0], [58.0, 5.0, -75.0, 100.0], 0.6),
                ([43.0, 3.0, -80.0, 100.0], [60.0, 3.0, -80.0, 105.0], 0.25),
            ],
        }
    }
}

/// Seconds to go back to the relaxed pose at the end of a cycle (before stretching for speed).
const RELAX_SECS: f64 = 0.7;
/// Seed variation: gesture amplitude (about the relaxed pose) and blend durations; the
/// slowest timing still leaves the last gesture of a cycle inside [`DEFAULT_FRAMES`].
const AMPLITUDE_RANGE: std::ops::Range<f64> = 0.9..1.1;
const TIMING_RANGE: std::ops::Range<f64> = 0.9..1.1;

/// One minimum-jerk blend of the timeline.
struct Blend {
    start_secs: f64,
    duration_secs: f64,
    from: [f64; PARAM_COUNT],
    to: [f64; PARAM_COUNT],
    gesture: Gesture,
}

/// A procedural clip of `frames` frames at `fps` (an `fps` below [`MIN_PROCEDURAL_FPS`] or
/// not finite means [`DEFAULT_FPS`]): the gestures of [`Gesture::SEQUENCE`] in turn, cycling
/// from and back to a relaxed pose. `seed` varies the relaxed pose, amplitudes and timings a
/// little; the same seed gives the same clip. The torso stays at the origin facing +X.
pub fn procedural(frames: usize, fps: f64, seed: u64) -> MotionClip {
    let fps = if fps.is_finite() && fps >= MIN_PROCEDURAL_FPS {
        fps
    } else {
        DEFAULT_FPS
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let blends = timeline(frames as f64 / fps, &mut rng);
    let mut current = 0;
    let frames = (0..frames)
        .map(|k| {
            let t = k as f64 / fps;
            while current + 1 < blends.len()
                && t > blends[current].start_secs + blends[current].duration_secs
            {
                current += 1;
            }
            let blend = &blends[current];
            let s = min_jerk((t - blend.start_secs) / blend.duration_secs);
            MotionFrame {
                params_deg: std::array::from_fn(|i| {
                    blend.from[i] + (blend.to[i] - blend.from[i]) * s
                }),
                placement: TorsoPlacement::default(),
                head_dir_in_torso: super::HEAD_UPRIGHT,
                gesture: blend.gesture.name().to_owned(),
            }
        })
        .collect();
    MotionClip { fps, frames }
}

/// Minimum-jerk blend from 0 to 1 (zero speed and acceleration at both ends).
fn min_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (6.0 * t - 15.0))
}

/// Relaxed: arms 16-20 deg out and elbows 10-20 deg bent, clear of the torso.
fn relaxed_pose(rng: &mut ChaCha8Rng) -> [f64; PARAM_COUNT] {
    let mut relaxed = [0.0; PARAM_COUNT];
    for side in Side::BOTH {
        let angles = ArmAngles {
            flexion_deg: rng.random_range(2.0..8.0),
            abduction_deg: rng.random_range(16.0..20.0),
            twist_deg: rng.random_range(-5.0..5.0),
            elbow_deg: rng.random_range(10.0..20.0),
        };
        angles.write_to(&mut relaxed, side);
    }
    relaxed
}

/// Blends covering at least `duration_secs` (whole cycles, so always at least one blend).
fn timeline(duration_secs: f64, rng: &mut ChaCha8Rng) -> Vec<Blend> {
    let relaxed = relaxed_pose(rng);
    let mut timeline = Timeline {
        blends: Vec::new(),
        end_secs: 0.0,
        pose: relaxed,
    };
    while timeline.blends.is_empty() || timeline.end_secs < duration_secs {
        for gesture in Gesture::SEQUENCE {
            let amplitude = rng.random_range(AMPLITUDE_RANGE);
            for &(l, r, nominal_secs) in gesture.keys() {
                let mut key = [0.0; PARAM_COUNT];
                key[..4].copy_from_slice(&l);
                key[4..].copy_from_slice(&r);
                let key = std::array::from_fn(|i| relaxed[i] + amplitude * (key[i] - relaxed[i]));
                timeline.blend_to(gesture, key, nominal_secs * rng.random_range(TIMING_RANGE));
            }
        }
        let last = Gesture::SEQUENCE[Gesture::SEQUENCE.len() - 1];
        timeline.blend_to(last, relaxed, RELAX_SECS * rng.random_range(TIMING_RANGE));
    }
    timeline.blends
}

/// Blends so far, ending at `end_secs` in `pose`.
struct Timeline {
    blends: Vec<Blend>,
    end_secs: f64,
    pose: [f64; PARAM_COUNT],
}

impl Timeline {
    /// Appends a blend to `key` (clamped by [`within_procedural_limits`]) lasting `secs`, or
    /// longer if needed to keep within [`PROCEDURAL_PEAK_SPEED_DEG_S`].
    fn blend_to(&mut self, gesture: Gesture, key: [f64; PARAM_COUNT], secs: f64) {
        let to = within_procedural_limits(key);
        let largest_change = (0..PARAM_COUNT)
            .map(|i| (to[i] - self.pose[i]).abs())
            .fold(0.0, f64::max);
        let duration_secs =
            secs.max(MIN_JERK_PEAK_FACTOR * largest_change / PROCEDURAL_PEAK_SPEED_DEG_S);
        self.blends.push(Blend {
            start_secs: self.end_secs,
            duration_secs,
            from: self.pose,
            to,
            gesture,
        });
        self.end_secs += duration_secs;
        self.pose = to;
    }
}

/// Clamps into the joint limits and below [`PROCEDURAL_MAX_ABDUCTION_DEG`]. Blends between
/// clamped keys stay clamped: each angle moves monotonically between its two key values.
fn within_procedural_limits(params: [f64; PARAM_COUNT]) -> [f64; PARAM_COUNT] {
    let mut out = params;
    for side in Side::BOTH {
        let mut a = ArmAngles::from_params(&params, side).clamped();
        a.abduction_deg = a.abduction_deg.min(PROCEDURAL_MAX_ABDUCTION_DEG);
        a.write_to(&mut out, side);
    }
    out
}
