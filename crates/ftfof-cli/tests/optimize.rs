//! `ftfof optimize` and `ftfof select` on small runs with untrained (random) models.

mod common;
use common::{ftfof, text, write_untrained_model};

#[test]
fn optimize_resume_and_select() {
    let d = tempfile::tempdir().unwrap();
    write_untrained_model(&d.path().join("fd.safetensors"), 1, "detachment", 100);
    write_untrained_model(&d.path().join("fp.safetensors"), 2, "prepressure", 100);
    let base = [
        "optimize",
        "--fd",
        "fd.safetensors",
        "--fp",
        "fp.safetensors",
        "--pop",
        "20",
        "--seed",
        "4",
        "--checkpoint-every",
        "3",
    ];

    let mut full = base.to_vec();
    full.extend(["--generations", "8", "--out", "full"]);
    let o = ftfof(&full, d.path());
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    assert!(so.contains("NSGA-II 20 x 8 generations"), "{so}");
    let pareto = std::fs::read_to_string(d.path().join("full/pareto.csv")).unwrap();
    let header = pareto.lines().next().unwrap();
    assert!(
        header.starts_with("row,u_P3x,")
            && header.contains(",f_s1,f_s3,f_s7,f_s2,f_s5,")
            && header.contains("h:no_bending"),
        "{header}"
    );
    assert!(
        header.contains(",P8z_m,") && header.contains(",P8z_mm,"),
        "{header}"
    );
    let history = std::fs::read_to_string(d.path().join("full/history.csv")).unwrap();
    assert_eq!(history.lines().count(), 1 + 8);
    assert!(
        history.starts_with("generation,n_evals,n_feasible,front_size,hypervolume,best_f_s1,"),
        "{history}"
    );
    let selected: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(d.path().join("full/selected.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(selected["control_points"].as_array().unwrap().len(), 16);
    let svg = std::fs::read_to_string(d.path().join("full/pareto_star.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("f_s7") && svg.contains("#d62728"));

    // 5 generations, then resume to 8: identical front.
    let mut part = base.to_vec();
    part.extend(["--generations", "5", "--out", "part"]);
    assert!(ftfof(&part, d.path()).status.success());
    let mut resume = base.to_vec();
    resume.extend(["--generations", "8", "--out", "part", "--resume"]);
    let o = ftfof(&resume, d.path());
    assert!(o.status.success(), "{}", text(&o).1);
    assert!(text(&o).0.contains("resuming from generation 5"));
    assert_eq!(
        std::fs::read_to_string(d.path().join("part/pareto.csv")).unwrap(),
        pareto
    );
    assert_eq!(
        std::fs::read_to_string(d.path().join("part/history.csv")).unwrap(),
        history
    );

    // A checkpoint of other settings is refused.
    let mut other = base.to_vec();
    let seed_at = other.iter().position(|a| *a == "--seed").unwrap() + 1;
    other[seed_at] = "5";
    other.extend(["--generations", "9", "--out", "part", "--resume"]);
    let o = ftfof(&other, d.path());
    assert!(
        !o.status.success() && text(&o).1.contains("other inputs or settings"),
        "{}",
        text(&o).1
    );

    let o = ftfof(
        &[
            "select",
            "--pareto",
            "full/pareto.csv",
            "--out",
            "chosen.json",
        ],
        d.path(),
    );
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    assert!(so.contains("chosen row"), "{so}");
    let chosen: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("chosen.json")).unwrap())
            .unwrap();
    assert_eq!(chosen["control_points"].as_array().unwrap().len(), 16);
    assert!(chosen["rhs"]["levels"].is_array());
    assert_eq!(
        chosen, selected,
        "select on pareto.csv picks what optimize picked"
    );
    assert!(d.path().join("chosen.svg").exists());
}

#[test]
fn outputs_are_byte_identical_for_any_thread_count() {
    // Population 40: the problem's row loop splits it (≥ 16 rows per thread) and the GRU
    // forward runs on the threads too; MST-M3F has the joint_limits constraint.
    let d = tempfile::tempdir().unwrap();
    write_untrained_model(&d.path().join("fd.safetensors"), 1, "detachment", 100);
    write_untrained_model(&d.path().join("fp.safetensors"), 2, "prepressure", 100);
    let files = ["pareto.csv", "history.csv", "selected.json"];
    let mut outputs: Vec<Vec<String>> = Vec::new();
    for threads in ["1", "2", "3"] {
        let out = format!("t{threads}");
        let o = ftfof(
            &[
                "optimize",
                "--fd",
                "fd.safetensors",
                "--fp",
                "fp.safetensors",
                "--pop",
                "40",
                "--generations",
                "4",
                "--seed",
                "6",
                "--threads",
                threads,
                "--out",
                &out,
                "--quiet",
            ],
            d.path(),
        );
        assert!(o.status.success(), "{}", text(&o).1);
        outputs.push(
            files
                .iter()
                .map(|f| std::fs::read_to_string(d.path().join(&out).join(f)).unwrap())
                .collect(),
        );
    }
    assert!(outputs[0][0].lines().count() > 1, "an empty front");
    for (t, o) in outputs.iter().enumerate().skip(1) {
        for (f, (a, b)) in files.iter().zip(outputs[0].iter().zip(o)) {
            assert!(a == b, "{f} differs between 1 and {} threads", t + 1);
        }
    }
}

#[test]
fn bad_models_are_refused_with_the_reason() {
    let d = tempfile::tempdir().unwrap();
    write_untrained_model(&d.path().join("fd.safetensors"), 1, "detachment", 50);
    write_untrained_model(&d.path().join("fp.safetensors"), 2, "prepressure", 100);
    let o = ftfof(
        &[
            "optimize",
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
    let (_, se) = text(&o);
    assert!(
        !o.status.success() && se.contains("trained on 50 time steps"),
        "{se}"
    );
    std::fs::write(d.path().join("junk.safetensors"), b"not a model").unwrap();
    let o = ftfof(
        &[
            "optimize",
            "--fd",
            "junk.safetensors",
            "--fp",
            "fp.safetensors",
            "--out",
            "o",
        ],
        d.path(),
    );
    let (_, se) = text(&o);
    assert!(
        !o.status.success() && se.contains("junk.safetensors") && !se.contains("panicked"),
        "{se}"
    );
}
