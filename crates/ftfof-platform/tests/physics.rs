//! Physical behaviour of the virtual platform (physics-model.md §3, reference figures §3.10).

use ftfof_core::{Baseline, BaselineKind, DecisionVector, FootCurve, SegmentDurations};
use ftfof_platform::reference::{
    PAPER_OPTIMUM_M3F_MM, PAPER_OPTIMUM_Q_MM, VerticalLift, paper_optimum,
};
use ftfof_platform::{
    FootParams, PlatformParams, RobotInfo, Simulation, TrialSpec, derive, record_trial, simulate,
};
use ftfof_profile::Profile;

fn m3f(t: f64) -> Profile {
    let mut p = ftfof_profile::builtin("mst-m3f").unwrap();
    p.durations = SegmentDurations::equal(t);
    p
}

/// MST-M3F on the physics-model.md foot and body (`foot_preset = "mst-m3f-v0"`, the default
/// before issue 16): the preset physics-model.md §3.10's reference figures were made with.
fn m3f_v0(t: f64) -> Profile {
    let mut p = m3f(t);
    ftfof_platform::params::set_foot_preset(&mut p, "mst-m3f-v0");
    p
}

/// The vertical-lift reference row of physics-model.md §3.10 as documented: a quintic straight
/// up to 30 mm, a half-sine swing to a 50 mm apex, a quintic straight down.
fn vertical_lift(p: &Profile) -> VerticalLift {
    VerticalLift::reference(p)
}

fn baseline(p: &Profile, kind: BaselineKind) -> Baseline {
    Baseline::new(kind, p.start, p.landing, 0.064, p.durations.total()).unwrap()
}

/// max F_d, max F_p, max |a| as the importer derives them from the sensed recording, and the
/// true force at snap-off from the simulator's metadata.
fn figures(spec: TrialSpec, p: &Profile, surface: &str, seed: u64) -> [f64; 4] {
    let params = PlatformParams::from_profile(p, surface).unwrap();
    let rec = record_trial(&spec, &params, &RobotInfo::from_profile(p), seed).unwrap();
    let d = derive(&rec, p.samples, 3.0).unwrap();
    let snap = rec
        .meta
        .simulator
        .as_ref()
        .unwrap()
        .diagnostics
        .release_tension_n;
    [
        d.features.max_fd_n,
        d.features.max_fp_n,
        d.features.max_abs_accel_mps2.unwrap(),
        snap.unwrap(),
    ]
}

fn sim(curve: &dyn FootCurve, p: &Profile, surface: &str, seed: u64) -> Simulation {
    simulate(
        curve,
        &PlatformParams::from_profile(p, surface).unwrap(),
        seed,
    )
    .unwrap()
}

#[test]
fn vertical_lift_is_much_worse_than_a_heel_to_toe_peel() {
    for (p, snap) in [(m3f_v0(1.0), true), (m3f(1.0), false)] {
        let opt = paper_optimum(&p, PAPER_OPTIMUM_M3F_MM).unwrap();
        for seed in [0, 1, 2] {
            let a = sim(&opt, &p, "painted", seed);
            let v = sim(&vertical_lift(&p), &p, "painted", seed);
            assert!(!a.flags.no_complete_detachment && !v.flags.no_complete_detachment);
            let (fa, fv) = (a.diagnostics.max_fd_true_n, v.diagnostics.max_fd_true_n);
            let (ja, jv) = (
                a.diagnostics.max_body_accel_mps2,
                v.diagnostics.max_body_accel_mps2,
            );
            assert!(fv > 1.4 * fa, "seed {seed}: vertical {fv} N vs peel {fa} N");
            // physics-model.md's foot: ≥ 1.8×; the calibrated foot 1.6–5× over these seeds
            // (when its last ligament peels out rather than running through, the vertical
            // lift's snap is small too; the heterogeneity field near the pad's end decides).
            let factor = if snap { 1.8 } else { 1.4 };
            assert!(
                jv > factor * ja,
                "seed {seed}: vertical jitter {jv} vs peel {ja} m/s²"
            );
            // With the snap release the vertical lift ends with tension stored in the strip: a
            // bigger release. (With the ligament release of the calibrated foot, whether its
            // last ligament runs through or peels out depends on the seed's heterogeneity
            // field near the pad's end; its jitter is asserted above.)
            if snap {
                assert!(
                    v.diagnostics.release_tension_n.unwrap()
                        > 1.5 * a.diagnostics.release_tension_n.unwrap()
                );
            }
        }
    }
}

