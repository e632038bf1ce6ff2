//! The regression corpus of the `profile_toml` fuzz target (`fuzz/fuzz_targets/profile_toml.rs`):
//! every file of `tests/fuzz-regressions/profile_toml/` once crashed, hung or exhausted memory;
//! each goes through the same steps as the fuzz target and must now return (an error or a
//! profile) without panicking.

use ftfof_profile::{Profile, ProfileOrigin};
use std::path::Path;

/// The fuzz target's body.
fn exercise(text: &str) -> bool {
    let Ok(p) = Profile::from_toml(text, ProfileOrigin::File("fuzz.toml".into())) else {
        return false;
    };
    for u in [0.0, 0.5, 1.0] {
        if let Ok((_, tr)) = p.decode_trajectory(&[u; 12]) {
            let _ = p.check(&tr);
        }
    }
    true
}

#[test]
fn every_regression_input_is_handled() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-regressions/profile_toml");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let bytes = std::fs::read(&path).unwrap();
        if let Ok(text) = std::str::from_utf8(&bytes) {
            let loaded = exercise(text);
            // Every input of this corpus is one the loader must refuse.
            assert!(!loaded, "{} loaded", path.display());
        }
        n += 1;
    }
    assert!(n >= 1, "the corpus in {} is empty", dir.display());
}
