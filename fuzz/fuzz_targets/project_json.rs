//! `Project::from_json` on arbitrary text: it must return `Ok` or a typed error, never panic,
//! and a project it accepts must survive a save/load round trip.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use voxarm::engine::project::Project;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz.json");
    if let Ok(project) = Project::from_json(text, path) {
        let again = Project::from_json(&project.to_json(), path);
        assert!(again.is_ok(), "a loaded project does not reload: {again:?}");
    }
});