#[test]
fn faster_trajectory_gives_a_higher_peak() {
    // physics-model.md's foot: monotone over 0.6–2 s, twice as fast clearly higher.
    let mut last = f64::INFINITY;
    for t in [0.6, 0.75, 1.0, 1.5, 2.0] {
        let p = m3f_v0(t);
        let opt = paper_optimum(&p, PAPER_OPTIMUM_M3F_MM).unwrap();
        let f = sim(&opt, &p, "painted", 0).diagnostics.max_fd_true_n;
        assert!(
            f < last,
            "T = {t} s: peak {f} N should be below the faster run's {last} N"
        );
        last = f;
    }
    // Same path, same seed: only the rate law differs. Twice as fast is clearly higher.
    let slow = sim(
        &paper_optimum(&m3f_v0(2.0), PAPER_OPTIMUM_M3F_MM).unwrap(),
        &m3f_v0(2.0),
        "painted",
        3,
    );
    let fast = sim(
        &paper_optimum(&m3f_v0(1.0), PAPER_OPTIMUM_M3F_MM).unwrap(),
        &m3f_v0(1.0),
        "painted",
        3,
    );
    assert!(fast.diagnostics.max_fd_true_n > 1.05 * slow.diagnostics.max_fd_true_n);
    // The Table 2 calibration has a weaker rate law (n = 0.215): faster is still worse, for
    // the optimum and the polynomial, over 0.6 → 1 → 2 s (noise-free, so only the rate law
    // and the geometry differ).
    for (name, curve) in [("optimum", 0usize), ("polynomial", 1usize)] {
        let mut last = f64::INFINITY;
        for t in [0.6, 1.0, 2.0] {
            let p = m3f(t);
            let c: Box<dyn FootCurve> = if curve == 0 {
                Box::new(paper_optimum(&p, PAPER_OPTIMUM_M3F_MM).unwrap())
            } else {
                Box::new(baseline(&p, BaselineKind::Polynomial))
            };
            let params = ftfof_platform::calibrate::noise_free(
                &PlatformParams::from_profile(&p, "painted").unwrap(),
            );
            let f = simulate(c.as_ref(), &params, 0)
                .unwrap()
                .diagnostics
                .max_fd_true_n;
            assert!(
                f < last,
                "{name}, T = {t} s: peak {f} N, the faster run's {last} N"
            );
            last = f;
        }
    }
}

#[test]
fn rough_is_lower_than_painted_which_is_lower_than_glass() {
    let p = m3f(1.0);
    let curves: Vec<Box<dyn FootCurve>> = vec![
        Box::new(paper_optimum(&p, PAPER_OPTIMUM_M3F_MM).unwrap()),
        Box::new(baseline(&p, BaselineKind::Cycloid)),
        Box::new(baseline(&p, BaselineKind::Polynomial)),
    ];
    for c in &curves {
        for seed in [0, 5] {
            let r = sim(c.as_ref(), &p, "rough", seed).diagnostics.max_fd_true_n;
            let m = sim(c.as_ref(), &p, "painted", seed)
                .diagnostics
                .max_fd_true_n;
            let g = sim(c.as_ref(), &p, "glass", seed).diagnostics.max_fd_true_n;
            assert!(
                r < m && m < g,
                "rough {r} < painted {m} < glass {g} N (seed {seed})"
            );
        }
    }
}

#[test]
fn static_prepressure_equals_a() {
    let p = m3f(1.0);
    let opt = paper_optimum(&p, PAPER_OPTIMUM_M3F_MM).unwrap();
    for surface in ["glass", "painted", "rough"] {
        let s = sim(&opt, &p, surface, 0);
        let n = s.t_s.len();
        // The last 50 ms of the dwell at the landing point: the servo has settled.
        let tail: Vec<f64> = s.fz_true_n[n - 50..].iter().map(|f| -f).collect();
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        assert!(
            (mean - p.optimal_prepressure_n).abs() < 1e-3 * p.optimal_prepressure_n,
            "{surface}: static pre-pressure {mean} N, a = {} N",
            p.optimal_prepressure_n
        );
        // And at t = 0 the platform starts from the same initial pre-pressure.
        assert!((s.fz_true_n[0] + p.optimal_prepressure_n).abs() < 1e-12);
        // The sensed, tare-corrected value agrees within bias drift and noise.
        let sensed = s.fz_n[n - 50..]
            .iter()
            .map(|f| -(f - s.draws.tare_n[2]))
            .sum::<f64>()
            / 50.0;
        assert!(
            (sensed - p.optimal_prepressure_n).abs() < 0.1,
            "{surface}: sensed {sensed} N"
        );
    }
}

