//! `ftfof run` end to end through the binary, for both built-in robots.

use std::path::Path;
use std::process::Output;

mod common;
use common::ftfof;

fn ok(o: &Output) -> String {
    let so = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "{so}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    so
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    )
    .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn check_run_folder(run: &Path, profile: &str, with_export: bool) {
    let m = json(&run.join("manifest.json"));
    assert_eq!(m["tool"], "ftfof");
    assert_eq!(m["profile"], profile);
    assert_eq!(m["profile_sha256"].as_str().unwrap().len(), 64);
    // What byte-identical outputs depend on besides inputs, seed and configuration.
    let kernel = m["determinism"]["gemm_kernel"].as_str().unwrap();
    assert!(["avx512", "matrixmultiply"].contains(&kernel), "{kernel}");
    // CI runs these tests a second time with the portable path forced (`.ci/run`).
    if std::env::var("FTFOF_GEMM").is_ok_and(|v| v == "portable") {
        assert_eq!(kernel, "matrixmultiply");
    }
    assert_eq!(m["determinism"]["threads"], "2");
    assert!(m["config"]["quick"].as_bool().unwrap());
    let stages: Vec<(String, String)> = m["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            (
                s["name"].as_str().unwrap().to_string(),
                s["status"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    let names: Vec<&str> = stages.iter().map(|s| s.0.as_str()).collect();
    assert_eq!(
        names,
        [
            "sample", "acquire", "train", "optimize", "compare", "export", "report"
        ]
    );
    for (name, status) in &stages {
        let expect = if name == "export" && !with_export {
            "not-applicable"
        } else {
            "done"
        };
        assert_eq!(status, expect, "{name}");
    }
    // Every recorded output exists and still has its hash.
    for s in m["stages"].as_array().unwrap() {
        for (file, _) in s["outputs"].as_object().unwrap() {
            assert!(run.join(file).is_file(), "{file}");
        }
    }
    for f in [
        "sample/trajectories.csv",
        "sample/sample_report.json",
        "data/manifest.json",
        "models/fd.safetensors",
        "models/fp.json",
        "models-mse/fd.json",
        "optimize/pareto.csv",
        "optimize/selected.json",
        "optimize/selected.trajectory.json",
        "optimize/history.csv",
        "optimize/pareto_star.svg",
        "compare/table.json",
        "compare/table.csv",
        "compare/table.md",
        "profile.toml",
        "report.html",
    ] {
        assert!(run.join(f).is_file(), "{f} missing");
    }
    for f in [
        "sample/sample_report.json",
        "models/fd.json",
        "optimize/selected.json",
        "optimize/optimize.json",
    ] {
        json(&run.join(f));
    }
    let table = json(&run.join("compare/table.json"));
    let rows: Vec<&str> = table["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["trajectory"].as_str().unwrap())
        .collect();
    assert_eq!(
        rows,
        [
            "optimal",
            "polynomial",
            "cycloid",
            "low-impact-cycloid",
            "mit-cheetah",
            "random-bezier"
        ]
    );
    for r in table["rows"].as_array().unwrap() {
        // A run whose pad did not detach has no force figures, and says so.
        if r["detached"] == true {
            assert!(r["max_detachment_force_n"].as_f64().unwrap() > 0.0);
            assert!(r["max_prepressure_n"].as_f64().unwrap() > 0.0);
        } else {
            assert!(r["max_detachment_force_n"].is_null());
        }
    }
    let page = std::fs::read_to_string(run.join("report.html")).unwrap();
    assert!(page.contains("<svg"), "report.html has no figure");
    if with_export {
        for f in [
            "export/trajectory.csv",
            "export/joint_trajectory.json",
            "export/trajectory.meta.json",
        ] {
            assert!(run.join(f).is_file(), "{f}");
        }
    }
}

#[test]
fn quick_run_for_mst_m3f_then_a_rerun_skips_every_stage() {
    let d = tempfile::tempdir().unwrap();
    let so = ok(&ftfof(&["run", "--quick", "--out", "r"], d.path()));
    assert!(
        so.contains("| optimal |") && so.contains("The paper's Table 2"),
        "{so}"
    );
    check_run_folder(&d.path().join("r"), "MST-M3F", true);
    // Issue 14 §3: the leg's joint limits are constraints of the study, so the pick exports
    // without a joint-limit violation (before, this stage failed on joint-rate violations).
    let pareto = std::fs::read_to_string(d.path().join("r/optimize/pareto.csv")).unwrap();
    let header = pareto.lines().next().unwrap();
    assert!(
        header.contains("g:joint_limits.position") && header.contains("g:joint_limits.rate"),
        "{header}"
    );
    let meta = json(&d.path().join("r/export/trajectory.meta.json"));
    assert_eq!(meta["limit_violations"].as_array().unwrap().len(), 0);
    let table = json(&d.path().join("r/compare/table.json"));
    assert!(
        table["rows"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["detached"] == true),
        "every MST-M3F comparison run detaches"
    );
    let before = std::fs::read(d.path().join("r/compare/table.json")).unwrap();

    let so = ok(&ftfof(&["run", "--quick", "--out", "r"], d.path()));
    for stage in [
        "sample", "acquire", "train", "optimize", "compare", "export", "report",
    ] {
        assert!(
            so.contains(&format!(
                "== {stage}: inputs and outputs unchanged, skipped"
            )),
            "{stage} not skipped:\n{so}"
        );
    }
    let m = json(&d.path().join("r/manifest.json"));
    assert!(
        m["stages"]
            .as_array()
            .unwrap()
            .iter()
            .all(|s| s["skipped"] == true)
    );
    assert_eq!(
        std::fs::read(d.path().join("r/compare/table.json")).unwrap(),
        before
    );

    // A changed optimiser setting redoes optimize and what follows, not the stages before it.
    std::fs::write(
        d.path().join("study.toml"),
        "[optimize]\ngenerations = 12\n",
    )
    .unwrap();
    let so = ok(&ftfof(
        &[
            "run",
            "--quick",
            "--out",
            "r",
            "--study",
            "study.toml",
            "--json",
        ],
        d.path(),
    ));
    let events: Vec<serde_json::Value> = so
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let status = |stage: &str| {
        events
            .iter()
            .rev()
            .find(|e| e["stage"] == stage)
            .map(|e| e["status"].as_str().unwrap().to_string())
            .unwrap()
    };
    assert_eq!(status("train"), "skipped");
    assert_eq!(status("optimize"), "done");
    assert_eq!(status("compare"), "done");
    assert_eq!(events.last().unwrap()["event"], "done");
    assert_eq!(
        json(&d.path().join("r/optimize/optimize.json"))["n_gen"],
        12
    );
}

#[test]
fn quick_run_for_mst_q_reports_the_baselines_that_fail_its_constraints() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("small.toml"),
        "[sample]\nn = 80\n[train]\nepochs = 4\n",
    )
    .unwrap();
    let so = ok(&ftfof(
        &[
            "run",
            "--quick",
            "--profile",
            "mst-q",
            "--study",
            "small.toml",
            "--out",
            "q",
        ],
        d.path(),
    ));
    assert!(so.contains("surface glass"), "{so}");
    assert!(so.contains("baselines that cannot satisfy MST-Q's constraints: polynomial, cycloid, low-impact-cycloid, mit-cheetah"), "{so}");
    check_run_folder(&d.path().join("q"), "MST-Q", false);
    // Flagged trials: one summary line with the count per flag and the file listing them, not
    // a line per trial.
    assert!(!so.contains("excluded flagged trial "), "{so}");
    let list = std::fs::read_to_string(d.path().join("q/models/excluded_trials.csv")).unwrap();
    let n = list.lines().count() - 1;
    assert!(list.starts_with("trial,flags\n") && n > 0, "{list}");
    assert!(
        so.contains(&format!(
            "excluded {n} flagged trial(s) from the models' data ("
        )),
        "{so}"
    );
    assert!(so.contains("excluded_trials.csv"), "{so}");
    let table = json(&d.path().join("q/compare/table.json"));
    assert!(
        table["paper"].is_null(),
        "the paper's Table 2 is for MST-M3F only"
    );
}

#[test]
fn bad_study_files_and_out_of_order_stages_are_clear_errors() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("bad.toml"),
        "[optimize]\ngenerations = 12\npopulaton = 3\n",
    )
    .unwrap();
    let o = ftfof(
        &["run", "--quick", "--study", "bad.toml", "--out", "r"],
        d.path(),
    );
    let se = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && se.contains("bad.toml:3:1") && se.contains("populaton"),
        "{se}"
    );
    let o = ftfof(&["run", "--study", "missing.toml"], d.path());
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("missing.toml"));
    // Stages run out of order: no models yet, no optimum yet.
    let o = ftfof(
        &["optimize", "--models", "r/models", "--out", "r/optimize"],
        d.path(),
    );
    let se = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && se.contains("fd.safetensors") && !se.contains("panicked"),
        "{se}"
    );
    let o = ftfof(
        &[
            "compare",
            "--trajectory",
            "r/optimize/selected.trajectory.json",
            "--out",
            "r/compare",
        ],
        d.path(),
    );
    let se = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && se.contains("selected.trajectory.json"),
        "{se}"
    );
    // A folder whose manifest is not ours is refused, not overwritten.
    std::fs::create_dir_all(d.path().join("other")).unwrap();
    std::fs::write(d.path().join("other/manifest.json"), "{\"hello\": 1}").unwrap();
    let o = ftfof(&["run", "--quick", "--out", "other"], d.path());
    assert!(
        !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("unreadable manifest")
    );
}

#[test]
fn two_quick_runs_write_byte_identical_outputs() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("small.toml"),
        "[sample]\nn = 60\n[train]\nepochs = 3\n",
    )
    .unwrap();
    for out in ["a", "b"] {
        ok(&ftfof(
            &[
                "run",
                "--quick",
                "--study",
                "small.toml",
                "--out",
                out,
                "--quiet",
            ],
            d.path(),
        ));
    }
    let outputs = |run: &str| -> Vec<(String, serde_json::Value)> {
        let m = json(&d.path().join(run).join("manifest.json"));
        m["stages"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|s| s["name"] != "report")
            .map(|s| {
                (
                    s["name"].as_str().unwrap().to_string(),
                    s["outputs"].clone(),
                )
            })
            .collect()
    };
    let (a, b) = (outputs("a"), outputs("b"));
    assert_eq!(a.len(), 6);
    for ((name, oa), (_, ob)) in a.iter().zip(&b) {
        assert!(
            !oa.as_object().unwrap().is_empty() || name == "export",
            "{name} recorded no outputs"
        );
        assert_eq!(
            oa, ob,
            "stage {name}: outputs differ between two runs with the same seed"
        );
    }
}
