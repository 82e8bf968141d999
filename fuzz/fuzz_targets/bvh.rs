//! The BVH parser on arbitrary text (as `Bvh::load` reads it: lossy UTF-8). A clip it
//! accepts must have one value per channel in every frame, and forward kinematics of its
//! first frame must not panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use voxarm::engine::bvh;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(clip) = bvh::parse(&text) {
        let channels = clip.channel_count();
        assert!(clip.frames.iter().all(|f| f.len() == channels));
        let _ = clip.global_positions(0);
    }
});
