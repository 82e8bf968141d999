//! Where the studio's board is held for each camera's lens calibration: a chessboard 1 to
//! 1.8 m in front of the camera (a ChArUco board where its markers can be read), tilted 20 to
//! 45 degrees about an axis that turns from image to image, rolled up to 20 degrees, its
//! centre spread over the picture (corners and edges included, where the lens distortion
//! shows). The whole sheet stays in the image.

use glam::{DQuat, DVec2, DVec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::render::PlacedBoard;
use crate::engine::calib::board::BoardSpec;
use crate::engine::camera::Camera;

/// Board images per camera: the 15 to 20 a careful calibration takes.
pub const DEFAULT_BOARD_VIEWS: usize = 16;
/// A chessboard's distance from the camera: its squares 13 to 25 px wide in the paper's
/// cameras, where the detector finds every corner.
const DISTANCE_CM: (f64, f64) = (100.0, 180.0);
/// A ChArUco board is held where its marker bits are this many pixels wide: below about 3 px
/// the markers do not decode; above 6 the board fills the picture.
const MARKER_BIT_PX: (f64, f64) = (3.5, 6.0);
const TILT_DEG: (f64, f64) = (20.0, 45.0);
const ROLL_DEG: f64 = 20.0;
/// The sheet's corners stay this far inside the image.
const EDGE_MARGIN_PX: f64 = 6.0;
/// Where the board's centre aims, as a share of the image from its edges.
const AIM_SPREAD: f64 = 0.28;

/// The board poses of one camera (deterministic in `seed` and `camera_index`).
pub fn board_poses(
    camera: &Camera,
    spec: &BoardSpec,
    views: usize,
    seed: u64,
    camera_index: usize,
) -> Vec<PlacedBoard> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(104_729) ^ (camera_index as u64 + 1));
    let d = camera.decomposition();
    let r = &d.camera_from_world_rotation;
    let t = &d.camera_from_world_translation_cm;
    // World from camera: p_w = R^T (p_c - t).
    let to_world_dir = |v: DVec3| {
        let w = r.transpose() * nalgebra::Vector3::new(v.x, v.y, v.z);
        DVec3::new(w.x, w.y, w.z)
    };
    let to_world = |p: DVec3| to_world_dir(p - DVec3::new(t.x, t.y, t.z));
    let [w, h] = camera.image_size_px.map(f64::from);
    let (near, far) = distance_range_cm(camera, spec);
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..views)
        .map(|k| {
            // Aim points on a 4 x 4 pattern over the image, jittered.
            let (gx, gy) = ((k % 4) as f64 / 3.0, ((k / 4) % 4) as f64 / 3.0);
            let aim = DVec2::new(
                w * (AIM_SPREAD + (1.0 - 2.0 * AIM_SPREAD) * gx + rng.random_range(-0.04..0.04)),
                h * (AIM_SPREAD + (1.0 - 2.0 * AIM_SPREAD) * gy + rng.random_range(-0.04..0.04)),
            );
            let phi = k as f64 * golden;
            let tilt = rng.random_range(TILT_DEG.0..TILT_DEG.1).to_radians();
            let roll = rng.random_range(-ROLL_DEG..ROLL_DEG).to_radians();
            let rotation = DQuat::from_axis_angle(DVec3::new(phi.cos(), phi.sin(), 0.0), tilt)
                * DQuat::from_rotation_z(roll);
            let (x_axis, y_axis) = (rotation * DVec3::X, rotation * DVec3::Y);
            let mut distance = rng.random_range(near..far);
            let ray = camera.ray_through(aim);
            let dir_c = {
                let v = r * nalgebra::Vector3::new(
                    ray.dir_in_world.x,
                    ray.dir_in_world.y,
                    ray.dir_in_world.z,
                );
                DVec3::new(v.x, v.y, v.z)
            };
            let half = DVec2::new(
                f64::from(spec.inner_corners[0].saturating_sub(1)),
                f64::from(spec.inner_corners[1].saturating_sub(1)),
            ) * (spec.square_cm / 2.0);
            let place = |distance: f64| {
                let centre = dir_c * distance;
                let origin = centre - x_axis * half.x - y_axis * half.y;
                PlacedBoard {
                    spec: *spec,
                    origin_in_world: to_world(origin),
                    x_axis_in_world: to_world_dir(x_axis),
                    y_axis_in_world: to_world_dir(y_axis),
                }
            };
            let mut board = place(distance);
            for _ in 0..20 {
                if sheet_inside(camera, &board) {
                    break;
                }
                distance *= 1.08;
                board = place(distance);
            }
            board
        })
        .collect()
}

/// The range of distances the board is held at.
fn distance_range_cm(camera: &Camera, spec: &BoardSpec) -> (f64, f64) {
    let Some(markers) = spec.markers else {
        return DISTANCE_CM;
    };
    let k = camera.decomposition().k;
    let focal_px = 0.5 * (k[(0, 0)] + k[(1, 1)]);
    let bit_cm = spec.square_cm * markers.size / markers.cells() as f64;
    (
        focal_px * bit_cm / MARKER_BIT_PX.1,
        focal_px * bit_cm / MARKER_BIT_PX.0,
    )
}

fn sheet_inside(camera: &Camera, board: &PlacedBoard) -> bool {
    let [w, h] = camera.image_size_px.map(f64::from);
    board.sheet_corners_in_world().iter().all(|p| {
        camera.project(*p).is_some_and(|px| {
            px.x > EDGE_MARGIN_PX
                && px.y > EDGE_MARGIN_PX
                && px.x < w - EDGE_MARGIN_PX
                && px.y < h - EDGE_MARGIN_PX
        })
    })
}
