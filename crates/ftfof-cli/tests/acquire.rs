//! `ftfof acquire` and `ftfof import` exercised as a user would.

use std::path::Path;

mod common;
use common::{ftfof, text};

fn ok(args: &[&str], cwd: &Path) -> String {
    let o = ftfof(args, cwd);
    let (so, se) = text(&o);
    assert!(o.status.success(), "ftfof {args:?} failed:\n{so}\n{se}");
    so
}

#[test]
fn sample_acquire_import_pipeline() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(&["sample", "--n", "12", "--seed", "4", "--out", "set"], p);
    for out in ["data", "again"] {
        let so = ok(
            &[
                "acquire",
                "--platform",
                "virtual",
                "--surface",
                "painted",
                "--set",
                "set/trajectories.csv",
                "--out",
                out,
                "--seed",
                "9",
                "--threads",
                "2",
            ],
            p,
        );
        assert!(so.contains("acquired 12 trials"), "{so}");
    }
    let a = std::fs::read(p.join("data/manifest.json")).unwrap();
    let b = std::fs::read(p.join("again/manifest.json")).unwrap();
    assert_eq!(a, b, "same seed, same data set (hashes in the manifest)");
    for f in ["meta.json", "traj.csv", "force.csv", "imu.csv"] {
        assert!(p.join("data/sample-00000").join(f).exists(), "{f}");
    }
    let so = ok(&["import", "data"], p);
    assert!(so.contains("imported 12 trial(s)"), "{so}");
    let series = std::fs::read_to_string(p.join("data/derived/series.csv")).unwrap();
    let mut lines = series.lines();
    assert_eq!(
        lines.next().unwrap(),
        "trial,k,t_s,x_m,z_m,vx_mps,vz_mps,fd_N,fp_N"
    );
    assert_eq!(lines.count(), 12 * 100);
    let features = std::fs::read_to_string(p.join("data/derived/features.csv")).unwrap();
    assert_eq!(features.lines().count(), 13);
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(p.join("data/derived/import_report.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(report["imported"].as_array().unwrap().len(), 12);
    // Writing into a folder that already holds a data set needs --force.
    let o = ftfof(
        &["acquire", "--set", "set/trajectories.csv", "--out", "data"],
        p,
    );
    let (_, se) = text(&o);
    assert!(
        !o.status.success() && se.contains("already holds files"),
        "{se}"
    );
}

#[test]
fn baselines_give_the_comparison_runs() {
    let d = tempfile::tempdir().unwrap();
    let so = ok(
        &[
            "acquire",
            "--baselines",
            "--out",
            "cmp",
            "--seed",
            "0",
            "--quiet",
        ],
        d.path(),
    );
    for name in [
        "polynomial",
        "cycloid",
        "low-impact-cycloid",
        "mit-cheetah",
        "paper-optimum",
    ] {
        assert!(so.contains(name), "{name} missing:\n{so}");
    }
    // The optimum's max F_d is the lowest of the comparison.
    let fd = |name: &str| -> f64 {
        let line = so
            .lines()
            .find(|l| l.trim_start().starts_with(name))
            .unwrap_or_else(|| panic!("{name}: {so}"));
        line.split_whitespace().nth(1).unwrap().parse().unwrap()
    };
    assert!(fd("paper-optimum") < fd("cycloid"), "{so}");
    assert!(fd("paper-optimum") < fd("polynomial"), "{so}");
}

#[test]
fn import_refuses_bad_trials_unless_skipped() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(&["sample", "--n", "3", "--seed", "2", "--out", "set"], p);
    ok(
        &[
            "acquire",
            "--set",
            "set/trajectories.csv",
            "--out",
            "data",
            "--quiet",
        ],
        p,
    );
    // A hand-edited file no longer matches the manifest.
    let force = p.join("data/sample-00001/force.csv");
    let s = std::fs::read_to_string(&force).unwrap();
    let mut lines: Vec<String> = s.lines().map(String::from).collect();
    let mut fields: Vec<&str> = lines[10].split(',').collect();
    fields[3] = "NaN";
    lines[10] = fields.join(",");
    std::fs::write(&force, lines.join("\n") + "\n").unwrap();
    let o = ftfof(&["import", "data"], p);
    let (_, se) = text(&o);
    assert!(!o.status.success());
    assert!(
        se.contains("manifest") && se.contains("sample-00001/force.csv"),
        "{se}"
    );
    // Without the manifest: refused with file and line, then imported with --skip-bad.
    std::fs::remove_file(p.join("data/manifest.json")).unwrap();
    let o = ftfof(&["import", "data"], p);
    let (_, se) = text(&o);
    assert!(!o.status.success());
    assert!(se.contains("force.csv:11") && se.contains("NaN"), "{se}");
    assert!(se.contains("--skip-bad"), "{se}");
    let so = ok(&["import", "data", "--skip-bad"], p);
    assert!(so.contains("imported 2 trial(s)"), "{so}");
    assert!(
        so.contains("skipped 1 bad trial(s)") && so.contains("sample-00001"),
        "{so}"
    );
}

