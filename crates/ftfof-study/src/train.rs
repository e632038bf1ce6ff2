//! The train stage (`ftfof train`): the F_d, F_p (and body) surrogate models (GRU + DILATE or
//! MSE) from a data set, into a models folder.

use crate::estimate::{ANNOUNCE_AFTER_S, available_memory_bytes, human_bytes, human_duration};
use crate::events::{Ctx, Event, Progress};
use crate::say;
use ftfof_model::coverage::TrainingCurves;
use ftfof_model::features::FEATURE_NAMES;
use ftfof_model::folder::{
    EnsembleFile, TrainSummary, dataset_hash, member_stem, train_summary_file_name,
};
use ftfof_model::io::save_model;
use ftfof_model::train::{
    Checkpoint, Control, Dataset, EpochRecord, LossKind, NanPolicy, TrainConfig, TrainObserver,
    Trainer, write_loss_csv,
};
use ftfof_platform::{FlagPolicy, ImportOptions, Target as SeriesTarget, import_dataset};
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use std::path::{Path, PathBuf};

/// Which model to train.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum TrainTarget {
    /// F_d, the detachment force (written as fd.safetensors).
    Detachment,
    /// F_p, the pre-pressure (written as fp.safetensors).
    Prepressure,
    /// Both F_d and F_p, one after the other.
    Both,
    /// The body-acceleration envelope |a_body| (written as fb.safetensors), trained on the
    /// recordings that have an imu.csv (the others are skipped with a count).
    Body,
    /// F_d, F_p and the body acceleration.
    All,
}

impl TrainTarget {
    /// Whether this choice trains the model `which` (Detachment, Prepressure or Body).
    fn includes(self, which: TrainTarget) -> bool {
        self == which
            || match self {
                TrainTarget::Both => {
                    matches!(which, TrainTarget::Detachment | TrainTarget::Prepressure)
                }
                TrainTarget::All => true,
                _ => false,
            }
    }
}

/// Whether a profile's objectives need the body-acceleration model (f_b1 or f_b2).
pub fn needs_body_model(profile: &ftfof_profile::Profile) -> bool {
    profile.objectives.iter().any(|o| o.needs_body())
}

/// The profile's objective codes that need the body-acceleration model, for messages.
pub fn body_codes(profile: &ftfof_profile::Profile) -> String {
    profile
        .objectives
        .iter()
        .filter(|o| o.needs_body())
        .map(|o| o.code())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The models a profile's study trains: F_d and F_p, and the body model when its objectives
/// need it (so the paper's study trains and writes what it always did).
pub fn study_target(profile: &ftfof_profile::Profile) -> TrainTarget {
    if needs_body_model(profile) {
        TrainTarget::All
    } else {
        TrainTarget::Both
    }
}

/// The loss function.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Loss {
    /// DILATE: α·soft-DTW + (1 − α)·TDI (the paper's).
    Dilate,
    /// Mean squared error (the paper's comparison).
    Mse,
}

/// The settings of a training (`ftfof train`, the study's train stage).
#[derive(Debug, Clone, PartialEq)]
pub struct TrainSettings {
    /// The data set folder (written by `ftfof acquire`, or real recordings); repeat it to train on
    /// several folders at once (trial ids must be unique across them).
    pub data: Vec<PathBuf>,
    /// Which model(s) to train.
    pub target: TrainTarget,
    /// Loss.
    pub loss: Loss,
    /// Hidden size H.
    pub hidden: usize,
    /// Maximum epochs.
    pub epochs: usize,
    /// Early stopping patience (epochs without a validation improvement).
    pub patience: usize,
    /// Adam learning rate.
    pub lr: f64,
    /// Mini-batch size.
    pub batch: usize,
    /// DILATE shape weight α.
    pub alpha: f64,
    /// DILATE smoothing γ.
    pub gamma: f64,
    /// Clip the global gradient norm to this value.
    pub clip: Option<f64>,
    /// On NaN/Inf: roll back to the last good weights (halving the learning rate) up to this many
    /// times, instead of stopping.
    pub rollbacks: Option<usize>,
    /// Seed (split, initial weights, shuffling).
    pub seed: u64,
    /// Threads: the models (targets and ensemble members) train concurrently, one thread each
    /// while there are at least as many models, the rest go to DILATE (the models do not depend
    /// on it).
    pub threads: usize,
    /// Skip trials that fail validation (they are listed) instead of refusing the data set.
    pub skip_bad: bool,
    /// Output folder for the models (fd/fp .safetensors + .json, loss CSV, checkpoints).
    pub out: PathBuf,
    /// Continue from the checkpoint in --out (same data; --epochs may be raised).
    pub resume: bool,
    /// Train an ensemble of K models per target: member 0 is the plain model (fd.safetensors),
    /// members 1..K-1 (fd.m1.safetensors, ...) use seed + k and a bootstrap resample of the same
    /// training split. `ftfof optimize` then scores mean + kappa * spread over the members.
    pub ensemble: usize,
    /// Start every member from the weights (and normalisation) of the same member in this models
    /// folder instead of random weights (closed-loop refinement retrains this way).
    pub warm_start: Option<PathBuf>,
}

