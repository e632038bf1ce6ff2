//! `ftfof calibrate` as a user runs it: a small end-to-end fit on recordings made with a
//! `--platform-file`, the fitted table accepted back by `acquire`, and bad inputs each with a
//! clear message naming the file or key.

use std::path::Path;

mod common;
use common::{ftfof, text};

/// These tests exercise the calibration tool on MST-M3F with physics-model.md's foot
/// (`mst-m3f-v0`, the preset their truths and figures were chosen around; the default foot is
/// the Table 2 calibration of issue 16): every `sample`, `acquire`, `calibrate` and `compare`
/// without a `--profile` of its own runs on `v0.toml`, the built-in profile with
/// `[platform] foot_preset = "mst-m3f-v0"`, written into the test folder.
fn on_v0<'a>(args: &[&'a str], cwd: &Path) -> Vec<&'a str> {
    let mut v = args.to_vec();
    let sub = ["sample", "acquire", "calibrate", "compare"];
    if args.first().is_some_and(|a| sub.contains(a)) && !args.contains(&"--profile") {
        let file = cwd.join("v0.toml");
        if !file.is_file() {
            let o = ftfof(&["profile", "show", "mst-m3f"], cwd);
            assert!(o.status.success());
            let mut t = String::from_utf8(o.stdout).unwrap();
            t.push_str("\n[platform]\nfoot_preset = \"mst-m3f-v0\"\n");
            std::fs::write(&file, t).unwrap();
        }
        v.extend(["--profile", "v0.toml"]);
    }
    v
}

fn ok(args: &[&str], cwd: &Path) -> String {
    let args = on_v0(args, cwd);
    let o = ftfof(&args, cwd);
    let (so, se) = text(&o);
    assert!(o.status.success(), "ftfof {args:?} failed:\n{so}\n{se}");
    so
}

fn fails(args: &[&str], cwd: &Path) -> String {
    let args = on_v0(args, cwd);
    let o = ftfof(&args, cwd);
    let (so, se) = text(&o);
    assert!(
        !o.status.success(),
        "ftfof {args:?} should fail:\n{so}\n{se}"
    );
    format!("{so}\n{se}")
}

/// 8 recordings on painted made with a0 = 2.6 mm (the preset is 2 mm), and 8 on glass. (With
/// G0 freed as well, the 6 fit trials let a0 run to its lower bound and the tool reports both
/// keys as not identifiable: a0 alone is what they determine.)
fn setup(p: &Path) {
    ok(&["sample", "--n", "8", "--seed", "4", "--out", "set"], p);
    // A platform file replaces the profile's [platform] table, so it names the preset too.
    std::fs::write(
        p.join("truth.toml"),
        "[platform]\nfoot_preset = \"mst-m3f-v0\"\n[platform.foot]\na0_m = 0.0026\n",
    )
    .unwrap();
    for (surface, out) in [("painted", "data"), ("glass", "data-glass")] {
        ok(
            &[
                "acquire",
                "--surface",
                surface,
                "--set",
                "set/trajectories.csv",
                "--platform-file",
                "truth.toml",
                "--out",
                out,
                "--seed",
                "3",
                "--quiet",
            ],
            p,
        );
    }
}

