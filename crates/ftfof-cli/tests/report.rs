//! `ftfof report` on a small real run folder built with the stage commands: every section is
//! there, the page is self-contained and deterministic, and missing parts become notes.

use std::path::Path;
use std::process::Output;

mod common;
use common::ftfof;

/// Stderr with miette's line wrapping and box drawing removed.
fn err_text(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr)
        .replace(['│', '×'], " ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

fn ok(args: &[&str], cwd: &Path) -> String {
    let o = ftfof(args, cwd);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "ftfof {args:?} failed:\n{out}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

const SECTIONS: [&str; 15] = [
    "summary",
    "paths",
    "velocity",
    "forces",
    "dilate-mse",
    "loss",
    "pareto",
    "rhs",
    "compare",
    "history",
    "uncertainty",
    "refine",
    "export",
    "config",
    "data",
];

/// A small run folder `R` in `dir`, as `ftfof run` lays it out (without export/).
fn build_run(dir: &Path) {
    for args in [
        "sample --n 60 --seed 3 --out R/sample",
        "acquire --set R/sample/trajectories.csv --out R/data --quiet",
        "train --data R/data --epochs 3 --hidden 16 --out R/models --quiet",
        "train --data R/data --epochs 3 --hidden 16 --loss mse --out R/models-mse --quiet",
        "optimize --models R/models --pop 30 --gens 10 --out R/optimize --quiet",
        "compare --trajectory R/optimize/selected.trajectory.json --out R/compare --quiet",
    ] {
        ok(&args.split(' ').collect::<Vec<_>>(), dir);
    }
    let profile = ok(&["profile", "show", "mst-m3f"], dir);
    std::fs::write(dir.join("R/profile.toml"), profile).unwrap();
    std::fs::write(
        dir.join("R/manifest.json"),
        r#"{
  "tool": "ftfof",
  "version": "0.1.0",
  "profile": "MST-M3F",
  "stages": [
    {"name": "sample", "status": "done", "wall_time_s": 0.25, "skipped": false, "outputs": {"sample/trajectories.csv": "abc"}},
    {"name": "train", "status": "done", "wall_time_s": 1.5}
  ],
  "config": {"sample": {"n": 60, "seed": 3}, "note": "a <tag> & \"quotes\""},
  "something_new": [1, 2, 3]
}
"#,
    )
    .unwrap();
}

/// The text of the `<script type="application/json" id=ID>` element.
fn script<'a>(page: &'a str, id: &str) -> &'a str {
    let open = format!("<script type=\"application/json\" id=\"{id}\">");
    let start = page.find(&open).unwrap_or_else(|| panic!("no script {id}")) + open.len();
    let len = page[start..].find("</script>").unwrap();
    &page[start..start + len]
}

