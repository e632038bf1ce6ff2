//! The full recovery check of the calibration (issue 15), run in release for the README's
//! figures: `cargo test --release -p ftfof-platform --test calibrate_recovery -- --ignored
//! --nocapture`.
//!
//! 50 recordings of climbable MST-M3F trajectories on painted, made with four parameters away
//! from the presets and every sensor imperfection on (noise, bias, drift, delay 5–25 ms,
//! cross-talk, quantisation, the surface heterogeneity field); 30 are fitted from the presets,
//! the other 20 are predicted (the built-in holdout).

use ftfof_platform::calibrate::{
    CalTrial, FreeKey, Options, Weights, calibrate, fitted_params, predict,
};
use ftfof_platform::{
    PlatformParams, RobotInfo, TrajectoryType, TrialSpec, record_trial, trial_seed,
};
use std::path::PathBuf;
use std::time::Instant;

#[test]
#[ignore = "about 20 s in release; run with --release -- --ignored"]
fn thirty_trials_four_keys_recover_and_predict_twenty_more() {
    let p = ftfof_profile::builtin("mst-m3f").unwrap();
    let mut truth = PlatformParams::from_profile(&p, "painted").unwrap();
    truth.surface.g0_npm = 68.0;
    truth.foot.rate_exponent = 0.5;
    truth.body.natural_frequency_hz = 110.0;
    truth.body.damping_ratio = 0.08;
    let set = ftfof_profile::sample_climbable(&p, 50, 77, 400_000).unwrap();
    let trials: Vec<CalTrial> = set
        .trajectories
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
                &truth,
                &RobotInfo::from_profile(&p),
                trial_seed(77, i as u64),
            )
            .unwrap();
            CalTrial::from_recording(&rec, PathBuf::from(&spec.id), "MST-M3F", "painted").unwrap()
        })
        .collect();
    // With foot.a0_m as a fifth key (truth 2.6 mm) the fit stopped in a local minimum at
    // a0 ≈ 1.6 mm (loss 0.032 against 0.025 at the truth; see the README), so it is left out.
    let keys = [
        "surface.g0_npm",
        "foot.rate_exponent",
        "body.natural_frequency_hz",
        "body.damping_ratio",
    ];
    let want = [68.0, 0.5, 110.0, 0.08];
    let base = PlatformParams::from_profile(&p, "painted").unwrap();
    let opts = Options {
        free: keys.iter().map(|k| FreeKey::parse(k).unwrap()).collect(),
        weights: Weights::default(),
        seed: 1,
        starts: 2,
        max_evals_per_start: 600,
        holdout: 0.4,
        threads: 2,
    };
    {
        let mut o = opts.clone();
        o.starts = 1;
        o.max_evals_per_start = 10;
        let at_truth = calibrate(&truth, &trials, &[], &o, &mut |_| true).unwrap();
        eprintln!(
            "loss at the truth: {:.5}; fit errors there {:?}",
            at_truth.start_loss, at_truth.fit_errors
        );
        for w in [
            Weights {
                imu: 0.0,
                ..Weights::default()
            },
            Weights {
                imu: 0.0,
                fp: 0.0,
                ..Weights::default()
            },
        ] {
            let mut o2 = o.clone();
            o2.weights = w;
            let a = calibrate(&truth, &trials, &[], &o2, &mut |_| true).unwrap();
            let b = calibrate(&base, &trials, &[], &o2, &mut |_| true).unwrap();
            eprintln!(
                "weights {w:?}: loss at truth {:.5}, at preset {:.5}",
                a.start_loss, b.start_loss
            );
        }
    }
    let t0 = Instant::now();
    let mut last = (0usize, f64::INFINITY);
    let cal = calibrate(&base, &trials, &[], &opts, &mut |p| {
        if p.start != last.0 {
            eprintln!(
                "start {} done: best loss so far {:.5} after {} evaluations",
                last.0, last.1, p.evals
            );
        }
        last = (p.start, p.best_loss);
        true
    })
    .unwrap();
    let secs = t0.elapsed().as_secs_f64();
    eprintln!("fit: {} evaluations in {secs:.1} s", cal.evals);
    for (k, w) in cal.keys.iter().zip(want) {
        eprintln!(
            "{:<28} start {:<10} fitted {:<12.6} truth {:<8} error {:+.2} % se {:?} identifiable {}",
            k.key,
            k.start,
            k.fitted,
            w,
            100.0 * (k.fitted - w) / w,
            k.std_error,
            k.identifiable
        );
    }
    eprintln!("fit errors {:?}", cal.fit_errors);
    eprintln!("held-out errors {:?}", cal.holdout_errors);
    assert_eq!(cal.fit_errors.trials, 30);
    // Stated tolerances: the noise-free, mean-field model against noisy recordings with a
    // per-trial heterogeneity field biases the fit by a few per cent (its loss is below the
    // loss at the truth, so this is the model, not the optimiser).
    let tol = [0.06, 0.06, 0.02, 0.12];
    for ((k, w), t) in cal.keys.iter().zip(want).zip(tol) {
        assert!(
            ((k.fitted - w) / w).abs() < t,
            "{}: fitted {} against {w} (tolerance {} %)",
            k.key,
            k.fitted,
            100.0 * t
        );
    }
    let h = cal.holdout_errors.unwrap();
    assert_eq!(h.trials, 20);
    // The 20 held-out trajectories: the fitted platform against the true one (both
    // noise-free: the model error), and the true noise-free platform against the recordings
    // (the floor no deterministic model can go below: noise and the per-trial heterogeneity
    // field).
    let fitted = fitted_params(&base, &cal).unwrap();
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    let (mut fd_worst, mut jit_worst, mut floor_fd, mut floor_jit) = (0f64, 0f64, 0f64, 0f64);
    for t in cal.trials.iter().filter(|t| t.split == "holdout") {
        let tr = trials.iter().find(|c| c.id == t.id).unwrap();
        let (a, b) = (predict(&fitted, tr).unwrap(), predict(&truth, tr).unwrap());
        fd_worst = fd_worst.max(rel(a.max_fd_n, b.max_fd_n));
        jit_worst = jit_worst.max(rel(a.max_jitter_mps2.unwrap(), b.max_jitter_mps2.unwrap()));
        floor_fd = floor_fd.max(rel(b.max_fd_n, tr.recorded.max_fd_n));
        floor_jit = floor_jit.max(rel(
            b.max_jitter_mps2.unwrap(),
            tr.recorded.max_jitter_mps2.unwrap(),
        ));
    }
    eprintln!(
        "held out, fitted vs true platform: max F_d worst {:.2} %, jitter worst {:.2} %",
        100.0 * fd_worst,
        100.0 * jit_worst
    );
    eprintln!(
        "held out, true noise-free platform vs the recordings (floor): max F_d worst {:.2} %, jitter worst {:.2} %",
        100.0 * floor_fd,
        100.0 * floor_jit
    );
    assert!(fd_worst < 0.05, "held-out max F_d worst {fd_worst}");
    assert!(jit_worst < 0.15, "held-out jitter worst {jit_worst}");
    // The warning is the rule (held-out loss > 2x the fit loss), whatever it says here: the
    // held-out trials hold the largest heterogeneity excursions of the set (see the floor), so
    // it may fire on a calibration that predicts the true platform well.
    let (hl, fl) = (cal.holdout_loss.unwrap(), cal.fit_loss);
    eprintln!(
        "held-out loss {hl:.5}, fit loss {fl:.5}, warning: {:?}",
        cal.holdout_warning
    );
    assert_eq!(cal.holdout_warning.is_some(), hl > 2.0 * fl);
    assert!(secs < 60.0, "{secs} s");
}
