//! The `ftfof` binary exercised as a user would.

use std::path::Path;

mod common;
use common::{ftfof, text};

fn builtin_toml(dir: &Path) -> String {
    let o = ftfof(&["profile", "show", "mst-m3f"], dir);
    assert!(o.status.success());
    String::from_utf8(o.stdout).unwrap()
}

#[test]
fn sample_writes_a_reproducible_climbable_set() {
    let d = tempfile::tempdir().unwrap();
    for out in ["a", "b"] {
        let o = ftfof(
            &[
                "sample",
                "--profile",
                "mst-m3f",
                "--n",
                "40",
                "--seed",
                "1",
                "--out",
                out,
            ],
            d.path(),
        );
        let (so, se) = text(&o);
        assert!(o.status.success(), "{se}");
        assert!(so.contains("kept 40 climbable trajectories"), "{so}");
    }
    let a = std::fs::read(d.path().join("a/trajectories.csv")).unwrap();
    let b = std::fs::read(d.path().join("b/trajectories.csv")).unwrap();
    assert_eq!(a, b, "same seed, same bytes");
    let csv = String::from_utf8(a).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header.len(), 4 + 12 + 12 + 48 + 3);
    assert_eq!(&header[4..7], ["P3x_m", "P4x_m", "P5x_m"]);
    assert_eq!(lines.count(), 40);
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(d.path().join("a/sample_report.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(report["kept"], 40);
    assert_eq!(
        report["draws"].as_u64().unwrap(),
        report["rejected"].as_u64().unwrap() + 40
    );
    assert!(
        report["rejections_by_rule"]
            .as_array()
            .unwrap()
            .iter()
            .any(|r| r["rule"] == "no_bending")
    );
    // Another seed gives another set.
    let o = ftfof(
        &["sample", "--n", "40", "--seed", "2", "--out", "c"],
        d.path(),
    );
    assert!(o.status.success());
    assert_ne!(
        std::fs::read(d.path().join("c/trajectories.csv")).unwrap(),
        b
    );
}

#[test]
fn toml_errors_show_file_line_and_the_unknown_key() {
    let d = tempfile::tempdir().unwrap();
    let bad = builtin_toml(d.path()).replacen("samples = 100", "samples = 100\nsampels = 3", 1);
    std::fs::write(d.path().join("bad.toml"), &bad).unwrap();
    let o = ftfof(&["sample", "--profile", "bad.toml", "--n", "5"], d.path());
    let (_, se) = text(&o);
    assert!(!o.status.success());
    let line = bad.lines().position(|l| l.starts_with("sampels")).unwrap() + 1;
    assert!(se.contains(&format!("bad.toml:{line}:1")), "{se}");
    assert!(se.contains("unknown field `sampels`"), "{se}");
    assert!(!se.contains("panicked"), "{se}");
}

#[test]
fn infeasible_profile_names_rule_and_numbers() {
    let d = tempfile::tempdir().unwrap();
    let bad = builtin_toml(d.path()).replacen(
        "detachment_height_m = 0.009",
        "detachment_height_m = 0.07",
        1,
    );
    std::fs::write(d.path().join("inf.toml"), &bad).unwrap();
    let o = ftfof(&["profile", "check", "inf.toml"], d.path());
    let (_, se) = text(&o);
    assert!(!o.status.success());
    assert!(
        se.contains("P5z")
            && se.contains("0.07")
            && se.contains("0.064")
            && se.contains("transition point"),
        "{se}"
    );
    let line = bad.lines().position(|l| l.starts_with("P5z")).unwrap() + 1;
    assert!(se.contains(&format!("inf.toml:{line}:")), "{se}");
}

#[test]
fn shown_profile_round_trips_and_unknown_names_are_listed() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("mine.toml"), builtin_toml(d.path())).unwrap();
    let o = ftfof(&["profile", "check", "mine.toml"], d.path());
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    assert!(so.contains("ok: the profile is valid"), "{so}");
    assert!(
        so.contains("leg (illustrative") && so.contains("knee_pitch"),
        "{so}"
    );
    let o = ftfof(&["profile", "check", "mst-z"], d.path());
    let (_, se) = text(&o);
    assert!(
        !o.status.success() && se.contains("mst-m3f,") && se.contains("mst-q"),
        "{se}"
    );
    let o = ftfof(&["profile", "list"], d.path());
    assert!(text(&o).0.contains("mst-q"));
}

#[test]
fn evaluate_the_papers_optimum_and_reject_bad_vectors() {
    let d = tempfile::tempdir().unwrap();
    let o = ftfof(
        &[
            "evaluate",
            "--profile",
            "mst-m3f",
            "--mm",
            "--decision",
            "2.3,18.3,31.4,108.8,123.7,124.5,23.6,25.5,29.0,48.6,30.5,11.1",
            "--out",
            "opt.csv",
        ],
        d.path(),
    );
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    assert!(so.contains("max z = 63.98"), "{so}");
    assert!(
        so.contains("rules: met") && so.trim_end().ends_with("wrote opt.csv"),
        "{so}"
    );
    let csv = std::fs::read_to_string(d.path().join("opt.csv")).unwrap();
    assert_eq!(csv.lines().count(), 101);
    let o = ftfof(&["evaluate", "--decision", "1,2,3"], d.path());
    assert!(!o.status.success() && text(&o).1.contains("needs 12"));
    let o = ftfof(
        &[
            "evaluate",
            "--mm",
            "--decision",
            "2.3,18.3,31.4,108.8,123.7,124.5,1.0,25.5,29.0,48.6,30.5,11.1",
        ],
        d.path(),
    );
    let (so, _) = text(&o);
    assert!(so.contains("BROKEN") && so.contains("P3z"), "{so}");
}

#[test]
fn mstq_rejects_the_analytic_baselines() {
    let d = tempfile::tempdir().unwrap();
    let o = ftfof(&["baselines", "--profile", "mst-q", "--out", "b"], d.path());
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    for name in ["polynomial", "cycloid", "low-impact-cycloid", "mit-cheetah"] {
        let line = so
            .lines()
            .find(|l| l.trim_start().starts_with(name))
            .unwrap();
        assert!(line.contains("violated: detachment_corridor.x"), "{line}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("b/baselines.json")).unwrap())
            .unwrap();
    assert_eq!(json.as_array().unwrap().len(), 5);
}

/// The GEMM-path switch: `portable` is accepted, a typo is an error naming the variable (not
/// silently the default path).
#[test]
fn gemm_path_switch_is_checked() {
    let d = tempfile::tempdir().unwrap();
    let run = |value: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_ftfof"))
            .args(["profile", "list"])
            .current_dir(d.path())
            .env("NO_COLOR", "1")
            .env("FTFOF_GEMM", value)
            .output()
            .unwrap()
    };
    assert!(run("portable").status.success());
    assert!(run("auto").status.success());
    let o = run("avx2");
    let (_, se) = text(&o);
    assert!(!o.status.success());
    assert!(
        se.contains("FTFOF_GEMM") && se.contains("`avx2` is not a GEMM path"),
        "{se}"
    );
}
