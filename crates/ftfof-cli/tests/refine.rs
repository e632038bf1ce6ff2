//! Beyond the paper, through the binary: an ensemble study, the pick's uncertainty, the
//! distance-to-data guard, and `ftfof refine` (virtual and external platform).

use std::path::Path;
use std::process::Output;

mod common;
use common::{ftfof, text};

fn ok(o: &Output) -> String {
    let (so, se) = text(o);
    assert!(o.status.success(), "{so}\n{se}");
    so
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    )
    .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .lines()
        .map(|l| l.split(',').map(String::from).collect())
        .collect()
}

/// A quick study with an ensemble of two: tiny, so the whole file runs in seconds.
const STUDY: &str = "[sample]\nn = 60\n[train]\nensemble = 2\nepochs = 3\nmse_comparison = false\n[optimize]\npopulation = 20\ngenerations = 10\n";

fn quick_run(dir: &Path) {
    std::fs::write(dir.join("study.toml"), STUDY).unwrap();
    ok(&ftfof(
        &[
            "run",
            "--quick",
            "--study",
            "study.toml",
            "--out",
            "run",
            "--quiet",
        ],
        dir,
    ));
}

#[test]
fn ensemble_study_reports_the_spread_and_distance_at_the_pick() {
    let tmp = tempfile::tempdir().unwrap();
    quick_run(tmp.path());
    let models = tmp.path().join("run/models");
    for stem in ["fd", "fp"] {
        let list = json(&models.join(format!("{stem}.ensemble.json")));
        assert_eq!(
            list["members"],
            serde_json::json!([
                format!("{stem}.safetensors"),
                format!("{stem}.m1.safetensors")
            ])
        );
        // Members share the validation split but not the training rows (bootstrap).
        let m0 = json(&models.join(format!("{stem}.train.json")));
        let m1 = json(&models.join(format!("{stem}.m1.train.json")));
        assert_eq!(m0["validation"], m1["validation"]);
        assert_ne!(m0["best_val_loss"], m1["best_val_loss"]);
    }
    let unc = json(&tmp.path().join("run/optimize/selected.uncertainty.json"));
    assert_eq!(unc["members"], 2);
    assert_eq!(unc["kappa"], 1.0);
    let objs = unc["objectives"].as_array().unwrap();
    assert_eq!(objs.len(), 5);
    for o in objs {
        let (m, s, p) = (
            o["mean"].as_f64().unwrap(),
            o["spread"].as_f64().unwrap(),
            o["pessimistic"].as_f64().unwrap(),
        );
        assert!(s >= 0.0 && (p - (m + s)).abs() < 1e-12, "{o}");
    }
    // f_s5 (adhesion path length) does not depend on the models: no spread.
    assert_eq!(objs[4]["spread"], 0.0);
    // The pick's objectives in selected.json are the pessimistic ones the optimiser minimised.
    let sel = json(&tmp.path().join("run/optimize/selected.json"));
    let f0 = sel["objectives"][0].as_f64().unwrap();
    assert!((f0 - objs[0]["pessimistic"].as_f64().unwrap()).abs() < 1e-9 * f0.abs().max(1.0));
    // The distance to the nearest of the 60 training curves, and the front's range around it.
    let d = unc["data_distance_m"].as_f64().unwrap();
    let [lo, _, hi] = [0, 1, 2].map(|k| unc["front_data_distance_m"][k].as_f64().unwrap());
    assert!(d > 0.0 && lo <= d && d <= hi, "{unc}");
    assert!(
        unc["nearest_trial"]
            .as_str()
            .unwrap()
            .starts_with("sample-")
    );
    // Per-step mean and spread of the pick's forces.
    let forces = csv_rows(&tmp.path().join("run/optimize/selected.forces.csv"));
    assert_eq!(
        forces[0],
        [
            "t_s",
            "fd_mean_n",
            "fd_spread_n",
            "fp_mean_n",
            "fp_spread_n"
        ]
    );
    assert_eq!(forces.len(), 101);

    // The guard as a constraint: a bound below every front distance makes it bind.
    let profile = std::fs::read_to_string(tmp.path().join("run/profile.toml"))
        .unwrap()
        .replace(
            "kappa = 1.0",
            &format!("kappa = 1.0\nmax_data_distance_m = {}", lo / 2.0),
        );
    std::fs::write(tmp.path().join("guarded.toml"), profile).unwrap();
    ok(&ftfof(
        &[
            "optimize",
            "--profile",
            "guarded.toml",
            "--models",
            "run/models",
            "--pop",
            "20",
            "--gens",
            "10",
            "--out",
            "guarded",
            "--quiet",
        ],
        tmp.path(),
    ));
    let pareto = csv_rows(&tmp.path().join("guarded/pareto.csv"));
    let col = pareto[0]
        .iter()
        .position(|h| h == "g:data_distance")
        .expect("pareto.csv has the data_distance constraint");
    let unc = json(&tmp.path().join("guarded/selected.uncertainty.json"));
    assert_eq!(unc["max_data_distance_m"].as_f64().unwrap(), lo / 2.0);
    let g: f64 = pareto[1][col].parse().unwrap();
    let d = unc["data_distance_m"].as_f64().unwrap();
    // Either the front is feasible (distance within the bound) or it is the least violating.
    assert!(
        g <= 0.0 || (g - (d - lo / 2.0)).abs() < 1e-9,
        "g = {g}, d = {d}"
    );

    // The distance as the last (lowest-priority) objective.
    let profile = std::fs::read_to_string(tmp.path().join("run/profile.toml"))
        .unwrap()
        .replace("kappa = 1.0", "kappa = 1.0\ndata_distance_objective = true");
    std::fs::write(tmp.path().join("objective.toml"), profile).unwrap();
    ok(&ftfof(
        &[
            "optimize",
            "--profile",
            "objective.toml",
            "--models",
            "run/models",
            "--pop",
            "20",
            "--gens",
            "10",
            "--out",
            "objective",
            "--quiet",
        ],
        tmp.path(),
    ));
    let summary = json(&tmp.path().join("objective/optimize.json"));
    assert_eq!(summary["objectives"].as_array().unwrap().len(), 6);
    assert_eq!(summary["objectives"][5], "data_distance");
    let pareto = csv_rows(&tmp.path().join("objective/pareto.csv"));
    let col = pareto[0].iter().position(|h| h == "data_distance").unwrap();
    let sel = json(&tmp.path().join("objective/selected.json"));
    let row = sel["row"].as_u64().unwrap() as usize;
    let unc = json(&tmp.path().join("objective/selected.uncertainty.json"));
    let d: f64 = pareto[row + 1][col].parse().unwrap();
    assert!((d - unc["data_distance_m"].as_f64().unwrap()).abs() < 1e-12);
    assert_eq!(sel["objectives"][5].as_f64().unwrap(), d);
    // `select` reads the sixth column back and picks the same row.
    ok(&ftfof(
        &[
            "select",
            "--profile",
            "objective.toml",
            "--pareto",
            "objective/pareto.csv",
            "--out",
            "again.json",
        ],
        tmp.path(),
    ));
    assert_eq!(json(&tmp.path().join("again.json"))["row"], sel["row"]);

    // Without the curves neither the guard nor the objective can work, and each says so.
    std::fs::remove_file(models.join("training-curves.safetensors")).unwrap();
    for (profile, key) in [
        ("guarded.toml", "max_data_distance_m"),
        ("objective.toml", "data_distance_objective"),
    ] {
        let o = ftfof(
            &[
                "optimize",
                "--profile",
                profile,
                "--models",
                "run/models",
                "--pop",
                "20",
                "--gens",
                "10",
                "--out",
                "guarded2",
            ],
            tmp.path(),
        );
        let (_, se) = text(&o);
        assert!(!o.status.success());
        // (miette wraps long lines, so check words that stay whole.)
        assert!(
            se.contains(&format!("uncertainty.{key}")) && se.contains("does not exist"),
            "{se}"
        );
    }
}

