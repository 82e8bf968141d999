//! The Middlebury `*_par.txt` parser on arbitrary text.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use voxarm::engine::io::middlebury;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(cameras) = middlebury::parse_par(text, Path::new("fuzz_par.txt")) {
        for cam in &cameras {
            let _ = cam.name();
            let _ = cam.image_from_world_m();
        }
    }
});
