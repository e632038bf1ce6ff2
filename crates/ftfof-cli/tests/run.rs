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
    assert!(
        ["avx512", "avx2", "matrixmultiply"].contains(&kernel),
        "{kernel}"
    );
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
    // The old rows first (the fixed reference set keeps the baselines' names), then the
    // like-for-like set at the pick's apex and the paper's optimum of the built-in robots.
    assert_eq!(
        rows,
        [
            "optimal",
            "polynomial",
            "cycloid",
            "low-impact-cycloid",
            "mit-cheetah",
            "random-bezier",
            "polynomial-at-apex",
            "cycloid-at-apex",
            "low-impact-cycloid-at-apex",
            "mit-cheetah-at-apex",
            "paper-optimum",
        ]
    );
    // The fixed reference lift is the paper's optimum's apex, whatever the pick.
    let reference_lift = if profile == "MST-M3F" { 0.064 } else { 0.0229 };
    assert_eq!(table["reference_lift_m"], reference_lift);
    let apex = table["pick_apex_m"].as_f64().unwrap();
    for r in table["rows"].as_array().unwrap() {
        let name = r["trajectory"].as_str().unwrap();
        let set = r["set"].as_str().unwrap();
        match set {
            "reference" => assert_eq!(r["lift_height_m"], reference_lift, "{name}"),
            "like-for-like" => {
                assert!(name.ends_with("-at-apex"), "{name}");
                assert_eq!(r["lift_height_m"].as_f64().unwrap(), apex, "{name}");
            }
            _ => assert!(r["lift_height_m"].is_null(), "{name}"),
        }
    }
    // The pick's warning agrees with its row: set exactly when it gave no valid measurement.
    let pick = &table["rows"][0];
    let invalid = pick["detached"] == false
        || pick["flags"]
            .as_array()
            .unwrap()
            .iter()
            .any(|f| f == "foot_low_when_plate_arrived");
    assert_eq!(table["pick_warning"].is_null(), !invalid, "{pick}");
    assert_eq!(
        m["warnings"].as_array().map_or(0, |w| w.len()),
        usize::from(invalid)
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
    let o = ftfof(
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
    );
    // Today's MST-Q foot often gives a pick that does not detach on glass: every stage is done,
    // and the run says so with exit status 3 (check_run_folder checks the table agrees).
    let so = String::from_utf8_lossy(&o.stdout).into_owned();
    let se = String::from_utf8_lossy(&o.stderr).into_owned();
    match o.status.code() {
        Some(0) => {}
        Some(3) => assert!(
            se.contains("WARNING: The pick gave no valid measurement"),
            "{se}"
        ),
        c => panic!("exit status {c:?}\n{so}\n{se}"),
    }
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
    // The failure guard is on by default wherever the data hold failures.
    let unc = json(&d.path().join("q/optimize/selected.uncertainty.json"));
    assert_eq!(
        unc["failure_guard"].as_bool().unwrap(),
        unc["failures_known"].as_u64().unwrap() > 0,
        "{unc}"
    );
    assert_eq!(o.status.code() == Some(3), !table["pick_warning"].is_null());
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

/// A pick that gives no valid measurement on the platform ends `ftfof run` with a warning naming
/// the cause and what to change, exit status 3 (every stage done), the manifest's `warnings`,
/// and a banner at the top of the report. The comparison's platform (the study's `[compare]
/// platform_file`) puts the photo switch 0.5 m above the plate, which no foot path reaches, so
/// the pick cannot detach there whatever the optimiser chose or the platform's physics.
#[test]
fn a_pick_that_does_not_detach_ends_the_run_with_a_warning_and_exit_status_3() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("high-switch.toml"), "switch_height_m = 0.5\n").unwrap();
    std::fs::write(
        d.path().join("study.toml"),
        "[sample]\nn = 80\n[train]\nepochs = 4\nmse_comparison = false\n[optimize]\npopulation = 12\ngenerations = 4\n[compare]\nplatform_file = \"high-switch.toml\"\n",
    )
    .unwrap();
    let args = ["run", "--quick", "--study", "study.toml", "--out", "r"];
    let o = ftfof(&args, d.path());
    let (so, se) = (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    );
    assert_eq!(o.status.code(), Some(3), "{so}\n{se}");
    // The run's last word names the cause (the platform's flag) and what to change (the
    // compare stage said it once already, when it happened).
    let warning = se
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .filter(|l| l.starts_with("WARNING: The pick gave no valid measurement"))
        .unwrap_or_else(|| panic!("no warning in\n{se}"));
    assert!(warning.contains("photo_switch_not_fired"), "{warning}");
    assert!(warning.contains("500.0 mm above the plate"), "{warning}");
    assert!(warning.contains("failure guard"), "{warning}");
    assert!(warning.contains("exit status 3"), "{warning}");
    // Every stage is done: the outputs are valid, the pick is what does not work.
    let m = json(&d.path().join("r/manifest.json"));
    assert!(
        m["stages"]
            .as_array()
            .unwrap()
            .iter()
            .all(|s| s["status"] == "done" || s["status"] == "not-applicable"),
        "{m}"
    );
    assert!(
        m["warnings"][0]
            .as_str()
            .unwrap()
            .contains("photo_switch_not_fired"),
        "{m}"
    );
    let table = json(&d.path().join("r/compare/table.json"));
    assert_eq!(table["rows"][0]["detached"], false);
    assert!(
        table["pick_warning"]["causes"]
            .as_array()
            .unwrap()
            .contains(&serde_json::json!("photo_switch_not_fired"))
    );
    let md = std::fs::read_to_string(d.path().join("r/compare/table.md")).unwrap();
    assert!(
        md.contains("**WARNING: The pick gave no valid measurement"),
        "{md}"
    );
    // The report says it at the top, before the table of contents.
    let page = std::fs::read_to_string(d.path().join("r/report.html")).unwrap();
    let banner = page
        .find("id=\"pick-warning\"")
        .expect("the report has the pick banner");
    assert!(banner < page.find("<nav>").unwrap());
    assert!(page[banner..].contains("photo_switch_not_fired"));
    // A rerun skips every stage and says it again, with the same status.
    let o = ftfof(&args, d.path());
    assert_eq!(o.status.code(), Some(3));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("WARNING: The pick gave no valid measurement")
    );
}
