//! The plain 3x4 projection matrix parser on arbitrary text; an accepted matrix is then
//! handed to `Camera::new`, which must reject a bad one with an error, not a panic.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use voxarm::engine::camera::Camera;
use voxarm::engine::io::pmatrix;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok((matrix, _line)) = pmatrix::parse_matrix(text, Path::new("fuzz.txt")) {
        let _ = Camera::new("fuzz", [640, 480], matrix);
    }
});
