//! The first run tells the truth (issue 18): exit codes and failed stages, one process per run
//! folder, the whole study validated before the first stage.

use std::path::Path;
use std::time::{Duration, Instant};

mod common;
use common::{ftfof, text};

/// A study small enough for seconds in a debug build.
const TINY: &str = "[sample]\nn = 24\n[train]\nhidden = 4\nepochs = 2\npatience = 2\nmse_comparison = false\n[optimize]\npopulation = 8\ngenerations = 2\n";

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    )
    .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn a_failed_stage_fails_the_run_is_recorded_and_reported() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("tiny.toml"), TINY).unwrap();
    // The export cannot write its folder: a file is in the way.
    std::fs::create_dir_all(d.path().join("r")).unwrap();
    std::fs::write(d.path().join("r/export"), "in the way").unwrap();
    let o = ftfof(
        &["run", "--quick", "--study", "tiny.toml", "--out", "r"],
        d.path(),
    );
    let (so, se) = text(&o);
    assert!(!o.status.success(), "a failed stage exited 0:\n{so}\n{se}");
    assert!(se.contains("stage `export` failed"), "{se}");
    // No advice that cannot work for `run`.
    assert!(
        !se.contains("pass --allow-limit-violations") && !se.contains("--resume"),
        "{se}"
    );
    assert!(so.contains("export") && so.contains("(FAILED)"), "{so}");
    let m = json(&d.path().join("r/manifest.json"));
    let stage = |name: &str| {
        m["stages"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["name"] == name)
            .unwrap_or_else(|| panic!("no stage {name}: {m}"))
            .clone()
    };
    assert_eq!(stage("export")["status"], "failed");
    assert!(
        !stage("export")["message"]
            .as_str()
            .unwrap_or_default()
            .is_empty()
    );
    assert_eq!(stage("report")["status"], "done");
    // The manifest was final (wall time) when the report was built; the report says what failed.
    assert!(m["wall_time_s"].as_f64().unwrap() > 0.0);
    let page = std::fs::read_to_string(d.path().join("r/report.html")).unwrap();
    assert!(page.contains("Stage `export` failed"), "no failure banner");
    assert!(page.contains("the export stage failed"));
    assert!(!page.contains("export/ is missing (run"));
    assert!(
        page.contains(" UTC ("),
        "started_unix_s is not shown as a date"
    );
    // The run summary shows the final wall time, not the 0.0 of an unfinished manifest.
    let key = "<td>wall_time_s</td><td class=\"num\">";
    let at = page.find(key).expect("no wall_time_s row") + key.len();
    let shown: f64 = page[at..at + page[at..].find('<').unwrap()]
        .parse()
        .unwrap();
    assert!(shown > 0.0, "wall_time_s {shown} in the report");
    // Nothing was left holding the folder.
    assert!(!d.path().join("r/run.lock").exists());
}

#[test]
fn study_settings_are_checked_before_any_stage_naming_file_key_and_line() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("s.toml"),
        "seed = 3\n[optimize]\npopulation = 8\ngenerations = 0\n",
    )
    .unwrap();
    let o = ftfof(
        &["run", "--quick", "--study", "s.toml", "--out", "r"],
        d.path(),
    );
    let (_, se) = text(&o);
    assert!(!o.status.success());
    assert!(
        se.contains("s.toml:4:1") && se.contains("[optimize] generations"),
        "{se}"
    );
    assert!(!se.contains("--generations"), "names the flag: {se}");
    assert!(!d.path().join("r").exists(), "a stage ran before the check");
    std::fs::write(d.path().join("s.toml"), "[acquire]\nsurface = \"ice\"\n").unwrap();
    let o = ftfof(
        &["run", "--quick", "--study", "s.toml", "--out", "r"],
        d.path(),
    );
    let (_, se) = text(&o);
    assert!(
        !o.status.success() && se.contains("s.toml:2:1") && se.contains("ice"),
        "{se}"
    );
    std::fs::write(d.path().join("s.toml"), "[sample]\nn = 5\n").unwrap();
    let o = ftfof(
        &["run", "--quick", "--study", "s.toml", "--out", "r"],
        d.path(),
    );
    let (_, se) = text(&o);
    assert!(!o.status.success() && se.contains("s.toml:2:1"), "{se}");
    assert!(!d.path().join("r").exists());
}

