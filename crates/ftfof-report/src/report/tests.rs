//! Tests of the page's sections and helpers.

#[test]
fn a_film_radius_cell_compares_with_f_c_in_millimetres() {
    assert_eq!(
        film_radius_cell(Some(0.00223), Some(0.006)),
        "2.23 < f_c (over-bent)"
    );
    assert_eq!(film_radius_cell(Some(0.0066), Some(0.006)), "6.60 ≥ f_c");
    assert_eq!(film_radius_cell(Some(0.0066), None), "6.60");
    assert_eq!(film_radius_cell(None, Some(0.006)), "–");
}

use super::*;

#[test]
fn missing_manifest_is_a_clear_error() {
    let d = tempfile::tempdir().unwrap();
    let e = build_report(d.path()).unwrap_err().to_string();
    assert!(e.contains("manifest.json"), "{e}");
    std::fs::write(d.path().join("manifest.json"), "[1, 2]").unwrap();
    let e = build_report(d.path()).unwrap_err().to_string();
    assert!(e.contains("not a JSON object"), "{e}");
    std::fs::write(d.path().join("manifest.json"), "{nope").unwrap();
    let e = build_report(d.path()).unwrap_err().to_string();
    assert!(e.contains("not valid JSON"), "{e}");
    let e = build_report(&d.path().join("absent"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("does not exist"), "{e}");
}

#[test]
fn an_almost_empty_run_gives_notes_not_panics() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("manifest.json"),
        r#"{"tool": "ftfof", "version": "0.1.0", "profile": "mst-m3f", "extra": {"a": [1]}, "stages": [{"name": "sample", "status": "done", "wall_time_s": 0.5, "x": 1}]}"#,
    )
    .unwrap();
    std::fs::create_dir_all(d.path().join("optimize")).unwrap();
    std::fs::write(d.path().join("optimize/pareto.csv"), "row,f_s1\n0,abc\n").unwrap();
    std::fs::write(d.path().join("optimize/selected.json"), "{\"row\": 7}").unwrap();
    let page = build_report(d.path()).unwrap();
    for (id, _) in SECTIONS {
        assert!(page.contains(&format!("<section id=\"{id}\">")), "{id}");
    }
    assert!(page.contains("not available: optimize/pareto.csv has a non-numeric"));
    assert!(page.contains("not available: models/ is missing"));
    assert!(page.contains("not available: compare/table.json is missing"));
    // The built-in profile named by the manifest stands in for a missing profile.toml.
    assert!(page.contains("FTFOF run report: MST-M3F"));
    assert!(
        page.contains("<td>sample</td><td>done</td><td class=\"num\">0.500</td><td>x = 1</td>")
    );
    assert!(page.contains("id=\"selected-json\">{\"row\":7}</script>"));
    assert_eq!(page, build_report(d.path()).unwrap());
}

#[test]
fn single_row_front_and_odd_files_do_not_panic() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    std::fs::write(p.join("manifest.json"), "{\"stages\": \"not a list\"}").unwrap();
    std::fs::write(p.join("profile.toml"), "this is not toml [").unwrap();
    for sub in ["optimize", "models", "compare/recordings", "data", "export"] {
        std::fs::create_dir_all(p.join(sub)).unwrap();
    }
    std::fs::write(p.join("optimize/pareto.csv"), "row,f_a,f_b\n0,1.5,2.5\n").unwrap();
    std::fs::write(
        p.join("optimize/selected.json"),
        r#"{"row": 0, "rhs": {"levels": [], "chosen": 0, "stop": "SingleRow"}}"#,
    )
    .unwrap();
    std::fs::write(
        p.join("optimize/history.csv"),
        "generation,hypervolume\n1,\n2,\n",
    )
    .unwrap();
    std::fs::write(p.join("models/fd.loss.csv"), "epoch,train_loss\n1,NaN\n").unwrap();
    std::fs::write(p.join("models/fd.safetensors"), b"garbage").unwrap();
    std::fs::write(
        p.join("compare/table.json"),
        r#"{"rows": [{"trajectory": "x"}]}"#,
    )
    .unwrap();
    std::fs::create_dir_all(p.join("compare/recordings/broken")).unwrap();
    std::fs::write(p.join("compare/recordings/broken/meta.json"), "{").unwrap();
    let page = build_report(p).unwrap();
    for (id, _) in SECTIONS {
        assert!(page.contains(&format!("<section id=\"{id}\">")), "{id}");
    }
    assert!(page.contains("not available: the profile (profile.toml: invalid profile"));
    // Notes name files relative to the run folder.
    assert!(
        page.contains("not available: a comparison run (compare/recordings/broken: "),
        "{page}"
    );
    assert!(!page.contains(&p.display().to_string()));
    assert!(page.contains("not available: models/fd.safetensors:"));
    assert!(page.contains("not available: the manifest lists no stages"));
    assert!(page.contains("not available: no RHS level was run"));
    assert!(page.contains("not available: export/ is empty"));
    assert!(page.contains("lacks the epoch, train_loss or val_loss column"));
    assert!(page.contains("Hypervolume: no finite data to plot"));
    assert!(page.contains("max F_d: no finite value to plot"));
    // No paper figures: no empty "paper" columns.
    assert!(page.contains("<th>max F_d (N)</th>") && !page.contains("<th>paper (N)</th>"));
    assert_eq!(
        page.matches("<svg ").count(),
        page.matches("</svg>").count()
    );
}

#[test]
fn script_blocks_cannot_be_closed_by_their_content() {
    assert_eq!(script_safe("\"</script>\""), "\"\\u003c/script>\"");
}