#[test]
fn report_of_a_real_run_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    build_run(dir);

    let out = ok(&["report", "--run", "R"], dir);
    assert!(out.contains("wrote R/report.html"), "{out}");
    let page = std::fs::read_to_string(dir.join("R/report.html")).unwrap();

    // Every section, in order, each with its heading in the table of contents.
    let mut at = 0;
    for id in SECTIONS {
        let pos = page
            .find(&format!("<section id=\"{id}\">"))
            .unwrap_or_else(|| panic!("section {id} missing"));
        assert!(pos > at, "section {id} out of order");
        at = pos;
        assert!(
            page.contains(&format!("<a href=\"#{id}\">")),
            "{id} not in the contents"
        );
    }
    assert!(page.starts_with("<!DOCTYPE html>") && page.trim_end().ends_with("</html>"));
    assert!(page.contains("FTFOF run report: MST-M3F"));

    // Self-contained: the only URL is the SVG namespace.
    let xmlns = "http://www.w3.org/2000/svg";
    let n_svg = page.matches("<svg ").count();
    assert_eq!(page.matches(xmlns).count(), n_svg);
    let stripped = page.replace(xmlns, "");
    assert!(!stripped.contains("http://") && !stripped.contains("https://"));
    assert!(!page.contains("<script src") && !page.contains("<link") && !page.contains("<img"));

    // Balanced markup.
    assert_eq!(n_svg, page.matches("</svg>").count());
    for tag in ["section", "table", "figure", "pre", "script", "tr"] {
        assert_eq!(
            page.matches(&format!("<{tag}>")).count() + page.matches(&format!("<{tag} ")).count(),
            page.matches(&format!("</{tag}>")).count(),
            "<{tag}> not balanced"
        );
    }

    // The figures: paths + 2 velocity + 3 × (F_d, F_p) + 2 loss + star + scatter + 3 bars + 2 history
    // + the pick's F_d and F_p with their ensemble band.
    assert_eq!(n_svg, 1 + 2 + 6 + 2 + 2 + 3 + 2 + 2, "figures");
    assert!(page.contains(">optimum's control points</text>"));
    for baseline in ["polynomial", "cycloid", "random-bezier"] {
        assert!(page.contains(&format!(">{baseline}</text>")), "{baseline}");
    }
    assert!(page.contains("±V_pl,x = 0.80 m/s") && page.contains("±V_pl,z = 0.77 m/s"));
    // The force figures use the trainer's validation split, and both loss functions.
    assert!(page.contains("validation trajectories of the trainer's seeded split"));
    assert!(
        page.contains("predicted, DILATE (models/)")
            && page.contains("predicted, MSE (models-mse/)")
    );
    assert!(page.contains("F_d, DILATE (models/)") && page.contains("F_p, MSE (models-mse/)"));
    assert!(page.contains("<td>peak_error (N)</td>"));
    assert!(
        page.contains("DILATE training (models/)") && page.contains("MSE training (models-mse/)")
    );
    assert!(page.contains("Pareto front in star coordinates") && page.contains("#d62728"));
    // RHS trace: one row per level, with the objective names.
    let sel: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("R/optimize/selected.json")).unwrap(),
    )
    .unwrap();
    let levels = sel["rhs"]["levels"].as_array().unwrap().len();
    assert!(levels >= 1);
    let rhs = &page[page.find("<section id=\"rhs\">").unwrap()
        ..page.find("<section id=\"compare\">").unwrap()];
    assert_eq!(rhs.matches("<tr>").count(), levels + 1);
    assert!(rhs.contains("<td>f_s1</td>"));
    // The comparison table with the paper's figures beside ours.
    let cmp = &page[page.find("<section id=\"compare\">").unwrap()
        ..page.find("<section id=\"history\">").unwrap()];
    assert!(
        cmp.contains("<th>paper (N)</th>")
            && cmp.contains("<td>polynomial</td>")
            && cmp.contains(">7.49</td>")
            && cmp.contains(">327.3</td>")
    );
    assert!(page.contains(">Hypervolume</text>") && page.contains(">front size</text>"));
    // Export is optional: a note, not a failure.
    assert!(page.contains("not available: export/ is missing"));
    // The configuration, escaped.
    assert!(page.contains("&quot;something_new&quot;") && page.contains("a &lt;tag&gt; &amp;"));
    assert!(page.contains("<td>sample</td><td>done</td><td class=\"num\">0.250</td>"));
    assert!(page.contains("[optimizer]"));

    // Raw data that re-plots: the CSV exactly, and selected.json as JSON.
    let csv: String = serde_json::from_str(script(&page, "pareto-csv")).unwrap();
    assert_eq!(
        csv,
        std::fs::read_to_string(dir.join("R/optimize/pareto.csv")).unwrap()
    );
    let embedded: serde_json::Value = serde_json::from_str(script(&page, "selected-json")).unwrap();
    assert_eq!(embedded, sel);
    let _: serde_json::Value = serde_json::from_str(script(&page, "compare-json")).unwrap();

    // Deterministic for the same inputs; --out writes elsewhere, the same bytes.
    ok(&["report", "--run", "R", "--out", "elsewhere/r.html"], dir);
    assert_eq!(
        std::fs::read_to_string(dir.join("elsewhere/r.html")).unwrap(),
        page
    );

    // Optional parts removed: notes instead of figures, never a failure.
    std::fs::remove_dir_all(dir.join("R/models-mse")).unwrap();
    std::fs::remove_dir_all(dir.join("R/compare")).unwrap();
    std::fs::remove_file(dir.join("R/profile.toml")).unwrap();
    ok(&["report", "--run", "R"], dir);
    let page = std::fs::read_to_string(dir.join("R/report.html")).unwrap();
    for id in SECTIONS {
        assert!(page.contains(&format!("<section id=\"{id}\">")), "{id}");
    }
    assert!(page.contains("not available: compare/table.json is missing"));
    assert!(page.contains("not available: the MSE pair (models-mse/ is missing)"));
    assert!(page.contains("not available: profile.toml is missing"));
    // The manifest's profile name stands in for the missing profile.toml.
    assert!(page.contains("±V_pl,x = 0.80 m/s"));
    assert_eq!(
        page.matches("<svg ").count(),
        page.matches("</svg>").count()
    );
}

#[test]
fn report_errors_are_clear() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let o = ftfof(&["report", "--run", "nope"], dir);
    assert!(!o.status.success());
    let err = err_text(&o);
    assert!(
        err.contains("nope") && err.contains("does not exist"),
        "{err}"
    );

    std::fs::create_dir_all(dir.join("R/optimize")).unwrap();
    let o = ftfof(&["report", "--run", "R"], dir);
    assert!(!o.status.success());
    let err = err_text(&o);
    assert!(err.contains("manifest.json is missing"), "{err}");
    assert!(!dir.join("R/report.html").exists());

    std::fs::write(dir.join("R/manifest.json"), "{\"tool\": ").unwrap();
    let o = ftfof(&["report", "--run", "R"], dir);
    assert!(!o.status.success());
    let err = err_text(&o);
    assert!(
        err.contains("manifest.json") && err.contains("not valid JSON"),
        "{err}"
    );
}
