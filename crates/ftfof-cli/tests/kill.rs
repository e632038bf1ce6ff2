//! SIGKILL at arbitrary points of `ftfof run`: no signal handler runs, so nothing is flushed or
//! checkpointed on the way out. The run folder must still be consistent (atomic writes, the
//! manifest recording a stage as running until its outputs are complete), and rerunning
//! `ftfof run` on it must complete with the data outputs of an uninterrupted run with the same
//! seed, byte for byte.
#![cfg(unix)]

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Small enough that a debug-build run takes a few seconds, large enough that every stage runs
/// long enough to be killed in (NSGA-II writes a checkpoint every 50 generations).
const STUDY: &str = "[sample]\nn = 40\n[train]\nepochs = 4\nmse_comparison = false\n[optimize]\ngenerations = 120\n";

fn args(out: &str) -> Vec<String> {
    [
        "run",
        "--quick",
        "--study",
        "study.toml",
        "--quiet",
        "--out",
        out,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// The uninterrupted reference run, with `--json` instead of `--quiet` (the output files do not
/// depend on it); returns its stdout.
fn reference_run(dir: &Path, out: &str) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_ftfof"))
        .args([
            "run",
            "--quick",
            "--study",
            "study.toml",
            "--json",
            "--out",
            out,
        ])
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .output()
        .expect("ftfof runs");
    assert!(
        completed(&o.status),
        "the reference run failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

fn spawn(dir: &Path, out: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_ftfof"))
        .args(args(out))
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("ftfof starts")
}

/// A run that finished every stage: exit status 0, or 3 when its pick gave no valid measurement
/// on the platform (a warning, not a failed stage; which of the two a tiny study's pick gets
/// depends on the platform and the GEMM path, and this test compares outputs, not picks).
fn completed(status: &std::process::ExitStatus) -> bool {
    status.success() || status.code() == Some(3)
}

fn run_to_end(dir: &Path, out: &str) -> Output {
    let o = Command::new(env!("CARGO_BIN_EXE_ftfof"))
        .args(args(out))
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .output()
        .expect("ftfof runs");
    assert!(
        completed(&o.status),
        "ftfof run --out {out} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn manifest(run: &Path) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(run.join("manifest.json")).ok()?;
    // A reader never sees a half-written manifest (atomic rename); a parse failure here would
    // be a bug, so it is not silently retried.
    Some(serde_json::from_str(&text).expect("manifest.json is always complete JSON"))
}

fn stage_status(run: &Path, stage: &str) -> Option<String> {
    let m = manifest(run)?;
    m["stages"]
        .as_array()?
        .iter()
        .find(|s| s["name"] == stage)
        .map(|s| s["status"].as_str().unwrap_or("").to_string())
}

/// Every data output of a finished run: path → SHA-256, from the manifest (the report, which
/// shows wall times, is left out).
fn data_outputs(run: &Path) -> BTreeMap<String, String> {
    let m = manifest(run).expect("a finished run has a manifest");
    let mut out = BTreeMap::new();
    for s in m["stages"].as_array().unwrap() {
        assert_eq!(s["status"], "done", "stage {} is not done", s["name"]);
        if s["name"] == "report" {
            continue;
        }
        for (path, hash) in s["outputs"].as_object().unwrap() {
            out.insert(path.clone(), hash.as_str().unwrap().to_string());
        }
    }
    out
}

/// Checks that the hashes recorded in the manifest are those of the files on disk (the rerun
/// did not record outputs it then failed to write, or skip a stage whose files changed).
fn check_files_match_manifest(run: &Path, outputs: &BTreeMap<String, String>) {
    use sha2::Digest;
    for (path, hash) in outputs {
        let bytes = std::fs::read(run.join(path)).unwrap_or_else(|e| panic!("{path}: {e}"));
        let h: String = sha2::Sha256::digest(&bytes)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(&h, hash, "{path}: file differs from its manifest hash");
    }
}

/// When to kill.
#[derive(Debug, Clone, Copy)]
enum When {
    /// As soon as the manifest shows this stage running.
    StageRunning(&'static str),
    /// As soon as this file exists below the run folder (e.g. the first checkpoint).
    FileExists(&'static str),
    /// After a fixed delay from the start.
    After(Duration),
}

/// Starts a run in `out`, SIGKILLs it at `when`, and returns whether it was still running when
/// killed (a run that finished first is not an interruption).
fn kill_at(dir: &Path, out: &str, when: When) -> bool {
    let mut child = spawn(dir, out);
    let run = dir.join(out);
    let t0 = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        let now = match when {
            When::StageRunning(stage) => stage_status(&run, stage).as_deref() == Some("running"),
            When::FileExists(f) => run.join(f).exists(),
            When::After(d) => t0.elapsed() >= d,
        };
        if now {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "{when:?} never happened"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    use std::os::unix::process::ExitStatusExt;
    status.signal() == Some(9)
}

/// For each sequence of `points`: kills a run in a fresh folder at each point in turn (each
/// kill after the first hits a rerun that is resuming), finishes it, and compares its outputs
/// with an uninterrupted run's.
fn check_kill_points(points: &[Vec<When>]) {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    std::fs::write(p.join("study.toml"), STUDY).unwrap();
    let t0 = Instant::now();
    let events = reference_run(p, "straight");
    // The first event is the up-front estimate (estimate.rs), before any stage.
    let first: serde_json::Value = serde_json::from_str(events.lines().next().unwrap()).unwrap();
    assert_eq!(first["event"], "estimate", "{events}");
    assert!(first["total_s_max"].as_f64().unwrap() > 0.0, "{first}");
    assert!(first["train_memory_bytes"].as_u64().unwrap() > 0, "{first}");
    let reference = data_outputs(&p.join("straight"));
    assert!(reference.keys().any(|k| k.starts_with("optimize/")));
    let straight_s = t0.elapsed();
    eprintln!("uninterrupted run: {straight_s:?}");

    let mut interrupted = 0;
    let mut attempts = 0;
    for (i, kills) in points.iter().enumerate() {
        let out = format!("killed-{i}");
        // Each kill after the first hits a rerun that is itself resuming.
        for &when in kills.iter() {
            let killed = kill_at(p, &out, when);
            attempts += 1;
            interrupted += usize::from(killed);
            let status = stage_status(&p.join(&out), "report");
            eprintln!("{kills:?} / {when:?}: killed = {killed}, report = {status:?}");
        }
        run_to_end(p, &out);
        let got = data_outputs(&p.join(&out));
        check_files_match_manifest(&p.join(&out), &got);
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            reference.keys().collect::<Vec<_>>(),
            "{kills:?}: the resumed run wrote other files"
        );
        for (path, hash) in &reference {
            assert_eq!(
                &got[path], hash,
                "{kills:?}: {path} differs from the uninterrupted run's"
            );
        }
    }
    // The points are chosen inside the run; if most of them missed, the test proves nothing.
    assert!(
        interrupted * 2 > attempts,
        "only {interrupted} of {attempts} kill points hit a running process"
    );
}

/// A kill in each stage that writes data, and at a few fixed delays.
#[test]
fn sigkill_anywhere_then_rerun_matches_an_uninterrupted_run() {
    use When::*;
    check_kill_points(&[
        vec![StageRunning("sample")],
        vec![StageRunning("acquire")],
        vec![StageRunning("train")],
        vec![FileExists("models/fd.checkpoint.safetensors")],
        vec![StageRunning("optimize")],
        vec![FileExists("optimize/checkpoint.json")],
        vec![StageRunning("compare")],
        vec![After(Duration::from_millis(40))],
        vec![After(Duration::from_millis(400))],
        // Killed in training, then again while the rerun continues training and in NSGA-II.
        vec![
            FileExists("models/fd.checkpoint.safetensors"),
            After(Duration::from_millis(150)),
            FileExists("optimize/checkpoint.json"),
        ],
    ]);
}

/// Many more delays, spread over the whole run (slow: run with `--ignored`).
#[test]
#[ignore]
fn sigkill_at_many_delays_then_rerun_matches_an_uninterrupted_run() {
    let points: Vec<Vec<When>> = (0..30)
        .map(|k| vec![When::After(Duration::from_millis(20 + 80 * k))])
        .collect();
    check_kill_points(&points);
}