/// physics-model.md §3.10, painted, T = 1 s, seed 0: (max F_d, max F_p, max jitter, F at snap).
#[test]
fn reference_figures_within_15_percent_and_ranked() {
    // physics-model.md §3.10's figures are those of its foot and body (`mst-m3f-v0`).
    let p = m3f_v0(1.0);
    let rows: Vec<(&str, TrialSpec, [f64; 4])> = vec![
        (
            "optimum",
            TrialSpec::bezier(
                "opt",
                paper_optimum(&p, PAPER_OPTIMUM_M3F_MM).unwrap(),
                None,
                ftfof_platform::TrajectoryType::FtfofBezier5x3,
            ),
            [6.90, 5.02, 99.0, 3.81],
        ),
        (
            "polynomial",
            TrialSpec::baseline("poly", baseline(&p, BaselineKind::Polynomial)),
            [7.24, 5.04, 131.0, 5.10],
        ),
        (
            "cycloid",
            TrialSpec::baseline("cyc", baseline(&p, BaselineKind::Cycloid)),
            [7.87, 5.10, 154.0, 5.74],
        ),
        (
            "vertical lift",
            TrialSpec::vertical_lift("vert", vertical_lift(&p)),
            [12.72, 5.06, 284.0, 12.78],
        ),
    ];
    let mut got = Vec::new();
    for (name, spec, reference) in rows {
        let [fd, fp, j, snap] = figures(spec, &p, "painted", 0);
        for (what, v, r) in [
            ("max F_d", fd, reference[0]),
            ("max F_p", fp, reference[1]),
            ("jitter", j, reference[2]),
            ("F at snap", snap, reference[3]),
        ] {
            assert!(
                (v - r).abs() <= 0.15 * r,
                "{name}: {what} = {v:.3}, reference {r} (±15 %)"
            );
        }
        got.push((name, fd, j));
    }
    for w in got.windows(2) {
        assert!(
            w[0].1 < w[1].1,
            "F_d ranking: {} {:.3} < {} {:.3}",
            w[0].0,
            w[0].1,
            w[1].0,
            w[1].1
        );
        assert!(
            w[0].2 < w[1].2,
            "jitter ranking: {} {:.1} < {} {:.1}",
            w[0].0,
            w[0].2,
            w[1].0,
            w[1].2
        );
    }
}

/// Lag (in samples, sub-sample by a parabola through the peak) that maximises the
/// cross-correlation of the first differences of `b` against those of `a`, over a fixed range
/// of samples (so every lag sums the same number of terms).
fn xcorr_lag(a: &[f64], b: &[f64], max_lag: usize) -> f64 {
    let da: Vec<f64> = a.windows(2).map(|w| w[1] - w[0]).collect();
    let db: Vec<f64> = b.windows(2).map(|w| w[1] - w[0]).collect();
    let c: Vec<f64> = (0..=max_lag)
        .map(|l| (max_lag..da.len()).map(|i| da[i - l] * db[i]).sum())
        .collect();
    let k = (0..c.len()).max_by(|&i, &j| c[i].total_cmp(&c[j])).unwrap();
    if k == 0 || k == max_lag {
        return k as f64;
    }
    let (y0, y1, y2) = (c[k - 1], c[k], c[k + 1]);
    k as f64 + 0.5 * (y0 - y2) / (y0 - 2.0 * y1 + y2)
}

