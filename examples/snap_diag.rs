use glam::DVec2;
use voxarm::engine::calib::subpix::{Kind, Picture, refine};
use voxarm::engine::project::Project;
use voxarm::engine::studio::truth::Truth;
use voxarm::engine::target::Target;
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
        for half in [3u32, 4, 5, 6, 8] {
            for kind in [Kind::Centre, Kind::Corner] {
                let mut errs = vec![];
                let mut raw = vec![];
                let mut fails = 0;
                for c in &cam.correspondences {
                    let p = target.point(&c.point).unwrap();
                    let t = tc.project(p.in_world_cm).unwrap();
                    let click = DVec2::from(c.pixel_px);
                    raw.push((click - t).length());
                    match refine(Picture::Rgb(&img), click, half, kind, 4.0) {
                        Some(f) => {
                            errs.push((f.position_px - t).length());
                            if half == 6
                                && kind == Kind::Centre
                                && (cam.name == "above" || cam.name == "right_front")
                            {
                                let d = f.position_px - t;
                                println!(
                                    "  {} off ({:.2},{:.2}) spread {:.2} iso {:.2}",
                                    c.point, d.x, d.y, f.spread_px, f.isotropy
                                );
                            }
                        }
                        None => fails += 1,
                    }
                }
                let rms = |v: &Vec<f64>| {
                    (v.iter().map(|e| e * e).sum::<f64>() / v.len().max(1) as f64).sqrt()
                };
                println!(
                    "{} half {half} {kind:?}: clicks {:.3} -> snapped {:.3} px rms (max {:.3}), {fails} failed",
                    cam.name,
                    rms(&raw),
                    rms(&errs),
                    errs.iter().cloned().fold(0.0, f64::max)
                );
            }
        }
    }
}
