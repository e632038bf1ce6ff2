//! `ftfof limits` and `ftfof export` exercised as a user would.

use ftfof_core::DecisionVector;
use ftfof_profile::{TrajectoryFile, builtin};
use serde::Deserialize;
use std::path::{Path, PathBuf};

mod common;
use common::{ftfof, text};

const PAPER_OPT_MM: &str =
    "2.3, 18.3, 31.4, 108.8, 123.7, 124.5, 23.6, 25.5, 29.0, 48.6, 30.5, 11.1";

/// A diagnostic with miette's line wrapping and gutter removed.
fn flat(s: &str) -> String {
    s.split_whitespace()
        .filter(|w| *w != "│")
        .collect::<Vec<_>>()
        .join(" ")
}

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../ftfof-kin/examples")
        .join(name)
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Duration {
    sec: i32,
    nanosec: u32,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    stamp: Duration,
    frame_id: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Point {
    positions: Vec<f64>,
    velocities: Vec<f64>,
    accelerations: Vec<f64>,
    effort: Vec<f64>,
    time_from_start: Duration,
}

/// trajectory_msgs/msg/JointTrajectory, as a ROS 2 user would read it.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct JointTrajectory {
    header: Header,
    joint_names: Vec<String>,
    points: Vec<Point>,
}

fn limits_json(profile: &str, dir: &Path) -> serde_json::Value {
    let o = ftfof(&["limits", "--profile", profile, "--json"], dir);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    serde_json::from_str(&out).unwrap()
}

#[test]
fn limits_of_the_illustrative_leg() {
    let d = tempfile::tempdir().unwrap();
    let v = limits_json("mst-m3f", d.path());
    let c = &v["computed"];
    let vx = c["velocity_x"]["raw"].as_f64().unwrap();
    let vz = c["velocity_z"]["raw"].as_f64().unwrap();
    // Of the order of the paper's raw V_pl (1.012, 0.961) m/s, and at least it: the paper's
    // configuration is inside the feasible set.
    assert!((1.012 * 0.95..4.0).contains(&vx), "{vx}");
    assert!((0.961 * 0.95..4.0).contains(&vz), "{vz}");
    assert_eq!(c["velocity_x"]["limit"].as_f64().unwrap(), vx * 0.8);
    assert_eq!(
        c["position_x"]["limit"].as_f64().unwrap(),
        c["position_x"]["raw"].as_f64().unwrap() * 0.85
    );
    assert_eq!(c["velocity_x"]["joints"].as_array().unwrap().len(), 3);
    assert_eq!(c["velocity_x"]["joint_rates"].as_array().unwrap().len(), 3);
    assert!(c["position_x"]["joint_rates"].is_null());
    assert_eq!(c["grid_per_joint"], 32);
    assert!(
        v["leg_label"]
            .as_str()
            .unwrap()
            .contains("not the real MST-M3F")
    );
    // The built-in profile still uses the paper's published limits.
    assert_eq!(v["profile_limits"]["position_m"][0], 0.16);
    assert_eq!(v["profile_limits"]["velocity_mps"][1], 0.77);
    // Text output: both limits, the attaining joints, method and resolution.
    let o = ftfof(
        &["limits", "--profile", "mst-m3f", "--grid", "12"],
        d.path(),
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    for s in [
        "P_pl,x",
        "P_pl,z",
        "V_pl,x",
        "V_pl,z",
        "at joints",
        "12^3 = 1728 points",
    ] {
        assert!(out.contains(s), "missing {s}: {out}");
    }
}

#[test]
fn urdf_profile_with_limits_from_the_leg_matches_the_dh_leg() {
    let d = tempfile::tempdir().unwrap();
    let urdf = limits_json(
        example("mst_m3f_leg_limits.toml").to_str().unwrap(),
        d.path(),
    );
    let dh = limits_json("mst-m3f", d.path());
    for k in ["position_x", "position_z", "velocity_x", "velocity_z"] {
        let a = urdf["computed"][k]["raw"].as_f64().unwrap();
        let b = dh["computed"][k]["raw"].as_f64().unwrap();
        assert!((a - b).abs() < 1e-6, "{k}: {a} vs {b}");
    }
    // That profile uses them.
    let px = urdf["computed"]["position_x"]["limit"].as_f64().unwrap();
    assert_eq!(
        urdf["profile_limits"]["position_m"][0].as_f64().unwrap(),
        px
    );
    assert_eq!(urdf["profile_limits"]["source"], "leg");
    assert!(
        urdf["leg_source"]
            .as_str()
            .unwrap()
            .contains("foot link `foot`")
    );
}

#[test]
fn a_profile_without_a_leg_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let o = ftfof(&["limits", "--profile", "mst-q"], d.path());
    let (_, err) = text(&o);
    assert!(!o.status.success());
    assert!(err.contains("has no [leg] table"), "{err}");
}

