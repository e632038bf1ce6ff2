//! The recording format: write → import → re-derive round trip, determinism of the data-set
//! builder, and a corpus of broken recordings that each give their own clear error.

use ftfof_core::{Baseline, BaselineKind};
use ftfof_platform::reference::{PAPER_OPTIMUM_M3F_MM, paper_optimum};
use ftfof_platform::{
    BuildOptions, FlagPolicy, ImportError, ImportOptions, PlatformParams, ProblemKind, RobotInfo,
    TrajectoryType, TrialSpec, build_dataset, derive, import_dataset, read_recording, record_trial,
    trial_seed,
};
use ftfof_profile::Profile;
use std::path::Path;

fn profile() -> Profile {
    ftfof_profile::builtin("mst-m3f").unwrap()
}

fn specs(p: &Profile, n_random: usize) -> Vec<TrialSpec> {
    let mut v = vec![TrialSpec::bezier(
        "optimum",
        paper_optimum(p, PAPER_OPTIMUM_M3F_MM).unwrap(),
        None,
        TrajectoryType::FtfofBezier5x3,
    )];
    for kind in [BaselineKind::Cycloid, BaselineKind::Polynomial] {
        v.push(TrialSpec::baseline(
            format!("baseline-{}", kind.name()),
            Baseline::new(kind, p.start, p.landing, 0.064, p.durations.total()).unwrap(),
        ));
    }
    let set = ftfof_profile::sample_climbable(p, n_random, 3, 100_000).unwrap();
    for t in &set.trajectories {
        v.push(TrialSpec::bezier(
            format!("sample-{:05}", t.id),
            p.trajectory(&t.decision).unwrap(),
            Some(t.decision),
            TrajectoryType::RandomBezier,
        ));
    }
    v
}

fn opts(p: &Profile) -> ImportOptions {
    ImportOptions {
        skip_bad: false,
        n_steps: p.samples,
        jitter_sigma: p.jitter_threshold_sigma,
        flag_policy: FlagPolicy::ExcludeInvalid,
    }
}

fn build(dir: &Path, p: &Profile, specs: &[TrialSpec], threads: usize) {
    let params = PlatformParams::from_profile(p, "painted").unwrap();
    build_dataset(
        dir,
        specs,
        &params,
        &RobotInfo::from_profile(p),
        BuildOptions {
            master_seed: 42,
            threads,
        },
        &|_, _| {},
    )
    .unwrap();
}

#[test]
fn write_import_rederive_round_trip() {
    let p = profile();
    let specs = specs(&p, 3);
    let d = tempfile::tempdir().unwrap();
    build(d.path(), &p, &specs, 2);
    let report = import_dataset(d.path(), &opts(&p)).unwrap();
    assert!(report.skipped.is_empty() && report.excluded_flagged.is_empty());
    assert_eq!(report.dataset.len(), specs.len());
    let params = PlatformParams::from_profile(&p, "painted").unwrap();
    for (i, spec) in specs.iter().enumerate() {
        // In memory, never written: the same series bit for bit.
        let rec = record_trial(
            spec,
            &params,
            &RobotInfo::from_profile(&p),
            trial_seed(42, i as u64),
        )
        .unwrap();
        let direct = derive(&rec, p.samples, p.jitter_threshold_sigma).unwrap();
        let imported = &report.dataset.trials[i];
        assert_eq!(&direct, imported, "trial {}", spec.id);
        // And the recording itself reads back identically.
        let back = read_recording(&d.path().join(&spec.id)).unwrap();
        assert_eq!(back, rec, "trial {}", spec.id);
        assert_eq!(imported.fd_n.len(), p.samples);
        assert!(imported.features.max_fd_n > 0.5 && imported.features.max_fp_n > 4.0);
        // The body envelope's maximum is the whole recording's max |a| (incl. the dwell), and
        // its maximum before the detachment window's end never exceeds the recording's there.
        let fb = imported
            .fb_mps2
            .as_ref()
            .expect("virtual recordings have an IMU");
        assert_eq!(fb.len(), p.samples);
        let max_fb = fb.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(Some(max_fb), imported.features.max_abs_accel_mps2);
    }
    {
        let ds = &report.dataset;
        let (with, skipped) = ds.with_body();
        assert_eq!((with.len(), skipped), (ds.len(), 0));
        assert_eq!(
            with.targets_f32(ftfof_platform::Target::Body).len(),
            ds.len() * p.samples
        );
    }
    // The hand-off to model training: [N, n, 5] inputs and [N, n] targets.
    let ds = &report.dataset;
    assert_eq!(ds.inputs_f32().len(), ds.len() * p.samples * 5);
    assert_eq!(
        ds.targets_f32(ftfof_platform::Target::Detachment).len(),
        ds.len() * p.samples
    );
    let fp = ds.targets_f32(ftfof_platform::Target::Prepressure);
    assert!(
        (fp[p.samples - 1] - 5.0).abs() < 0.5,
        "F_p at T: {}",
        fp[p.samples - 1]
    );
    // Positions on the grid are the analytic curve's.
    let opt = paper_optimum(&p, PAPER_OPTIMUM_M3F_MM).unwrap();
    let s = ftfof_core::FootCurve::sample(&opt, p.samples).unwrap();
    for k in 0..p.samples {
        assert_eq!(ds.trials[0].t_s[k], s.t[k]);
        let [x, z] = ds.trials[0].position_m[k];
        // Rebuilt from meta.json's control points and segment end times: equal to rounding.
        assert!((x - s.position[k].x).abs() < 1e-12 && (z - s.position[k].z).abs() < 1e-12);
    }
}

