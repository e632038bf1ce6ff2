//! Exports the training arrays that `ftfof train` builds from a data set folder, as NumPy `.npy`
//! files, so that a PyTorch trainer (`bench/compare/train_torch.py`) learns from exactly the same
//! inputs, targets and train/validation split:
//!
//! `cargo run --release -p ftfof-cli --example export_training_set DATA OUT [SEED]`
//!
//! Writes `OUT/x.npy` (f32 `[N, T, 5]`: x, z, vx, vz, phase), `OUT/fd.npy` and `OUT/fp.npy`
//! (f32 `[N, T]`), and `OUT/train_idx.npy` / `OUT/val_idx.npy` (i64, the trainer's split for
//! `SEED`, default 1, validation fraction 0.15). Same trial filter as `ftfof train`: flagged
//! invalid trials and `baseline-*` trials are left out.

use ftfof_model::train::split_indices;
use ftfof_platform::{FlagPolicy, ImportOptions, Target, import_dataset};
use ftfof_profile::builtin;
use std::path::{Path, PathBuf};

/// Writes a little-endian `.npy` (format 1.0) of `shape` with dtype `descr` and raw `bytes`.
fn write_npy(path: &Path, descr: &str, shape: &[usize], bytes: &[u8]) {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_txt = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_txt}, }}");
    // Magic (6) + version (2) + header length (2) + header, padded to a multiple of 64.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    out.extend(bytes);
    std::fs::write(path, out).expect("write .npy");
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn i64_bytes(v: &[usize]) -> Vec<u8> {
    v.iter().flat_map(|x| (*x as i64).to_le_bytes()).collect()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        eprintln!("usage: export_training_set DATA OUT [SEED]");
        std::process::exit(2);
    }
    let data = PathBuf::from(&args[0]);
    let out = PathBuf::from(&args[1]);
    let seed: u64 = args.get(2).map_or(1, |s| s.parse().expect("seed"));
    let profile = builtin("mst-m3f").expect("built-in profile");
    let opts = ImportOptions::for_profile(&profile, false, FlagPolicy::ExcludeInvalid);
    let ds = import_dataset(&data, &opts).expect("import").dataset;
    let sub = ftfof_platform::Dataset {
        n_steps: ds.n_steps,
        trials: ds
            .trials
            .iter()
            .filter(|t| !t.id.starts_with(ftfof_platform::BASELINE_TRIAL_PREFIX))
            .cloned()
            .collect(),
    };
    let (n, t) = (sub.len(), sub.n_steps);
    std::fs::create_dir_all(&out).expect("create OUT");
    write_npy(
        &out.join("x.npy"),
        "<f4",
        &[n, t, 5],
        &f32_bytes(&sub.inputs_f32()),
    );
    for (name, target) in [("fd", Target::Detachment), ("fp", Target::Prepressure)] {
        let y = sub.targets_f32(target);
        write_npy(
            &out.join(format!("{name}.npy")),
            "<f4",
            &[n, t],
            &f32_bytes(&y),
        );
    }
    let (train, val) = split_indices(n, 0.15, seed).expect("split");
    write_npy(
        &out.join("train_idx.npy"),
        "<i8",
        &[train.len()],
        &i64_bytes(&train),
    );
    write_npy(
        &out.join("val_idx.npy"),
        "<i8",
        &[val.len()],
        &i64_bytes(&val),
    );
    println!(
        "{n} trials × {t} steps: {} train, {} validation → {}",
        train.len(),
        val.len(),
        out.display()
    );
}
