//! Up-front estimates of a study run (`ftfof run`): before any stage runs, how long acquisition, training
//! and NSGA-II will take with the resolved settings, and how much memory training needs — so a
//! study that would take hours, or a data set that cannot fit in memory, is announced (or
//! refused) at the start, not discovered after sampling and acquisition.
//!
//! The times are calibrated on this machine by running a little of the real work: one
//! virtual-platform trial, one training epoch on a small synthetic data set (with each loss),
//! and one NSGA-II evaluation of a small population through untrained surrogates of the
//! configured size. Each is scaled by the count the run will do; together they take well under
//! a second. They are estimates: training stops early when the validation loss stalls, so its
//! figure is an upper bound (every epoch run), and the optimiser's own bookkeeping is not
//! counted.

use crate::config::RunConfig;
use crate::events::{Ctx, Event};
use ftfof_core::{Baseline, BaselineKind};
use ftfof_model::features::N_FEATURES;
use ftfof_model::io::ModelManifest;
use ftfof_model::surrogate::Surrogate;
use ftfof_model::train::{
    Dataset, LossKind, NanPolicy, Normalisation, TrainConfig, Trainer, training_memory_bytes,
};
use ftfof_model::{Gru, adam::AdamConfig};
use ftfof_moo::{Evaluation, Matrix, Problem};
use ftfof_optimize::{FtfofProblem, SurrogateForces};
use ftfof_platform::{PlatformParams, RobotInfo, TrialSpec, record_trial};
use ftfof_profile::Profile;
use miette::{IntoDiagnostic, Result, miette};
use std::time::Instant;

/// Threads a study run gives training and NSGA-II (run.rs passes `threads: 2` to both).
const RUN_THREADS: usize = 2;

/// Most series of the synthetic calibration data set (about one 32-series mini-batch after the
/// 15 % validation split): enough to time a mini-batch, few enough to stay fast at any batch
/// size.
const CAL_SERIES: usize = 40;

/// Floating-point operations one calibration measurement may spend (a few tenths of a second):
/// a large H gets fewer calibration series and rows, so the calibration stays quick however
/// big the model.
const CAL_FLOPS: f64 = 4e8;

/// Longest series the training calibration runs; longer grids are scaled from it (the GRU part
/// linearly, DILATE's (T + 2)² matrices quadratically).
const CAL_STEPS: usize = 100;

/// Most individuals one calibration evaluation runs; larger populations scale linearly.
const CAL_ROWS: usize = 64;

/// What a run will cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Acquisition of the climbable set on the virtual platform, s.
    pub acquire_s: f64,
    /// Training of every model, every epoch run (an upper bound: early stopping ends it
    /// sooner), s.
    pub train_s: f64,
    /// NSGA-II: the initial population and every generation, s.
    pub optimize_s: f64,
    /// Models trained (2 DILATE per ensemble member, and 2 MSE with the comparison pair).
    pub models: usize,
    /// Peak memory of training the largest model, bytes.
    pub train_memory_bytes: u64,
    /// What the system can still give (`MemAvailable`), bytes; `None` where unknown.
    pub available_memory_bytes: Option<u64>,
    /// Time the calibration itself took, s.
    pub calibration_s: f64,
}

impl Estimate {
    /// The three stages together, s.
    pub fn total_s(&self) -> f64 {
        self.acquire_s + self.train_s + self.optimize_s
    }
}

/// Peak training memory of the run's largest model (a DILATE one), bytes: models are trained
/// one at a time, so this is the run's peak whatever the ensemble size.
fn train_memory(cfg: &RunConfig, profile: &Profile) -> u64 {
    training_memory_bytes(
        cfg.sample_n,
        profile.samples,
        N_FEATURES,
        cfg.hidden,
        cfg.batch,
        RUN_THREADS,
        true,
    )
}

/// Refuses a run whose training would not fit in the memory available now.
fn check_memory(cfg: &RunConfig, profile: &Profile, need: u64, avail: Option<u64>) -> Result<()> {
    match avail {
        Some(avail) if need > avail => Err(miette!(
            help = "lower [sample] n (fewer trials), the profile's [trajectory] samples (a shorter grid: DILATE keeps (steps + 2)² matrices per thread) or [train] hidden / batch in the study file",
            "training on {} trials × {} steps (H = {}, batch {}) needs about {} of memory, but only {} is available; refusing before the first stage",
            cfg.sample_n,
            profile.samples,
            cfg.hidden,
            cfg.batch,
            human_bytes(need),
            human_bytes(avail)
        )),
        _ => Ok(()),
    }
}