#[test]
fn calibrate_end_to_end_and_bad_inputs() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    setup(p);

    let so = ok(
        &[
            "calibrate",
            "--data",
            "data",
            "--free",
            "foot.a0_m",
            "--out",
            "cal",
            "--starts",
            "1",
            "--max-evals",
            "60",
            "--seed",
            "2",
        ],
        p,
    );
    assert!(so.contains("foot.a0_m"), "{so}");
    // The holdout: 2 of the 8 trials kept out and reported. (On the 6 remaining trials a0
    // runs to its lower bound — fit.json marks it at_bound — so the value is checked on the
    // fit of all 8 above, the holdout's reporting here.)
    let so = ok(
        &[
            "calibrate",
            "--data",
            "data",
            "--free",
            "foot.a0_m",
            "--out",
            "cal-holdout",
            "--starts",
            "1",
            "--max-evals",
            "60",
            "--holdout",
            "0.25",
            "--seed",
            "2",
        ],
        p,
    );
    assert!(so.contains("held out:"), "{so}");
    let res = std::fs::read_to_string(p.join("cal-holdout/residuals.csv")).unwrap();
    assert!(
        res.contains(",holdout,fd,") && res.contains(",fit,fp,"),
        "{res}"
    );
    for f in [
        "platform.toml",
        "fit.json",
        "residuals.csv",
        "calibration.html",
    ] {
        assert!(p.join("cal").join(f).is_file(), "missing cal/{f}");
    }
    let fit: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p.join("cal/fit.json")).unwrap()).unwrap();
    let keys = fit["keys"].as_array().unwrap();
    let a0 = keys.iter().find(|k| k["key"] == "foot.a0_m").unwrap();
    let v = a0["fitted"].as_f64().unwrap();
    assert!(
        (v - 0.0026).abs() < 0.0002,
        "a0 fitted {v}, truth 0.0026: {a0}"
    );
    assert_eq!(a0["start"].as_f64().unwrap(), 0.002);
    assert!(fit["holdout_loss"].is_null());
    let res = std::fs::read_to_string(p.join("cal/residuals.csv")).unwrap();
    assert!(res.starts_with("trial,path,split,series"), "{res}");
    assert!(res.contains(",fit,fd,"), "{res}");
    let table = std::fs::read_to_string(p.join("cal/platform.toml")).unwrap();
    assert!(
        table.contains("[platform.foot]") && table.contains("a0_m"),
        "{table}"
    );

    // The fitted table is accepted by acquire.
    let so = ok(
        &[
            "acquire",
            "--surface",
            "painted",
            "--set",
            "set/trajectories.csv",
            "--platform-file",
            "cal/platform.toml",
            "--out",
            "refit",
            "--quiet",
        ],
        p,
    );
    let _ = so;
    assert!(p.join("refit/manifest.json").is_file());

    // Bad inputs.
    let e = fails(
        &[
            "calibrate",
            "--data",
            "data",
            "--free",
            "foot.wheels",
            "--out",
            "x",
        ],
        p,
    );
    assert!(e.contains("`foot.wheels` is not a [platform] key"), "{e}");
    let e = fails(
        &[
            "calibrate",
            "--data",
            "data",
            "--free",
            "sensor.noise_n",
            "--out",
            "x",
        ],
        p,
    );
    assert!(e.contains("cannot be fitted") && e.contains("noise"), "{e}");
    let e = fails(
        &[
            "calibrate",
            "--data",
            "data",
            "--free",
            "surface.g0_npm=60..120",
            "--out",
            "x",
        ],
        p,
    );
    // (miette wraps long messages, so the phrases are checked apart)
    assert!(
        e.contains("exclude its start (preset)") && e.contains("value 55"),
        "{e}"
    );
    let e = fails(
        &[
            "calibrate",
            "--data",
            "data",
            "--data",
            "data-glass",
            "--free",
            "foot.a0_m",
            "--out",
            "x",
        ],
        p,
    );
    assert!(
        e.contains("data-glass") && e.contains("recorded on surface `glass`"),
        "{e}"
    );
    let e = fails(
        &[
            "calibrate",
            "--profile",
            "mst-q",
            "--data",
            "data",
            "--free",
            "foot.a0_m",
            "--out",
            "x",
        ],
        p,
    );
    assert!(e.contains("recorded with profile `MST-M3F`"), "{e}");
    // Summary targets (a paper's table): the paper's optimum with max F_d 6.9 ± 0.3 N.
    let prof = ftfof_profile::builtin("mst-m3f").unwrap();
    let tr = ftfof_platform::reference::paper_optimum(
        &prof,
        ftfof_platform::reference::PAPER_OPTIMUM_M3F_MM,
    )
    .unwrap();
    std::fs::write(
        p.join("opt.trajectory.json"),
        ftfof_profile::TrajectoryFile::new(&tr, Some("MST-M3F"), None).to_json(),
    )
    .unwrap();
    std::fs::write(
        p.join("targets.csv"),
        "trajectory,surface,max_fd_n,max_fd_tol_n\nopt.trajectory.json,painted,6.9,0.3\n",
    )
    .unwrap();
    let so = ok(
        &[
            "calibrate",
            "--targets",
            "targets.csv",
            "--surface",
            "painted",
            "--free",
            "surface.g0_npm",
            "--out",
            "calt",
            "--starts",
            "1",
            "--max-evals",
            "40",
        ],
        p,
    );
    assert!(
        so.contains("target targets.csv:2 opt.trajectory.json max_fd_n"),
        "{so}"
    );
    std::fs::write(
        p.join("bad-targets.csv"),
        "trajectory,surface,max_fd_n,max_fd_tol_n\nopt.trajectory.json,painted,6.9,0.3\nmissing.trajectory.json,painted,7.0,0.3\n",
    )
    .unwrap();
    let e = fails(
        &[
            "calibrate",
            "--targets",
            "bad-targets.csv",
            "--free",
            "surface.g0_npm",
            "--out",
            "x",
        ],
        p,
    );
    assert!(
        e.contains("bad-targets.csv:3: trajectory file `missing.trajectory.json` not found"),
        "{e}"
    );
    // Trajectories named instead of given as files: the paper's optimum of the profile's robot
    // and `compare`'s analytic baselines at a stated lift (issue 16's Table 2 fit).
    std::fs::write(
        p.join("table2.csv"),
        "trajectory,surface,max_fd_n,max_fd_tol_n,max_jitter_mps2,max_jitter_tol_mps2\npaper-optimum,painted,5.4,0.54,58.41,14.6\npolynomial@0.064,painted,7.49,0.75,327.27,81.8\n",
    )
    .unwrap();
    let so = ok(
        &[
            "calibrate",
            "--targets",
            "table2.csv",
            "--surface",
            "painted",
            "--free",
            "surface.g0_npm",
            "--out",
            "cal2",
            "--starts",
            "1",
            "--max-evals",
            "20",
        ],
        p,
    );
    assert!(
        so.contains("target table2.csv:2 paper-optimum max_fd_n")
            && so.contains("target table2.csv:3 polynomial@0.064 max_jitter_mps2"),
        "{so}"
    );
    for (spec, why) in [
        ("spline@0.05", "unknown baseline `spline`"),
        ("cycloid@-0.01", "the lift height after"),
    ] {
        std::fs::write(
            p.join("bad2.csv"),
            format!("trajectory,surface,max_fd_n,max_fd_tol_n\n{spec},painted,7,0.5\n"),
        )
        .unwrap();
        let e = fails(
            &[
                "calibrate",
                "--targets",
                "bad2.csv",
                "--free",
                "surface.g0_npm",
                "--out",
                "x",
            ],
            p,
        );
        assert!(
            e.contains("bad2.csv:2: `") && e.contains(why),
            "{spec}: {e}"
        );
    }
    std::fs::write(p.join("bad.toml"), "[platform.foot]\nwheels = 3\n").unwrap();
    let e = fails(
        &[
            "acquire",
            "--set",
            "set/trajectories.csv",
            "--platform-file",
            "bad.toml",
            "--out",
            "y",
        ],
        p,
    );
    assert!(
        e.contains("bad.toml") && e.contains("platform.foot.wheels"),
        "{e}"
    );
}

