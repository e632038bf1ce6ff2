//! The report explains a run (issue 18): which stage failed, dates, results that contradict the
//! paper, the DILATE-vs-MSE trade-off, in sentences computed from the run's own files.

use ftfof_report::build_report;
use std::path::Path;

fn write(dir: &Path, rel: &str, text: &str) {
    let p = dir.join(rel);
    std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    std::fs::write(p, text).unwrap();
}

fn sidecar(kind: &str, mse: f64, peak: f64, timing: f64) -> String {
    format!(
        r#"{{"loss": {{"kind": "{kind}"}}, "metrics": {{"mse": {mse}, "peak_error": {peak}, "peak_time_error": {timing}}}}}"#
    )
}

#[test]
fn the_report_says_what_failed_and_interprets_the_headline_results() {
    let d = tempfile::tempdir().unwrap();
    let run = d.path();
    write(
        run,
        "manifest.json",
        r#"{"tool": "ftfof", "version": "0.1.0", "profile": "MST-M3F", "started_unix_s": 1798761599, "wall_time_s": 12.5,
            "stages": [{"name": "sample", "status": "done", "wall_time_s": 0.5},
                       {"name": "export", "status": "failed", "wall_time_s": 0.1, "message": "15 joint-limit violation(s) in 1001 samples"}]}"#,
    );
    // Whole-trial jitter up against the polynomial (the paper: down), its maximum at landing.
    write(
        run,
        "compare/table.json",
        r#"{"profile": "MST-M3F", "surface": "painted", "duration_s": 1.0, "note": "n",
            "rows": [
              {"trajectory": "optimal", "detached": true, "max_detachment_force_n": 4.0, "max_prepressure_n": 5.0,
               "max_body_jitter_mps2": 260.0, "max_detachment_jitter_mps2": 50.0,
               "fd_change_vs_polynomial_pct": -43.0, "jitter_change_vs_polynomial_pct": 103.1,
               "detachment_jitter_change_vs_polynomial_pct": -61.0, "meets_profile_constraints": true, "violated": [], "flags": []},
              {"trajectory": "polynomial", "detached": true, "max_detachment_force_n": 7.0, "max_prepressure_n": 5.1,
               "max_body_jitter_mps2": 128.0, "max_detachment_jitter_mps2": 128.0,
               "fd_change_vs_polynomial_pct": 0.0, "jitter_change_vs_polynomial_pct": 0.0,
               "detachment_jitter_change_vs_polynomial_pct": 0.0, "meets_profile_constraints": true, "violated": [], "flags": []}],
            "paper": [
              {"trajectory": "polynomial", "max_detachment_force_n": 7.49, "max_prepressure_n": 5.41, "max_body_jitter_mps2": 327.27},
              {"trajectory": "optimal", "max_detachment_force_n": 5.40, "max_prepressure_n": 5.85, "max_body_jitter_mps2": 58.41}]}"#,
    );
    write(run, "models/fd.json", &sidecar("dilate", 1.97, 0.30, 0.05));
    write(run, "models-mse/fd.json", &sidecar("mse", 0.12, 0.50, 0.01));
    let page = build_report(run).unwrap();

    // Which stage failed and why, at the top (before the sections).
    let banner = page
        .find("Stage `export` failed")
        .expect("no failure banner");
    assert!(banner < page.find("<nav>").unwrap());
    assert!(page.contains("15 joint-limit violation(s)"));
    assert!(page.contains("the export stage failed"));
    assert!(!page.contains("export/ is missing (run"));
    // A date, not a raw number.
    assert!(
        page.contains("2026-12-31 23:59:59 UTC (1798761599)"),
        "no date"
    );
    // The contradiction, explained from the run's numbers, beside the table.
    assert!(
        page.contains("whole-trial body jitter is +103 % against the polynomial here, while the paper reports -82 %"),
        "no interpretation"
    );
    assert!(page.contains("occurs at the landing"));
    // F_d agrees with the paper (both lower): no sentence for it.
    assert!(!page.contains("maximum detachment force is -43 %"));
    // DILATE vs MSE in one sentence from the sidecars.
    assert!(
        page.contains("DILATE's MSE is 16× the MSE model's (1.97 vs 0.120 N²)"),
        "no DILATE-vs-MSE sentence: {}",
        page.find("What the figures")
            .map(|i| &page[i..(i + 400).min(page.len())])
            .unwrap_or("none")
    );
    assert!(page.contains("its peak error lower (0.300 vs 0.500 N)"));
    assert!(page.contains("its peak timing error higher (50 vs 10 ms)"));
    assert!(
        page.contains("in this run it trades F_d MSE, F_d peak timing for F_d peak error"),
        "no verdict"
    );
    // The sign convention is named in the header.
    assert!(page.contains("jitter change vs polynomial (%)"));
}

#[test]
fn no_interpretation_without_paper_figures() {
    let d = tempfile::tempdir().unwrap();
    let run = d.path();
    write(
        run,
        "manifest.json",
        r#"{"tool": "ftfof", "profile": "MST-Q", "stages": []}"#,
    );
    write(
        run,
        "compare/table.json",
        r#"{"profile": "MST-Q", "surface": "glass", "duration_s": 1.0, "note": "n", "paper": null,
            "rows": [{"trajectory": "optimal", "detached": true, "max_body_jitter_mps2": 260.0,
                      "jitter_change_vs_polynomial_pct": 103.0, "meets_profile_constraints": true}]}"#,
    );
    let page = build_report(run).unwrap();
    assert!(!page.contains("while the paper reports"));
    assert!(!page.contains("class=\"failed\""));
}

