//! The OpenCV JSON reader on arbitrary text; what it accepts must also read back after
//! `write_json` (which takes any camera name), and turn into voxarm projection matrices.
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
    let path = Path::new("fuzz.json");
    if let Ok(cameras) = opencv::parse_json(text, path) {
        for cam in &cameras {
            let p = cam.image_from_world_cm(WorldUnit::Millimetre, PixelOrigin::FirstPixelCentre);
            let _ = Camera::new(&cam.name, cam.image_size_px.unwrap_or([640, 480]), p);
        }
        let again = opencv::parse_json(&opencv::write_json(&cameras), path);
        assert!(again.is_ok(), "written JSON does not read back: {again:?}");
    }
});