/// A deterministic pseudo-random value in [0, 1) for calibration inputs (their values do not
/// change the cost).
fn unit(i: usize) -> f64 {
    let x = (i as u64 ^ 0x9e37_79b9_7f4a_7c15).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    ((x ^ (x >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// Seconds of one virtual-platform trial (simulation and the recording's files) of a
/// polynomial swing of the profile's duration.
fn time_trial(cfg: &RunConfig, profile: &Profile) -> Result<f64> {
    let params = PlatformParams::from_profile(profile, &cfg.surface).into_diagnostic()?;
    let b = Baseline::new(
        BaselineKind::Polynomial,
        profile.start,
        profile.landing,
        profile.limits.position_m[1],
        profile.durations.total(),
    )
    .into_diagnostic()?;
    let spec = TrialSpec::baseline("estimate", b);
    let robot = RobotInfo::from_profile(profile);
    fastest_of(3, || {
        let rec = record_trial(&spec, &params, &robot, cfg.seed).into_diagnostic()?;
        rec.to_files().into_diagnostic()?;
        Ok(())
    })
}

/// The shortest of `n` timings of `f`, s: the first run pays for page faults and workspace
/// allocation that the real stage pays once, and a busy machine only ever adds time.
fn fastest_of(n: usize, mut f: impl FnMut() -> Result<()>) -> Result<f64> {
    let mut best = f64::INFINITY;
    for _ in 0..n.max(1) {
        let t0 = Instant::now();
        f()?;
        best = best.min(t0.elapsed().as_secs_f64());
    }
    Ok(best)
}

/// Floating-point operations of one GRU step (the three gates' two matrix products) of one
/// series, forward only.
fn gru_step_flops(hidden: usize) -> f64 {
    let h = hidden as f64;
    2.0 * 3.0 * h * (h + N_FEATURES as f64)
}

/// Seconds of one training epoch per series on `steps`-step series with `loss`.
fn time_epoch_per_series(cfg: &RunConfig, steps: usize, loss: LossKind) -> Result<f64> {
    // Forward and backward are about three forward passes.
    let per_series = 3.0 * gru_step_flops(cfg.hidden) * steps as f64;
    let n = ((CAL_FLOPS / per_series) as usize).clamp(4, CAL_SERIES);
    let inputs: Vec<f32> = (0..n * steps * N_FEATURES)
        .map(|i| unit(i) as f32)
        .collect();
    let targets: Vec<f32> = (0..n * steps).map(|i| unit(i + 7) as f32).collect();
    let data = Dataset::new(inputs, targets, n, steps, N_FEATURES).into_diagnostic()?;
    // The learning rate and clipping of the run do not change an epoch's cost; PyTorch's
    // defaults keep the synthetic fit from diverging (which would end the epoch early and
    // under-estimate it).
    let config = TrainConfig {
        hidden_size: cfg.hidden,
        loss,
        adam: AdamConfig::default(),
        batch_size: cfg.batch,
        max_epochs: 2,
        patience: 2,
        seed: cfg.seed,
        nan_policy: NanPolicy::Stop,
        threads: RUN_THREADS,
        ..TrainConfig::default()
    };
    let mut trainer = Trainer::new(&data, config).into_diagnostic()?;
    let epoch = fastest_of(2, || {
        trainer
            .run_epoch(&mut ())
            .map(|_| ())
            .map_err(|e| miette!("calibrating the training estimate: {e}"))
    })?;
    Ok(epoch / n as f64)
}

/// Seconds of one NSGA-II evaluation of `rows` individuals (decode, constraints and both
/// surrogates' forward passes), with untrained models of the configured size.
fn time_evaluation(cfg: &RunConfig, profile: &Profile, rows: usize) -> Result<f64> {
    let steps = profile.samples;
    let surrogate = |target: &str, seed: u64| -> Result<Surrogate> {
        let gru = Gru::init(N_FEATURES, cfg.hidden, seed).into_diagnostic()?;
        let manifest = ModelManifest::for_trajectory_features(
            target,
            cfg.hidden,
            steps,
            Normalisation::identity(N_FEATURES),
            LossKind::Mse,
        );
        Surrogate::new(&gru, manifest).into_diagnostic()
    };
    // Every ensemble member runs its own forward pass on every individual.
    let k = cfg.ensemble.max(1) as u64;
    let mut forces = SurrogateForces::ensemble(
        (0..k)
            .map(|m| surrogate("detachment", 2 * m + 1))
            .collect::<Result<_>>()?,
        (0..k)
            .map(|m| surrogate("prepressure", 2 * m + 2))
            .collect::<Result<_>>()?,
        steps,
        RUN_THREADS,
    )
    .into_diagnostic()?;
    // The body model's forward pass too when the profile's objectives need it.
    if crate::train::needs_body_model(profile) {
        forces = forces
            .with_body(
                (0..k)
                    .map(|m| surrogate("body", 2 * k + m + 1))
                    .collect::<Result<_>>()?,
                steps,
            )
            .into_diagnostic()?;
    }
    let problem = FtfofProblem::new(profile, &forces)
        .into_diagnostic()?
        .with_threads(RUN_THREADS);
    let nv = problem.n_var();
    let x = Matrix::new(rows, nv, (0..rows * nv).map(unit).collect()).into_diagnostic()?;
    let mut out = Evaluation::for_problem(&problem, rows);
    fastest_of(2, || {
        problem
            .evaluate(&x, &mut out)
            .map_err(|e| miette!("calibrating the NSGA-II estimate: {e}"))
    })
}

/// Calibrates and computes the estimate of a run with `cfg` on `profile`.
pub fn estimate(cfg: &RunConfig, profile: &Profile) -> Result<Estimate> {
    let t0 = Instant::now();
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);

    // Acquisition: trials spread over every core (the pipeline's `threads: None`).
    let trial_s = time_trial(cfg, profile)?;
    let acquire_s = trial_s * cfg.sample_n.div_ceil(threads) as f64;

    // Training: per series and epoch, the GRU's part (what MSE costs) grows linearly with the
    // grid, DILATE's extra part quadratically.
    let steps = profile.samples;
    let cal_steps = steps.min(CAL_STEPS);
    let mse = time_epoch_per_series(cfg, cal_steps, LossKind::Mse)?;
    let dilate = time_epoch_per_series(
        cfg,
        cal_steps,
        LossKind::Dilate {
            alpha: cfg.alpha,
            gamma: cfg.gamma,
        },
    )?;
    let r = steps as f64 / cal_steps as f64;
    let per_series_mse = mse * r;
    let per_series_dilate = per_series_mse + (dilate - mse).max(0.0) * r * r;
    let epoch_mse = per_series_mse * cfg.sample_n as f64;
    let epoch_dilate = per_series_dilate * cfg.sample_n as f64;
    // The DILATE pair has `ensemble` members per target, the MSE pair one; models are trained
    // one after the other.
    let targets = if crate::train::needs_body_model(profile) {
        3
    } else {
        2
    };
    let dilate_models = targets * cfg.ensemble.max(1);
    let mse_models = if cfg.mse_comparison { 2 } else { 0 };
    let models = dilate_models + mse_models;
    let train_s =
        cfg.epochs as f64 * (dilate_models as f64 * epoch_dilate + mse_models as f64 * epoch_mse);

    // NSGA-II: the initial population and one offspring population per generation.
    let per_row =
        targets as f64 * cfg.ensemble.max(1) as f64 * gru_step_flops(cfg.hidden) * steps as f64;
    let rows = cfg
        .population
        .min(((CAL_FLOPS / per_row) as usize).clamp(1, CAL_ROWS))
        .max(1);
    let eval_s = time_evaluation(cfg, profile, rows)?;
    let optimize_s =
        eval_s * (cfg.population as f64 / rows as f64) * (cfg.generations as f64 + 1.0);

    Ok(Estimate {
        acquire_s,
        train_s,
        optimize_s,
        models,
        train_memory_bytes: train_memory(cfg, profile),
        available_memory_bytes: available_memory_bytes(),
        calibration_s: t0.elapsed().as_secs_f64(),
    })
}

/// "about 40 s" / "under 1 s": a duration in the estimate's table.
fn about(s: f64) -> String {
    if s < 1.0 {
        "under 1 s".into()
    } else {
        format!("about {}", human_duration(s))
    }
}

/// The announcement printed before the first stage.
pub fn render(cfg: &RunConfig, profile: &Profile, e: &Estimate) -> String {
    let mem = match e.available_memory_bytes {
        Some(a) => format!(
            "{} of memory ({} available)",
            human_bytes(e.train_memory_bytes),
            human_bytes(a)
        ),
        None => format!("{} of memory", human_bytes(e.train_memory_bytes)),
    };
    let mut s = format!(
        "== estimate (calibrated on this machine in {:.1} s)\n",
        e.calibration_s
    );
    s += &format!(
        "   acquire   {} trials on the virtual platform: {}\n",
        cfg.sample_n,
        about(e.acquire_s)
    );
    s += &format!(
        "   train     {} models, at most {} epochs each on {} × {} steps: at most {} (early stopping usually ends sooner); needs about {mem}\n",
        e.models,
        cfg.epochs,
        cfg.sample_n,
        profile.samples,
        about(e.train_s).replace("about ", "")
    );
    s += &format!(
        "   optimize  NSGA-II {} × {}: {}\n",
        cfg.population,
        cfg.generations,
        about(e.optimize_s)
    );
    s += &format!(
        "   in all    {} for these stages; stages already done are skipped",
        about(e.total_s()).replace("about ", "at most about ")
    );
    s
}

/// Refuses up front a run whose training would not fit in memory, then announces the estimate
/// (a message and one `estimate` event; skipped when no one reads it, see
/// [`crate::StudyEvents::wants_estimate`]). Called by a study run after its settings are
/// checked and before the first stage.
pub fn announce(ctx: &Ctx<'_>, cfg: &RunConfig, profile: &Profile) -> Result<()> {
    // The memory check comes first: calibrating a model too large for memory would itself
    // exhaust it.
    check_memory(
        cfg,
        profile,
        train_memory(cfg, profile),
        available_memory_bytes(),
    )?;
    if !ctx.events.wants_estimate() {
        // No one reads the times: skip the calibration.
        return Ok(());
    }
    let e = match estimate(cfg, profile) {
        Ok(e) => e,
        Err(err) => {
            // The calibration runs the stages' own code on the profile; when it fails, the
            // stage that needs it reports the problem with its full context, so the estimate is
            // announced as missing rather than stopping the run here.
            ctx.events.event(&Event::Estimate(
                serde_json::json!({"error": err.to_string()}),
            ));
            ctx.say(format!("== estimate: not available ({err})"));
            return Ok(());
        }
    };
    ctx.events.event(&Event::Estimate(serde_json::json!({
        "acquire_s": e.acquire_s,
        "train_s_max": e.train_s,
        "optimize_s": e.optimize_s,
        "total_s_max": e.total_s(),
        "models": e.models,
        "train_memory_bytes": e.train_memory_bytes,
        "available_memory_bytes": e.available_memory_bytes,
    })));
    let mut text = render(cfg, profile, &e);
    if e.total_s() > ANNOUNCE_AFTER_S {
        text.push_str(
            "\n   (Ctrl-C stops with a checkpoint; rerunning `ftfof run` continues where it stopped)",
        );
    }
    ctx.say(text);
    Ok(())
}

/// Runs longer than this are announced with an estimate before (or, when the estimate comes
/// from timing the first unit of work, right after) they start.
pub const ANNOUNCE_AFTER_S: f64 = 120.0;

/// "12 min", "3.4 h": a duration for an announcement.
pub fn human_duration(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// "1.5 GiB": a byte count for a message.
pub fn human_bytes(b: u64) -> String {
    let b = b as f64;
    if b >= (1u64 << 40) as f64 {
        format!("{:.1} TiB", b / (1u64 << 40) as f64)
    } else if b >= (1u64 << 30) as f64 {
        format!("{:.1} GiB", b / (1u64 << 30) as f64)
    } else {
        format!("{:.0} MiB", (b / (1u64 << 20) as f64).max(1.0))
    }
}

/// The memory the system can still give this process (`MemAvailable` of `/proc/meminfo`), or
/// `None` where it cannot be read (other systems: no check).
pub fn available_memory_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `ftfof run --quick`'s settings, through serde so that fields added to `RunConfig` with a
    /// default do not break this test.
    fn quick_config(profile: &Profile) -> RunConfig {
        serde_json::from_value(serde_json::json!({
            "profile": "mst-m3f",
            "seed": 1,
            "quick": true,
            "sample_n": 200,
            "surface": "painted",
            "hidden": 16,
            "epochs": 30,
            "patience": 10,
            "lr": 1e-3,
            "batch": 32,
            "alpha": 0.5,
            "gamma": 0.01,
            "clip": null,
            "mse_comparison": true,
            "population": profile.optimizer.population.min(40),
            "generations": 30,
            "lift_m": null,
            "rate_hz": 1000.0,
        }))
        .unwrap()
    }

    #[test]
    fn the_estimate_scales_with_the_settings_and_calibrates_quickly() {
        let profile = crate::profile::load_profile("mst-m3f").unwrap();
        let cfg = quick_config(&profile);
        let e = estimate(&cfg, &profile).unwrap();
        assert!(
            e.acquire_s > 0.0 && e.train_s > 0.0 && e.optimize_s > 0.0,
            "{e:?}"
        );
        assert_eq!(e.models, 4);
        assert!(
            e.calibration_s < 10.0,
            "calibration took {} s",
            e.calibration_s
        );
        // Ten times the generations: about ten times the NSGA-II time (timing noise aside).
        let long = RunConfig {
            generations: 300,
            epochs: 300,
            ..cfg.clone()
        };
        let l = estimate(&long, &profile).unwrap();
        assert!(l.optimize_s > 3.0 * e.optimize_s, "{l:?} vs {e:?}");
        assert!(l.train_s > 3.0 * e.train_s, "{l:?} vs {e:?}");
        let three = RunConfig {
            ensemble: 3,
            ..cfg.clone()
        };
        assert_eq!(estimate(&three, &profile).unwrap().models, 8);
        let text = render(&cfg, &profile, &e);
        assert!(text.contains("acquire   200 trials"), "{text}");
        assert!(text.contains("NSGA-II"), "{text}");
        assert!(text.contains("at most 30 epochs"), "{text}");
    }

    #[test]
    fn a_failing_calibration_is_announced_and_left_to_the_stage() {
        let profile = crate::profile::load_profile("mst-m3f").unwrap();
        let cfg = RunConfig {
            surface: "no-such-surface".into(),
            ..quick_config(&profile)
        };
        let e = estimate(&cfg, &profile).unwrap_err();
        assert!(format!("{e}").contains("no-such-surface"), "{e}");
        assert!(announce(&Ctx::silent(), &cfg, &profile).is_ok());
    }

    #[test]
    fn training_beyond_the_available_memory_is_refused_with_what_to_change() {
        let profile = crate::profile::load_profile("mst-m3f").unwrap();
        let cfg = quick_config(&profile);
        let need = train_memory(&cfg, &profile);
        assert!(check_memory(&cfg, &profile, need, Some(need)).is_ok());
        assert!(check_memory(&cfg, &profile, need, None).is_ok());
        let e = check_memory(&cfg, &profile, need, Some(need / 2)).unwrap_err();
        let msg = format!("{e:?}");
        assert!(msg.contains("training on 200 trials × 100 steps"), "{msg}");
        assert!(msg.contains("refusing before the first stage"), "{msg}");
        assert!(msg.contains("[sample] n"), "{msg}");
    }

    #[test]
    fn durations_and_sizes_read_naturally() {
        assert_eq!(human_duration(50.0), "50 s");
        assert_eq!(human_duration(720.0), "12 min");
        assert_eq!(human_duration(3.0 * 3600.0), "3.0 h");
        assert_eq!(human_bytes(3 << 30), "3.0 GiB");
        assert_eq!(human_bytes(5 << 20), "5 MiB");
        assert_eq!(human_bytes(2 << 40), "2.0 TiB");
    }
}