#[test]
fn export_of_the_paper_optimum() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("exp");
    let o = ftfof(
        &[
            "export",
            "--profile",
            "mst-m3f",
            "--decision",
            PAPER_OPT_MM,
            "--mm",
            "--out",
            out.to_str().unwrap(),
        ],
        d.path(),
    );
    let (stdout, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(stdout.contains("1001 samples at 1000 Hz"), "{stdout}");
    // joint_trajectory.json parses back and is strictly increasing in time.
    let jt: JointTrajectory =
        serde_json::from_str(&std::fs::read_to_string(out.join("joint_trajectory.json")).unwrap())
            .unwrap();
    assert_eq!(jt.joint_names, ["hip_yaw", "hip_pitch", "knee_pitch"]);
    assert_eq!(jt.header.frame_id, "");
    assert_eq!((jt.header.stamp.sec, jt.header.stamp.nanosec), (0, 0));
    assert_eq!(jt.points.len(), 1001);
    for w in jt.points.windows(2) {
        let (a, b) = (&w[0].time_from_start, &w[1].time_from_start);
        assert!((b.sec, b.nanosec) > (a.sec, a.nanosec));
        assert!(b.nanosec < 1_000_000_000);
    }
    let last = &jt.points[1000];
    assert_eq!(
        (last.time_from_start.sec, last.time_from_start.nanosec),
        (1, 0)
    );
    assert_eq!(
        (
            jt.points[1].time_from_start.sec,
            jt.points[1].time_from_start.nanosec
        ),
        (0, 1_000_000)
    );
    for p in &jt.points {
        assert_eq!(p.positions.len(), 3);
        assert_eq!(p.velocities.len(), 3);
        assert_eq!(p.accelerations.len(), 3);
        assert!(p.effort.is_empty());
    }
    // Starts and ends at rest, in the stance configuration.
    let stance = &builtin("mst-m3f").unwrap().leg.unwrap().stance_joints;
    for (i, q0) in stance.iter().enumerate() {
        assert!((jt.points[0].positions[i] - q0).abs() < 1e-9);
        assert!(jt.points[0].velocities[i].abs() < 1e-12);
        assert!(last.velocities[i].abs() < 1e-9);
    }
    // Joint rates agree with the finite differences of the joint positions.
    for k in 1..1000 {
        for i in 0..3 {
            let fd = (jt.points[k + 1].positions[i] - jt.points[k - 1].positions[i]) / 0.002;
            assert!(
                (fd - jt.points[k].velocities[i]).abs() < 1e-3,
                "t = {} s joint {i}: {fd} vs {}",
                k as f64 / 1000.0,
                jt.points[k].velocities[i]
            );
            // The foot jerk jumps at the segment joints (the curve is C2, not C3), so the
            // central difference of the rates is only checked away from T1 and T2.
            if k.abs_diff(333) <= 1 || k.abs_diff(667) <= 1 {
                continue;
            }
            let fdd = (jt.points[k + 1].velocities[i] - jt.points[k - 1].velocities[i]) / 0.002;
            assert!(
                (fdd - jt.points[k].accelerations[i]).abs()
                    < 1e-2 + 5e-4 * jt.points[k].accelerations[i].abs(),
                "t = {} s joint {i}: {fdd} vs {}",
                k as f64 / 1000.0,
                jt.points[k].accelerations[i]
            );
        }
    }
    // trajectory.csv: one column per joint by name, same numbers as the JSON.
    let mut r = csv::Reader::from_path(out.join("trajectory.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(
        header,
        [
            "t_s",
            "x_m",
            "y_m",
            "z_m",
            "vx_mps",
            "vy_mps",
            "vz_mps",
            "ax_mps2",
            "ay_mps2",
            "az_mps2",
            "q_hip_yaw",
            "q_hip_pitch",
            "q_knee_pitch",
            "qd_hip_yaw",
            "qd_hip_pitch",
            "qd_knee_pitch",
            "qdd_hip_yaw",
            "qdd_hip_pitch",
            "qdd_knee_pitch"
        ]
    );
    let rows: Vec<Vec<f64>> = r
        .records()
        .map(|rec| rec.unwrap().iter().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 1001);
    let max_z = rows.iter().map(|r| r[3]).fold(f64::MIN, f64::max);
    assert!((max_z - 0.06398).abs() < 5e-5, "{max_z}");
    assert_eq!(rows[500][11], jt.points[500].positions[1]);
    // The units sidecar describes every column.
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("trajectory.meta.json")).unwrap())
            .unwrap();
    let cols = meta["columns"].as_array().unwrap();
    assert_eq!(cols.len(), header.len());
    assert_eq!(cols[12]["name"], "q_knee_pitch");
    assert_eq!(cols[12]["unit"], "rad");
    assert_eq!(cols[15]["unit"], "rad/s");
    assert_eq!(meta["rate_hz"], 1000.0);
    assert!(meta["limit_violations"].as_array().unwrap().is_empty());
    assert!(meta["max_ik_residual_m"].as_f64().unwrap() < 1e-9);
}

