//! A robot profile (TOML) from outside: parse, resolve the constraint policy, decode and check
//! three points of the unit cube.
#![no_main]

use ftfof_profile::{Profile, ProfileOrigin};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // A file origin, as `ftfof --profile my.toml` uses; a `[leg] urdf` path is read relative to
    // the working directory (there is none, which exercises the missing-file error).
    let Ok(p) = Profile::from_toml(text, ProfileOrigin::File("fuzz.toml".into())) else {
        return;
    };
    for u in [0.0, 0.5, 1.0] {
        if let Ok((_, tr)) = p.decode_trajectory(&[u; 12]) {
            let _ = p.check(&tr);
        }
    }
});
