//! Writes three untrained (seeded, PyTorch-initialised) GRU models of the paper's size (H = 64,
//! n = 100) as `DIR/fd.safetensors`, `DIR/fp.safetensors` and `DIR/fb.safetensors` (the body
//! model, loaded only for a profile with f_b1 or f_b2), for timing `ftfof optimize`
//! without trained models: `cargo run --release -p ftfof-optimize --example untrained_models DIR`.
//! Their predictions are meaningless; only their cost is that of real models.

use ftfof_model::Gru;
use ftfof_model::io::{ModelManifest, save_model};
use ftfof_model::train::{LossKind, Normalisation};
use std::path::PathBuf;

fn main() {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "untrained-models".into()),
    );
    std::fs::create_dir_all(&dir).expect("create the output folder");
    for (name, seed, target, mean, std) in [
        ("fd", 1, "detachment", 3.0, 2.0),
        ("fp", 2, "prepressure", 3.0, 2.0),
        ("fb", 3, "body", 40.0, 20.0),
    ] {
        let norm = Normalisation {
            input_mean: vec![0.06, 0.025, 0.0, 0.0, 0.5],
            input_std: vec![0.04, 0.02, 0.2, 0.2, 0.29],
            output_mean: mean,
            output_std: std,
        };
        let manifest = ModelManifest::for_trajectory_features(target, 64, 100, norm, LossKind::Mse);
        let gru = Gru::init(5, 64, seed).expect("init");
        save_model(&dir.join(format!("{name}.safetensors")), &gru, &manifest).expect("save");
    }
    println!(
        "wrote {}/fd.safetensors, fp.safetensors and fb.safetensors (untrained, for timing only)",
        dir.display()
    );
}