fn paper_trajectory_file(dir: &Path, total_s: f64) -> PathBuf {
    let p = builtin("mst-m3f").unwrap();
    let mm = [
        2.3, 18.3, 31.4, 108.8, 123.7, 124.5, 23.6, 25.5, 29.0, 48.6, 30.5, 11.1,
    ];
    let dv = DecisionVector::from_mm(mm);
    let tr = ftfof_core::BezierTrajectory::from_decision(
        &dv,
        p.start,
        p.landing,
        ftfof_core::SegmentDurations::equal(total_s),
    )
    .unwrap();
    let f = TrajectoryFile::new(&tr, Some("MST-M3F"), Some(&dv));
    let path = dir.join(format!("traj-{total_s}.json"));
    std::fs::write(&path, f.to_json()).unwrap();
    path
}

#[test]
fn export_from_a_trajectory_file_equals_export_from_the_decision_vector() {
    let d = tempfile::tempdir().unwrap();
    let file = paper_trajectory_file(d.path(), 1.0);
    let a = d.path().join("a");
    let b = d.path().join("b");
    let o = ftfof(
        &[
            "export",
            "--trajectory",
            file.to_str().unwrap(),
            "--rate",
            "250",
            "--out",
            a.to_str().unwrap(),
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let o = ftfof(
        &[
            "export",
            "--decision",
            PAPER_OPT_MM,
            "--mm",
            "--rate",
            "250",
            "--out",
            b.to_str().unwrap(),
        ],
        d.path(),
    );
    assert!(o.status.success(), "{}", text(&o).1);
    let ca = std::fs::read_to_string(a.join("trajectory.csv")).unwrap();
    let cb = std::fs::read_to_string(b.join("trajectory.csv")).unwrap();
    assert_eq!(ca.lines().count(), 252);
    assert_eq!(ca, cb);
    // A file that is not a trajectory file is named.
    let bad = d.path().join("bad.json");
    std::fs::write(&bad, r#"{"format": "ftfof-trajectory", "version": 1, "control_points_m": [[0,0,0]], "segment_durations_s": [0.3, 0.3, 0.3]}"#).unwrap();
    let o = ftfof(&["export", "--trajectory", bad.to_str().unwrap()], d.path());
    let err = flat(&text(&o).1);
    assert!(!o.status.success());
    assert!(err.contains("needs 16 points P0..P15, got 1"), "{err}");
    std::fs::write(
        &bad,
        r#"{"format": "ftfof-trajectory", "version": 1, "extra": 1}"#,
    )
    .unwrap();
    let o = ftfof(&["export", "--trajectory", bad.to_str().unwrap()], d.path());
    let err = flat(&text(&o).1);
    assert!(err.contains("unknown field `extra`"), "{err}");
}

#[test]
fn joint_rate_violations_are_errors_naming_time_joint_and_value_unless_allowed() {
    let d = tempfile::tempdir().unwrap();
    // The paper's optimum in 0.25 s: the hip pitch would need about 4 × 6.6 rad/s.
    let file = paper_trajectory_file(d.path(), 0.25);
    let out = d.path().join("fast");
    let args = [
        "export",
        "--trajectory",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    let o = ftfof(&args, d.path());
    let err = flat(&text(&o).1);
    assert!(!o.status.success());
    assert!(err.contains("joint-limit violation(s)"), "{err}");
    assert!(err.contains("joint `hip_pitch` rate"), "{err}");
    assert!(err.contains("t = 0.026000 s"), "{err}");
    assert!(err.contains("[-6.800000, 6.800000]"), "{err}");
    assert!(!out.join("joint_trajectory.json").exists());
    // With the flag: a warning, the files, and the violations in the sidecar.
    let mut allowed = args.to_vec();
    allowed.push("--allow-limit-violations");
    let o = ftfof(&allowed, d.path());
    let (_, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("warning:") && err.contains("hip_pitch"),
        "{err}"
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("trajectory.meta.json")).unwrap())
            .unwrap();
    let v = &meta["limit_violations"][0];
    assert_eq!(v["kind"], "rate");
    assert!(v["value"].as_f64().unwrap().abs() > 6.8);
}

#[test]
fn an_unreachable_trajectory_names_the_time() {
    let d = tempfile::tempdir().unwrap();
    // P5 far above the leg's reach.
    let o = ftfof(
        &[
            "export",
            "--decision",
            "2.3, 18.3, 31.4, 108.8, 123.7, 124.5, 23.6, 25.5, 400.0, 48.6, 30.5, 11.1",
            "--mm",
            "--out",
            d.path().join("x").to_str().unwrap(),
        ],
        d.path(),
    );
    let err = flat(&text(&o).1);
    assert!(!o.status.success());
    assert!(
        err.contains("at t = ") && err.contains("not reachable"),
        "{err}"
    );
}
