//! A URDF leg from outside: parse and build the serial chain from `base_link` to `foot`.
#![no_main]

use ftfof_kin::SerialChain;
use ftfof_kin::urdf::UrdfChainSpec;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    for base in [Some("base_link"), None] {
        let spec = UrdfChainSpec {
            foot: "foot",
            base,
            overrides: Vec::new(),
        };
        let _ = SerialChain::from_urdf_str(text, "fuzz.urdf", &spec);
    }
});