struct Observer<'a> {
    ctx: &'a Ctx<'a>,
    pb: Box<dyn Progress + 'a>,
    checkpoint: &'a Path,
    loss_csv: &'a Path,
    error: Option<String>,
    /// For the estimate announced after the first epoch.
    name: &'a str,
    max_epochs: usize,
    started: std::time::Instant,
    announced: bool,
}

impl TrainObserver for Observer<'_> {
    fn on_batch(&mut self, _epoch: usize, batch: usize, n_batches: usize, _loss: f64) {
        self.pb.set_length(n_batches as u64);
        self.pb.set_position(batch as u64 + 1);
    }

    fn on_epoch(&mut self, record: &EpochRecord, trainer: &Trainer) -> Control {
        self.pb.set_prefix(format!(
            "epoch {} train {:.5} val {:.5} best {:.5}",
            record.epoch, record.train_loss, record.val_loss, record.best_val_loss
        ));
        // The first epoch's time gives the estimate of the whole run; announced when long.
        if !self.announced {
            self.announced = true;
            let per_epoch = self.started.elapsed().as_secs_f64();
            let left = self.max_epochs.saturating_sub(record.epoch) as f64 * per_epoch;
            if left > ANNOUNCE_AFTER_S {
                say!(
                    self.ctx,
                    "{}: one epoch takes {per_epoch:.1} s; up to {} more epochs ≈ {} (early stopping usually ends sooner; Ctrl-C writes a checkpoint)",
                    self.name,
                    self.max_epochs.saturating_sub(record.epoch),
                    human_duration(left)
                );
            }
        }
        // A checkpoint and the loss curve after every epoch, so an interrupted run loses at most one.
        let saved = trainer
            .checkpoint()
            .save(self.checkpoint)
            .and_then(|_| write_loss_csv(self.loss_csv, trainer.records()));
        match saved {
            Ok(()) if self.ctx.cancelled() => Control::Stop,
            Ok(()) => Control::Continue,
            Err(e) => {
                self.error = Some(format!("cannot save the checkpoint: {e}"));
                Control::Stop
            }
        }
    }
}

