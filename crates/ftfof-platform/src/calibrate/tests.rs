//! Tests of the calibration: key parsing and bounds, the optimiser and linear algebra on known
//! problems, delay estimation, recovery of known parameters from noisy virtual recordings, and
//! a pair of keys the data cannot separate.

use super::*;
use crate::acquire::{TrialSpec, record_trial};
use crate::recording::{RobotInfo, TrajectoryType};
use crate::sim::trial_seed;

/// MST-M3F on the physics-model.md foot (`mst-m3f-v0`): these tests exercise the calibration
/// tool on the preset they were designed with, not the Table 2 calibration (issue 16).
fn profile() -> Profile {
    let mut p = ftfof_profile::builtin("mst-m3f").unwrap();
    crate::params::set_foot_preset(&mut p, "mst-m3f-v0");
    p
}

/// `n` noisy recordings (sensor noise, bias, drift, delay and heterogeneity on) of climbable
/// trajectories, made with `truth`.
pub(super) fn recordings(truth: &PlatformParams, n: usize, seed: u64) -> Vec<CalTrial> {
    let p = profile();
    let set = ftfof_profile::sample_climbable(&p, n, seed, 100_000).unwrap();
    set.trajectories
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let spec = TrialSpec::bezier(
                format!("t{i:03}"),
                p.trajectory(&t.decision).unwrap(),
                Some(t.decision),
                TrajectoryType::RandomBezier,
            );
            let rec = record_trial(
                &spec,
                truth,
                &RobotInfo::from_profile(&p),
                trial_seed(seed, i as u64),
            )
            .unwrap();
            CalTrial::from_recording(
                &rec,
                PathBuf::from(format!("t{i:03}")),
                "MST-M3F",
                "painted",
            )
            .unwrap()
        })
        .collect()
}

fn free(specs: &[&str]) -> Vec<FreeKey> {
    specs.iter().map(|s| FreeKey::parse(s).unwrap()).collect()
}

fn opts(free: Vec<FreeKey>) -> Options {
    Options {
        free,
        weights: Weights::default(),
        seed: 1,
        starts: 2,
        max_evals_per_start: 250,
        holdout: 0.0,
        threads: 2,
    }
}