#[test]
fn injected_delay_is_the_cross_correlation_lag() {
    let p = m3f(1.0);
    let opt = paper_optimum(&p, PAPER_OPTIMUM_M3F_MM).unwrap();
    let params = PlatformParams::from_profile(&p, "painted").unwrap();
    for seed in 0..6 {
        let rec = record_trial(
            &TrialSpec::bezier(
                "d",
                opt.clone(),
                None,
                ftfof_platform::TrajectoryType::FtfofBezier5x3,
            ),
            &params,
            &RobotInfo::from_profile(&p),
            seed,
        )
        .unwrap();
        let s = simulate(&opt, &params, seed).unwrap();
        // The true force through the sensor's known low-pass (no delay), against the sensed force.
        let alpha = 1.0 - (-2.0 * std::f64::consts::PI * params.sensor.lowpass_hz * s.dt_s).exp();
        let mut y = s.fz_true_n[0];
        let filtered: Vec<f64> = s
            .fz_true_n
            .iter()
            .zip(&s.fx_true_n)
            .map(|(z, x)| {
                y += alpha * (z + s.draws.crosstalk * x - y);
                y
            })
            .collect();
        let lag_s = xcorr_lag(&filtered, &rec.force.fz_n, 40) * s.dt_s;
        let recorded = rec.meta.simulator.as_ref().unwrap().delay_s;
        assert!((0.005..=0.025).contains(&recorded));
        assert!(
            (lag_s - recorded).abs() < 0.3e-3,
            "seed {seed}: cross-correlation lag {lag_s} s, meta.json delay {recorded} s"
        );
    }
}

#[test]
fn every_trajectory_of_a_200_sample_climbable_set_detaches() {
    let p = m3f(1.0);
    let set = ftfof_profile::sample_climbable(&p, 200, 11, 400_000).unwrap();
    let params = PlatformParams::from_profile(&p, "painted").unwrap();
    for (i, t) in set.trajectories.iter().enumerate() {
        let tr = p.trajectory(&t.decision).unwrap();
        let s = simulate(&tr, &params, ftfof_platform::trial_seed(11, i as u64)).unwrap();
        assert!(
            !s.flags.no_complete_detachment && !s.flags.photo_switch_not_fired,
            "climbable trajectory {i} (draw {}) did not detach: {:?}, peel front {} m",
            t.draw,
            s.flags.names(),
            s.diagnostics.final_peel_front_m
        );
        assert!(s.events.t_detach.unwrap() <= s.events.t_switch.unwrap());
    }
}

#[test]
fn mst_q_vertical_detachment_needs_the_mst_q_foot() {
    let q = ftfof_profile::builtin("mst-q").unwrap();
    let opt = paper_optimum(&q, PAPER_OPTIMUM_Q_MM).unwrap();
    let params = PlatformParams::from_profile(&q, "glass").unwrap();
    assert_eq!(params.foot.preset, "mst-q");
    let s = simulate(&opt, &params, 0).unwrap();
    assert!(!s.flags.no_complete_detachment, "{:?}", s.flags.names());
    assert!(s.events.t_switch.is_some());
    // The same trajectory with the M3F foot does not detach (physics-model.md §3.5).
    let mut m3f_foot = params.clone();
    m3f_foot.foot = FootParams {
        pad_length_m: 0.050,
        ..FootParams::mst_m3f()
    };
    let s = simulate(&opt, &m3f_foot, 0).unwrap();
    assert!(s.flags.no_complete_detachment);
}

#[test]
fn same_seed_same_trial_other_seed_other_noise() {
    let p = m3f(1.0);
    let c = baseline(&p, BaselineKind::Cycloid);
    let a = sim(&c, &p, "painted", 7);
    let b = sim(&c, &p, "painted", 7);
    // (Simulation holds NaN peel angles where there is no peel, so compare field by field.)
    assert!(a.fz_n == b.fz_n && a.fx_n == b.fx_n && a.fy_n == b.fy_n);
    assert!(a.fz_true_n == b.fz_true_n && a.accel_mps2 == b.accel_mps2);
    assert!(a.events == b.events && a.flags == b.flags && a.draws == b.draws);
    let other = sim(&c, &p, "painted", 8);
    assert_ne!(a.fz_n, other.fz_n);
    assert_ne!(a.draws.delay_s, other.draws.delay_s);
}

