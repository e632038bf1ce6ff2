//! `ftfof train` on a small virtual data set: both models written, resume is bit-identical.

use std::process::Output;

mod common;
use common::ftfof;

fn ok(o: Output) -> String {
    let so = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{so}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    so
}

#[test]
fn train_writes_both_models_and_resumes_identically() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(ftfof(
        &["sample", "--n", "24", "--seed", "2", "--out", "set"],
        p,
    ));
    ok(ftfof(
        &["acquire", "--set", "set/trajectories.csv", "--out", "data"],
        p,
    ));
    let common = [
        "train", "--data", "data", "--hidden", "8", "--batch", "8", "--seed", "3", "--quiet",
    ];
    let mut a = common.to_vec();
    a.extend(["--epochs", "3", "--out", "a"]);
    let so = ok(ftfof(&a, p));
    assert!(
        so.contains("detachment: stopped after 3 epochs") && so.contains("prepressure:"),
        "{so}"
    );
    for f in [
        "fd.safetensors",
        "fd.json",
        "fd.loss.csv",
        "fp.safetensors",
        "fp.json",
        "fp.train.json",
    ] {
        assert!(p.join("a").join(f).exists(), "{f}");
    }
    let sidecar: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p.join("a/fd.json")).unwrap()).unwrap();
    assert_eq!(sidecar["target"], "detachment");
    assert_eq!(sidecar["loss"]["kind"], "dilate");
    assert_eq!(sidecar["dataset_hash"].as_str().unwrap().len(), 64);
    assert!(sidecar["metrics"]["mse"].as_f64().unwrap().is_finite());
    assert_eq!(
        std::fs::read_to_string(p.join("a/fd.loss.csv"))
            .unwrap()
            .lines()
            .count(),
        4
    );

    // Interrupted after 2 epochs, resumed to 3: the same weights.
    let mut b = common.to_vec();
    b.extend(["--epochs", "2", "--out", "b"]);
    ok(ftfof(&b, p));
    let mut c = common.to_vec();
    c.extend(["--epochs", "3", "--out", "b", "--resume"]);
    let so = ok(ftfof(&c, p));
    assert!(so.contains("resuming after epoch 2"), "{so}");
    for f in ["fd.safetensors", "fp.safetensors"] {
        assert_eq!(
            std::fs::read(p.join("a").join(f)).unwrap(),
            std::fs::read(p.join("b").join(f)).unwrap(),
            "{f}"
        );
    }
    // The trained pair drives the optimiser.
    let so = ok(ftfof(
        &[
            "optimize", "--models", "a", "--pop", "12", "--gens", "3", "--out", "opt", "--quiet",
        ],
        p,
    ));
    assert!(so.contains("chosen row"), "{so}");
}

#[test]
fn train_refuses_a_missing_or_broken_data_set() {
    let d = tempfile::tempdir().unwrap();
    let o = ftfof(&["train", "--data", "nowhere", "--out", "m"], d.path());
    assert!(!o.status.success());
    let se = String::from_utf8_lossy(&o.stderr);
    assert!(se.contains("nowhere") && !se.contains("panicked"), "{se}");
}