#[test]
fn data_set_is_the_same_on_one_or_two_threads() {
    let p = profile();
    let specs = specs(&p, 4);
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    build(a.path(), &p, &specs, 1);
    build(b.path(), &p, &specs, 2);
    let ma = std::fs::read(a.path().join("manifest.json")).unwrap();
    let mb = std::fs::read(b.path().join("manifest.json")).unwrap();
    assert_eq!(ma, mb, "manifests (with every file's hash) differ");
}

/// One good virtual trial in a fresh folder; returns (tempdir, trial dir).
fn one_trial() -> (tempfile::TempDir, std::path::PathBuf) {
    let p = profile();
    let d = tempfile::tempdir().unwrap();
    let s = vec![TrialSpec::baseline(
        "t",
        Baseline::new(BaselineKind::Cycloid, p.start, p.landing, 0.064, 1.0).unwrap(),
    )];
    build(d.path(), &p, &s, 1);
    // Drop the manifest so the tests exercise the file checks, not the hash check.
    std::fs::remove_file(d.path().join("manifest.json")).unwrap();
    let t = d.path().join("t");
    (d, t)
}

fn edit(path: &Path, f: impl FnOnce(String) -> String) {
    let s = std::fs::read_to_string(path).unwrap();
    std::fs::write(path, f(s)).unwrap();
}

fn problems(dir: &Path) -> Vec<ftfof_platform::Problem> {
    read_recording(dir).expect_err("the recording is broken")
}

