//! The full recovery checks of the calibration (issue 15), run in release for the README's
//! figures: `cargo test --release -p ftfof-platform --test calibrate_recovery -- --ignored
//! --nocapture --test-threads 1`.
//!
//! 50 recordings of climbable MST-M3F trajectories on painted, made with parameters away from
//! the presets and every sensor imperfection on (noise, bias, drift, delay 5–25 ms, cross-talk,
//! quantisation, the surface heterogeneity field); 30 are fitted from the presets, the other 20
//! are predicted (the built-in holdout). The truths are the numbers the recordings were made
//! with, never the tool's output.

use ftfof_platform::calibrate::{
    CalTrial, Calibration, FreeKey, Options, Weights, calibrate, fitted_params, loss_at, predict,
    set_value,
};
use ftfof_platform::{
    PlatformParams, RobotInfo, TrajectoryType, TrialSpec, record_trial, trial_seed,
};
use std::path::PathBuf;
use std::time::Instant;

/// The keys the recordings were made with away from the presets, and their true values.
const TRUTH: [(&str, f64); 5] = [
    ("surface.g0_npm", 68.0),
    ("foot.rate_exponent", 0.5),
    ("body.natural_frequency_hz", 110.0),
    ("body.damping_ratio", 0.08),
    ("foot.a0_m", 0.0026),
];

/// MST-M3F on physics-model.md's foot (`mst-m3f-v0`), the preset these recoveries were
/// designed with (the truths lie on either side of its values); the Table 2 calibration of
/// issue 16 is a different starting point, not a different tool.
fn profile() -> ftfof_profile::Profile {
    let mut p = ftfof_profile::builtin("mst-m3f").unwrap();
    ftfof_platform::params::set_foot_preset(&mut p, "mst-m3f-v0");
    p
}

/// A second truth, on the other side of the presets (G0, f_n and a0 below them).
const TRUTH_LOW: [(&str, f64); 5] = [
    ("surface.g0_npm", 44.0),
    ("foot.rate_exponent", 0.3),
    ("body.natural_frequency_hz", 75.0),
    ("body.damping_ratio", 0.12),
    ("foot.a0_m", 0.0014),
];

/// The presets with the keys of `table` set.
fn truth_of(table: &[(&str, f64)]) -> PlatformParams {
    let mut t = PlatformParams::from_profile(&profile(), "painted").unwrap();
    for (k, v) in table {
        set_value(&mut t, k, *v).unwrap();
    }
    t
}

/// The presets with the first `keys` of [`TRUTH`] set.
fn truth(keys: usize) -> PlatformParams {
    truth_of(&TRUTH[..keys])
}

/// 50 noisy recordings made with `truth` (seed 77, or `CAL_RECOVERY_SEED`).
fn recordings(truth: &PlatformParams) -> Vec<CalTrial> {
    let p = profile();
    // CAL_RECOVERY_SEED: the trajectories' and recordings' seed (77 for the README's tables).
    let seed: u64 = std::env::var("CAL_RECOVERY_SEED")
        .map(|v| v.parse().expect("CAL_RECOVERY_SEED is an integer"))
        .unwrap_or(77);
    let set = ftfof_profile::sample_climbable(&p, 50, seed, 400_000).unwrap();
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
            CalTrial::from_recording(&rec, PathBuf::from(&spec.id), "MST-M3F", "painted").unwrap()
        })
        .collect()
}

fn options(keys: usize) -> Options {
    options_of(&TRUTH[..keys])
}

fn options_of(table: &[(&str, f64)]) -> Options {
    Options {
        free: table
            .iter()
            .map(|(k, _)| FreeKey::parse(k).unwrap())
            .collect(),
        weights: Weights::default(),
        seed: 1,
        starts: 2,
        max_evals_per_start: 300,
        holdout: 0.4,
        threads: 2,
    }
}

