//! The cv::FileStorage YAML reader on arbitrary text; every camera it accepts must turn into
//! a voxarm projection matrix (and `Camera::new` must answer, not panic).
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use voxarm::engine::camera::Camera;
use voxarm::engine::io::WorldUnit;
use voxarm::engine::io::foreign::PixelOrigin;
use voxarm::engine::io::opencv;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(cameras) = opencv::parse_yaml(text, Path::new("fuzz.yml")) {
        for cam in &cameras {
            let p = cam.image_from_world_cm(WorldUnit::Millimetre, PixelOrigin::FirstPixelCentre);
            let _ = Camera::new(&cam.name, cam.image_size_px.unwrap_or([640, 480]), p);
        }
    }
});
