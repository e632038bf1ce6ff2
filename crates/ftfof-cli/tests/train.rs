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

/// Issue 17: the body-acceleration model. Trained on the trials with an imu.csv (the others are
/// skipped with a count); a data set without any is an error only when the model is asked for;
/// `optimize` with f_b1 in the priority needs it and says how to get it.
#[test]
fn the_body_model_learns_from_the_trials_with_an_imu_and_is_asked_for_only_by_f_b1() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(ftfof(
        &["sample", "--n", "12", "--seed", "2", "--out", "set"],
        p,
    ));
    ok(ftfof(
        &["acquire", "--set", "set/trajectories.csv", "--out", "data"],
        p,
    ));
    let train = |target: &str, out: &str| {
        ftfof(
            &[
                "train", "--data", "data", "--hidden", "8", "--batch", "8", "--seed", "3",
                "--epochs", "2", "--quiet", "--target", target, "--out", out,
            ],
            p,
        )
    };
    // Two trials lose their IMU: skipped with a count. (Without the manifest: its hashes would
    // rightly refuse the edited trials.)
    std::fs::remove_file(p.join("data/manifest.json")).unwrap();
    let mut dirs: Vec<_> = std::fs::read_dir(p.join("data"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|e| e.join("imu.csv").exists())
        .collect();
    dirs.sort();
    for t in &dirs[..2] {
        std::fs::remove_file(t.join("imu.csv")).unwrap();
        let meta = t.join("meta.json");
        let mut m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&meta).unwrap()).unwrap();
        m["imu"] = serde_json::Value::Null;
        std::fs::write(&meta, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    }
    let so = ok(train("all", "all"));
    assert!(
        so.contains("body: skipped 2 of ") && so.contains(" trial(s) without an imu.csv"),
        "{so}"
    );
    for f in [
        "fd.safetensors",
        "fp.safetensors",
        "fb.safetensors",
        "fb.json",
    ] {
        assert!(p.join("all").join(f).exists(), "{f}");
    }
    let sidecar: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p.join("all/fb.json")).unwrap()).unwrap();
    assert_eq!(sidecar["target"], "body");
    // F_d and F_p alone do not need an IMU (and `both` does not train fb).
    ok(train("both", "pair"));
    assert!(!p.join("pair/fb.safetensors").exists());
    // The paper's profile optimises on a folder without fb ...
    let opt = |profile: &str, out: &str| {
        ftfof(
            &[
                "optimize",
                "--profile",
                profile,
                "--models",
                "pair",
                "--pop",
                "8",
                "--gens",
                "2",
                "--quiet",
                "--out",
                out,
            ],
            p,
        )
    };
    ok(opt("mst-m3f", "o1"));
    // ... f_b1 asks for it, with the fix.
    let text = String::from_utf8(ftfof(&["profile", "show", "mst-m3f"], p).stdout).unwrap();
    let fb = text.replace("priority = [\"f_s1\", ", "priority = [\"f_s1\", \"f_b1\", ");
    assert_ne!(fb, text);
    std::fs::write(p.join("fb.toml"), fb).unwrap();
    let o = opt("fb.toml", "o2");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("f_b1") && err.contains("--target all"),
        "{err}"
    );
    // A data set without any IMU: an error for the body model only.
    for t in &dirs[2..] {
        std::fs::remove_file(t.join("imu.csv")).unwrap();
        let meta = t.join("meta.json");
        let mut m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&meta).unwrap()).unwrap();
        m["imu"] = serde_json::Value::Null;
        std::fs::write(&meta, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    }
    ok(train("both", "pair2"));
    let o = train("body", "body");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("body: 0 of the ") && err.contains("have an imu.csv"),
        "{err}"
    );
}
