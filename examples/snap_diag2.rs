use glam::DVec2;
use voxarm::engine::calib::subpix::{Picture, snap};
use voxarm::engine::project::Project;
use voxarm::engine::studio::truth::Truth;
fn main() {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).unwrap());
    let project = Project::load(&dir.join("project.json")).unwrap();
    let truth = Truth::load(&dir.join("truth.json")).unwrap();
    let target = project.load_target(&dir.join("project.json")).unwrap();
    for cam in &project.cameras {
        let tc = truth.camera(&cam.name).unwrap().camera().unwrap();
        let img = image::open(dir.join(cam.images.calibration.as_ref().unwrap()))
            .unwrap()
            .to_rgb8();
        let mut errs = vec![];
        let mut raw = vec![];
        let mut fails = 0;
        let mut mean = DVec2::ZERO;
        for c in &cam.correspondences {
            let t = tc
                .project(target.point(&c.point).unwrap().in_world_cm)
                .unwrap();
            let click = DVec2::from(c.clicked_px.unwrap_or(c.pixel_px));
            raw.push((click - t).length());
            match snap(Picture::Rgb(&img), click, 4.0) {
                Some(f) => {
                    errs.push((f.position_px - t).length());
                    mean += f.position_px - t;
                    if (f.position_px - t).length() > 0.6 || std::env::var("ALL").is_ok() {
                        println!(
                            "   {} err {:.2} spread {:.3} {:?}",
                            c.point,
                            (f.position_px - t).length(),
                            f.spread_px,
                            f.kind
                        );
                    }
                }
                None => fails += 1,
            }
        }
        let rms =
            |v: &Vec<f64>| (v.iter().map(|e| e * e).sum::<f64>() / v.len().max(1) as f64).sqrt();
        mean /= errs.len().max(1) as f64;
        println!(
            "{}: clicks {:.3} -> snapped {:.3} px rms (max {:.3}), mean ({:.2},{:.2}) {fails} failed",
            cam.name,
            rms(&raw),
            rms(&errs),
            errs.iter().cloned().fold(0.0, f64::max),
            mean.x,
            mean.y
        );
    }
}
