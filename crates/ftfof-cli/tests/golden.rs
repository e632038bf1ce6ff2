//! The golden test of `ftfof run`: the quick study of both built-in robots, every data output
//! hashed and compared with `tests/golden/quick-study.json`.
//!
//! It pins the study's behaviour across refactors: a change that alters any file of sample/,
//! data/, models/, models-mse/, optimize/, compare/ or export/ fails here, naming the stage.
//! The runs use the portable GEMM path (`FTFOF_GEMM=portable`), whose rounding is the same on
//! every x86-64 CPU, so the hashes hold on machines with and without AVX-512.
//!
//! A change that is meant to alter the outputs (a fix, a new model) regenerates the file with
//! `FTFOF_UPDATE_GOLDEN=1 cargo test -p ftfof-cli --test golden`, and the commit says why.
//! `FTFOF_GOLDEN_BIN=PATH` runs another `ftfof` binary (e.g. the previous commit's build) to
//! record or compare its outputs.

use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

const GOLDEN: &str = "tests/golden/quick-study.json";

/// One digest per stage: SHA-256 over the stage's `path<TAB>sha256` lines (the manifest's output
/// hashes, sorted by path).
fn stage_digests(run: &Path) -> BTreeMap<String, String> {
    let text = std::fs::read_to_string(run.join("manifest.json")).unwrap();
    let m: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut out = BTreeMap::new();
    for s in m["stages"].as_array().unwrap() {
        let name = s["name"].as_str().unwrap();
        if name == "report" {
            // The page carries the run's dates and wall times.
            continue;
        }
        let status = s["status"].as_str().unwrap();
        assert!(
            status == "done" || status == "not-applicable",
            "stage {name} of {}: {status}",
            run.display()
        );
        let outputs = s["outputs"].as_object().unwrap();
        let mut h = Sha256::new();
        for (path, hash) in outputs {
            h.update(format!("{path}\t{}\n", hash.as_str().unwrap()).as_bytes());
        }
        let digest: String = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
        out.insert(
            name.to_string(),
            format!("{status}, {} files {digest}", outputs.len()),
        );
    }
    out
}

fn binary() -> PathBuf {
    std::env::var_os("FTFOF_GOLDEN_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_ftfof")))
}

#[test]
fn the_quick_study_of_both_robots_writes_the_golden_outputs() {
    let d = tempfile::tempdir().unwrap();
    let mut got: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for profile in ["mst-m3f", "mst-q"] {
        // The run folder is named like the built-in profile on purpose: a rerun in the same
        // directory must still read the built-in profile, not the folder (it once did not).
        let out = profile;
        for _ in 0..2 {
            let o = Command::new(binary())
                .args(["run", "--quick", "--profile", profile, "--out", out])
                .arg("--quiet")
                .current_dir(d.path())
                .env("NO_COLOR", "1")
                .env("FTFOF_GEMM", "portable")
                .output()
                .expect("ftfof runs");
            // Exit status 3 (a pick without a valid measurement) is a result too; only a
            // failed stage (1) is not.
            assert!(
                o.status.success() || o.status.code() == Some(3),
                "{profile}: {}\n{}",
                String::from_utf8_lossy(&o.stdout),
                String::from_utf8_lossy(&o.stderr)
            );
        }
        got.insert(profile.to_string(), stage_digests(&d.path().join(out)));
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(GOLDEN);
    if std::env::var_os("FTFOF_UPDATE_GOLDEN").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        let mut text = serde_json::to_string_pretty(&got).unwrap();
        text.push('\n');
        std::fs::write(&path, text).unwrap();
        eprintln!("wrote {}", path.display());
        return;
    }
    let want: BTreeMap<String, BTreeMap<String, String>> = serde_json::from_str(
        &std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    )
    .unwrap();
    let mut differ = Vec::new();
    for (profile, stages) in &want {
        for (stage, digest) in stages {
            let g = got.get(profile).and_then(|s| s.get(stage));
            if g != Some(digest) {
                differ.push(format!(
                    "{profile} {stage}: want {digest}, got {}",
                    g.map(String::as_str).unwrap_or("no such stage")
                ));
            }
        }
        if got.get(profile).map(BTreeMap::len) != Some(stages.len()) {
            differ.push(format!("{profile}: the stages differ from {GOLDEN}"));
        }
    }
    assert!(
        differ.is_empty(),
        "outputs differ from {GOLDEN} (see the file's module docs to regenerate it for an intended change):\n{}",
        differ.join("\n")
    );
}