#[test]
fn objectives_carry_units_and_coinciding_lines_stay_visible() {
    let d = tempfile::tempdir().unwrap();
    let run = d.path();
    write(
        run,
        "manifest.json",
        r#"{"tool": "ftfof", "profile": "MST-M3F", "stages": []}"#,
    );
    write(
        run,
        "optimize/optimize.json",
        r#"{"objectives": ["f_s1", "f_s5"]}"#,
    );
    write(
        run,
        "optimize/pareto.csv",
        "row,f_s1,f_s5\n0,4.1,0.02\n1,4.5,0.01\n",
    );
    // Every feasible trajectory is on the front: the two count lines coincide.
    write(
        run,
        "optimize/history.csv",
        "generation,n_evals,n_feasible,front_size,hypervolume\n1,8,3,3,0.1\n2,16,5,5,0.2\n3,24,8,8,0.3\n",
    );
    let page = build_report(run).unwrap();
    assert!(page.contains("objectives f_s1 (N), f_s5 (m)"), "no units");
    // The front size is drawn after (on top of) the feasible count, and dashed.
    let feasible = page
        .find("<title>feasible</title>")
        .expect("no feasible line");
    let front = page
        .find("<title>front size</title>")
        .expect("no front-size line");
    assert!(
        front > feasible,
        "the front size is drawn under the feasible count"
    );
    let line_start = page[..front].rfind("<polyline").unwrap();
    assert!(page[line_start..front].contains("stroke-dasharray"));
}

/// A pick that gave no valid measurement (compare/table.json `pick_warning`) is said at the top
/// of the page, before the sections; the comparison names the fixed reference lift, shows each
/// row's set and lift, and reads the paper's optimum against the paper's Table 2 "optimal".
#[test]
fn a_pick_without_a_valid_measurement_is_said_at_the_top() {
    let d = tempfile::tempdir().unwrap();
    let run = d.path();
    write(
        run,
        "manifest.json",
        r#"{"tool": "ftfof", "profile": "MST-M3F", "stages": [{"name": "compare", "status": "done"}]}"#,
    );
    write(
        run,
        "compare/table.json",
        r#"{"profile": "MST-M3F", "surface": "painted", "duration_s": 1.0, "note": "n",
            "reference_lift_m": 0.064, "reference_lift_source": "the profile's [compare] reference_lift_m",
            "reference_duration_s": 1.0, "pick_apex_m": 0.031,
            "pick_warning": {"causes": ["no_complete_detachment"], "message": "The pick gave no valid measurement on the platform: the pad did not detach completely."},
            "rows": [
              {"trajectory": "optimal", "set": "pick", "duration_s": 1.0, "detached": false, "meets_profile_constraints": true,
               "violated": [], "flags": ["no_complete_detachment"]},
              {"trajectory": "polynomial", "set": "reference", "lift_height_m": 0.064, "duration_s": 1.0, "detached": true,
               "max_detachment_force_n": 7.0, "fd_change_vs_polynomial_pct": 0.0, "fd_change_vs_polynomial_at_apex_pct": 40.0,
               "meets_profile_constraints": true, "violated": [], "flags": []},
              {"trajectory": "polynomial-at-apex", "set": "like-for-like", "lift_height_m": 0.031, "duration_s": 1.0, "detached": true,
               "max_detachment_force_n": 5.0, "fd_change_vs_polynomial_pct": -28.6, "fd_change_vs_polynomial_at_apex_pct": 0.0,
               "meets_profile_constraints": true, "violated": [], "flags": []},
              {"trajectory": "paper-optimum", "set": "paper", "duration_s": 1.0, "detached": true,
               "max_detachment_force_n": 6.97, "meets_profile_constraints": true, "violated": [], "flags": []}],
            "paper": [
              {"trajectory": "polynomial", "max_detachment_force_n": 7.49, "max_prepressure_n": 5.41, "max_body_jitter_mps2": 327.27},
              {"trajectory": "optimal", "max_detachment_force_n": 5.40, "max_prepressure_n": 5.85, "max_body_jitter_mps2": 58.41}]}"#,
    );
    let page = build_report(run).unwrap();
    let banner = page.find("id=\"pick-warning\"").expect("no pick banner");
    assert!(banner < page.find("<nav>").unwrap());
    assert!(page[banner..].starts_with(
        "id=\"pick-warning\"><strong>The pick does not give a valid measurement on the platform (no_complete_detachment).</strong> The pick gave no valid measurement"
    ));
    assert!(page.contains("fixed reference polynomial: lift 64 mm"));
    assert!(page.contains("own apex, 31 mm"));
    assert!(page.contains("reference (64 mm, 1 s)"));
    assert!(page.contains("like-for-like (31 mm, 1 s)"));
    assert!(
        page.contains("F_d change vs polynomial at the pick&#39;s apex (%)")
            || page.contains("F_d change vs polynomial at the pick's apex (%)")
    );
    // The paper's optimum row carries the paper's figure for P_f (5.40 N) beside ours (6.97 N).
    let row = &page[page
        .find("<td>paper-optimum</td>")
        .expect("paper-optimum row")..];
    let row = &row[..row.find("</tr>").unwrap()];
    assert!(row.contains("6.97") && row.contains("5.40"), "{row}");
    // Without a warning there is no banner.
    let t = std::fs::read_to_string(run.join("compare/table.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&t).unwrap();
    let mut v = v;
    v["pick_warning"] = serde_json::Value::Null;
    write(run, "compare/table.json", &v.to_string());
    assert!(!build_report(run).unwrap().contains("id=\"pick-warning\""));
}