#[test]
fn flags_are_computed_from_the_trajectory() {
    // The film figures below are those of physics-model.md's foot (`mst-m3f-v0`, adhesion as
    // estimated); the Table 2 calibration's adhesive (1.43 × G0) bends the film on rough too.
    let p = m3f_v0(0.6);
    // The vertical lift at T = 0.6 s exceeds V_pl,z = 0.77 m/s.
    let s = sim(&vertical_lift(&p), &p, "painted", 0);
    assert!(s.flags.velocity_limit_exceeded);
    let p1 = m3f(1.0);
    let s = sim(
        &paper_optimum(&p1, PAPER_OPTIMUM_M3F_MM).unwrap(),
        &p1,
        "painted",
        0,
    );
    assert!(!s.flags.velocity_limit_exceeded, "{:?}", s.flags.names());
    let p1 = m3f_v0(1.0);
    let s = sim(
        &paper_optimum(&p1, PAPER_OPTIMUM_M3F_MM).unwrap(),
        &p1,
        "painted",
        0,
    );
    // The over-bend flag is the film's elastica radius (issue 23): on painted the peel tension
    // bends the 0.25 mm PET below f_c = 6 mm at the peel front, as R ≈ sqrt(D/(2 G_K)) says for
    // the G_K ≈ 150–200 N/m this surface needs at these peel speeds; on rough (G0 = 25 N/m) the
    // same trajectory keeps it above f_c.
    let r = s.diagnostics.min_film_bend_radius_m.unwrap();
    assert!(s.flags.pet_overbend && (0.003..0.006).contains(&r), "{r} m");
    let rough = sim(
        &paper_optimum(&p1, PAPER_OPTIMUM_M3F_MM).unwrap(),
        &p1,
        "rough",
        0,
    );
    let r_rough = rough.diagnostics.min_film_bend_radius_m.unwrap();
    assert!(!rough.flags.pet_overbend && r_rough > 0.006, "{r_rough} m");
    // A fold-back peel that stays low, forward first and then up: the geometric room
    // z_h/(1 − cos θ) (a diagnostic) collapses to a fraction of a millimetre, the film's
    // elastica radius does not.
    let low = p1
        .trajectory(&DecisionVector::from_mm([
            30.0, 40.0, 50.0, 110.0, 125.0, 125.0, 0.5, 1.0, 10.0, 50.0, 30.0, 10.0,
        ]))
        .unwrap();
    let s = sim(&low, &p1, "painted", 0);
    let r_geo = s.diagnostics.min_fold_back_radius_m.unwrap();
    let r_film = s.diagnostics.min_film_bend_radius_m.unwrap();
    assert!(
        r_geo < 1e-3 && r_film > 1e-3,
        "R_geo {r_geo} m, film {r_film} m"
    );
}

#[test]
fn profile_platform_table_overrides_and_rejects_unknown_keys() {
    let text = ftfof_profile::builtin_text("mst-m3f").unwrap();
    let with = |extra: &str| {
        Profile::from_toml(
            &format!("{text}\n{extra}"),
            ftfof_profile::ProfileOrigin::File("t.toml".into()),
        )
        .unwrap()
    };
    let p = with(
        "[platform.foot]\na0_m = 0.003\nk_leg_npm = 2500\n[platform.surface.custom]\ng0_npm = 40.0\nheterogeneity = 0.2\n",
    );
    let params = PlatformParams::from_profile(&p, "custom").unwrap();
    assert_eq!(params.foot.a0_m, 0.003);
    assert_eq!(params.foot.k_leg_npm, 2500.0);
    assert_eq!(params.surface.g0_npm, 40.0);
    assert_eq!(params.surface.heterogeneity, 0.2);
    let bad = with("[platform.foot]\na0 = 0.003\n");
    let e = PlatformParams::from_profile(&bad, "painted")
        .unwrap_err()
        .to_string();
    assert!(e.contains("platform.foot.a0") && e.contains("a0_m"), "{e}");
    let bad = with("[platform]\nsurfce = 1\n");
    let e = PlatformParams::from_profile(&bad, "painted")
        .unwrap_err()
        .to_string();
    assert!(e.contains("platform.surfce"), "{e}");
    let e = PlatformParams::from_profile(&p, "marble")
        .unwrap_err()
        .to_string();
    assert!(e.contains("marble") && e.contains("painted"), "{e}");
    let plain = ftfof_profile::builtin("mst-m3f").unwrap();
    let e = PlatformParams::from_profile(&plain, "custom")
        .unwrap_err()
        .to_string();
    assert!(e.contains("platform.surface.custom"), "{e}");
    let neg = with("[platform.foot]\nk_leg_npm = -1\n");
    let e = PlatformParams::from_profile(&neg, "painted")
        .unwrap_err()
        .to_string();
    assert!(e.contains("k_leg_npm"), "{e}");
}