#[test]
fn evaluate_exits_2_when_not_feasible_and_documents_its_codes() {
    let d = tempfile::tempdir().unwrap();
    let paper = "2.3,18.3,31.4,108.8,123.7,124.5,23.6,25.5,29.0,48.6,30.5,11.1";
    let o = ftfof(&["evaluate", "--mm", "--decision", paper], d.path());
    assert_eq!(o.status.code(), Some(0), "{}", text(&o).1);
    // P4z at 200 mm lifts the curve above the position box.
    let high = "2.3,18.3,31.4,108.8,123.7,124.5,23.6,200,29.0,48.6,30.5,11.1";
    let o = ftfof(&["evaluate", "--mm", "--decision", high], d.path());
    let (so, _) = text(&o);
    assert!(so.contains("NOT feasible"), "{so}");
    assert_eq!(o.status.code(), Some(2));
    let o = ftfof(&["evaluate", "--decision", "1,2"], d.path());
    assert_eq!(o.status.code(), Some(1));
    let help = text(&ftfof(&["evaluate", "--help"], d.path())).0;
    assert!(
        help.contains("Exit status") && help.contains("2 NOT feasible"),
        "{help}"
    );
}

/// Waits until `path` exists (the holder has taken its lock).
fn wait_for(path: &Path) {
    let t = Instant::now();
    while !path.exists() {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn one_process_per_run_folder_and_a_killed_holders_lock_is_taken_over() {
    let d = tempfile::tempdir().unwrap();
    // Training that never ends by itself: the holder is killed below.
    std::fs::write(
        d.path().join("slow.toml"),
        "[sample]\nn = 24\n[train]\nhidden = 4\nepochs = 100000\npatience = 100000\n",
    )
    .unwrap();
    let mut holder = std::process::Command::new(env!("CARGO_BIN_EXE_ftfof"))
        .args([
            "run",
            "--quick",
            "--study",
            "slow.toml",
            "--out",
            "r",
            "--quiet",
        ])
        .current_dir(d.path())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let pid = holder.id();
    let lock = d.path().join("r/run.lock");
    wait_for(&lock);
    let info = json(&lock);
    assert_eq!(info["pid"], pid);
    assert_eq!(info["command"], "run");
    // A second run and a refine on the same folder are refused, naming the holder.
    for args in [
        &["run", "--quick", "--study", "slow.toml", "--out", "r"][..],
        &["refine", "--run", "r"][..],
    ] {
        let o = ftfof(args, d.path());
        let (_, se) = text(&o);
        assert!(
            !o.status.success()
                && se.contains("is in use by `ftfof run`")
                && se.contains(&format!("PID {pid} ")),
            "{args:?}: {se}"
        );
    }
    assert!(
        holder.try_wait().unwrap().is_none(),
        "the holder ended early"
    );
    // SIGKILL: no chance to remove the lock.
    holder.kill().unwrap();
    holder.wait().unwrap();
    assert!(lock.exists());
    // The next process sees a dead holder, takes the lock over and releases it when it ends
    // (here on an error: the run is not finished).
    let o = ftfof(&["refine", "--run", "r"], d.path());
    let (_, se) = text(&o);
    assert!(
        se.contains("taking over the stale lock") && se.contains(&format!("PID {pid} ")),
        "{se}"
    );
    assert!(
        !o.status.success(),
        "refine on an unfinished run succeeded: {se}"
    );
    assert!(
        !lock.exists(),
        "the lock was not released on the error path"
    );
}

/// A trajectory file of a paper optimum: the profile's own end points, `name` in the file.
fn trajectory_file(dir: &Path, profile: &str, name: Option<&str>, mm: [f64; 12]) -> String {
    let p = ftfof_profile::builtin(profile).unwrap();
    let dv = ftfof_core::DecisionVector::from_mm(mm);
    let tr = ftfof_core::BezierTrajectory::from_decision(
        &dv,
        p.start,
        p.landing,
        ftfof_core::SegmentDurations::equal(1.0),
    )
    .unwrap();
    let f = ftfof_profile::TrajectoryFile::new(&tr, name, Some(&dv));
    let file = format!("{profile}-{}.json", name.unwrap_or("anon"));
    std::fs::write(dir.join(&file), f.to_json()).unwrap();
    file
}

#[test]
fn export_and_select_refuse_inputs_written_for_another_profile() {
    let d = tempfile::tempdir().unwrap();
    let m3f = [
        2.3, 18.3, 31.4, 108.8, 123.7, 124.5, 23.6, 25.5, 29.0, 48.6, 30.5, 11.1,
    ];
    let q = [
        0.0, 0.0, 0.0, 65.0, 65.0, 65.0, 10.0, 15.0, 19.0, 15.0, 1.0, -38.34,
    ];
    let export = |file: &str, extra: &[&str]| {
        let mut args = vec![
            "export",
            "--profile",
            "mst-m3f",
            "--trajectory",
            file,
            "--allow-limit-violations",
            "--rate",
            "100",
            "--out",
            "e",
        ];
        args.extend(extra);
        ftfof(&args, d.path())
    };
    // Named for MST-Q.
    let named = trajectory_file(d.path(), "mst-m3f", Some("MST-Q"), m3f);
    let o = export(&named, &[]);
    let (_, se) = text(&o);
    assert!(
        !o.status.success() && se.contains("written for profile MST-Q, not for MST-M3F"),
        "{se}"
    );
    // Unnamed, but it lands where MST-Q lands.
    let anon = trajectory_file(d.path(), "mst-q", None, q);
    let o = export(&anon, &[]);
    let (_, se) = text(&o);
    assert!(
        !o.status.success() && se.contains("landing point P15 = (0.065"),
        "{se}"
    );
    // The explicit override writes it, with a warning.
    let o = export(&named, &["--allow-other-profile"]);
    let (_, se) = text(&o);
    assert!(o.status.success() && se.contains("warning"), "{se}");
    let own = trajectory_file(d.path(), "mst-m3f", Some("MST-M3F"), m3f);
    let o = export(&own, &[]);
    assert!(o.status.success(), "{}", text(&o).1);

    // A front optimised for MST-Q.
    common::write_untrained_model(&d.path().join("fd.safetensors"), 1, "detachment", 100);
    common::write_untrained_model(&d.path().join("fp.safetensors"), 2, "prepressure", 100);
    let o = ftfof(
        &[
            "optimize",
            "--profile",
            "mst-q",
            "--fd",
            "fd.safetensors",
            "--fp",
            "fp.safetensors",
            "--pop",
            "8",
            "--generations",
            "2",
            "--out",
            "o",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let select = |profile: &str| {
        ftfof(
            &[
                "select",
                "--profile",
                profile,
                "--pareto",
                "o/pareto.csv",
                "--out",
                "chosen.json",
            ],
            d.path(),
        )
    };
    let o = select("mst-m3f");
    let (_, se) = text(&o);
    assert!(
        !o.status.success() && se.contains("optimised for profile MST-Q") && se.contains("MST-M3F"),
        "{se}"
    );
    // Without optimize.json beside it, the landing point gives it away.
    std::fs::remove_file(d.path().join("o/optimize.json")).unwrap();
    let o = select("mst-m3f");
    let (_, se) = text(&o);
    assert!(
        !o.status.success() && se.contains("land at P15 = (0.065"),
        "{se}"
    );
    let o = select("mst-q");
    assert!(o.status.success(), "{}", text(&o).1);
}

#[test]
fn a_truncated_recording_is_skipped_with_its_reason_or_named_with_its_line() {
    let d = tempfile::tempdir().unwrap();
    let o = ftfof(
        &["sample", "--n", "4", "--seed", "2", "--out", "s"],
        d.path(),
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let o = ftfof(
        &[
            "acquire",
            "--set",
            "s/trajectories.csv",
            "--out",
            "data",
            "--quiet",
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", text(&o).1);
    // Cut force.csv of one trial in the middle of a line.
    let force = d.path().join("data/sample-00001/force.csv");
    let body = std::fs::read_to_string(&force).unwrap();
    let cut = body.len() / 2;
    let cut = body[..cut].rfind('\n').unwrap() + 4;
    std::fs::write(&force, &body[..cut]).unwrap();
    let broken_line = body[..cut].lines().count();

    // Without --skip-bad: refused, naming the file and the line of the parse error.
    for args in [
        &["import", "data"][..],
        &[
            "train", "--data", "data", "--epochs", "1", "--hidden", "4", "--out", "m",
        ][..],
    ] {
        let o = ftfof(args, d.path());
        let (_, se) = text(&o);
        assert!(!o.status.success(), "{args:?}");
        assert!(
            se.contains(&format!("sample-00001/force.csv:{broken_line}")),
            "{args:?}: {se}"
        );
    }
    // With --skip-bad: the good trials are used, the bad one listed with both reasons.
    let o = ftfof(&["import", "data", "--skip-bad"], d.path());
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    assert!(
        so.contains("skipped 1 bad trial")
            && so.contains(&format!("force.csv:{broken_line}"))
            && so.contains("content hash"),
        "{so}"
    );
    let o = ftfof(
        &[
            "train",
            "--data",
            "data",
            "--skip-bad",
            "--epochs",
            "1",
            "--hidden",
            "4",
            "--out",
            "m",
        ],
        d.path(),
    );
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    assert!(
        so.contains("skipped bad trial") && so.contains(&format!("force.csv:{broken_line}")),
        "{so}"
    );
}

#[test]
fn compare_files_share_one_sign_convention_and_name_paper_figures_only_where_they_exist() {
    let d = tempfile::tempdir().unwrap();
    let m3f = [
        2.3, 18.3, 31.4, 108.8, 123.7, 124.5, 23.6, 25.5, 29.0, 48.6, 30.5, 11.1,
    ];
    let q = [
        0.0, 0.0, 0.0, 65.0, 65.0, 65.0, 10.0, 15.0, 19.0, 15.0, 1.0, -38.34,
    ];
    let files = [
        (
            "mst-m3f",
            trajectory_file(d.path(), "mst-m3f", Some("MST-M3F"), m3f),
        ),
        (
            "mst-q",
            trajectory_file(d.path(), "mst-q", Some("MST-Q"), q),
        ),
    ];
    for (profile, file) in &files {
        let out = format!("c-{profile}");
        let o = ftfof(
            &[
                "compare",
                "--profile",
                profile,
                "--trajectory",
                file,
                "--out",
                &out,
            ],
            d.path(),
        );
        let (so, se) = text(&o);
        assert!(o.status.success(), "{se}");
        assert!(
            so.contains("table.md,") && so.contains("table.csv and") && so.contains("table.json"),
            "{so}"
        );
        let md = std::fs::read_to_string(d.path().join(&out).join("table.md")).unwrap();
        let table = json(&d.path().join(&out).join("table.json"));
        let mut rd = csv::Reader::from_path(d.path().join(&out).join("table.csv")).unwrap();
        let header = rd.headers().unwrap().clone();
        let col = header
            .iter()
            .position(|h| h == "fd_change_vs_polynomial_pct")
            .expect("the csv names the convention");
        assert!(md.contains("F_d change vs polynomial (%)"), "{md}");
        let optimal = &table["rows"][0];
        assert_eq!(optimal["trajectory"], "optimal");
        let rec = rd.records().next().unwrap().unwrap();
        if let Some(json_v) = optimal["fd_change_vs_polynomial_pct"].as_f64() {
            let csv_v: f64 = rec[col].parse().unwrap();
            assert_eq!(csv_v, json_v);
            // The Markdown row shows the same signed number.
            let md_row = md.lines().find(|l| l.starts_with("| optimal |")).unwrap();
            if json_v.abs() >= 0.5 {
                assert!(
                    md_row.contains(&format!("{json_v:+.0} %")),
                    "{md_row} vs {json_v}"
                );
            }
        }
        let note = table["note"].as_str().unwrap();
        if *profile == "mst-m3f" {
            assert!(note.contains("MST-M3F on real hardware"), "{note}");
        } else {
            assert!(
                !note.contains("on real hardware") && note.contains("no paper figures for MST-Q"),
                "{note}"
            );
        }
    }
}

#[test]
fn refine_on_a_folder_it_cannot_write_names_the_path() {
    let d = tempfile::tempdir().unwrap();
    // /sys cannot be written, not even by root.
    let o = ftfof(&["refine", "--run", "/sys"], d.path());
    let (_, se) = text(&o);
    assert!(
        !o.status.success() && se.contains("/sys/run.lock") && se.contains("os error"),
        "{se}"
    );
}
