use voxarm::engine::calib::board::{BoardSpec, find_chessboard};
use voxarm::engine::studio::{
    self, StudioConfig, boards,
    render::{CameraRenderer, RenderSettings},
    room::{Lighting, Room},
};
fn main() {
    let noise: f64 = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(2.0);
    let config = StudioConfig::default();
    let cams = studio::cameras(&config).unwrap();
    let spec = BoardSpec::default();
    for (ci, cam) in cams.iter().enumerate().take(2) {
        let r = CameraRenderer::new(cam, &Room::default(), &Lighting::default());
        let poses = boards::board_poses(cam, &spec, 16, 1, ci);
        for (k, b) in poses.iter().enumerate().take(6) {
            let img = r.render_board(
                b,
                &RenderSettings {
                    noise_sigma: noise,
                    gain: 1.0,
                    seed: 1,
                    stream: k as u64,
                },
            );
            let gray = image::DynamicImage::ImageRgb8(img).to_luma8();
            let Some(corners) = find_chessboard(&gray, &spec) else {
                println!("cam {ci} view {k}: none");
                continue;
            };
            // match labels: try 4 orientations / transpose to find the mapping with least error
            let mut best = (f64::MAX, glam::DVec2::ZERO);
            let (c, rr) = (spec.inner_corners[0] as i32, spec.inner_corners[1] as i32);
            for t in 0..8 {
                let mut sum = 0.0;
                let mut mean = glam::DVec2::ZERO;
                let mut n = 0.0;
                let mut ok = true;
                for cn in &corners {
                    let (mut i, mut j) = (cn.grid[0], cn.grid[1]);
                    if t & 4 != 0 {
                        std::mem::swap(&mut i, &mut j);
                    }
                    if t & 1 != 0 {
                        i = c - 1 - i;
                    }
                    if t & 2 != 0 {
                        j = rr - 1 - j;
                    }
                    if i < 0 || j < 0 || i >= c || j >= rr {
                        ok = false;
                        break;
                    }
                    let p = cam.project(b.corner_in_world(i as u32, j as u32)).unwrap();
                    let d = cn.pixel_px - p;
                    sum += d.length_squared();
                    mean += d;
                    n += 1.0;
                }
                if ok && sum < best.0 {
                    best = ((sum / n).sqrt(), mean / n);
                }
            }
            println!(
                "cam {ci} view {k}: {} corners, rms {:.3} px, mean offset ({:.3}, {:.3})",
                corners.len(),
                best.0,
                best.1.x,
                best.1.y
            );
        }
    }
}