/// Heavy: 1000 climbable MST-M3F trajectories on every surface preset all detach, and the
/// percentiles of max F_d stay in the §3.10 training range. `cargo test -- --ignored`.
#[test]
#[ignore]
fn a_1000_sample_climbable_set_detaches_on_every_surface() {
    let p = m3f(1.0);
    let set = ftfof_profile::sample_climbable(&p, 1000, 5, 2_000_000).unwrap();
    for surface in ["glass", "painted", "rough"] {
        let params = PlatformParams::from_profile(&p, surface).unwrap();
        let mut fd = Vec::new();
        for (i, t) in set.trajectories.iter().enumerate() {
            let tr = p.trajectory(&t.decision).unwrap();
            let s = simulate(&tr, &params, ftfof_platform::trial_seed(5, i as u64)).unwrap();
            assert!(
                !s.flags.no_complete_detachment && !s.flags.photo_switch_not_fired,
                "{surface}: trajectory {i} did not detach ({:?})",
                s.flags.names()
            );
            fd.push(s.diagnostics.max_fd_true_n);
        }
        fd.sort_by(f64::total_cmp);
        let q = |f: f64| fd[((fd.len() - 1) as f64 * f) as usize];
        println!(
            "{surface}: max F_d 10/50/90 % = {:.2} / {:.2} / {:.2} N",
            q(0.1),
            q(0.5),
            q(0.9)
        );
        assert!(q(0.1) > 0.3 && q(0.9) < 20.0);
    }
}

#[test]
fn sensor_chain_noise_quantisation_and_tare() {
    let p = m3f(1.0);
    let c = paper_optimum(&p, PAPER_OPTIMUM_M3F_MM).unwrap();
    let params = PlatformParams::from_profile(&p, "painted").unwrap();
    let s = simulate(&c, &params, 4).unwrap();
    // While the foot is in the air (after the snap, before the landing) the true force is 0:
    // the sensed force is bias + drift·t + white noise, quantised to 5 mN.
    let (t0, t1) = (
        s.events.t_detach.unwrap() + 0.05,
        s.events.t_touchdown.unwrap() - 0.01,
    );
    let idx: Vec<usize> = (0..s.t_s.len())
        .filter(|&i| s.t_s[i] > t0 && s.t_s[i] < t1)
        .collect();
    assert!(idx.len() > 200);
    for &i in &idx {
        assert_eq!(s.fz_true_n[i], 0.0);
        let k = s.fz_n[i] / 0.005;
        assert!(
            (k - k.round()).abs() < 1e-9,
            "{} N is not a multiple of 5 mN",
            s.fz_n[i]
        );
    }
    let resid: Vec<f64> = idx
        .iter()
        .map(|&i| s.fz_n[i] - s.draws.bias_n[2] - s.draws.drift_nps[2] * s.t_s[i])
        .collect();
    let mean = resid.iter().sum::<f64>() / resid.len() as f64;
    let sd = (resid.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / resid.len() as f64).sqrt();
    assert!(mean.abs() < 0.01, "residual mean {mean} N");
    assert!(
        (sd - 0.03).abs() < 0.006,
        "noise sd {sd} N, expected 0.03 N (+ quantisation)"
    );
    // The tare reads the bias (within the averaged noise and one quantisation step).
    assert!((s.draws.tare_n[2] - s.draws.bias_n[2]).abs() < 0.01);
    // Delay and cross-talk stay in their ranges.
    assert!((0.005..=0.025).contains(&s.draws.delay_s));
    assert!((0.01..=0.02).contains(&s.draws.crosstalk));
}