#[test]
fn keys_parse_with_aliases_bounds_and_clear_errors() {
    let k = FreeKey::parse("surface.adhesion_energy=20..120").unwrap();
    assert_eq!(k.key, "surface.g0_npm");
    assert_eq!((k.lower, k.upper), (20.0, 120.0));
    assert!(k.log_scale);
    assert!((k.value(k.unit(55.0)) - 55.0).abs() < 1e-9);
    let k = FreeKey::parse("platform.foot.rate_exponent").unwrap();
    // 0.1..0.8 spans a factor of 8, so it moves on a log scale; 0..1 cannot.
    assert!(k.log_scale, "{k:?}");
    let lin = FreeKey::parse("foot.beta_theta").unwrap();
    assert!(!lin.log_scale);
    let e = FreeKey::parse("foot.wheel_count").unwrap_err().to_string();
    assert!(
        e.contains("`foot.wheel_count` is not a [platform] key"),
        "{e}"
    );
    let e = FreeKey::parse("sensor.noise_n").unwrap_err().to_string();
    assert!(e.contains("noise property"), "{e}");
    let e = FreeKey::parse("surface.g0_npm=120..20")
        .unwrap_err()
        .to_string();
    assert!(e.contains("lower < upper"), "{e}");
    let e = FreeKey::parse("surface.g0_npm=a..20")
        .unwrap_err()
        .to_string();
    assert!(e.contains("`a` is not a number"), "{e}");
    let base = PlatformParams::from_profile(&profile(), "painted").unwrap();
    let e = check_free(&base, &free(&["surface.g0_npm=60..120"]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("exclude its start (preset) value 55"), "{e}");
    let e = check_free(&base, &free(&["foot.k_foot_npm"]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("no such part"), "{e}");
    let e = check_free(&base, &free(&["foot.a0_m", "foot.a0_m"]))
        .unwrap_err()
        .to_string();
    assert!(e.contains("twice"), "{e}");
}

#[test]
fn nelder_mead_finds_the_minimum_of_a_box_constrained_quadratic() {
    let target = [0.3, 0.8, 0.55];
    let mut f = |u: &[f64]| -> f64 {
        u.iter()
            .zip(&target)
            .enumerate()
            .map(|(i, (a, b))| (i + 1) as f64 * (a - b) * (a - b))
            .sum()
    };
    let (x, v, evals) = nelder_mead(&mut f, &[0.9, 0.1, 0.1], 0.15, 2000, &mut || false);
    assert!(v < 1e-9, "loss {v} after {evals} evaluations at {x:?}");
    for (a, b) in x.iter().zip(&target) {
        assert!((a - b).abs() < 1e-4, "{x:?}");
    }
    // A minimum outside the box ends on the bound.
    let mut g = |u: &[f64]| (u[0] - 1.5).powi(2) + (u[1] - 0.5).powi(2);
    let (x, _, _) = nelder_mead(&mut g, &[0.2, 0.2], 0.15, 2000, &mut || false);
    assert!(
        (x[0] - 1.0).abs() < 1e-4 && (x[1] - 0.5).abs() < 1e-3,
        "{x:?}"
    );
}

/// The linearisation of residuals `r` at `u` by central differences (as the fit makes it).
fn linearisation_of(r: &dyn Fn(&[f64]) -> Vec<f64>, u: &[f64]) -> Linearisation {
    let r0 = r(u);
    let p = u.len();
    let cols: Vec<Vec<f64>> = (0..p)
        .map(|j| {
            let (a, b, w) = Problem::fd_points(u, j, 1e-6);
            r(&a).iter().zip(r(&b)).map(|(x, y)| (y - x) / w).collect()
        })
        .collect();
    Linearisation {
        loss: r0.iter().map(|v| v * v).sum(),
        jtj: (0..p)
            .map(|a| {
                (0..p)
                    .map(|b| cols[a].iter().zip(&cols[b]).map(|(x, y)| x * y).sum())
                    .collect()
            })
            .collect(),
        jtr: (0..p)
            .map(|a| cols[a].iter().zip(&r0).map(|(x, y)| x * y).sum())
            .collect(),
    }
}

#[test]
fn levenberg_marquardt_follows_a_curved_valley_and_respects_the_box() {
    // Rosenbrock's valley as residuals in the unit cube: minimum 0 at (0.6, 0.36), reached
    // along the curved floor y = x² from a start far off it (where Nelder–Mead crawls).
    let r = |u: &[f64]| vec![10.0 * (u[1] - u[0] * u[0]), 0.6 - u[0]];
    let mut calls = 0usize;
    let mut ask = |q: Ask<'_>| -> (f64, Option<Linearisation>) {
        calls += 1;
        match q {
            Ask::Loss(u) => (r(u).iter().map(|v| v * v).sum(), None),
            Ask::Linearise(u) => {
                let l = linearisation_of(&r, u);
                (l.loss, Some(l))
            }
        }
    };
    let (x, v) = levenberg_marquardt(&mut ask, &[0.05, 0.95], &mut || false);
    assert!(v < 1e-12, "loss {v} at {x:?}");
    assert!(
        (x[0] - 0.6).abs() < 1e-5 && (x[1] - 0.36).abs() < 1e-5,
        "{x:?}"
    );
    assert!(calls < 100, "{calls} calls");
    // A minimum outside the box ends on the bound with the other key optimal.
    let r = |u: &[f64]| vec![u[0] - 1.5, 3.0 * (u[1] - 0.25 * u[0])];
    let mut ask = |q: Ask<'_>| -> (f64, Option<Linearisation>) {
        match q {
            Ask::Loss(u) => (r(u).iter().map(|v| v * v).sum(), None),
            Ask::Linearise(u) => {
                let l = linearisation_of(&r, u);
                (l.loss, Some(l))
            }
        }
    };
    let (x, _) = levenberg_marquardt(&mut ask, &[0.2, 0.9], &mut || false);
    assert!(
        (x[0] - 1.0).abs() < 1e-9 && (x[1] - 0.25).abs() < 1e-6,
        "{x:?}"
    );
}