/// `--folds K`: K more fits, each with one fold held out, reported per fold; `--resume` without
/// a checkpoint, or with one of other settings, is refused.
#[test]
fn folds_and_resume() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    setup(p);
    let args = [
        "calibrate",
        "--data",
        "data",
        "--free",
        "foot.a0_m",
        "--starts",
        "1",
        "--max-evals",
        "40",
        "--seed",
        "2",
        "--folds",
        "4",
        "--out",
        "cal",
    ];
    let so = ok(&args, p);
    for f in 1..=4 {
        assert!(
            so.contains(&format!("fold {f}/4: 2 trial(s) held out")),
            "{so}"
        );
    }
    let fit: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p.join("cal/fit.json")).unwrap()).unwrap();
    let folds = fit["folds"].as_array().unwrap();
    assert_eq!(folds.len(), 4);
    let mut held: Vec<String> = folds
        .iter()
        .flat_map(|f| f["held_out"].as_array().unwrap().clone())
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    held.sort();
    held.dedup();
    assert_eq!(held.len(), 8, "every trial held out exactly once: {held:?}");
    for f in folds {
        assert_eq!(f["holdout_errors"]["trials"], 2, "{f}");
        assert!(f["holdout_loss"].as_f64().unwrap() > 0.0, "{f}");
    }
    // A completed fit leaves no checkpoint.
    assert!(!p.join("cal/checkpoint.json").exists());
    let mut resume = args.to_vec();
    resume.push("--resume");
    let e = fails(&resume, p);
    assert!(e.contains("checkpoint.json"), "{e}");
    std::fs::write(
        p.join("cal/checkpoint.json"),
        r#"{"fingerprint": "0000000000000000", "evals": []}"#,
    )
    .unwrap();
    let e = fails(&resume, p);
    assert!(e.contains("other inputs or settings"), "{e}");
    let e = fails(
        &[
            "calibrate",
            "--data",
            "data",
            "--free",
            "foot.a0_m",
            "--folds",
            "9",
            "--out",
            "x",
        ],
        p,
    );
    assert!(
        e.contains("--folds") && e.contains("9 folds of 8 trials"),
        "{e}"
    );
}