#[test]
fn unknown_surface_and_missing_input_are_clear_errors() {
    let d = tempfile::tempdir().unwrap();
    let o = ftfof(
        &[
            "acquire",
            "--baselines",
            "--surface",
            "marble",
            "--out",
            "x",
        ],
        d.path(),
    );
    let (_, se) = text(&o);
    assert!(
        !o.status.success() && se.contains("marble") && se.contains("painted"),
        "{se}"
    );
    let o = ftfof(&["acquire", "--out", "x"], d.path());
    let (_, se) = text(&o);
    assert!(!o.status.success() && se.contains("--set"), "{se}");
    std::fs::write(d.path().join("bad.csv"), "id,draw\n0,0\n").unwrap();
    let o = ftfof(&["acquire", "--set", "bad.csv", "--out", "x"], d.path());
    let (_, se) = text(&o);
    assert!(
        !o.status.success() && se.contains("bad.csv:1") && se.contains("missing column"),
        "{se}"
    );
}

/// A set drawn with one duration is refused under a profile with another (it used to record
/// 1-s trials under a 0.6-s profile without a word), naming both values and the file and line.
#[test]
fn a_set_with_another_duration_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    ok(&["sample", "--n", "3", "--seed", "4", "--out", "set"], p);
    let text_m3f = ok(&["profile", "show", "mst-m3f"], p);
    let fast = text_m3f.replacen("duration_s = 1.0", "duration_s = 0.6", 1);
    assert_ne!(fast, text_m3f, "the template names duration_s");
    std::fs::write(p.join("fast.toml"), fast).unwrap();
    let o = ftfof(
        &[
            "acquire",
            "--profile",
            "fast.toml",
            "--set",
            "set/trajectories.csv",
            "--out",
            "data",
        ],
        p,
    );
    let (_, se) = text(&o);
    let se = se.replace("\n  │ ", " ");
    assert!(!o.status.success(), "{se}");
    assert!(se.contains("trajectories.csv:2"), "{se}");
    assert!(se.contains("column `d1_s` is 0.3333333333333333 s"), "{se}");
    assert!(se.contains("(duration_s = 0.6 s)"), "{se}");
    assert!(!p.join("data/manifest.json").exists());
}

/// A comparison row that did not detach names its recording relative to the comparison
/// folder, so the same comparison in two folders writes the same table.json.
#[test]
fn a_non_detaching_row_names_no_absolute_path() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    // A foot path that never rises more than 1 mm: the pad cannot peel off.
    let mut pts = vec![[0.0, 0.0, 0.0]; 3];
    for k in 3..13 {
        pts.push([0.01 * k as f64, 0.0, 0.001]);
    }
    pts.extend(vec![[0.12, 0.0, 0.0]; 3]);
    let file = serde_json::json!({
        "format": "ftfof-trajectory",
        "version": 1,
        "profile": "MST-M3F",
        "control_points_m": pts,
        "segment_durations_s": [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
    });
    std::fs::write(p.join("low.trajectory.json"), file.to_string()).unwrap();
    let mut tables = Vec::new();
    for out in ["one", "elsewhere/two"] {
        ok(
            &[
                "compare",
                "--trajectory",
                "low.trajectory.json",
                "--out",
                out,
                "--quiet",
            ],
            p,
        );
        tables.push(std::fs::read_to_string(p.join(out).join("table.json")).unwrap());
    }
    let t: serde_json::Value = serde_json::from_str(&tables[0]).unwrap();
    let optimal = t["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["trajectory"] == "optimal")
        .unwrap();
    assert_eq!(optimal["detached"], false, "{optimal}");
    let flags = optimal["flags"].to_string();
    assert!(flags.contains("recordings/optimal/"), "{flags}");
    assert!(!flags.contains(&p.display().to_string()), "{flags}");
    assert_eq!(tables[0], tables[1]);
}