#[test]
fn jacobi_eigen_decomposes_a_known_matrix() {
    let a = vec![
        vec![2.0, 1.0, 0.0],
        vec![1.0, 2.0, 0.0],
        vec![0.0, 0.0, 5.0],
    ];
    let (vals, vecs) = jacobi_eigen(&a);
    for (v, want) in vals.iter().zip([1.0, 3.0, 5.0]) {
        assert!((v - want).abs() < 1e-12, "{vals:?}");
    }
    // A·v = λ·v for each pair.
    for (l, v) in vals.iter().zip(&vecs) {
        for i in 0..3 {
            let av: f64 = (0..3).map(|j| a[i][j] * v[j]).sum();
            assert!((av - l * v[i]).abs() < 1e-12);
        }
    }
}

#[test]
fn the_estimated_delay_matches_the_injected_one() {
    let p = profile();
    let mut truth = PlatformParams::from_profile(&p, "painted").unwrap();
    truth.sensor.delay_range_s = [0.005, 0.025];
    let trials = recordings(&truth, 4, 21);
    let model = noise_free(&truth);
    let set = ftfof_profile::sample_climbable(&p, 4, 21, 100_000).unwrap();
    for (i, t) in trials.iter().enumerate() {
        let sim = run_trial(&trial_params(&model, t), t).unwrap();
        let d = estimate_delay(t, &sim);
        let tr = p.trajectory(&set.trajectories[i].decision).unwrap();
        let truth_sim = simulate(&tr, &truth, trial_seed(21, i as u64)).unwrap();
        assert!(
            (d - truth_sim.draws.delay_s).abs() < 1.5e-3,
            "trial {i}: estimated {d} s, injected {} s",
            truth_sim.draws.delay_s
        );
    }
}

/// Parameters different from the presets, used to make the recordings of the recovery tests.
pub(super) fn truth() -> PlatformParams {
    let mut t = PlatformParams::from_profile(&profile(), "painted").unwrap();
    t.surface.g0_npm = 68.0;
    t.foot.a0_m = 0.0026;
    t.foot.rate_exponent = 0.5;
    t.body.natural_frequency_hz = 110.0;
    t
}

