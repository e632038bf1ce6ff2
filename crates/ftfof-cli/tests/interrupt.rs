//! Ctrl-C during `ftfof run`: a checkpoint is written, the run folder stays consistent, and the
//! rerun finishes with the outputs of an uninterrupted run.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn manifest_stage_status(run: &Path, stage: &str) -> Option<String> {
    let text = std::fs::read_to_string(run.join("manifest.json")).ok()?;
    let m: serde_json::Value = serde_json::from_str(&text).ok()?;
    m["stages"]
        .as_array()?
        .iter()
        .find(|s| s["name"] == stage)
        .map(|s| s["status"].as_str().unwrap_or("").to_string())
}

#[test]
fn sigint_during_optimisation_checkpoints_and_the_rerun_matches_an_uninterrupted_run() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    std::fs::write(p.join("study.toml"), "[sample]\nn = 60\n[train]\nepochs = 3\nmse_comparison = false\n[optimize]\ngenerations = 400\n").unwrap();
    let args = ["run", "--quick", "--study", "study.toml", "--quiet"];

    let mut child = Command::new(env!("CARGO_BIN_EXE_ftfof"))
        .args(args)
        .args(["--out", "interrupted"])
        .current_dir(p)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let run = p.join("interrupted");
    let t0 = Instant::now();
    // Wait until NSGA-II has written its first checkpoint, then press Ctrl-C.
    while !(manifest_stage_status(&run, "optimize").as_deref() == Some("running")
        && run.join("optimize/checkpoint.json").exists())
    {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "optimize never started"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be interrupted"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "an interrupted run must not report success"
    );
    assert!(stderr.contains("interrupted at generation"), "{stderr}");
    // The advice is what works for `run`: rerun it (it has no --resume).
    assert!(
        stderr.contains("rerun `ftfof run` with the same options") && !stderr.contains("--resume"),
        "{stderr}"
    );
    assert_eq!(
        manifest_stage_status(&run, "optimize").as_deref(),
        Some("running")
    );

    // The rerun continues (from the checkpoint) and completes.
    let o = Command::new(env!("CARGO_BIN_EXE_ftfof"))
        .args(args)
        .args(["--out", "interrupted"])
        .current_dir(p)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        manifest_stage_status(&run, "report").as_deref(),
        Some("done")
    );

    let o = Command::new(env!("CARGO_BIN_EXE_ftfof"))
        .args(args)
        .args(["--out", "straight"])
        .current_dir(p)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "optimize/pareto.csv",
        "optimize/history.csv",
        "optimize/selected.json",
        "compare/table.json",
        "models/fd.safetensors",
    ] {
        assert_eq!(
            std::fs::read(run.join(f)).unwrap(),
            std::fs::read(p.join("straight").join(f)).unwrap(),
            "{f} differs after the interruption"
        );
    }
}
