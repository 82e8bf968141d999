//! Criterion benchmarks of the engine's stages (`cargo bench`).

use criterion::{Criterion, criterion_group, criterion_main};

use voxarm::engine::calib::{self, CalibConfig, Correspondence, Method};
use voxarm::engine::camera::RadialDistortion;
use voxarm::engine::rig;
use voxarm::engine::target::Target;

fn calibration(c: &mut Criterion) {
    let target = Target::cube50();
    let camera = &rig::cameras(1, 640, 480, RadialDistortion::default()).unwrap()[0];
    let clicks: Vec<Correspondence> = target
        .points
        .iter()
        .map(|p| Correspondence {
            point: p.name.clone(),
            pixel_px: camera.project(p.in_world_cm).unwrap().to_array(),
        })
        .collect();
    for method in Method::ALL {
        let config = CalibConfig {
            method,
            ..CalibConfig::default()
        };
        c.bench_function(
            &format!("calibrate_{}_20pts_with_loo", method.name()),
            |b| {
                b.iter(|| {
                    calib::calibrate("front", [640, 480], &target, &clicks, &config).unwrap()
                });
            },
        );
    }
}

criterion_group!(benches, calibration);
criterion_main!(benches);