#[test]
fn recovers_four_keys_from_noisy_recordings() {
    let truth = truth();
    let trials = recordings(&truth, 8, 5);
    let base = PlatformParams::from_profile(&profile(), "painted").unwrap();
    let keys = [
        "surface.g0_npm",
        "foot.a0_m",
        "foot.rate_exponent",
        "body.natural_frequency_hz",
    ];
    let cal = calibrate(&base, &trials, &[], &opts(free(&keys)), &mut |_| true).unwrap();
    let want = [68.0, 0.0026, 0.5, 110.0];
    // The optimiser reached the truth's basin: the fitted loss is not above the loss at the
    // true parameters (it is below: the noise-free model fits each trial's heterogeneity
    // field a little by moving G0 and n along their joint direction). A fit above it is an
    // optimiser failure (the former Nelder–Mead search's, on 30 trials).
    let at_truth = loss_at(&truth, &trials, &[], &opts(free(&keys))).unwrap();
    for (k, w) in cal.keys.iter().zip(want) {
        eprintln!("{}: fitted {} truth {w} start {}", k.key, k.fitted, k.start);
    }
    eprintln!(
        "loss {} at the truth {at_truth}, {} evaluations",
        cal.fit_loss, cal.evals
    );
    assert!(cal.fit_loss <= at_truth, "{} vs {at_truth}", cal.fit_loss);
    for (k, w) in cal.keys.iter().zip(want) {
        // G0 and n move a few per cent along their joint direction (G0·(1 + (v/v*)^n) at
        // similar peel speeds) at a loss below the truth's (measured +3.1 % and −3.8 %); a0
        // and f_n come back within 0.2 % and 0.01 %.
        let tol = match k.key.as_str() {
            "surface.g0_npm" | "foot.rate_exponent" => 0.06,
            "foot.a0_m" => 0.03,
            _ => 0.01,
        };
        assert!(
            rel(k.fitted, w) < tol,
            "{}: fitted {} against the truth {w} (start {})",
            k.key,
            k.fitted,
            k.start
        );
        // At one pre-pressure and similar peel speeds G0 and the rate exponent are determined
        // mostly jointly (G0·(1 + (v/v*)^n)): the tool names the pair rather than claim
        // separate standard errors; the other keys get theirs.
        match k.key.as_str() {
            "surface.g0_npm" | "foot.rate_exponent" if !k.identifiable => {
                let why = k.why_not.as_deref().unwrap();
                assert!(
                    why.contains("g0_npm") || why.contains("rate_exponent"),
                    "{why}"
                );
            }
            _ => {
                assert!(k.identifiable, "{k:?}");
                assert!(k.std_error.unwrap() > 0.0);
            }
        }
    }
    assert!(
        cal.fit_loss < cal.start_loss / 4.0,
        "{} vs {}",
        cal.fit_loss,
        cal.start_loss
    );
    // Against the recordings the per-trial heterogeneity field and noise leave an error no
    // deterministic model removes; against the true platform (noise-free) the fitted one
    // predicts new trajectories closely.
    let fitted = fitted_params(&base, &cal).unwrap();
    for t in &recordings(&truth, 4, 99) {
        let (a, b) = (predict(&fitted, t).unwrap(), predict(&truth, t).unwrap());
        assert!(
            rel(a.max_fd_n, b.max_fd_n) < 0.05,
            "{}: {a:?} vs {b:?}",
            t.id
        );
        let (ja, jb) = (a.max_jitter_mps2.unwrap(), b.max_jitter_mps2.unwrap());
        assert!(rel(ja, jb) < 0.15, "{}: {a:?} vs {b:?}", t.id);
    }
}

#[test]
fn two_keys_the_data_cannot_separate_are_named() {
    // With every trial at the same pre-pressure, G0 and φ_min enter only as the product
    // G0·φ(a): many pairs fit equally well.
    let trials = recordings(&truth(), 4, 9);
    let base = PlatformParams::from_profile(&profile(), "painted").unwrap();
    let mut o = opts(free(&["surface.g0_npm", "foot.phi_min"]));
    o.starts = 1;
    o.max_evals_per_start = 120;
    let cal = calibrate(&base, &trials, &[], &o, &mut |_| true).unwrap();
    eprintln!(
        "corr {:?}, eigenvalues {:?}, checks {:?}",
        cal.correlation, cal.eigenvalues, cal.profile_checks
    );
    for k in &cal.keys {
        assert!(!k.identifiable, "{k:?}");
        assert!(k.std_error.is_none());
        let why = k.why_not.as_deref().unwrap();
        assert!(why.contains("correlation") || why.contains("flat"), "{why}");
    }
    // Either the Jacobian already shows the flat direction (eigenvalue ratio below
    // FLAT_EIGEN_RATIO: no profile check is needed), or the profile check decides: the loss
    // along the weak direction stays within the noise on a step of a tenth of the bounds.
    let ratio = cal.eigenvalues[0] / cal.eigenvalues[1];
    match cal.profile_checks.first() {
        None => assert!(ratio <= FLAT_EIGEN_RATIO, "{:?}", cal.eigenvalues),
        Some(weak) => {
            assert!(weak.flat, "{weak:?}");
            assert!(
                weak.rise.iter().flatten().any(|r| *r < weak.threshold),
                "{weak:?}"
            );
        }
    }
}