/// `ftfof compare --platform-file` measures on the fitted table, not on the profile's own.
#[test]
fn compare_runs_on_the_platform_file() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    let tr = ftfof_core::BezierTrajectory::from_decision(
        &ftfof_core::DecisionVector::from_mm([
            2.3, 18.3, 31.4, 108.8, 123.7, 124.5, 23.6, 25.5, 29.0, 48.6, 30.5, 11.1,
        ]),
        ftfof_core::Point3::ZERO,
        ftfof_core::Point3::xz(0.12, 0.0),
        ftfof_core::SegmentDurations::equal(1.0),
    )
    .unwrap();
    let file = ftfof_profile::TrajectoryFile::new(&tr, Some("MST-M3F"), None);
    std::fs::write(p.join("opt.trajectory.json"), file.to_json()).unwrap();
    // A longer initial crack than the preset's 2 mm: an easier peel.
    std::fs::write(
        p.join("fitted.toml"),
        "[platform]\nfoot_preset = \"mst-m3f-v0\"\n[platform.foot]\na0_m = 0.008\n",
    )
    .unwrap();
    let max_fd = |out: &str, extra: &[&str]| -> f64 {
        let mut args = vec![
            "compare",
            "--trajectory",
            "opt.trajectory.json",
            "--out",
            out,
            "--quiet",
        ];
        args.extend_from_slice(extra);
        ok(&args, p);
        let t: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p.join(out).join("table.json")).unwrap())
                .unwrap();
        t["rows"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["trajectory"] == "optimal")
            .unwrap()["max_detachment_force_n"]
            .as_f64()
            .unwrap()
    };
    let own = max_fd("own", &[]);
    let fitted = max_fd("fitted", &["--platform-file", "fitted.toml"]);
    assert!(fitted != own, "{fitted} vs {own}");
    // A file that is not a platform table is an error naming it.
    std::fs::write(p.join("bad.toml"), "[platform.foot]\nwheels = 4\n").unwrap();
    let e = fails(
        &[
            "compare",
            "--trajectory",
            "opt.trajectory.json",
            "--out",
            "bad",
            "--platform-file",
            "bad.toml",
        ],
        p,
    );
    assert!(e.contains("bad.toml"), "{e}");
}
