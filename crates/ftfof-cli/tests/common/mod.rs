//! Shared helpers of the CLI integration tests: run the `ftfof` binary as a user would.

#![allow(dead_code)] // each test file uses a different subset

use ftfof_model::Gru;
use ftfof_model::io::{ModelManifest, save_model};
use ftfof_model::train::{LossKind, Normalisation};
use std::path::Path;
use std::process::{Command, Output};

/// Runs `ftfof ARGS` in `cwd` without colours and returns its output.
pub fn ftfof(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ftfof"))
        .args(args)
        .current_dir(cwd)
        .env("NO_COLOR", "1")
        .output()
        .expect("ftfof runs")
}

/// (stdout, stderr) as text.
pub fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Writes an untrained (seeded) H = 8 GRU model on `n_steps` steps, with its sidecar, at `path`:
/// a valid model file whose predictions are meaningless, for exercising the CLI.
pub fn write_untrained_model(path: &Path, seed: u64, target: &str, n_steps: usize) {
    let gru = Gru::init(5, 8, seed).unwrap();
    let manifest = ModelManifest::for_trajectory_features(
        target,
        8,
        n_steps,
        Normalisation {
            input_mean: vec![0.05, 0.02, 0.0, 0.0, 0.5],
            input_std: vec![0.04, 0.02, 0.3, 0.3, 0.3],
            output_mean: 3.0,
            output_std: 2.0,
        },
        LossKind::Mse,
    );
    save_model(path, &gru, &manifest).unwrap();
}