/// Fits the keys of `table` (made with its values) from the presets, prints the recovery
/// table and the held-out prediction errors, asserts the stated tolerances and returns the fit
/// time.
fn recover(table: &[(&str, f64)], tol: &[f64]) -> f64 {
    let keys = table.len();
    let truth = truth_of(table);
    let trials = recordings(&truth);
    let base = PlatformParams::from_profile(&profile(), "painted").unwrap();
    let opts = options_of(table);
    let at_truth = loss_at(&truth, &trials, &[], &opts).unwrap();
    let t0 = Instant::now();
    let cal: Calibration = calibrate(&base, &trials, &[], &opts, &mut |_| true).unwrap();
    let secs = t0.elapsed().as_secs_f64();
    eprintln!(
        "{keys} keys: {} evaluations in {secs:.1} s; loss: start {:.5}, fit {:.5}, at the truth {at_truth:.5}",
        cal.evals, cal.start_loss, cal.fit_loss
    );
    eprintln!("| key | truth | start | fitted | error |");
    for (k, (_, w)) in cal.keys.iter().zip(table) {
        eprintln!(
            "| {} | {w} | {} | {:.6} | {:+.2} % | (se {:?}, identifiable {})",
            k.key,
            k.start,
            k.fitted,
            100.0 * (k.fitted - w) / w,
            k.std_error,
            k.identifiable
        );
    }
    assert_eq!(cal.fit_errors.trials, 30);
    // The optimiser's own check: a fit above the truth's loss has not found the minimum.
    assert!(
        cal.fit_loss <= at_truth,
        "fit loss {} above the loss at the truth {at_truth}: an optimiser failure",
        cal.fit_loss
    );
    for ((k, (_, w)), t) in cal.keys.iter().zip(table).zip(tol) {
        assert!(
            ((k.fitted - w) / w).abs() < *t,
            "{}: fitted {} against {w} (tolerance {} %)",
            k.key,
            k.fitted,
            100.0 * t
        );
    }
    // The 20 held-out trajectories: the fitted platform against the true one (both
    // noise-free: the model error), and the true noise-free platform against the recordings
    // (the floor no deterministic model can go below).
    let h = cal.holdout_errors.unwrap();
    assert_eq!(h.trials, 20);
    let fitted = fitted_params(&base, &cal).unwrap();
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    let (mut fd_worst, mut jit_worst, mut floor_fd, mut floor_jit) = (0f64, 0f64, 0f64, 0f64);
    let (mut fd_mean, mut jit_mean) = (0f64, 0f64);
    for t in cal.trials.iter().filter(|t| t.split == "holdout") {
        let tr = trials.iter().find(|c| c.id == t.id).unwrap();
        let (a, b) = (predict(&fitted, tr).unwrap(), predict(&truth, tr).unwrap());
        let (e_fd, e_jit) = (
            rel(a.max_fd_n, b.max_fd_n),
            rel(a.max_jitter_mps2.unwrap(), b.max_jitter_mps2.unwrap()),
        );
        fd_worst = fd_worst.max(e_fd);
        jit_worst = jit_worst.max(e_jit);
        fd_mean += e_fd / 20.0;
        jit_mean += e_jit / 20.0;
        floor_fd = floor_fd.max(rel(b.max_fd_n, tr.recorded.max_fd_n));
        floor_jit = floor_jit.max(rel(
            b.max_jitter_mps2.unwrap(),
            tr.recorded.max_jitter_mps2.unwrap(),
        ));
    }
    eprintln!(
        "held out, fitted vs true platform: max F_d mean {:.2} % worst {:.2} %, jitter mean {:.2} % worst {:.2} %",
        100.0 * fd_mean,
        100.0 * fd_worst,
        100.0 * jit_mean,
        100.0 * jit_worst
    );
    eprintln!(
        "held out, true noise-free platform vs the recordings (floor): max F_d worst {:.2} %, jitter worst {:.2} %",
        100.0 * floor_fd,
        100.0 * floor_jit
    );
    assert!(fd_worst < 0.05, "held-out max F_d worst {fd_worst}");
    assert!(jit_worst < 0.15, "held-out jitter worst {jit_worst}");
    let (hl, fl) = (cal.holdout_loss.unwrap(), cal.fit_loss);
    eprintln!(
        "held-out loss {hl:.5}, fit loss {fl:.5}, warning: {:?}",
        cal.holdout_warning
    );
    assert_eq!(cal.holdout_warning.is_some(), hl > 2.0 * fl);
    secs
}

#[test]
#[ignore = "a 30-trial fit; run with --release -- --ignored"]
fn thirty_trials_four_keys_recover_and_predict_twenty_more() {
    let secs = recover(&TRUTH[..4], &[0.06, 0.06, 0.02, 0.12]);
    assert!(secs < 60.0, "{secs} s");
}

#[test]
#[ignore = "a 30-trial fit; run with --release -- --ignored"]
fn thirty_trials_five_keys_recover_and_predict_twenty_more() {
    let secs = recover(&TRUTH, &[0.06, 0.06, 0.02, 0.12, 0.05]);
    assert!(secs < 60.0, "{secs} s");
}

#[test]
#[ignore = "a 30-trial fit; run with --release -- --ignored"]
fn thirty_trials_five_keys_below_the_presets_recover_and_predict_twenty_more() {
    let secs = recover(&TRUTH_LOW, &[0.06, 0.06, 0.02, 0.12, 0.05]);
    assert!(secs < 60.0, "{secs} s");
}

/// The loss landscape between the false minimum the former Nelder–Mead search stopped in (4
/// keys: G0 = 90.0, n = 0.337, f_n = 107.1 Hz, ζ_b = 0.112; `STALL=g0,n,fn,zeta` for another
/// point) and the truth, on the straight line in the optimiser's coordinates (log scale for
/// G0, n and ζ_b): printed for the README. With the IMU compared over the whole trial (before
/// this session) the loss rose from 0.075 to 0.124 on the way; with the IMU window after
/// t_plate_ready it falls nearly monotonically.
#[test]
#[ignore = "a diagnostic; run with --release -- --ignored --nocapture"]
fn loss_between_the_former_stall_and_the_truth() {
    let truth = truth(4);
    let trials = recordings(&truth);
    let opts = options(4);
    let stall: Vec<f64> = match std::env::var("STALL") {
        Ok(v) => v.split(',').map(|x| x.parse().unwrap()).collect(),
        Err(_) => vec![90.0, 0.337, 107.1, 0.112],
    };
    let mut prev = f64::NAN;
    for i in 0..=20 {
        let s = i as f64 / 20.0;
        let mut p = truth.clone();
        for (f, (a, (_, b))) in opts.free.iter().zip(stall.iter().zip(TRUTH)) {
            let u = (1.0 - s) * f.unit(*a) + s * f.unit(b);
            set_value(&mut p, &f.key, f.value(u)).unwrap();
        }
        let l = loss_at(&p, &trials, &[], &opts).unwrap();
        eprintln!(
            "s = {s:.2}: loss {l:.5} {}",
            if l < prev { "" } else { "(not lower)" }
        );
        prev = l;
    }
}
