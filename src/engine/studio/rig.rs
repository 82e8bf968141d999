//! Camera rigs: the paper's four camera positions (front, straight above, right-front,
//! left-front of the person) as synthetic cameras, and rings of extra cameras.
//!
//! Focal lengths are realistic for the 640x480 CCD cameras of the paper's era with a 6 mm lens
//! on a 1/3" sensor (about 1.25 x the image width in pixels); the top camera has a wider lens
//! so that both arms stretched sideways stay in view. Everything scales with the image width,
//! so a 1280x960 rig sees the same field. World: cm, X front, Y the person's left, Z up,
//! origin at the waist, floor at z = -100.

use glam::DVec3;

use crate::engine::camera::{Camera, CameraError, RadialDistortion};

/// Where the paper's cameras look: a little above the waist, the centre of the arm volume.
pub const LOOK_AT_CM: DVec3 = DVec3::new(0.0, 0.0, 15.0);

/// One camera of a rig: name, position, point looked at, focal length per image width.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigCamera {
    pub name: &'static str,
    pub eye_cm: DVec3,
    pub target_cm: DVec3,
    pub focal_per_width: f64,
}

/// The paper's four positions.
pub const PAPER_RIG: [RigCamera; 4] = [
    RigCamera {
        name: "front",
        eye_cm: DVec3::new(350.0, 0.0, 30.0),
        target_cm: LOOK_AT_CM,
        focal_per_width: 1.25,
    },
    RigCamera {
        name: "above",
        eye_cm: DVec3::new(0.0, 0.0, 230.0),
        target_cm: DVec3::new(0.0, 0.0, 0.0),
        focal_per_width: 0.85,
    },
    RigCamera {
        name: "right_front",
        eye_cm: DVec3::new(250.0, -250.0, 60.0),
        target_cm: LOOK_AT_CM,
        focal_per_width: 1.25,
    },
    RigCamera {
        name: "left_front",
        eye_cm: DVec3::new(250.0, 250.0, 60.0),
        target_cm: LOOK_AT_CM,
        focal_per_width: 1.25,
    },
];

/// Extra cameras beyond the paper's four: a ring at 360 cm, alternating heights, starting
/// behind the person (where the paper had none).
fn ring_camera(index: usize, extra: usize) -> (String, DVec3) {
    let angle = std::f64::consts::PI + (index as f64) * std::f64::consts::TAU / (extra as f64);
    let height = if index.is_multiple_of(2) { 40.0 } else { 110.0 };
    (
        format!("ring_{}", index + 1),
        DVec3::new(360.0 * angle.cos(), 360.0 * angle.sin(), height),
    )
}

/// `count` cameras of `width` x `height` pixels: the paper's four first, then a ring.
pub fn cameras(
    count: usize,
    width: u32,
    height: u32,
    distortion: RadialDistortion,
) -> Result<Vec<Camera>, CameraError> {
    cameras_moved_back(count, width, height, distortion, &[])
}

/// As [`cameras`], each camera moved back along its line of sight: its distance to the
/// point it looks at times `distance_scales[i]` (1 for cameras beyond the slice), same lens,
/// so it sees more of the room at a smaller scale. The studio moves them back when a moving
/// person would leave their view.
pub fn cameras_moved_back(
    count: usize,
    width: u32,
    height: u32,
    distortion: RadialDistortion,
    distance_scales: &[f64],
) -> Result<Vec<Camera>, CameraError> {
    let size = [width, height];
    let w = f64::from(width);
    let extra = count.saturating_sub(PAPER_RIG.len());
    let paper = PAPER_RIG.iter().take(count).map(|rc| {
        (
            rc.name.to_owned(),
            rc.eye_cm,
            rc.target_cm,
            rc.focal_per_width,
        )
    });
    let ring = (0..extra).map(|i| {
        let (name, eye) = ring_camera(i, extra);
        (name, eye, LOOK_AT_CM, 1.25)
    });
    paper
        .chain(ring)
        .enumerate()
        .map(|(i, (name, eye, target, focal_per_width))| {
            let scale = distance_scales.get(i).copied().unwrap_or(1.0);
            let eye = target + (eye - target) * scale;
            Ok(
                Camera::look_at(name, size, focal_per_width * w, eye, target, DVec3::Z)?
                    .with_distortion(distortion),
            )
        })
        .collect()
}
