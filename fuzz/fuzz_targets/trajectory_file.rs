//! A trajectory file (JSON) from outside, as `ftfof export` / `ftfof compare` read it.
#![no_main]

use ftfof_profile::TrajectoryFile;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(f) = TrajectoryFile::from_json(text) {
        let _ = f.to_trajectory();
    }
});
