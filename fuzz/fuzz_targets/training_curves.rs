//! The foot curves stored next to a model (`training-curves.safetensors`,
//! `failure-curves.safetensors`), as `ftfof_model::coverage::TrainingCurves::load` parses them,
//! and a nearest-curve query on what was accepted.
#![no_main]

use ftfof_model::coverage::TrainingCurves;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(c) = TrainingCurves::from_bytes(data) {
        let probe = vec![[0.0, 0.0]; c.n_steps()];
        let _ = c.nearest(&probe);
        // Bytes it wrote itself read back the same.
        let again = TrainingCurves::from_bytes(&c.to_bytes().expect("re-serialise")).expect("re-read");
        assert_eq!(again, c);
    }
});
