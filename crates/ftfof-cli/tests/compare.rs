//! `ftfof compare` against a fixed reference set (issue 16, part 0): the baselines at the
//! profile's documented lift and duration whatever the pick, a like-for-like set at the pick's
//! apex, the paper's optimum as a row, and a warning for a pick without a valid measurement.

use std::path::Path;

mod common;
use common::{ftfof, text};

/// The paper's MST-M3F optimum P_f, mm (its apex is 63.98 mm, by hand from the control points).
const M3F_OPT_MM: [f64; 12] = [
    2.3, 18.3, 31.4, 108.8, 123.7, 124.5, 23.6, 25.5, 29.0, 48.6, 30.5, 11.1,
];

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    )
    .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Writes a trajectory file of the MST-M3F decision vector `mm` (1 s, equal thirds).
fn trajectory_file(dir: &Path, file: &str, mm: [f64; 12]) {
    let p = ftfof_profile::builtin("mst-m3f").unwrap();
    let dv = ftfof_core::DecisionVector::from_mm(mm);
    let tr = ftfof_core::BezierTrajectory::from_decision(
        &dv,
        p.start,
        p.landing,
        ftfof_core::SegmentDurations::equal(1.0),
    )
    .unwrap();
    let f = ftfof_profile::TrajectoryFile::new(&tr, Some("MST-M3F"), Some(&dv));
    std::fs::write(dir.join(file), f.to_json()).unwrap();
}

fn compare(dir: &Path, trajectory: &str, out: &str, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "compare",
        "--trajectory",
        trajectory,
        "--out",
        out,
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = ftfof(&args, dir);
    let (so, se) = text(&o);
    assert!(o.status.success(), "{so}\n{se}");
    json(&dir.join(out).join("table.json"))
}

fn row<'a>(t: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    t["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["trajectory"] == name)
        .unwrap_or_else(|| panic!("no row {name}"))
}

const REFERENCE: [&str; 4] = ["polynomial", "cycloid", "low-impact-cycloid", "mit-cheetah"];

#[test]
fn every_pick_meets_the_same_reference_set_and_its_like_for_like_one() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    trajectory_file(p, "paper.json", M3F_OPT_MM);
    // A lower pick: the paper's optimum with every z control point at 60 %.
    let mut low = M3F_OPT_MM;
    for z in &mut low[6..] {
        *z *= 0.6;
    }
    trajectory_file(p, "low.json", low);
    let a = compare(p, "paper.json", "a", &[]);
    let b = compare(p, "low.json", "b", &[]);
    for t in [&a, &b] {
        // The paper's lift (the apex of its optimum) and the profile's duration.
        assert_eq!(t["reference_lift_m"], 0.064);
        assert_eq!(t["reference_duration_s"], 1.0);
        assert!(
            t["reference_lift_source"]
                .as_str()
                .unwrap()
                .contains("[compare] reference_lift_m"),
            "{}",
            t["reference_lift_source"]
        );
        let names: Vec<&str> = t["rows"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["trajectory"].as_str().unwrap())
            .collect();
        assert_eq!(
            names,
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
        let apex = t["pick_apex_m"].as_f64().unwrap();
        for name in REFERENCE {
            let r = row(t, name);
            assert_eq!(r["set"], "reference");
            assert_eq!(r["lift_height_m"], 0.064);
            let like = row(t, &format!("{name}-at-apex"));
            assert_eq!(like["set"], "like-for-like");
            assert_eq!(like["lift_height_m"].as_f64().unwrap(), apex);
        }
        assert_eq!(row(t, "optimal")["set"], "pick");
        assert_eq!(row(t, "random-bezier")["set"], "random");
        assert_eq!(row(t, "paper-optimum")["set"], "paper");
        // Each yardstick against itself is 0 %, and the signed changes are (x − base) / base.
        let poly = row(t, "polynomial");
        let poly_apex = row(t, "polynomial-at-apex");
        assert_eq!(poly["fd_change_vs_polynomial_pct"], 0.0);
        assert_eq!(poly_apex["fd_change_vs_polynomial_at_apex_pct"], 0.0);
        let fd = |r: &serde_json::Value| r["max_detachment_force_n"].as_f64().unwrap();
        let opt = row(t, "optimal");
        let expect = 100.0 * (fd(opt) - fd(poly)) / fd(poly);
        let got = opt["fd_change_vs_polynomial_pct"].as_f64().unwrap();
        assert!((got - expect).abs() < 1e-9, "{got} vs {expect}");
        let expect = 100.0 * (fd(opt) - fd(poly_apex)) / fd(poly_apex);
        let got = opt["fd_change_vs_polynomial_at_apex_pct"].as_f64().unwrap();
        assert!((got - expect).abs() < 1e-9, "{got} vs {expect}");
    }
    // The apexes, by hand from the control points: the paper's optimum peaks at 63.98 mm.
    let apex_a = a["pick_apex_m"].as_f64().unwrap();
    assert!((apex_a - 0.063984).abs() < 2e-6, "{apex_a}");
    assert!(b["pick_apex_m"].as_f64().unwrap() < 0.045);
    // The reference rows are the same measurement for both picks; the like-for-like ones not.
    for name in REFERENCE {
        for k in [
            "max_detachment_force_n",
            "max_prepressure_n",
            "max_body_jitter_mps2",
        ] {
            assert_eq!(row(&a, name)[k], row(&b, name)[k], "{name} {k}");
        }
    }
    assert_ne!(
        row(&a, "polynomial-at-apex")["max_detachment_force_n"],
        row(&b, "polynomial-at-apex")["max_detachment_force_n"]
    );

    // The CSV keeps its old columns in their places and appends the new ones.
    let mut rd = csv::Reader::from_path(p.join("a/table.csv")).unwrap();
    let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(
        header,
        [
            "trajectory",
            "detached",
            "max_fd_N",
            "max_fp_N",
            "max_jitter_mps2",
            "max_detachment_jitter_mps2",
            "fd_change_vs_polynomial_pct",
            "jitter_change_vs_polynomial_pct",
            "detachment_jitter_change_vs_polynomial_pct",
            "meets_constraints",
            "violated",
            "flags",
            "min_film_bend_radius_m",
            "f_c_m",
            "set",
            "lift_height_m",
            "duration_s",
            "fd_change_vs_polynomial_at_apex_pct",
            "jitter_change_vs_polynomial_at_apex_pct",
            "detachment_jitter_change_vs_polynomial_at_apex_pct",
            "max_landing_jitter_mps2",
        ]
    );
    let recs: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    assert_eq!(recs.len(), 11);
    let poly = recs.iter().find(|r| &r[0] == "polynomial").unwrap();
    assert_eq!(
        (&poly[14], &poly[15], &poly[16]),
        ("reference", "0.064", "1")
    );
    let opt = &recs[0];
    assert_eq!(
        opt[17].parse::<f64>().unwrap(),
        row(&a, "optimal")["fd_change_vs_polynomial_at_apex_pct"]
            .as_f64()
            .unwrap()
    );
    let md = std::fs::read_to_string(p.join("a/table.md")).unwrap();
    assert!(
        md.contains("Changes against the fixed reference polynomial (lift 64.0 mm, T = 1 s;"),
        "{md}"
    );
    assert!(md.contains("| reference (64.0 mm, 1 s) |"), "{md}");
    assert!(!md.contains("WARNING"), "{md}");
    assert!(a["pick_warning"].is_null());
}