#[test]
fn refine_rounds_grow_the_data_set_measure_the_picks_and_resume() {
    let tmp = tempfile::tempdir().unwrap();
    quick_run(tmp.path());
    let args = [
        "refine",
        "--run",
        "run",
        "--rounds",
        "2",
        "--batch",
        "3",
        "--epochs",
        "2",
        "--generations",
        "5",
        "--quiet",
    ];
    ok(&ftfof(&args, tmp.path()));
    let rounds = csv_rows(&tmp.path().join("run/refine/rounds.csv"));
    assert_eq!(rounds.len(), 4, "header + rounds 0, 1, 2");
    let h = &rounds[0];
    let c = |name: &str| h.iter().position(|x| x == name).unwrap();
    let trials: Vec<usize> = rounds[1..]
        .iter()
        .map(|r| r[c("training_trials")].parse().unwrap())
        .collect();
    let detached: Vec<usize> = rounds[1..]
        .iter()
        .map(|r| r[c("candidates_detached")].parse().unwrap())
        .collect();
    // Each round trains on the earlier data plus its detached candidates.
    assert_eq!(trials[1], trials[0] + detached[1]);
    assert_eq!(trials[2], trials[1] + detached[2]);
    assert_eq!(rounds[2][c("candidates")], "3");
    // The first candidate of round 1 is the one-shot RHS pick.
    let sel = json(&tmp.path().join("run/optimize/selected.json"));
    let cands = csv_rows(&tmp.path().join("run/refine/round-1/candidates.csv"));
    assert_eq!(cands.len(), 4);
    assert_eq!(cands[1][1], sel["row"].to_string());
    // Round 0 is the one-shot pick, measured, with the one-shot models' error there.
    assert_eq!(rounds[1][c("candidates")], "0");
    assert!(!rounds[1][c("pick_fd_peak_error_n")].is_empty());
    // Every member was warm-started and retrained.
    let m = json(
        &tmp.path()
            .join("run/refine/round-1/models/fd.ensemble.json"),
    );
    assert_eq!(m["members"].as_array().unwrap().len(), 2);
    let summary = json(&tmp.path().join("run/refine/refine.json"));
    assert_eq!(summary["rounds"].as_array().unwrap().len(), 3);

    // The archive of measured trajectories: round 0's pick, then each round's candidates and
    // pick, each once (a round's first candidate is the previous pick, already archived).
    let archive = csv_rows(&tmp.path().join("run/refine/archive.csv"));
    let ah = &archive[0];
    let ac = |name: &str| ah.iter().position(|x| x == name).unwrap();
    assert_eq!(archive[1][ac("id")], "round-0-pick");
    let ids: Vec<&str> = archive[1..].iter().map(|r| r[ac("id")].as_str()).collect();
    assert!(!ids.contains(&"refine-r1-00"), "{ids:?}");
    assert!(
        ids.contains(&"refine-r1-01") && ids.contains(&"refine-r2-02"),
        "{ids:?}"
    );
    let units: Vec<String> = archive[1..]
        .iter()
        .map(|r| r[ac("u_P5x")..].join(","))
        .collect();
    let mut unique = units.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), units.len(), "each trajectory once");
    // The best measured one so far never gets worse in the first-priority objective, and the
    // last is the refined result, with its own comparison table.
    let first = format!(
        "best_measured_{}",
        &h[c("pick_measured_f_s1")]["pick_measured_".len()..]
    );
    let best: Vec<f64> = rounds[1..]
        .iter()
        .map(|r| r[c(&first)].parse().unwrap())
        .collect();
    assert!(best.windows(2).all(|w| w[1] <= w[0]), "{best:?}");
    let best_id = &rounds[3][c("best_id")];
    assert!(ids.contains(&best_id.as_str()), "{best_id} is archived");
    let best_row = archive[1..]
        .iter()
        .find(|r| &r[ac("id")] == best_id)
        .unwrap();
    assert_eq!(
        best_row[ac("measured_f_s1")].parse::<f64>().unwrap(),
        best[2]
    );
    let file = json(&tmp.path().join("run/refine/best.trajectory.json"));
    assert_eq!(file["profile"], "MST-M3F");
    assert_eq!(summary["best"]["id"], best_id.as_str());
    // Its Table 2 row against the baselines, all measured with the run's compare seed: when
    // the best is the one-shot pick, that is the run's own table.
    let table = json(&tmp.path().join("run/refine/best-compare/table.json"));
    let names: Vec<&str> = table["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["trajectory"].as_str().unwrap())
        .collect();
    assert!(
        names.contains(&"optimal") && names.contains(&"polynomial"),
        "{names:?}"
    );
    if best_id == "round-0-pick" {
        assert_eq!(
            table["rows"],
            json(&tmp.path().join("run/compare/table.json"))["rows"]
        );
    }

    // A rerun continues after the finished rounds: nothing is redone, the table is the same.
    let before = std::fs::read(tmp.path().join("run/refine/rounds.csv")).unwrap();
    let t0 = std::fs::metadata(tmp.path().join("run/refine/round-1/round.json"))
        .unwrap()
        .modified()
        .unwrap();
    ok(&ftfof(&args, tmp.path()));
    assert_eq!(
        std::fs::read(tmp.path().join("run/refine/rounds.csv")).unwrap(),
        before
    );
    let t1 = std::fs::metadata(tmp.path().join("run/refine/round-1/round.json"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(t0, t1);

    // Same run, same seed: the same refinement, byte for byte.
    std::fs::remove_dir_all(tmp.path().join("run/refine")).unwrap();
    ok(&ftfof(&args, tmp.path()));
    assert_eq!(
        std::fs::read(tmp.path().join("run/refine/rounds.csv")).unwrap(),
        before
    );

    // The report shows the refinement.
    ok(&ftfof(&["report", "--run", "run"], tmp.path()));
    let html = std::fs::read_to_string(tmp.path().join("run/report.html")).unwrap();
    assert!(
        html.contains("Closed-loop refinement"),
        "report lacks the section"
    );
    assert!(
        html.contains("best measured so far"),
        "report lacks the best so far"
    );
}

#[test]
fn refine_for_a_real_rig_writes_the_candidates_and_waits_for_recordings() {
    let tmp = tempfile::tempdir().unwrap();
    quick_run(tmp.path());
    let so = ok(&ftfof(
        &[
            "refine",
            "--run",
            "run",
            "--rounds",
            "1",
            "--batch",
            "2",
            "--platform",
            "external",
        ],
        tmp.path(),
    ));
    assert!(so.contains("put the recordings"), "{so}");
    let dir = tmp.path().join("run/refine/round-1/candidates");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(
        files,
        [
            "refine-r1-00.trajectory.json",
            "refine-r1-01.trajectory.json"
        ]
    );
    // They are trajectory files the other commands read: check one against the profile.
    let o = ftfof(
        &[
            "export",
            "--profile",
            "run/profile.toml",
            "--trajectory",
            "run/refine/round-1/candidates/refine-r1-00.trajectory.json",
            "--out",
            "exp",
            "--allow-limit-violations",
        ],
        tmp.path(),
    );
    ok(&o);
    // The "rig" (here the virtual platform, fed the trajectory files) records them; the rerun
    // imports the recordings and finishes the round.
    ok(&ftfof(
        &[
            "acquire",
            "--profile",
            "run/profile.toml",
            "--trajectory",
            "run/refine/round-1/candidates/refine-r1-00.trajectory.json",
            "run/refine/round-1/candidates/refine-r1-01.trajectory.json",
            "--out",
            "run/refine/round-1/data",
            "--seed",
            "5",
            "--quiet",
        ],
        tmp.path(),
    ));
    ok(&ftfof(
        &[
            "refine",
            "--run",
            "run",
            "--rounds",
            "1",
            "--batch",
            "2",
            "--platform",
            "external",
            "--epochs",
            "2",
            "--generations",
            "5",
            "--quiet",
        ],
        tmp.path(),
    ));
    let rounds = csv_rows(&tmp.path().join("run/refine/rounds.csv"));
    assert_eq!(rounds.len(), 3, "header + rounds 0 and 1");
    let cands = csv_rows(&tmp.path().join("run/refine/round-1/candidates.csv"));
    assert_eq!(cands.len(), 3);
    // With a rig, the archive holds the recorded candidates only (the picks are measured on
    // the virtual platform), and the best of them is the refined result.
    let archive = csv_rows(&tmp.path().join("run/refine/archive.csv"));
    let ids: Vec<&str> = archive[1..].iter().map(|r| r[0].as_str()).collect();
    assert_eq!(ids, ["refine-r1-00", "refine-r1-01"]);
    if archive[1..].iter().any(|r| r[3] == "true") {
        assert!(tmp.path().join("run/refine/best.trajectory.json").exists());
    }
    // Not a run folder: a clear error.
    let o = ftfof(&["refine", "--run", "nowhere"], tmp.path());
    let (_, se) = text(&o);
    assert!(!o.status.success());
    assert!(
        se.contains("nowhere/manifest.json") && se.contains("finished `ftfof run`"),
        "{se}"
    );
}

#[test]
fn failure_guard_learns_the_trajectories_that_did_not_detach() {
    let tmp = tempfile::tempdir().unwrap();
    let o = ftfof(&["profile", "show", "mst-q"], tmp.path());
    let profile = String::from_utf8_lossy(&o.stdout)
        .replace("kappa = 1.0", "kappa = 1.0\nfailure_guard = true");
    std::fs::write(tmp.path().join("q.toml"), profile).unwrap();
    std::fs::write(
        tmp.path().join("study.toml"),
        "[sample]\nn = 60\n[train]\nepochs = 3\nmse_comparison = false\n[optimize]\npopulation = 20\ngenerations = 10\n",
    )
    .unwrap();
    let o = ftfof(
        &[
            "run",
            "--quick",
            "--profile",
            "q.toml",
            "--study",
            "study.toml",
            "--out",
            "run",
            "--quiet",
        ],
        tmp.path(),
    );
    // Every stage done; 3 says the pick gave no valid measurement (the guard is no guarantee).
    assert!(
        matches!(o.status.code(), Some(0 | 3)),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // MST-Q's placeholder foot fails to detach on part of the climbable set: those trials are
    // not trained on, but their paths are kept for the guard.
    let train = json(&tmp.path().join("run/models/fd.train.json"));
    let trained = train["trials"].as_u64().unwrap() as usize;
    assert!(trained < 60, "{trained} of 60 trials usable");
    assert!(
        tmp.path()
            .join("run/models/failure-curves.safetensors")
            .exists()
    );
    let unc = json(&tmp.path().join("run/optimize/selected.uncertainty.json"));
    assert_eq!(unc["failure_guard"], true);
    assert_eq!(
        unc["failures_known"].as_u64().unwrap() as usize,
        60 - trained
    );
    // The constraint: the pick is at least as near to a trajectory that detached as to a failed one.
    let pareto = csv_rows(&tmp.path().join("run/optimize/pareto.csv"));
    let col = pareto[0]
        .iter()
        .position(|h| h == "g:failure_nearest")
        .unwrap();
    let (d_valid, d_fail) = (
        unc["data_distance_m"].as_f64().unwrap(),
        unc["failure_distance_m"].as_f64().unwrap(),
    );
    let sel = json(&tmp.path().join("run/optimize/selected.json"));
    let row = sel["row"].as_u64().unwrap() as usize;
    let g: f64 = pareto[row + 1][col].parse().unwrap();
    assert!(
        (g - (d_valid - d_fail)).abs() < 1e-9,
        "g {g} vs {d_valid} − {d_fail}"
    );
}