#[test]
fn two_keys_the_data_separate_are_not_flagged() {
    // G0 scales the whole peel force, the initial crack a0 shapes its rise and the snap: the
    // same four trials determine both. The start is the truth with these two keys at their
    // presets, so that nothing else is misfitted.
    let trials = recordings(&truth(), 4, 9);
    let mut base = truth();
    base.surface.g0_npm = 55.0;
    base.foot.a0_m = PlatformParams::from_profile(&profile(), "painted")
        .unwrap()
        .foot
        .a0_m;
    let mut o = opts(free(&["surface.g0_npm", "foot.a0_m"]));
    o.starts = 1;
    o.max_evals_per_start = 120;
    let cal = calibrate(&base, &trials, &[], &o, &mut |_| true).unwrap();
    eprintln!(
        "corr {:?}, eigenvalues {:?}, checks {:?}",
        cal.correlation, cal.eigenvalues, cal.profile_checks
    );
    for k in &cal.keys {
        assert!(k.identifiable, "{k:?}");
        assert!(k.std_error.is_some_and(|s| s > 0.0), "{k:?}");
    }
    // The weakest direction was checked and rose far above the threshold on both sides.
    let weak = &cal.profile_checks[0];
    assert!(!weak.flat, "{weak:?}");
    assert!(
        weak.rise
            .iter()
            .flatten()
            .all(|r| *r > 10.0 * weak.threshold),
        "{weak:?}"
    );
    for (k, w) in cal.keys.iter().zip([68.0, 0.0026]) {
        assert!(rel(k.fitted, w) < 0.1, "{k:?}");
    }
}

#[test]
fn folds_cover_the_trials_once_and_the_cache_replays_a_fit() {
    let f = folds(11, 3, 4).unwrap();
    let mut all: Vec<usize> = f.iter().flatten().copied().collect();
    all.sort_unstable();
    assert_eq!(all, (0..11).collect::<Vec<_>>());
    assert!(f.iter().all(|x| x.len() == 3 || x.len() == 4), "{f:?}");
    assert_eq!(f, folds(11, 3, 4).unwrap());
    assert!(folds(3, 4, 1).is_err() && folds(5, 1, 1).is_err());

    // An interrupted fit's evaluations, replayed, give the uninterrupted result bit for bit.
    let trials = recordings(&truth(), 3, 9);
    let base = PlatformParams::from_profile(&profile(), "painted").unwrap();
    let mut o = opts(free(&["surface.g0_npm", "foot.a0_m"]));
    o.max_evals_per_start = 40;
    let full = calibrate(&base, &trials, &[], &o, &mut |_| true).unwrap();
    let mut cache = EvalCache::default();
    let stopped = calibrate_with(
        &base,
        &trials,
        &[],
        &o,
        Control {
            holdout: None,
            cache: Some(&mut cache),
        },
        &mut |p| p.evals < 25,
    )
    .unwrap();
    assert!(stopped.interrupted);
    assert!(!cache.is_empty() && !cache.linearisations.is_empty());
    // Through JSON, as the CLI stores it.
    let mut cache: EvalCache =
        serde_json::from_str(&serde_json::to_string(&cache).unwrap()).unwrap();
    let mut simulated = 0usize;
    let resumed = calibrate_with(
        &base,
        &trials,
        &[],
        &o,
        Control {
            holdout: None,
            cache: Some(&mut cache),
        },
        &mut |p| {
            simulated = p.evals;
            true
        },
    )
    .unwrap();
    assert_eq!(resumed.values, full.values);
    assert_eq!(resumed.fit_loss.to_bits(), full.fit_loss.to_bits());
    assert_eq!(simulated, full.evals);
    // The same inputs and seed give the same fit bit for bit, on any thread count.
    let mut o1 = o.clone();
    o1.threads = 1;
    let single = calibrate(&base, &trials, &[], &o1, &mut |_| true).unwrap();
    assert_eq!(single.values, full.values);
    assert_eq!(single.fit_loss.to_bits(), full.fit_loss.to_bits());
    assert_eq!(single.evals, full.evals);
    // A cache of another problem (another seed) is not used.
    let mut o2 = o.clone();
    o2.seed = 2;
    assert_ne!(
        fingerprint(&base, &trials, &[], &o, &[]),
        fingerprint(&base, &trials, &[], &o2, &[])
    );
}