#[test]
fn lift_overrides_the_reference_and_a_profile_without_one_uses_the_pick_apex() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
    trajectory_file(p, "paper.json", M3F_OPT_MM);
    let t = compare(p, "paper.json", "lift", &["--lift", "0.05"]);
    assert_eq!(t["reference_lift_m"], 0.05);
    assert!(
        t["reference_lift_source"]
            .as_str()
            .unwrap()
            .contains("--lift")
    );
    assert_eq!(row(&t, "cycloid")["lift_height_m"], 0.05);

    // A robot of one's own without `[compare] reference_lift_m`: no fixed yardstick to invent,
    // so the reference set is at the pick's apex, and the table says so.
    let o = ftfof(&["profile", "show", "mst-m3f"], p);
    let own = String::from_utf8_lossy(&o.stdout)
        .replace("reference_lift_m = 0.064\n", "")
        .replace("name = \"MST-M3F\"", "name = \"My robot\"");
    assert!(!own.contains("reference_lift_m ="));
    std::fs::write(p.join("own.toml"), own).unwrap();
    let f = json(&p.join("paper.json"));
    let mut f = f;
    f["profile"] = serde_json::json!("My robot");
    std::fs::write(p.join("own.json"), f.to_string()).unwrap();
    let t = compare(p, "own.json", "own", &["--profile", "own.toml"]);
    assert_eq!(t["reference_lift_m"], t["pick_apex_m"]);
    assert!(
        t["reference_lift_source"]
            .as_str()
            .unwrap()
            .contains("sets no [compare] reference_lift_m")
    );
    // The paper's optimum is a row for the paper's robots only.
    assert!(
        t["rows"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["trajectory"] != "paper-optimum")
    );
}

/// A pick whose pad cannot peel off (the foot never rises more than 1 mm): the table carries
/// the warning with the platform's flag and what to change, Markdown leads with it, and
/// `compare` prints it on stderr even with --quiet (its exit status stays 0: it measured).
#[test]
fn a_pick_that_does_not_detach_is_a_warning_with_its_cause() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path();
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
    std::fs::write(p.join("low.json"), file.to_string()).unwrap();
    let o = ftfof(
        &[
            "compare",
            "--trajectory",
            "low.json",
            "--out",
            "c",
            "--quiet",
        ],
        p,
    );
    let (so, se) = text(&o);
    assert!(o.status.success(), "{so}\n{se}");
    assert!(
        se.contains("WARNING: The pick gave no valid measurement"),
        "{se}"
    );
    let t = json(&p.join("c/table.json"));
    let opt = row(&t, "optimal");
    assert_eq!(opt["detached"], false);
    let causes: Vec<&str> = t["pick_warning"]["causes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert!(
        causes.contains(&"no_complete_detachment") || causes.contains(&"photo_switch_not_fired"),
        "{causes:?}"
    );
    // The row's flags start with the platform's own flag names.
    assert_eq!(opt["flags"][0], causes[0]);
    let msg = t["pick_warning"]["message"].as_str().unwrap();
    assert!(msg.contains("Do not use it on the robot"), "{msg}");
    assert!(msg.contains("failure guard"), "{msg}");
    let md = std::fs::read_to_string(p.join("c/table.md")).unwrap();
    assert!(
        md.lines()
            .nth(2)
            .unwrap()
            .starts_with("**WARNING: The pick gave no valid measurement"),
        "{md}"
    );
}
