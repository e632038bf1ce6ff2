//! A model from outside: the JSON sidecar and the safetensors weights, checked against each
//! other as `ftfof_model::io::load_model` does. The input is `sidecar \0 weights`.
#![no_main]

use ftfof_model::Gru;
use ftfof_model::io::ModelManifest;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (side, weights) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (&[][..], data),
    };
    let model = Gru::from_safetensors(weights);
    let manifest = serde_json::from_slice::<ModelManifest>(side);
    if let (Ok(model), Ok(manifest)) = (model, manifest) {
        let _ = manifest.check_against(&model, std::path::Path::new("fuzz.json"));
    }
});