#[test]
fn fitted_table_reads_back_through_the_profile() {
    let base = PlatformParams::from_profile(&profile(), "painted").unwrap();
    let fit = |key: &str, v: f64| KeyFit {
        key: key.into(),
        start: 0.0,
        fitted: v,
        lower: 0.0,
        upper: 1.0,
        at_bound: false,
        std_error: None,
        identifiable: true,
        why_not: None,
    };
    let keys = [
        fit("surface.g0_npm", 61.5),
        fit("foot.a0_m", 0.0031),
        fit("body.natural_frequency_hz", 97.0),
    ];
    let table = fitted_table(None, &base, &keys);
    let mut p = profile();
    p.platform = Some(table);
    let q = PlatformParams::from_profile(&p, "custom").unwrap();
    assert_eq!(q.surface.g0_npm, 61.5);
    assert_eq!(
        q.surface.preload_saturation_n,
        base.surface.preload_saturation_n
    );
    assert_eq!(q.surface.heterogeneity, base.surface.heterogeneity);
    assert_eq!(q.foot.a0_m, 0.0031);
    assert_eq!(q.body.natural_frequency_hz, 97.0);
}

#[test]
fn a_recording_of_another_surface_or_profile_is_refused_with_its_folder() {
    let p = profile();
    let params = PlatformParams::from_profile(&p, "glass").unwrap();
    let spec = TrialSpec::bezier(
        "g",
        crate::reference::paper_optimum(&p, crate::reference::PAPER_OPTIMUM_M3F_MM).unwrap(),
        None,
        TrajectoryType::FtfofBezier5x3,
    );
    let rec = record_trial(&spec, &params, &RobotInfo::from_profile(&p), 1).unwrap();
    let e = CalTrial::from_recording(&rec, "data/g".into(), "MST-M3F", "painted")
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.starts_with("data/g: meta.json: recorded on surface `glass`"),
        "{e}"
    );
    let e = CalTrial::from_recording(&rec, "data/g".into(), "MST-Q", "glass")
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("recorded with profile `MST-M3F`, but the calibration is for `MST-Q`"),
        "{e}"
    );
}

#[test]
fn split_is_deterministic_and_disjoint() {
    let (a, b) = split(30, 0.2, 3);
    assert_eq!((a.len(), b.len()), (24, 6));
    assert_eq!(split(30, 0.2, 3), (a.clone(), b.clone()));
    assert!(b.iter().all(|i| !a.contains(i)));
    assert_eq!(split(5, 0.0, 1).1.len(), 0);
}

#[test]
fn summary_targets_alone_recover_the_adhesion_energy() {
    // Figures as a paper's table would give them: the truth's noise-free max F_d and max F_p of
    // three trajectories, with tolerances.
    let p = profile();
    let mut truth = PlatformParams::from_profile(&p, "painted").unwrap();
    truth.surface.g0_npm = 70.0;
    let set = ftfof_profile::sample_climbable(&p, 3, 13, 100_000).unwrap();
    let targets: Vec<SummaryTarget> = set
        .trajectories
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let tr = p.trajectory(&t.decision).unwrap();
            let sim = run_curve(&noise_free(&truth), &tr).unwrap();
            let fd = target_figure(&sim, "max_fd_n").unwrap();
            SummaryTarget {
                source: format!("targets.csv:{}", i + 2),
                trajectory: format!("t{i}"),
                curve: Box::new(tr),
                max_fd_n: Some(Tolerance {
                    value: fd,
                    tol: 0.1,
                }),
                max_fp_n: None,
                max_jitter_mps2: None,
                detach_height_m: None,
            }
        })
        .collect();
    let base = PlatformParams::from_profile(&p, "painted").unwrap();
    let mut o = opts(free(&["surface.g0_npm"]));
    o.starts = 1;
    let cal = calibrate(&base, &[], &targets, &o, &mut |_| true).unwrap();
    assert!(rel(cal.keys[0].fitted, 70.0) < 0.02, "{:?}", cal.keys[0]);
    assert_eq!(cal.targets.len(), 3);
    assert!(cal.targets.iter().all(|t| t.within), "{:?}", cal.targets);
}