#[test]
fn broken_recordings_each_give_their_own_error() {
    // Truncated CSV: cut in the middle of a row.
    let (_d, t) = one_trial();
    edit(&t.join("force.csv"), |s| s[..s.len() / 2].to_string());
    let ps = problems(&t);
    let p = &ps[0];
    assert_eq!(p.kind, ProblemKind::Truncated, "{p}");
    assert!(p.file.ends_with("force.csv") && p.line.is_some(), "{p}");
    assert!(p.to_string().contains("truncated"), "{p}");

    // NaN in a value.
    let (_d, t) = one_trial();
    edit(&t.join("force.csv"), |s| {
        let mut lines: Vec<String> = s.lines().map(String::from).collect();
        let f: Vec<&str> = lines[101].split(',').collect();
        lines[101] = format!("{},{},{},NaN,{},{}", f[0], f[1], f[2], f[4], f[5]);
        lines.join("\n") + "\n"
    });
    let ps = problems(&t);
    assert_eq!(ps.len(), 1);
    assert_eq!(ps[0].kind, ProblemKind::NonFinite);
    assert_eq!(ps[0].line, Some(102));
    assert!(
        ps[0].to_string().contains("force.csv:102") && ps[0].message.contains("fz_N"),
        "{}",
        ps[0]
    );

    // A missing column.
    let (_d, t) = one_trial();
    edit(&t.join("traj.csv"), |s| {
        s.lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_string())
            .collect::<Vec<_>>()
            .join("\n")
            + "\n"
    });
    let ps = problems(&t);
    assert_eq!(ps.len(), 1, "{ps:?}");
    assert_eq!(ps[0].kind, ProblemKind::MissingColumn);
    assert!(
        ps[0].to_string().contains("traj.csv:1") && ps[0].message.contains("`phase`"),
        "{}",
        ps[0]
    );

    // Reversed time.
    let (_d, t) = one_trial();
    edit(&t.join("force.csv"), |s| {
        let mut lines: Vec<&str> = s.lines().collect();
        lines[1..].reverse();
        lines.join("\n") + "\n"
    });
    let ps = problems(&t);
    assert_eq!(ps[0].kind, ProblemKind::NonMonotonicTime, "{}", ps[0]);
    assert_eq!(ps[0].line, Some(3));
    assert!(ps[0].message.contains("increase"), "{}", ps[0]);

    // Wrong format version.
    let (_d, t) = one_trial();
    edit(&t.join("meta.json"), |s| {
        s.replacen(
            "\"format_version\": \"1.0\"",
            "\"format_version\": \"2.0\"",
            1,
        )
    });
    let ps = problems(&t);
    assert_eq!(ps.len(), 1);
    assert_eq!(ps[0].kind, ProblemKind::FormatVersion);
    assert_eq!(ps[0].line, Some(2));
    assert!(
        ps[0].to_string().contains("meta.json:2") && ps[0].message.contains("2.0"),
        "{}",
        ps[0]
    );

    // Wrong unit in a header.
    let (_d, t) = one_trial();
    edit(&t.join("force.csv"), |s| s.replacen("fz_N", "fz_mN", 1));
    let ps = problems(&t);
    assert_eq!(ps[0].kind, ProblemKind::Units, "{}", ps[0]);
    assert!(ps[0].message.contains("fz_mN") && ps[0].message.contains("fz_N"));

    // An extra column.
    let (_d, t) = one_trial();
    edit(&t.join("imu.csv"), |s| {
        s.lines()
            .map(|l| format!("{l},0"))
            .collect::<Vec<_>>()
            .join("\n")
            .replacen(",0", ",temperature", 1)
            + "\n"
    });
    let ps = problems(&t);
    assert_eq!(ps[0].kind, ProblemKind::ExtraColumn, "{}", ps[0]);
    assert!(ps[0].message.contains("temperature"));

    // A photo switch that never fires.
    let (_d, t) = one_trial();
    edit(&t.join("force.csv"), |s| {
        s.lines()
            .enumerate()
            .map(|(i, l)| {
                if i == 0 {
                    l.to_string()
                } else {
                    let mut f: Vec<&str> = l.split(',').collect();
                    f[4] = "0";
                    f.join(",")
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
            + "\n"
    });
    let ps = problems(&t);
    assert_eq!(ps.len(), 1);
    assert_eq!(ps[0].kind, ProblemKind::PhotoSwitchNeverFires);

    // A length mismatch between traj.csv and force.csv (rows cut at a line boundary).
    let (_d, t) = one_trial();
    edit(&t.join("traj.csv"), |s| {
        s.lines().take(900).collect::<Vec<_>>().join("\n") + "\n"
    });
    let ps = problems(&t);
    assert_eq!(ps[0].kind, ProblemKind::LengthMismatch, "{}", ps[0]);
    assert!(ps[0].file.ends_with("traj.csv"));

    // An unknown key in meta.json.
    let (_d, t) = one_trial();
    edit(&t.join("meta.json"), |s| {
        s.replacen("\"operator\"", "\"operatr\"", 1)
    });
    let ps = problems(&t);
    assert_eq!(ps[0].kind, ProblemKind::Schema);
    assert!(
        ps[0].message.contains("operatr") && ps[0].line.is_some(),
        "{}",
        ps[0]
    );
}

#[test]
fn a_bad_trial_refuses_the_data_set_unless_skipped_and_listed() {
    let p = profile();
    let specs = specs(&p, 2);
    let d = tempfile::tempdir().unwrap();
    build(d.path(), &p, &specs, 2);
    // A hand-edited file no longer matches the manifest's hash.
    edit(&d.path().join("sample-00001/force.csv"), |s| {
        s.replacen("0.001,", "0.0010,", 1)
    });
    match import_dataset(d.path(), &opts(&p)) {
        Err(ImportError::Refused(bad)) => {
            assert_eq!(bad.len(), 1);
            let ps = &bad[0].problems;
            assert_eq!(ps.len(), 1);
            assert_eq!(ps[0].kind, ProblemKind::HashMismatch);
            assert!(ps[0].file.ends_with("sample-00001/force.csv"));
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    // With skip_bad the trial that fails its hash is skipped and listed, the other imported.
    let report = import_dataset(
        d.path(),
        &ImportOptions {
            skip_bad: true,
            ..opts(&p)
        },
    )
    .unwrap();
    assert!(!report.dataset.trials.is_empty());
    assert!(report.dataset.trials.iter().all(|t| t.id != "sample-00001"));
    assert_eq!(report.skipped.len(), 1);
    assert_eq!(
        report.skipped[0].problems[0].kind,
        ProblemKind::HashMismatch
    );
    // Without the manifest the folder is imported trial by trial: break one trial's data.
    std::fs::remove_file(d.path().join("manifest.json")).unwrap();
    edit(&d.path().join("sample-00001/force.csv"), |s| {
        s.replacen("0.0010,", "nan,", 1)
    });
    let e = import_dataset(d.path(), &opts(&p)).unwrap_err();
    let ImportError::Refused(bad) = &e else {
        panic!("expected a refusal, got {e:?}")
    };
    assert_eq!(bad.len(), 1);
    assert!(bad[0].dir.ends_with("sample-00001"));
    assert!(e.to_string().contains("force.csv:3"), "{e}");
    let r = import_dataset(
        d.path(),
        &ImportOptions {
            skip_bad: true,
            ..opts(&p)
        },
    )
    .unwrap();
    assert_eq!(r.dataset.len(), specs.len() - 1);
    assert_eq!(r.skipped.len(), 1);
    assert!(r.skipped[0].dir.ends_with("sample-00001"));
    assert!(!r.warnings.is_empty(), "no manifest: a warning");
    assert!(r.dataset.trials.iter().all(|t| t.id != "sample-00001"));
}

#[test]
fn flagged_trials_are_excluded_and_listed_by_default() {
    let p = profile();
    // A 4 mm lift straight up and back down never peels the pad off: no complete detachment,
    // no photo switch.
    let z = [
        0.0, 0.0, 0.0, 1.0, 2.5, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 2.5, 1.0, 0.0, 0.0, 0.0,
    ];
    let low = ftfof_core::BezierTrajectory::new(
        ftfof_core::ControlPoints(std::array::from_fn(|i| {
            ftfof_core::Point3::xz(0.0, z[i] * 1e-3)
        })),
        p.durations,
    )
    .unwrap();
    let mut specs = specs(&p, 1);
    specs.push(TrialSpec::bezier(
        "too-low",
        low,
        None,
        TrajectoryType::Custom,
    ));
    let d = tempfile::tempdir().unwrap();
    let params = PlatformParams::from_profile(&p, "painted").unwrap();
    let s = build_dataset(
        d.path(),
        &specs,
        &params,
        &RobotInfo::from_profile(&p),
        BuildOptions {
            master_seed: 1,
            threads: 2,
        },
        &|_, _| {},
    )
    .unwrap();
    let flagged: Vec<&str> = s.flagged.iter().map(|(id, _)| id.as_str()).collect();
    assert!(flagged.contains(&"too-low"), "{:?}", s.flagged);
    let (_, f) = s.flagged.iter().find(|(id, _)| id == "too-low").unwrap();
    assert!(f.contains(&"no_complete_detachment".to_string()));
    assert!(s.manifest.flag_policy.contains("excludes"));
    // Excluded and listed by default, not a bad file.
    let r = import_dataset(d.path(), &opts(&p)).unwrap();
    assert_eq!(r.dataset.len(), specs.len() - 1);
    assert!(r.skipped.is_empty());
    assert_eq!(r.excluded_flagged.len(), 1);
    assert_eq!(r.excluded_flagged[0].0, "too-low");
    assert!(r.excluded_flagged[0].1.contains(&"no_complete_detachment"));
    // Asked to keep flagged trials, it cannot be derived (no switch), so it is a bad trial.
    let keep = ImportOptions {
        flag_policy: FlagPolicy::KeepAll,
        ..opts(&p)
    };
    let e = import_dataset(d.path(), &keep).unwrap_err();
    assert!(e.to_string().contains("photo switch never fires"), "{e}");
}

#[test]
fn a_real_recording_with_a_custom_trajectory_imports() {
    // A lab's own recording: source real, no simulator section, a custom trajectory known only
    // through traj.csv, no IMU, no plate-ready event (read from the module position).
    let p = profile();
    let (_d, t) = one_trial();
    let virt = read_recording(&t).unwrap();
    let reference = derive(&virt, p.samples, p.jitter_threshold_sigma).unwrap();
    edit(&t.join("meta.json"), |s| {
        let mut m: serde_json::Value = serde_json::from_str(&s).unwrap();
        m["source"] = "real".into();
        m["simulator"] = serde_json::Value::Null;
        m["imu"] = serde_json::Value::Null;
        m["trajectory"]["type"] = "custom".into();
        m["trajectory"]["params"] = serde_json::json!({});
        m.as_object_mut().unwrap().remove("events");
        serde_json::to_string_pretty(&m).unwrap()
    });
    std::fs::remove_file(t.join("imu.csv")).unwrap();
    let rec = read_recording(&t).unwrap();
    assert!(rec.imu.is_none() && rec.meta.simulator.is_none());
    let d = derive(&rec, p.samples, p.jitter_threshold_sigma).unwrap();
    assert_eq!(d.source, ftfof_platform::Source::Real);
    assert!(d.features.max_abs_accel_mps2.is_none() && d.fb_mps2.is_none());
    let ds = ftfof_platform::Dataset {
        n_steps: p.samples,
        trials: vec![d.clone(), reference.clone()],
    };
    let (with, skipped) = ds.with_body();
    assert_eq!((with.len(), skipped), (1, 1));
    // The force series do not depend on how the trajectory was described.
    assert_eq!(d.fd_n, reference.fd_n);
    assert_eq!(d.features.max_fd_n, reference.features.max_fd_n);
    assert_eq!(d.features.max_fp_n, reference.features.max_fp_n);
    // The plate-ready time found from the module position is within one sample of the event.
    assert!((d.features.t_plate_ready_s - reference.features.t_plate_ready_s).abs() <= 1.001e-3);
    // Positions from traj.csv (1 nm resolution, linear interpolation) and central-difference
    // velocities match the analytic curve closely.
    for k in 0..p.samples {
        for c in 0..2 {
            assert!((d.position_m[k][c] - reference.position_m[k][c]).abs() < 1e-5);
            assert!((d.velocity_mps[k][c] - reference.velocity_mps[k][c]).abs() < 0.02);
        }
    }
    let r = import_dataset(&t, &opts(&p)).unwrap();
    assert_eq!(r.dataset.len(), 1);
}

/// A trial that the simulator already flagged `photo_switch_not_fired` (and whose switch indeed
/// never fires) is listed with that flag once, not twice.
#[test]
fn a_flag_is_listed_once() {
    let (d, t) = one_trial();
    edit(&t.join("force.csv"), |s| {
        s.lines()
            .enumerate()
            .map(|(i, l)| {
                if i == 0 {
                    l.to_string()
                } else {
                    let mut f: Vec<&str> = l.split(',').collect();
                    f[4] = "0";
                    f.join(",")
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
            + "\n"
    });
    edit(&t.join("meta.json"), |s| {
        let e = s.replacen(
            "\"photo_switch_not_fired\": false",
            "\"photo_switch_not_fired\": true",
            1,
        );
        assert_ne!(e, s, "meta.json carries the simulator's flags");
        e
    });
    let p = profile();
    let e = import_dataset(d.path(), &opts(&p)).unwrap_err();
    let ftfof_platform::ImportError::Empty {
        excluded_flagged, ..
    } = e
    else {
        panic!("expected an empty data set, got {e}");
    };
    assert_eq!(excluded_flagged.len(), 1);
    let flags = &excluded_flagged[0].1;
    assert_eq!(
        flags
            .iter()
            .filter(|f| **f == "photo_switch_not_fired")
            .count(),
        1,
        "{flags:?}"
    );
}

/// `derive` and `curve_of` report typed errors whose messages are the ones the importer's
/// problem lists (and the CLI) always printed.
#[test]
fn derive_and_curve_errors_are_typed_with_their_messages() {
    use ftfof_platform::{CurveError, DeriveError, curve_of};
    let p = profile();
    let (_d, t) = one_trial();
    let rec = read_recording(&t).unwrap();
    let sigma = p.jitter_threshold_sigma;

    let e = derive(&rec, 2, sigma).unwrap_err();
    assert_eq!(e, DeriveError::GridTooShort { n_steps: 2 });
    assert_eq!(
        e.to_string(),
        "the model grid needs at least 3 samples, got 2"
    );

    let mut no_switch = rec.clone();
    no_switch.force.photo_switch.iter_mut().for_each(|v| *v = 0);
    let e = derive(&no_switch, p.samples, sigma).unwrap_err();
    assert_eq!(e, DeriveError::PhotoSwitchNeverFires);
    assert_eq!(e.to_string(), "the photo switch never fires");

    let mut short_force = rec.clone();
    short_force.force.fz_n.pop();
    let n = short_force.force.t_s.len();
    assert_eq!(
        derive(&short_force, p.samples, sigma)
            .unwrap_err()
            .to_string(),
        format!(
            "force table: {n} time samples and columns of other lengths (or fewer than 2 rows)"
        )
    );

    // The cycloid of the fixture needs its lift height; without it the curve cannot be rebuilt.
    let mut no_lift = rec.clone();
    no_lift.meta.trajectory.params.remove("lift_height_m");
    assert!(matches!(
        curve_of(&no_lift.meta),
        Err(CurveError::MissingLiftHeight)
    ));
    let e = derive(&no_lift, p.samples, sigma).unwrap_err();
    assert_eq!(e, DeriveError::Curve(CurveError::MissingLiftHeight));
    assert_eq!(
        e.to_string(),
        "trajectory.params needs `lift_height_m` for this type"
    );

    let mut bad_times = rec.clone();
    bad_times.meta.trajectory.segment_end_times_s = Some([0.3, 0.2, 1.0]);
    assert_eq!(
        curve_of(&bad_times.meta).err().unwrap().to_string(),
        "trajectory.segment_end_times_s [0.3, 0.2, 1] must increase strictly from > 0"
    );
    bad_times.meta.trajectory.segment_end_times_s = Some([0.2, 0.6, 0.9]);
    assert_eq!(
        curve_of(&bad_times.meta).err().unwrap().to_string(),
        format!(
            "trajectory.segment_end_times_s ends at 0.9 s but trajectory.duration_s is {} s",
            bad_times.meta.trajectory.duration_s
        )
    );

    let mut bezier = rec.clone();
    bezier.meta.trajectory.kind = TrajectoryType::RandomBezier;
    bezier.meta.trajectory.segment_end_times_s = None;
    bezier.meta.trajectory.control_points_m = None;
    assert_eq!(
        curve_of(&bezier.meta).err().unwrap().to_string(),
        "a Bezier trajectory needs control_points_m"
    );
    bezier.meta.trajectory.control_points_m = Some(vec![[0.0, 0.0]; 3]);
    assert_eq!(
        curve_of(&bezier.meta).err().unwrap(),
        CurveError::ControlPointCount { got: 3 }
    );
    bezier.meta.trajectory.control_points_m = Some(vec![[0.0, 0.0]; 16]);
    assert_eq!(
        curve_of(&bezier.meta).err().unwrap().to_string(),
        "a Bezier trajectory needs segment_end_times_s"
    );
}
