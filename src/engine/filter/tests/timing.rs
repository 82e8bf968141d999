//! Speed of the pose filter per frame. Prints only; timing belongs in benches, never in
//! an assertion: `cargo test --release --lib engine::filter -- --ignored --nocapture`.

use std::time::Instant;

use super::*;
use crate::engine::pose::PARAM_COUNT;

#[test]
#[ignore = "timing print, run by hand"]
fn filter_ms_per_frame() {
    const FRAMES: usize = 20_000;
    for refit_every in [1, 5, 30] {
        let config = PoseFilterConfig {
            filter: ArKalmanConfig {
                coefficients: Coefficients::Fitted(FitConfig {
                    refit_every,
                    ..FitConfig::default()
                }),
                ..ArKalmanConfig::default()
            },
            ..PoseFilterConfig::default()
        };
        let mut filter = PoseFilter::new(&config).unwrap();
        let noise = white_noise(2.0, FRAMES * PARAM_COUNT, 1);
        let start = Instant::now();
        for t in 0..FRAMES {
            let m = (t % 50 >= 5).then(|| {
                std::array::from_fn(|i| {
                    40.0 * (0.1 * t as f64 + i as f64).sin() + noise[t * PARAM_COUNT + i]
                })
            });
            std::hint::black_box(filter.step(m));
        }
        let ms = start.elapsed().as_secs_f64() * 1e3 / FRAMES as f64;
        println!("refit_every {refit_every:>2}: filter_ms {ms:.5} per frame (8 parameters)");
    }
}