/// Issue 14 §5: the photo switch, the linear module and the plate run on one clock, so the foot
/// cannot touch the moved plate before it is at the landing point. A touchdown before
/// `t_plate_ready` was a sub-step artefact (the landing sub-steps of the interval that ends at
/// the plate-ready sample started before the plate was there).
#[test]
fn touchdown_never_precedes_plate_ready() {
    let mut checked = 0;
    for t in [0.6, 1.0] {
        let p = m3f(t);
        let mut curves: Vec<Box<dyn FootCurve>> = vec![
            Box::new(paper_optimum(&p, PAPER_OPTIMUM_M3F_MM).unwrap()),
            Box::new(baseline(&p, BaselineKind::Polynomial)),
            Box::new(baseline(&p, BaselineKind::Cycloid)),
            Box::new(baseline(&p, BaselineKind::MitCheetah)),
            Box::new(baseline(&p, BaselineKind::LowImpactCycloid)),
        ];
        let set = ftfof_profile::sample_climbable(&p, 60, 3, 400_000).unwrap();
        for tr in &set.trajectories {
            curves.push(Box::new(p.trajectory(&tr.decision).unwrap()));
        }
        for (i, c) in curves.iter().enumerate() {
            for seed in 0..3 {
                let s = sim(c.as_ref(), &p, "painted", seed);
                let (Some(td), Some(tr)) = (s.events.t_touchdown, s.events.t_plate_ready) else {
                    continue;
                };
                assert!(
                    td >= tr,
                    "T = {t} s, curve {i}, seed {seed}: touchdown {td} s before plate ready {tr} s"
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 300, "{checked} landings checked");
}

/// The film's smallest bend radius goes from the simulation into `meta.json` and the derived
/// features unchanged (issue 23).
#[test]
fn film_bend_radius_is_recorded_and_derived() {
    let p = m3f(1.0);
    let spec = TrialSpec::baseline("poly", baseline(&p, BaselineKind::Polynomial));
    let params = PlatformParams::from_profile(&p, "painted").unwrap();
    let s = simulate(spec.curve.as_ref(), &params, 3).unwrap();
    let rec = record_trial(&spec, &params, &RobotInfo::from_profile(&p), 3).unwrap();
    let meta = rec.meta.simulator.as_ref().unwrap();
    let r = s.diagnostics.min_film_bend_radius_m.unwrap();
    assert_eq!(meta.diagnostics.min_film_bend_radius_m, Some(r));
    assert_eq!(meta.flags.pet_overbend, r < p.foot.min_bend_radius_m);
    let d = derive(&rec, p.samples, 3.0).unwrap();
    assert_eq!(d.features.min_film_bend_radius_m, Some(r));
    let json = serde_json::to_string(&rec.meta).unwrap();
    assert!(json.contains("\"min_film_bend_radius_m\""), "{json}");
}

/// Issue 16 §2: with the calibrated MST-Q foot (k_foot = 1500 N/m) at least 97 % of the MST-Q
/// climbable set detaches and gives a valid measurement on glass; the old placeholder
/// (`mst-q-v0`, 400 N/m) does not reach it — so the figure is the foot's, not the sample's.
#[test]
fn mst_q_climbable_set_detaches_with_the_calibrated_foot_not_with_the_placeholder() {
    let q = ftfof_profile::builtin("mst-q").unwrap();
    let set = ftfof_profile::sample_climbable(&q, 200, 1, 100_000).unwrap();
    let valid_share = |params: &PlatformParams| {
        let ok = set
            .trajectories
            .iter()
            .enumerate()
            .filter(|(i, t)| {
                let tr = q.trajectory(&t.decision).unwrap();
                let s = simulate(&tr, params, ftfof_platform::trial_seed(3, *i as u64)).unwrap();
                !s.flags.invalidates_measurement()
            })
            .count();
        ok as f64 / set.trajectories.len() as f64
    };
    let calibrated = PlatformParams::from_profile(&q, "glass").unwrap();
    assert_eq!(calibrated.foot.k_foot_npm, Some(1500.0));
    let mut placeholder = calibrated.clone();
    placeholder.foot = FootParams::preset("mst-q-v0").unwrap();
    assert_eq!(placeholder.foot.k_foot_npm, Some(400.0));
    let (new, old) = (valid_share(&calibrated), valid_share(&placeholder));
    assert!(new >= 0.97, "calibrated MST-Q foot: {new:.3} valid");
    assert!(old < 0.90, "placeholder MST-Q foot: {old:.3} valid");
}

/// The mixed-mode toughening factor (1 + β_ψ·max(cos θ, 0)²) raises the force of a low-angle
/// peel and leaves an opening (θ ≥ 90°) peel alone: β_ψ = 0 is the model without it.
#[test]
fn mode_mix_toughens_low_angle_peels_only() {
    let p = m3f(1.0);
    let base = PlatformParams::from_profile(&p, "painted").unwrap();
    let mut mixed = base.clone();
    mixed.foot.mode_mix = 2.0;
    // The documented vertical lift peels at low angles (the arm behind the front).
    let lift = vertical_lift(&p);
    let f = |c: &dyn FootCurve, q: &PlatformParams| {
        simulate(c, q, 0).unwrap().diagnostics.max_fd_true_n
    };
    let (f0, f2) = (f(&lift, &base), f(&lift, &mixed));
    assert!(
        f2 > 1.1 * f0,
        "vertical lift: {f0} N without, {f2} N with mode mixing"
    );
    // The factor itself (exact numbers) is tested next to the peel solve (sim.rs).
}

/// max F_d, max F_p and max |a| as the importer derives them, on the noise-free platform (what
/// `ftfof calibrate --targets` fits).
fn noise_free_figures(spec: TrialSpec, p: &Profile) -> [f64; 3] {
    let params =
        ftfof_platform::calibrate::noise_free(&PlatformParams::from_profile(p, "painted").unwrap());
    let rec = record_trial(&spec, &params, &RobotInfo::from_profile(p), 0).unwrap();
    let d = derive(&rec, p.samples, 3.0).unwrap();
    [
        d.features.max_fd_n,
        d.features.max_fp_n,
        d.features.max_abs_accel_mps2.unwrap(),
    ]
}

/// Issue 16 §1: the default MST-M3F platform (the Table 2 calibration) against the paper's
/// measurements (Table 2: polynomial 7.49 N / 327.27 m/s² / 5.41 N, cycloid 7.24 / 285.22 /
/// 5.21, optimum 5.40 / 58.41 / 5.85), at the assumed T = 1 s and 64 mm lift, with the
/// tolerances of the issue: ±10 % in max F_d and max F_p, ±25 % in max body jitter, and the
/// optimum below both baselines in both. Two parts are not reached and are asserted as such,
/// so that a change that reaches them is noticed (crates/ftfof-platform/README.md says why):
/// the optimum's max F_p (the platform lands every trajectory on the same static pre-pressure
/// plus a small overshoot; its contact has no shear coupling for the paper's arc landing) and
/// the cycloid below the polynomial (its vertical take-off peels at a lower
/// angle).
#[test]
fn the_calibrated_default_reproduces_the_papers_table_2() {
    let p = m3f(1.0);
    let [opt, poly, cyc] = [
        noise_free_figures(
            TrialSpec::bezier(
                "opt",
                paper_optimum(&p, PAPER_OPTIMUM_M3F_MM).unwrap(),
                None,
                ftfof_platform::TrajectoryType::FtfofBezier5x3,
            ),
            &p,
        ),
        noise_free_figures(
            TrialSpec::baseline("poly", baseline(&p, BaselineKind::Polynomial)),
            &p,
        ),
        noise_free_figures(
            TrialSpec::baseline("cyc", baseline(&p, BaselineKind::Cycloid)),
            &p,
        ),
    ];
    let within = |name: &str, what: &str, v: f64, target: f64, tol: f64| {
        assert!(
            (v - target).abs() <= tol * target,
            "{name}: {what} = {v:.3}, paper {target} (±{:.0} %)",
            tol * 100.0
        );
    };
    within("optimum", "max F_d", opt[0], 5.40, 0.10);
    within("polynomial", "max F_d", poly[0], 7.49, 0.10);
    within("cycloid", "max F_d", cyc[0], 7.24, 0.10);
    within("optimum", "max jitter", opt[2], 58.41, 0.25);
    within("polynomial", "max jitter", poly[2], 327.27, 0.25);
    within("cycloid", "max jitter", cyc[2], 285.22, 0.25);
    within("polynomial", "max F_p", poly[1], 5.41, 0.10);
    within("cycloid", "max F_p", cyc[1], 5.21, 0.10);
    // The paper's headline: the optimum lowers max F_d and body jitter against both baselines.
    assert!(
        opt[0] < cyc[0] && opt[0] < poly[0],
        "F_d {opt:?} {poly:?} {cyc:?}"
    );
    assert!(
        opt[2] < 0.35 * cyc[2] && opt[2] < 0.35 * poly[2],
        "jitter {opt:?} {poly:?} {cyc:?}"
    );
    // Not reached (see the doc comment): the optimum's F_p stays at the static pre-pressure,
    // and the cycloid stays above the polynomial in F_d.
    assert!(
        opt[1] < 5.85 * 0.9,
        "optimum max F_p {} now reaches the paper's",
        opt[1]
    );
    assert!(
        cyc[0] > poly[0],
        "the cycloid is now below the polynomial: {cyc:?} {poly:?}"
    );
}