/// The trials a surrogate is trained on, and the trajectories that failed on the platform.
pub struct TrainingSet {
    /// Every usable trial except the baseline runs.
    pub data: ftfof_platform::Dataset,
    /// Commanded foot paths (x, z on the profile's grid) of the well-formed recordings that gave
    /// no valid force measurement (did not detach, photo switch not fired, foot low when the
    /// plate arrived): (trial id, path). The failure guard keeps the optimiser away from them.
    pub failed: Vec<(String, Vec<[f64; 2]>)>,
    /// Trials of the climbable set left out of the models' data by the flag policy: (trial id,
    /// its flags), in folder order.
    pub excluded: Vec<(String, Vec<&'static str>)>,
}

impl TrainingSet {
    /// Writes [`EXCLUDED_TRIALS_FILE`] into `out` (`trial,flags`, flags joined by `;`) when a
    /// trial was excluded, prints one line with the count per flag and that file (instead of a
    /// line per trial: an MST-Q study excludes a few hundred), and one
    /// `excluded_trials` event with the whole list. Returns the file written, if any.
    pub fn record_exclusions(&self, ctx: &Ctx<'_>, out: &Path) -> Result<Option<PathBuf>> {
        if self.excluded.is_empty() {
            return Ok(None);
        }
        let mut csv = String::from("trial,flags\n");
        let mut counts: std::collections::BTreeMap<&str, usize> = Default::default();
        for (id, flags) in &self.excluded {
            csv.push_str(&format!("{id},{}\n", flags.join(";")));
            for f in flags {
                *counts.entry(f).or_default() += 1;
            }
        }
        let path = out.join(EXCLUDED_TRIALS_FILE);
        crate::output::write_atomic(&path, csv.as_bytes())?;
        let per_flag = counts
            .iter()
            .map(|(f, n)| format!("{n} {f}"))
            .collect::<Vec<_>>()
            .join(", ");
        say!(
            ctx,
            "excluded {} flagged trial(s) from the models' data ({per_flag}; a trial can carry \
             several flags); listed in {}",
            self.excluded.len(),
            path.display()
        );
        let trials: Vec<serde_json::Value> = self
            .excluded
            .iter()
            .map(|(id, flags)| serde_json::json!({"trial": id, "flags": flags}))
            .collect();
        ctx.events.event(&Event::ExcludedTrials(serde_json::json!({
            "count": self.excluded.len(), "per_flag": counts, "file": path, "trials": trials
        })));
        Ok(Some(path))
    }
}

/// The commanded path of a failed trial on the profile's grid, when its metadata defines the
/// curve analytically.
fn failed_path(dir: &Path, samples: usize) -> Option<Vec<[f64; 2]>> {
    let meta = ftfof_platform::read_meta(&dir.join("meta.json")).ok()?;
    let curve = ftfof_platform::curve_of(&meta).ok()??;
    let mut s = ftfof_core::Samples::default();
    curve.sample_into(samples, &mut s).ok()?;
    Some(s.position.iter().map(|p| [p.x, p.z]).collect())
}

/// Imports the data set folders of `data` (with the profile's grid) and keeps the trials a
/// surrogate is trained on: every usable trial except the baseline runs. Refuses duplicate trial
/// ids across folders and fewer than 2 trials.
pub fn load_training_set(
    ctx: &Ctx<'_>,
    data: &[PathBuf],
    profile: &ftfof_profile::Profile,
    skip_bad: bool,
) -> Result<TrainingSet> {
    let opts = ImportOptions::for_profile(profile, skip_bad, FlagPolicy::ExcludeInvalid);
    let mut all = ftfof_platform::Dataset {
        n_steps: profile.samples,
        trials: Vec::new(),
    };
    let mut seen = std::collections::HashMap::new();
    let mut failed = Vec::new();
    let mut excluded = Vec::new();
    for dir in data {
        let report = match import_dataset(dir, &opts) {
            Ok(r) => r,
            // A folder of failed trials only (a refinement round where nothing detached) still
            // teaches the failure guard; the others must leave at least 2 trials (checked below).
            Err(ftfof_platform::ImportError::Empty {
                skipped,
                excluded_flagged,
            }) if skipped.is_empty() || skip_bad => ftfof_platform::ImportReport {
                dataset: ftfof_platform::Dataset {
                    n_steps: profile.samples,
                    trials: Vec::new(),
                },
                skipped,
                excluded_flagged,
                warnings: Vec::new(),
            },
            Err(e) => {
                return Err(miette!(
                    help = "check the data set with `ftfof import DIR`; --skip-bad trains on the good trials",
                    "{e}"
                ));
            }
        };
        for (id, flags) in &report.excluded_flagged {
            if id.starts_with(ftfof_platform::BASELINE_TRIAL_PREFIX) {
                continue;
            }
            excluded.push((id.clone(), flags.clone()));
            if let Some(path) = failed_path(&dir.join(id), profile.samples) {
                failed.push((id.clone(), path));
            }
        }
        for s in &report.skipped {
            say!(ctx, "skipped bad trial {}:", s.dir.display());
            for pr in &s.problems {
                say!(ctx, "    {pr}");
            }
        }
        // Keep only the trials of the climbable set: baseline runs are for the comparison.
        for t in report.dataset.trials {
            if t.id.starts_with(ftfof_platform::BASELINE_TRIAL_PREFIX) {
                continue;
            }
            if let Some(first) = seen.insert(t.id.clone(), dir.clone()) {
                return Err(miette!(
                    "trial id `{}` is in both {} and {}; ids must be unique across --data folders",
                    t.id,
                    first.display(),
                    dir.display()
                ));
            }
            all.trials.push(t);
        }
    }
    if all.trials.len() < 2 {
        return Err(miette!(
            "{}: only {} usable trial(s); training needs at least 2",
            data.iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
            all.trials.len()
        ));
    }
    Ok(TrainingSet {
        data: all,
        failed,
        excluded,
    })
}

/// `ftfof train`: imports the data set, records the excluded trials and trains.
pub fn train(ctx: &Ctx<'_>, profile: &ftfof_profile::Profile, a: &TrainSettings) -> Result<()> {
    let set = load_training_set(ctx, &a.data, profile, a.skip_bad)?;
    std::fs::create_dir_all(&a.out)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot create {}", a.out.display()))?;
    set.record_exclusions(ctx, &a.out)?;
    train_on(ctx, a, profile, &set)
}

/// `ftfof train` on a data set already imported with [`load_training_set`] (so that `ftfof
/// run` parses the recordings once for the DILATE and the MSE pair).
pub fn train_on(
    ctx: &Ctx<'_>,
    a: &TrainSettings,
    profile: &ftfof_profile::Profile,
    set: &TrainingSet,
) -> Result<()> {
    train_many(ctx, &[a], profile, set)
}

/// Several trainings on one imported data set (the study's DILATE and MSE pairs), each into its
/// own models folder, their members sharing one pool of `runs[0].threads` threads.
///
/// Every member of every target of every run is its own job: they are independent and the
/// trainer gives the same bits for any thread count (the GRU is single-threaded, DILATE splits
/// the batch sample by sample), so the jobs share the cores (one each) instead of running one
/// after another with the GRU part on one core; pooling the runs keeps both cores busy when
/// early stopping ends one model long before another.
pub fn train_many(
    ctx: &Ctx<'_>,
    runs: &[&TrainSettings],
    profile: &ftfof_profile::Profile,
    set: &TrainingSet,
) -> Result<()> {
    let Some(first) = runs.first() else {
        return Ok(());
    };
    let dt = profile.durations.total() / (profile.samples.max(2) - 1) as f64;
    let prepared: Vec<Vec<PreparedTarget>> = runs
        .iter()
        .map(|a| prepare(ctx, a, set))
        .collect::<Result<_>>()?;
    let jobs: Vec<(usize, usize, usize)> = prepared
        .iter()
        .enumerate()
        .flat_map(|(r, targets)| {
            (0..targets.len()).flat_map(move |t| (0..runs[r].ensemble).map(move |k| (r, t, k)))
        })
        .collect();
    let budget = first.threads.max(1);
    let workers = budget.min(jobs.len()).max(1);
    let threads_per_job = (budget / workers).max(1);
    let job = |&(r, t, k): &(usize, usize, usize)| {
        train_member(ctx, runs[r], &prepared[r][t], k, threads_per_job, dt)
    };
    let results: Vec<Result<String>> = if workers == 1 {
        jobs.iter().map(job).collect()
    } else {
        let next = std::sync::atomic::AtomicUsize::new(0);
        let slots: Vec<std::sync::Mutex<Option<Result<String>>>> =
            jobs.iter().map(|_| std::sync::Mutex::new(None)).collect();
        std::thread::scope(|scope| {
            for _ in 0..workers {
                scope.spawn(|| {
                    loop {
                        let j = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(spec) = jobs.get(j) else { break };
                        let r = job(spec);
                        let failed = r.is_err();
                        *slots[j].lock().unwrap_or_else(|p| p.into_inner()) = Some(r);
                        if failed {
                            // The first failure ends the stage: no new job starts.
                            next.store(jobs.len(), std::sync::atomic::Ordering::Relaxed);
                        }
                    }
                });
            }
        });
        slots
            .into_iter()
            .filter_map(|s| s.into_inner().unwrap_or_else(|p| p.into_inner()))
            .collect()
    };
    // The first error in job order (the stage fails with it), else every target's ensemble list.
    let mut files: Vec<Vec<Vec<String>>> = prepared
        .iter()
        .map(|targets| vec![Vec::new(); targets.len()])
        .collect();
    for (res, &(r, t, _)) in results.into_iter().zip(&jobs) {
        files[r][t].push(res?);
    }
    for ((a, targets), members) in runs.iter().zip(&prepared).zip(files) {
        for (t, members) in targets.iter().zip(members) {
            EnsembleFile::new(t.name, members)
                .write(&a.out, t.stem)
                .into_diagnostic()?;
        }
    }
    Ok(())
}

/// Prepares one training: its folder's curve files and every target's data.
fn prepare(ctx: &Ctx<'_>, a: &TrainSettings, set: &TrainingSet) -> Result<Vec<PreparedTarget>> {
    let sub = &set.data;
    let inputs = sub.inputs_f32();
    std::fs::create_dir_all(&a.out).into_diagnostic()?;
    let targets: &[(TrainTarget, &str, SeriesTarget, &'static str)] = &[
        (
            TrainTarget::Detachment,
            "fd",
            SeriesTarget::Detachment,
            "detachment",
        ),
        (
            TrainTarget::Prepressure,
            "fp",
            SeriesTarget::Prepressure,
            "prepressure",
        ),
        (TrainTarget::Body, "fb", SeriesTarget::Body, "body"),
    ];
    if a.ensemble == 0 || a.ensemble > 64 {
        return Err(miette!(
            "--ensemble {}: need 1 to 64 members per target",
            a.ensemble
        ));
    }
    // The foot curves the models are trained on: the distance-to-data guard of `optimize`.
    let curves = TrainingCurves::from_features(
        &inputs,
        sub.len(),
        sub.n_steps,
        FEATURE_NAMES.len(),
        sub.trials.iter().map(|t| t.id.clone()).collect(),
    )
    .into_diagnostic()?;
    curves
        .save(&a.out.join(TRAINING_CURVES_FILE))
        .into_diagnostic()?;
    let failures_path = a.out.join(FAILURE_CURVES_FILE);
    if set.failed.is_empty() {
        // A stale file from an earlier training would describe other data.
        match std::fs::remove_file(&failures_path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(miette!("cannot remove {}: {e}", failures_path.display())),
        }
    } else {
        let mut xz = Vec::with_capacity(set.failed.len() * sub.n_steps * 2);
        for (_, path) in &set.failed {
            for p in path {
                xz.extend([p[0] as f32, p[1] as f32]);
            }
        }
        TrainingCurves::from_features(
            &xz,
            set.failed.len(),
            sub.n_steps,
            2,
            set.failed.iter().map(|(id, _)| id.clone()).collect(),
        )
        .and_then(|c| c.save(&failures_path))
        .into_diagnostic()?;
        say!(
            ctx,
            "{} trajectories gave no valid force measurement; their paths are in {} for the failure guard",
            set.failed.len(),
            failures_path.display()
        );
    }
    // The learned detachability constraint: a classifier on every trial's path, valid or not.
    // Its "failures" are the trials without a valid measurement and the valid ones whose pad
    // let go only after the commanded apex (issue 16): a foot still bonded while the swing
    // comes down drags its pad through the swing, and on the platform it lands as the plate
    // arrives — the calibrated foot's slow progressive releases made the optimiser pick such
    // trajectories, which the force models (they see the forces, not the timing) cannot tell.
    let detach_path = a.out.join(DETACH_CLASSIFIER_FILE);
    let nf = FEATURE_NAMES.len();
    let paths: Vec<Vec<[f64; 2]>> = inputs
        .chunks_exact(sub.n_steps * nf)
        .map(|trial| {
            trial
                .chunks_exact(nf)
                .map(|f| [f64::from(f[0]), f64::from(f[1])])
                .collect()
        })
        .collect();
    let late: Vec<bool> = sub.trials.iter().map(detached_after_apex).collect();
    let n_late = late.iter().filter(|&&l| l).count();
    if set.failed.is_empty() && n_late == 0 {
        match std::fs::remove_file(&detach_path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(miette!("cannot remove {}: {e}", detach_path.display())),
        }
    } else {
        let mut valid = Vec::with_capacity(paths.len());
        let mut failed: Vec<Vec<[f64; 2]>> = set.failed.iter().map(|(_, p)| p.clone()).collect();
        for (path, &l) in paths.into_iter().zip(&late) {
            if l {
                failed.push(path);
            } else {
                valid.push(path);
            }
        }
        let c = ftfof_optimize::DetachClassifier::fit(
            &valid,
            &failed,
            ftfof_optimize::detach::DEFAULT_POINTS,
        )
        .map_err(|e| miette!("detachability classifier: {e}"))?;
        crate::output::write_json(&detach_path, &c)?;
        say!(
            ctx,
            "detachability classifier on {} trajectories that detached in time and {} that did not ({} without a valid measurement, {} released only after their apex): {:.1} % right on them; {}",
            c.n_valid,
            c.n_failed,
            set.failed.len(),
            n_late,
            100.0 * c.training_accuracy,
            detach_path.display()
        );
    }
    // The body model learns from the trials with an IMU only.
    let mut body_cache: Option<(ftfof_platform::Dataset, Vec<f32>)> = None;
    let mut prepared: Vec<PreparedTarget> = Vec::new();
    for &(which, stem, series, name) in targets {
        if !a.target.includes(which) {
            continue;
        }
        let (sub, inputs) = if which == TrainTarget::Body {
            let (with, skipped) = sub.with_body();
            if with.len() < 2 {
                return Err(miette!(
                    help = "the body-acceleration model (objectives f_b1, f_b2) learns from the IMU series; record with an IMU, or leave f_b1 and f_b2 out of [objectives] priority",
                    "body: {} of the {} usable trial(s) have an imu.csv; training needs at least 2",
                    with.len(),
                    sub.len()
                ));
            }
            if skipped > 0 {
                say!(
                    ctx,
                    "body: skipped {skipped} of {} trial(s) without an imu.csv",
                    sub.len()
                );
            }
            let with_inputs = with.inputs_f32();
            let (set, inputs) = &*body_cache.insert((with, with_inputs));
            (set, inputs)
        } else {
            (sub, &inputs)
        };
        let targets = sub.targets_f32(series);
        let hash = dataset_hash(inputs, &targets);
        // A data set too large for memory is refused before training starts.
        let need = ftfof_model::train::training_memory_bytes(
            sub.len(),
            sub.n_steps,
            FEATURE_NAMES.len(),
            a.hidden,
            a.batch,
            a.threads.max(1),
            matches!(a.loss, Loss::Dilate),
        );
        if let Some(avail) = available_memory_bytes()
            && need > avail
        {
            return Err(miette!(
                help = "use fewer trials, a shorter grid ([trajectory] samples), a smaller H or --threads 1 (DILATE keeps (steps + 2)² matrices per thread)",
                "{name}: training on {} trials × {} steps (H = {}) needs about {} of memory, but only {} is available",
                sub.len(),
                sub.n_steps,
                a.hidden,
                human_bytes(need),
                human_bytes(avail)
            ));
        }
        let data = Dataset::new(
            inputs.clone(),
            targets,
            sub.len(),
            sub.n_steps,
            FEATURE_NAMES.len(),
        )
        .into_diagnostic()?;
        let warm = match &a.warm_start {
            Some(dir) => Some(ensemble_members(dir, stem)?),
            None => None,
        };
        prepared.push(PreparedTarget {
            which,
            stem,
            name,
            data,
            hash,
            n_trials: sub.len(),
            n_steps: sub.n_steps,
            warm,
        });
    }
    Ok(prepared)
}

/// One target's data, ready for its members' training.
struct PreparedTarget {
    which: TrainTarget,
    stem: &'static str,
    name: &'static str,
    data: Dataset,
    hash: String,
    n_trials: usize,
    n_steps: usize,
    warm: Option<Vec<PathBuf>>,
}

/// Trains member `k` of target `t` with `threads` DILATE workers; returns its model file name.
fn train_member(
    ctx: &Ctx<'_>,
    a: &TrainSettings,
    t: &PreparedTarget,
    k: usize,
    threads: usize,
    dt: f64,
) -> Result<String> {
    let member_stem = member_stem(t.stem, k);
    let member_name = if a.ensemble > 1 {
        format!("{} member {k}", t.name)
    } else {
        t.name.to_string()
    };
    let init = match &t.warm {
        Some(files) => {
            let file = files.get(k).ok_or_else(|| {
                    miette!(
                        help = "warm-start from a folder trained with at least as many members, or lower --ensemble",
                        "--warm-start: {} has {} member(s), --ensemble asks for {}",
                    t.name,
                        files.len(),
                        a.ensemble
                    )
                })?;
            let (model, manifest) = ftfof_model::io::load_model(file)
                .map_err(|e| miette!("--warm-start {}: {e}", file.display()))?;
            if model.hidden_size() != a.hidden || manifest.n_steps != t.n_steps {
                return Err(miette!(
                    "--warm-start {}: the model has H = {} and {} steps, this training H = {} and {} steps",
                    file.display(),
                    model.hidden_size(),
                    manifest.n_steps,
                    a.hidden,
                    t.n_steps
                ));
            }
            Some((model, manifest.normalisation))
        }
        None => None,
    };
    let config = TrainConfig {
        hidden_size: a.hidden,
        loss: match a.loss {
            Loss::Dilate => LossKind::Dilate {
                alpha: a.alpha,
                gamma: a.gamma,
            },
            Loss::Mse => LossKind::Mse,
        },
        adam: ftfof_model::adam::AdamConfig {
            lr: a.lr,
            ..Default::default()
        },
        batch_size: a.batch,
        max_epochs: a.epochs,
        patience: a.patience,
        clip_grad_norm: a.clip,
        // Member 0 is the plain model; the others differ in seed and resample, on one split.
        seed: a.seed.wrapping_add(k as u64),
        split_seed: (k > 0).then_some(a.seed),
        bootstrap_seed: (k > 0).then_some(a.seed.wrapping_add(k as u64)),
        normalisation: init.as_ref().map(|(_, n)| n.clone()),
        nan_policy: match a.rollbacks {
            Some(n) => NanPolicy::RollBack { max_rollbacks: n },
            None => NanPolicy::Stop,
        },
        threads,
        ..TrainConfig::default()
    };
    let ckpt = a.out.join(format!("{member_stem}.checkpoint.safetensors"));
    let loss_csv = a.out.join(format!("{member_stem}.loss.csv"));
    let mut trainer = if a.resume && ckpt.exists() {
        let mut ck =
            Checkpoint::load(&ckpt).map_err(|e| miette!("--resume: {}: {e}", ckpt.display()))?;
        ck.config.max_epochs = a.epochs;
        say!(ctx, "{member_name}: resuming after epoch {}", ck.epoch);
        Trainer::resume(&t.data, ck).map_err(|e| miette!("--resume: {}: {e}", ckpt.display()))?
    } else if let Some((model, _)) = &init {
        Trainer::warm_start(&t.data, config, model).into_diagnostic()?
    } else {
        Trainer::new(&t.data, config).into_diagnostic()?
    };
    let (n_train, n_val) = (trainer.split().0.len(), trainer.split().1.len());
    say!(
        ctx,
        "{member_name}: {} trials ({n_train} train{} / {n_val} validation), {} steps, H = {}{}",
        t.n_trials,
        if k > 0 { ", bootstrap resample" } else { "" },
        t.n_steps,
        a.hidden,
        if init.is_some() { ", warm start" } else { "" }
    );
    let mut obs = Observer {
        ctx,
        pb: ctx.progress(&member_name, 1),
        checkpoint: &ckpt,
        loss_csv: &loss_csv,
        error: None,
        name: &member_name,
        max_epochs: a.epochs,
        started: std::time::Instant::now(),
        announced: false,
    };
    let stop = trainer.run(&mut obs).map_err(|e| {
        miette!(
            help = "lower --lr, set --clip, or pass --rollbacks N",
            "{member_name}: {e}"
        )
    })?;
    obs.pb.finish();
    if let Some(e) = obs.error {
        return Err(miette!("{member_name}: {e}"));
    }
    if ctx.cancelled() {
        return Err(miette!(
            help = ctx.resume_help(),
            "{member_name}: interrupted after epoch {}; checkpoint written to {}",
            trainer.epoch(),
            ckpt.display()
        ));
    }
    let mut manifest = trainer.manifest(t.name, &FEATURE_NAMES);
    manifest.dataset_hash = Some(t.hash.clone());
    trainer
        .validation_metrics(dt, a.gamma)
        .into_diagnostic()?
        .insert_into(&mut manifest.metrics);
    let model_file = format!("{member_stem}.safetensors");
    let model_path = a.out.join(&model_file);
    save_model(&model_path, trainer.best_model(), &manifest).into_diagnostic()?;
    write_loss_csv(&loss_csv, trainer.records()).into_diagnostic()?;
    let summary = TrainSummary {
        target: t.name.to_string(),
        // The file name only: the summary must not depend on where the folder lives.
        model: model_file.clone(),
        trials: t.n_trials,
        train: n_train,
        validation: n_val,
        epochs: trainer.epoch(),
        stop: format!("{stop:?}"),
        best_val_loss: trainer.best_val_loss(),
        metrics: manifest.metrics.clone(),
        dataset_hash: t.hash.clone(),
    };
    summary
        .write(&a.out.join(train_summary_file_name(&member_stem)))
        .into_diagnostic()?;
    let unit = if t.which == TrainTarget::Body {
        "m/s²"
    } else {
        "N"
    };
    say!(
        ctx,
        "{member_name}: stopped after {} epochs ({stop:?}); best validation loss {:.6}; validation MSE {:.4} ({unit})², peak error {:.3} {unit}; wrote {}",
        trainer.epoch(),
        trainer.best_val_loss(),
        manifest.metrics.get("mse").copied().unwrap_or(f64::NAN),
        manifest
            .metrics
            .get("peak_error")
            .copied()
            .unwrap_or(f64::NAN),
        model_path.display()
    );
    Ok(model_file)
}

// The models folder's format (file names, ensemble lists, the data-set hash) is
// `ftfof_model::folder`'s; re-exported for the study's other stages.
pub use ftfof_model::folder::{
    DETACH_CLASSIFIER_FILE, EXCLUDED_TRIALS_FILE, FAILURE_CURVES_FILE, TRAINING_CURVES_FILE,
};

/// The member model files of `stem` in a models folder
/// ([`ftfof_model::folder::ensemble_members`]).
pub fn ensemble_members(dir: &Path, stem: &str) -> Result<Vec<PathBuf>> {
    ftfof_model::folder::ensemble_members(dir, stem).into_diagnostic()
}

/// Whether a valid trial's pad let go only after the commanded foot's apex: its photo switch
/// fired (`t_switch_s`, within a millisecond of the release) later than the highest grid
/// instant of its commanded path.
pub(crate) fn detached_after_apex(t: &ftfof_platform::DatasetTrial) -> bool {
    let apex = t
        .position_m
        .iter()
        .zip(&t.t_s)
        .fold((f64::NEG_INFINITY, 0.0), |best, (p, &ts)| {
            if p[1] > best.0 { (p[1], ts) } else { best }
        })
        .1;
    t.features.t_switch_s > apex
}

#[cfg(test)]
mod tests {
    use super::detached_after_apex;
    use ftfof_platform::{DatasetTrial, ScalarFeatures, Source, TrajectoryType};

    /// A trial whose commanded path rises to its apex at t = 0.5 s (z = sin(π t)) and whose
    /// photo switch fired at `t_switch`.
    fn trial(t_switch: f64) -> DatasetTrial {
        let t_s: Vec<f64> = (0..=100).map(|i| i as f64 / 100.0).collect();
        DatasetTrial {
            id: "t".into(),
            source: Source::Virtual,
            trajectory_type: TrajectoryType::RandomBezier,
            control_points_m: None,
            decision_m: None,
            position_m: t_s
                .iter()
                .map(|&t| [t, (std::f64::consts::PI * t).sin()])
                .collect(),
            velocity_mps: vec![[0.0, 0.0]; t_s.len()],
            fd_n: vec![0.0; t_s.len()],
            fp_n: vec![0.0; t_s.len()],
            fb_mps2: None,
            t_s,
            features: ScalarFeatures {
                max_fd_n: 0.0,
                mean_fd_n: 0.0,
                max_fp_n: 0.0,
                fd_jitter_fs7: 0.0,
                max_abs_accel_mps2: None,
                max_abs_accel_detachment_mps2: None,
                max_abs_accel_landing_mps2: None,
                t_switch_s: t_switch,
                t_plate_ready_s: t_switch + 0.15,
                min_film_bend_radius_m: None,
            },
            flags: Default::default(),
        }
    }

    #[test]
    fn a_pad_that_lets_go_after_the_apex_is_late() {
        assert!(!detached_after_apex(&trial(0.30)));
        assert!(!detached_after_apex(&trial(0.50)));
        assert!(detached_after_apex(&trial(0.51)));
        assert!(detached_after_apex(&trial(0.80)));
    }
}
