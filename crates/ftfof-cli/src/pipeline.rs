//! `ftfof run`: the paper's whole study, stage by stage, in a run folder with a manifest.
//!
//! Stages: sample → acquire → train → optimize → compare → export → report. Each stage is also
//! a subcommand; `run` calls the same code with the resolved configuration and records, in
//! `manifest.json`, a fingerprint of each stage's inputs (its settings, the profile text and the
//! fingerprints of the stages it reads) and a hash of every file it wrote. A rerun skips a stage
//! whose fingerprint and outputs are unchanged (`--force` redoes everything); a stage that was
//! interrupted is redone, and training and optimisation continue from their checkpoints.

use crate::commands::{load_profile, paper_optimum, print_profile, report_reference};
use crate::output::{set_quiet, write_atomic};
use crate::say;
use clap::Args;
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `ftfof run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Built-in profile name or path to a TOML profile (default: the study file's, else mst-m3f).
    #[arg(long)]
    pub profile: Option<String>,
    /// A first look in well under a minute: 200 trajectories, short training, a small population.
    #[arg(long)]
    pub quick: bool,
    /// A study file (TOML) overriding any stage's settings (see `ftfof run --help` and README).
    #[arg(long)]
    pub study: Option<PathBuf>,
    /// Master seed (default 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run folder (default: runs/<profile>, or runs/<profile>-quick with --quick).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A [platform] table file (e.g. `ftfof calibrate`'s CAL/platform.toml) that replaces the
    /// profile's [platform] table in acquisition (overrides the study's `[acquire] platform_file`).
    #[arg(long)]
    pub platform_file: Option<PathBuf>,
    /// Redo every stage, even those whose inputs are unchanged.
    #[arg(long)]
    pub force: bool,
    /// Only the final table (no progress bars, no stage chatter).
    #[arg(long)]
    pub quiet: bool,
    /// Machine-readable events on stdout, one JSON object per line (implies --quiet).
    #[arg(long)]
    pub json: bool,
}

/// The study file: every key optional; unknown keys are errors.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Study {
    /// Profile (built-in name or path relative to the study file).
    pub profile: Option<String>,
    /// Master seed.
    pub seed: Option<u64>,
    /// `[sample]`.
    #[serde(default)]
    pub sample: SampleStudy,
    /// `[acquire]`.
    #[serde(default)]
    pub acquire: AcquireStudy,
    /// `[train]`.
    #[serde(default)]
    pub train: TrainStudy,
    /// `[optimize]`.
    #[serde(default)]
    pub optimize: OptimizeStudy,
    /// `[compare]`.
    #[serde(default)]
    pub compare: CompareStudy,
    /// `[export]`.
    #[serde(default)]
    pub export: ExportStudy,
}

/// `[sample]` of a study file.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SampleStudy {
    /// Climbable trajectories to draw (paper: 1000).
    pub n: Option<usize>,
}

/// `[acquire]` of a study file.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AcquireStudy {
    /// Surface preset of the virtual platform (default: painted for MST-M3F, glass for MST-Q).
    pub surface: Option<String>,
    /// A [platform] table file (e.g. `ftfof calibrate`'s CAL/platform.toml) that replaces the
    /// profile's [platform] table in acquisition; a path relative to the study file.
    pub platform_file: Option<String>,
}

/// `[train]` of a study file.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrainStudy {
    /// Hidden size H (64).
    pub hidden: Option<usize>,
    /// Maximum epochs (500).
    pub epochs: Option<usize>,
    /// Early-stopping patience (30).
    pub patience: Option<usize>,
    /// Adam learning rate (1e-3).
    pub lr: Option<f64>,
    /// Mini-batch size (32).
    pub batch: Option<usize>,
    /// DILATE α (0.5).
    pub alpha: Option<f64>,
    /// DILATE γ (0.01).
    pub gamma: Option<f64>,
    /// Gradient-norm clipping.
    pub clip: Option<f64>,
    /// Also train an MSE pair for the paper's DILATE-vs-MSE comparison (true).
    pub mse_comparison: Option<bool>,
    /// Ensemble members per target (1: the paper's single pair); see `ftfof train --ensemble`.
    pub ensemble: Option<usize>,
}

/// `[optimize]` of a study file.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizeStudy {
    /// Population (the profile's; paper 200).
    pub population: Option<usize>,
    /// Generations (the profile's; paper 2000).
    pub generations: Option<usize>,
}

/// `[compare]` of a study file.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CompareStudy {
    /// Lift height of the fixed reference baselines, m (default: the profile's `[compare]
    /// reference_lift_m`, else the optimum's apex).
    pub lift_m: Option<f64>,
    /// A `[platform]` table file for the comparison only (default: the acquisition's), e.g. to
    /// read an old run's pick on a newly calibrated platform; relative to the study file.
    pub platform_file: Option<String>,
}

/// `[export]` of a study file.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ExportStudy {
    /// Controller rate, Hz (1000).
    pub rate_hz: Option<f64>,
}

/// The fully resolved configuration of a run (written into the manifest).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunConfig {
    /// Profile argument (built-in name or path).
    pub profile: String,
    /// Master seed.
    pub seed: u64,
    /// Quick mode.
    pub quick: bool,
    /// Climbable trajectories.
    pub sample_n: usize,
    /// Surface preset.
    pub surface: String,
    /// The [platform] table file of acquisition, if any (`--platform-file` or `[acquire]
    /// platform_file`).
    #[serde(default)]
    pub platform_file: Option<String>,
    /// SHA-256 of that file's content (part of the acquire stage's fingerprint, so a new
    /// table redoes acquisition).
    #[serde(default)]
    pub platform_file_sha256: Option<String>,
    /// Hidden size.
    pub hidden: usize,
    /// Maximum epochs.
    pub epochs: usize,
    /// Patience.
    pub patience: usize,
    /// Learning rate.
    pub lr: f64,
    /// Batch size.
    pub batch: usize,
    /// DILATE α.
    pub alpha: f64,
    /// DILATE γ.
    pub gamma: f64,
    /// Gradient clipping.
    pub clip: Option<f64>,
    /// Train the MSE comparison pair.
    pub mse_comparison: bool,
    /// Ensemble members per target of the DILATE models.
    #[serde(default = "one_member")]
    pub ensemble: usize,
    /// Population.
    pub population: usize,
    /// Generations.
    pub generations: usize,
    /// Lift height of the fixed reference baselines, m (None: the profile's reference lift,
    /// else the optimum's apex).
    pub lift_m: Option<f64>,
    /// The [platform] table file of the comparison when it differs from acquisition's
    /// (`[compare] platform_file`).
    #[serde(default)]
    pub compare_platform_file: Option<String>,
    /// SHA-256 of that file's content (part of the compare stage's fingerprint).
    #[serde(default)]
    pub compare_platform_file_sha256: Option<String>,
    /// Export rate, Hz.
    pub rate_hz: f64,
}

fn one_member() -> usize {
    1
}

/// One stage's record in the manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageRecord {
    /// Stage name.
    pub name: String,
    /// "done", "running" (interrupted), "failed" or "not-applicable".
    pub status: String,
    /// Fingerprint of the stage's inputs.
    pub fingerprint: String,
    /// Wall time of the last execution, s.
    pub wall_time_s: f64,
    /// Whether this invocation skipped it (inputs and outputs unchanged).
    pub skipped: bool,
    /// SHA-256 of every file the stage wrote, by path relative to the run folder.
    pub outputs: BTreeMap<String, String>,
    /// Why it failed or does not apply.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
}

/// `manifest.json` of a run folder.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunManifest {
    /// Always "ftfof".
    pub tool: String,
    /// Tool version.
    pub version: String,
    /// Git revision the tool was built from, if known.
    pub git_revision: Option<String>,
    /// Command line.
    pub argv: Vec<String>,
    /// Profile name.
    pub profile: String,
    /// SHA-256 of the profile text.
    pub profile_sha256: String,
    /// Resolved configuration.
    pub config: RunConfig,
    /// Stages, in pipeline order.
    pub stages: Vec<StageRecord>,
    /// What byte-identical outputs depend on besides the inputs, the seed and the configuration:
    /// the GRU's GEMM path on this CPU ("avx512" or "matrixmultiply"; they round differently)
    /// and the thread count of training and NSGA-II (2).
    #[serde(default)]
    pub determinism: BTreeMap<String, String>,
    /// Start of this invocation, seconds since the Unix epoch (only here, never in data files).
    pub started_unix_s: u64,
    /// Warnings about the result that are not a failed stage: today, a pick that gave no valid
    /// measurement on the platform (compare/table.json `pick_warning`), with its cause.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// Total wall time of this invocation, s.
    pub wall_time_s: f64,
}

fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Hashes every file below `rel` (a file or a folder) of the run folder, sorted by path.
fn hash_outputs(run: &Path, rel: &[&str]) -> Result<BTreeMap<String, String>> {
    let mut out = BTreeMap::new();
    let mut stack: Vec<PathBuf> = rel.iter().map(|r| run.join(r)).collect();
    while let Some(p) = stack.pop() {
        if p.is_dir() {
            for e in std::fs::read_dir(&p)
                .into_diagnostic()
                .wrap_err_with(|| format!("cannot read {}", p.display()))?
            {
                stack.push(e.into_diagnostic()?.path());
            }
        } else if p.is_file() {
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            if name.starts_with('.') && name.contains(".tmp-") {
                continue; // an atomic write in progress elsewhere, not an output
            }
            let bytes = std::fs::read(&p)
                .into_diagnostic()
                .wrap_err_with(|| format!("cannot read {}", p.display()))?;
            let key = p
                .strip_prefix(run)
                .unwrap_or(&p)
                .to_string_lossy()
                .replace('\\', "/");
            out.insert(key, sha256_hex(&bytes));
        }
    }
    Ok(out)
}

/// Removes the `.NAME.tmp-PID` files that a killed process left below `rel` of the run folder
/// (every atomic writer of the toolkit names its temporary file so). A file whose process is
/// still alive is kept; without `/proc` (not Linux) nothing is removed.
fn remove_stale_temp_files(run: &Path, rel: &[&str]) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let mut stack: Vec<PathBuf> = rel.iter().map(|r| run.join(r)).collect();
    while let Some(p) = stack.pop() {
        if p.is_dir() {
            if let Ok(rd) = std::fs::read_dir(&p) {
                stack.extend(rd.filter_map(|e| e.ok().map(|e| e.path())));
            }
            continue;
        }
        let Some(name) = p.file_name().map(|n| n.to_string_lossy().into_owned()) else {
            continue;
        };
        let pid = name
            .strip_prefix('.')
            .and_then(|n| n.rsplit_once(".tmp-"))
            .and_then(|(_, pid)| pid.parse::<u32>().ok());
        if let Some(pid) = pid
            && !Path::new(&format!("/proc/{pid}")).exists()
            && std::fs::remove_file(&p).is_ok()
        {
            tracing::info!(file = %p.display(), "removed a temporary file of a killed run");
        }
    }
}

struct Runner {
    dir: PathBuf,
    manifest: RunManifest,
    previous: BTreeMap<String, StageRecord>,
    force: bool,
    json: bool,
    record_while_running: bool,
    /// The first stage that failed (not interrupted): later stages are not run, the report is
    /// still built (it says which stage failed and why), and `run` then exits with this error.
    failure: Option<miette::Report>,
}

impl Runner {
    fn save(&self) -> Result<()> {
        let mut s = serde_json::to_string_pretty(&self.manifest).into_diagnostic()?;
        s.push('\n');
        write_atomic(&self.dir.join("manifest.json"), s.as_bytes())
    }

    fn event(&self, value: serde_json::Value) {
        if self.json {
            println!("{value}");
        }
    }

    /// Runs (or skips) one stage. `f` gets `resume = true` when the same stage was interrupted.
    ///
    /// An interrupt is returned as an error at once (the stage stays "running" and the next run
    /// continues it). Any other failure is recorded as "failed" with its message, kept in
    /// `self.failure`, and `Ok` is returned so that `run` can still build the report; every later
    /// stage except the report is then not run.
    fn stage(
        &mut self,
        name: &str,
        fingerprint: &str,
        outputs: &[&str],
        f: impl FnOnce(bool) -> Result<()>,
    ) -> Result<()> {
        if crate::interrupt::requested() {
            return Err(miette!(
                help = "rerun `ftfof run` with the same options to continue",
                "interrupted before stage `{name}`"
            ));
        }
        if self.failure.is_some() && name != "report" {
            return Ok(());
        }
        let prev = self.previous.get(name).cloned();
        if !self.force
            && let Some(p) = &prev
            && p.status == "done"
            && p.fingerprint == fingerprint
            && hash_outputs(&self.dir, outputs)? == p.outputs
        {
            say!("== {name}: inputs and outputs unchanged, skipped");
            tracing::info!(stage = name, "stage skipped: inputs and outputs unchanged");
            self.event(serde_json::json!({"event": "stage", "stage": name, "status": "skipped"}));
            self.manifest.stages.push(StageRecord {
                skipped: true,
                ..p.clone()
            });
            return self.save();
        }
        let resume = !self.force
            && prev
                .as_ref()
                .is_some_and(|p| p.status == "running" && p.fingerprint == fingerprint);
        remove_stale_temp_files(&self.dir, outputs);
        tracing::info!(stage = name, resume, fingerprint, "stage started");
        say!(
            "\n== {name}{}",
            if resume {
                " (continuing the interrupted stage)"
            } else {
                ""
            }
        );
        self.event(serde_json::json!({"event": "stage", "stage": name, "status": "started", "resume": resume}));
        self.manifest.stages.push(StageRecord {
            name: name.into(),
            status: "running".into(),
            fingerprint: fingerprint.into(),
            wall_time_s: 0.0,
            skipped: false,
            outputs: BTreeMap::new(),
            message: None,
        });
        // The running record is what lets an interrupted stage resume. The report stage reads
        // the manifest itself and is cheap to redo, so it is recorded only once it is done.
        let mut record = None;
        if self.record_while_running {
            self.save()?;
        } else {
            record = self.manifest.stages.pop();
        }
        let t = Instant::now();
        let result = f(resume);
        if let Some(r) = record {
            self.manifest.stages.push(r);
        }
        let rec = self.manifest.stages.last_mut().expect("just pushed");
        rec.wall_time_s = t.elapsed().as_secs_f64();
        match result {
            Ok(()) => {
                rec.status = "done".into();
                rec.outputs = hash_outputs(&self.dir, outputs)?;
                let wall = rec.wall_time_s;
                tracing::info!(
                    stage = name,
                    wall_time_s = wall,
                    files = rec.outputs.len(),
                    "stage done"
                );
                self.event(serde_json::json!({"event": "stage", "stage": name, "status": "done", "wall_time_s": wall}));
                self.save()
            }
            Err(e) => {
                // An interrupted stage stays "running" so that the next run continues it; a
                // failed one is "failed", with its error (and the causes) as the message.
                let interrupted = crate::interrupt::requested();
                let wall = rec.wall_time_s;
                let message = error_chain(&e);
                rec.status = if interrupted { "running" } else { "failed" }.into();
                rec.message = Some(message.clone());
                self.save()?;
                let status = if interrupted { "interrupted" } else { "failed" };
                self.event(serde_json::json!({"event": "stage", "stage": name, "status": status, "wall_time_s": wall, "error": message}));
                if interrupted {
                    return Err(e.wrap_err(format!(
                        "stage `{name}` interrupted (rerun `ftfof run` with the same options to continue)"
                    )));
                }
                let e = e.wrap_err(format!("stage `{name}` failed"));
                if self.failure.is_none() {
                    self.failure = Some(e);
                } else {
                    eprintln!("error: {e:?}");
                }
                Ok(())
            }
        }
    }
}

/// An error and its causes on one line (`outer: cause: cause`).
fn error_chain(e: &miette::Report) -> String {
    let mut parts = Vec::new();
    let mut cur: Option<&dyn std::error::Error> = Some(e.as_ref());
    while let Some(err) = cur {
        parts.push(err.to_string());
        cur = err.source();
    }
    parts.join(": ")
}

fn fingerprint(parts: &[&str]) -> String {
    let mut h = Sha256::new();
    for p in parts {
        h.update((p.len() as u64).to_le_bytes());
        h.update(p.as_bytes());
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

fn read_study(path: &Path) -> Result<Study> {
    let text = ftfof_core::limits::read_capped_to_string(
        path,
        ftfof_core::limits::MAX_TEXT_BYTES,
        "a study TOML file",
    )
    .into_diagnostic()
    .wrap_err_with(|| format!("cannot read study file {}", path.display()))?;
    toml::from_str::<Study>(&text).map_err(|e| {
        let err = ftfof_profile::ProfileError::at(
            format!("invalid study file: {}", e.message()),
            e.span(),
        );
        crate::diagnostics::ProfileDiagnostic::new(err, &path.display().to_string(), &text).into()
    })
}

fn resolve(
    a: &RunArgs,
    study: &Study,
    study_dir: Option<&Path>,
) -> Result<(RunConfig, ftfof_profile::Profile)> {
    let profile_arg = match (&a.profile, &study.profile) {
        (Some(p), _) => p.clone(),
        (None, Some(p)) => {
            // A path in a study file is relative to the study file.
            let candidate = study_dir.map(|d| d.join(p));
            match candidate {
                Some(c) if c.exists() => c.display().to_string(),
                _ => p.clone(),
            }
        }
        (None, None) => "mst-m3f".into(),
    };
    let profile = load_profile(&profile_arg)?;
    let q = a.quick;
    let t = &study.train;
    let cfg = RunConfig {
        profile: profile_arg,
        seed: a.seed.or(study.seed).unwrap_or(1),
        quick: q,
        sample_n: study.sample.n.unwrap_or(if q { 200 } else { 1000 }),
        surface: study.acquire.surface.clone().unwrap_or_else(|| {
            if profile.name == "MST-Q" {
                "glass".into()
            } else {
                "painted".into()
            }
        }),
        hidden: t.hidden.unwrap_or(if q { 32 } else { 64 }),
        epochs: t.epochs.unwrap_or(if q { 15 } else { 500 }),
        patience: t.patience.unwrap_or(if q { 5 } else { 30 }),
        lr: t.lr.unwrap_or(if q { 3e-3 } else { 1e-3 }),
        batch: t.batch.unwrap_or(32),
        alpha: t.alpha.unwrap_or(0.5),
        gamma: t.gamma.unwrap_or(0.01),
        clip: t.clip,
        mse_comparison: t.mse_comparison.unwrap_or(true),
        ensemble: t.ensemble.unwrap_or(1),
        population: study.optimize.population.unwrap_or(if q {
            40
        } else {
            profile.optimizer.population
        }),
        generations: study.optimize.generations.unwrap_or(if q {
            40
        } else {
            profile.optimizer.generations
        }),
        lift_m: study.compare.lift_m,
        rate_hz: study.export.rate_hz.unwrap_or(1000.0),
        platform_file: None,
        platform_file_sha256: None,
        compare_platform_file: None,
        compare_platform_file_sha256: None,
    };
    let platform_file = match (&a.platform_file, &study.acquire.platform_file) {
        (Some(f), _) => Some(f.clone()),
        // A path in a study file is relative to the study file.
        (None, Some(f)) => Some(
            study_dir
                .map(|d| d.join(f))
                .unwrap_or_else(|| PathBuf::from(f)),
        ),
        (None, None) => None,
    };
    let mut cfg = cfg;
    // Read and check a platform file here, so a bad table fails before the first stage.
    let checked = |f: &Path| -> Result<String> {
        let table = crate::calibrate::read_platform_file(f)?;
        let mut q = profile.clone();
        q.platform = Some(table);
        ftfof_platform::params::PlatformParams::from_profile(&q, &cfg.surface)
            .map_err(|e| miette::miette!("{}: {e}", f.display()))?;
        let bytes = std::fs::read(f)
            .into_diagnostic()
            .wrap_err_with(|| format!("cannot read {}", f.display()))?;
        Ok(sha256_hex(&bytes))
    };
    if let Some(f) = platform_file {
        cfg.platform_file_sha256 = Some(checked(&f)?);
        cfg.platform_file = Some(f.display().to_string());
    }
    if let Some(f) = &study.compare.platform_file {
        let f = study_dir
            .map(|d| d.join(f))
            .unwrap_or_else(|| PathBuf::from(f));
        cfg.compare_platform_file_sha256 = Some(checked(&f)?);
        cfg.compare_platform_file = Some(f.display().to_string());
    }
    Ok((cfg, profile))
}

/// A study setting that a stage would refuse: `[table] key` and why.
#[derive(Debug)]
struct SettingError {
    table: &'static str,
    key: &'static str,
    message: String,
}

fn setting(table: &'static str, key: &'static str, message: impl Into<String>) -> SettingError {
    SettingError {
        table,
        key,
        message: message.into(),
    }
}

/// Refuses, before the first stage runs, every setting that a later stage would refuse (so a
/// NaN learning rate or `generations = 0` is not discovered after sampling, acquisition and
/// training). The profile itself was validated when it was loaded.
fn check_settings(cfg: &RunConfig, profile: &ftfof_profile::Profile) -> Result<(), SettingError> {
    if cfg.sample_n < 10 {
        return Err(setting(
            "sample",
            "n",
            format!(
                "n = {}: the pipeline needs at least 10 trajectories (85/15 split)",
                cfg.sample_n
            ),
        ));
    }
    if cfg.hidden == 0 {
        return Err(setting("train", "hidden", "hidden = 0: need at least 1"));
    }
    if cfg.batch == 0 {
        return Err(setting("train", "batch", "batch = 0: need at least 1"));
    }
    if cfg.epochs == 0 {
        return Err(setting("train", "epochs", "epochs = 0: need at least 1"));
    }
    ftfof_model::train::TrainConfig {
        hidden_size: cfg.hidden,
        loss: ftfof_model::train::LossKind::Dilate {
            alpha: cfg.alpha,
            gamma: cfg.gamma,
        },
        adam: ftfof_model::adam::AdamConfig {
            lr: cfg.lr,
            ..Default::default()
        },
        batch_size: cfg.batch,
        max_epochs: cfg.epochs,
        patience: cfg.patience,
        clip_grad_norm: cfg.clip,
        ..Default::default()
    }
    .validate()
    .map_err(|e| {
        let key = match &e {
            ftfof_model::ModelError::InvalidArgument { what, .. } => [
                "alpha", "gamma", "lr", "clip", "patience", "epochs", "batch",
            ]
            .into_iter()
            .find(|k| what.contains(k))
            .unwrap_or(""),
            _ => "",
        };
        setting("train", key, e.to_string())
    })?;
    if !(1..=64).contains(&cfg.ensemble) {
        return Err(setting(
            "train",
            "ensemble",
            format!("ensemble = {}: need 1 to 64 members", cfg.ensemble),
        ));
    }
    // What `ftfof optimize` requires of --pop and --generations.
    if cfg.population < 4 {
        return Err(setting(
            "optimize",
            "population",
            format!("population = {}: NSGA-II needs at least 4", cfg.population),
        ));
    }
    if cfg.generations < 1 {
        return Err(setting(
            "optimize",
            "generations",
            format!("generations = {}: need at least 1", cfg.generations),
        ));
    }
    if let Err(e) = ftfof_platform::params::PlatformParams::from_profile(profile, &cfg.surface) {
        return Err(setting("acquire", "surface", e.to_string()));
    }
    if !(cfg.rate_hz.is_finite() && cfg.rate_hz > 0.0) {
        return Err(setting(
            "export",
            "rate_hz",
            format!("rate_hz = {} must be finite and > 0", cfg.rate_hz),
        ));
    }
    if let Some(l) = cfg.lift_m
        && !(l.is_finite() && l > 0.0)
    {
        return Err(setting(
            "compare",
            "lift_m",
            format!("lift_m = {l} must be finite and > 0"),
        ));
    }
    Ok(())
}

/// Byte range of `key` in table `[table]` of a study file's text (or of a dotted
/// `table.key` at the top), for pointing at the line of a refused setting.
fn study_key_span(text: &str, table: &str, key: &str) -> Option<std::ops::Range<usize>> {
    let mut current = String::new();
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let start = offset;
        offset += line.len();
        let trimmed = line.trim_start();
        let indent = line.len() - trimmed.len();
        if let Some(h) = trimmed.strip_prefix('[') {
            current = h.split(']').next().unwrap_or("").trim().to_string();
            continue;
        }
        let Some((lhs, _)) = trimmed.split_once('=') else {
            continue;
        };
        let lhs = lhs.trim();
        let dotted = format!("{table}.{key}");
        if (current == table && lhs == key) || (current.is_empty() && lhs == dotted) {
            return Some(start + indent..start + indent + lhs.len());
        }
    }
    None
}

/// The refused setting as a diagnostic: in the study file at its key's line when the study sets
/// it, else naming the `--quick` or built-in default it came from.
fn setting_diagnostic(e: &SettingError, study: Option<&Path>) -> miette::Report {
    let key = if e.key.is_empty() {
        format!("[{}]", e.table)
    } else {
        format!("[{}] {}", e.table, e.key)
    };
    if let Some(path) = study
        && let Ok(text) = std::fs::read_to_string(path)
        && let Some(span) = (!e.key.is_empty())
            .then(|| study_key_span(&text, e.table, e.key))
            .flatten()
    {
        let err = ftfof_profile::ProfileError::at(
            format!(
                "invalid setting in study file {}: {key}: {}",
                path.display(),
                e.message
            ),
            Some(span),
        );
        return crate::diagnostics::ProfileDiagnostic::new(err, &path.display().to_string(), &text)
            .into();
    }
    miette!(
        "invalid setting {key} (from the defaults{}): {}",
        study
            .map(|p| format!(" and study file {}", p.display()))
            .unwrap_or_default(),
        e.message
    )
}

fn git_revision() -> Option<String> {
    option_env!("FTFOF_GIT_REVISION")
        .map(str::to_string)
        .filter(|s| !s.is_empty())
}

/// `ftfof run`.
pub fn run(a: RunArgs) -> Result<RunOutcome> {
    let started = Instant::now();
    let study = match &a.study {
        Some(p) => read_study(p)?,
        None => Study::default(),
    };
    let (cfg, profile) = resolve(&a, &study, a.study.as_deref().and_then(Path::parent))?;
    check_settings(&cfg, &profile).map_err(|e| setting_diagnostic(&e, a.study.as_deref()))?;
    // How long the study will take and whether training fits in memory, before any stage runs
    // (and before the run folder is created).
    crate::estimate::announce(&cfg, &profile, a.quiet, a.json)?;
    let quiet = a.quiet || a.json;
    let json = a.json;
    set_quiet(quiet);
    let dir = a.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(format!(
            "{}{}",
            profile.name.to_ascii_lowercase(),
            if cfg.quick { "-quick" } else { "" }
        ))
    });
    std::fs::create_dir_all(&dir)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot create run folder {}", dir.display()))?;
    // One process per run folder, released when `run` returns (also on errors and Ctrl-C).
    let _lock = crate::lock::acquire(&dir, "run")?;
    crate::output::set_in_run(true);
    let previous: BTreeMap<String, StageRecord> = match ftfof_core::limits::read_capped_to_string(
        &dir.join("manifest.json"),
        ftfof_core::limits::MAX_TEXT_BYTES,
        "a run manifest",
    ) {
        Ok(text) => match serde_json::from_str::<RunManifest>(&text) {
            Ok(m) => m.stages.into_iter().map(|s| (s.name.clone(), s)).collect(),
            Err(e) => {
                return Err(miette!(
                    help = "it is not a run folder of this tool, or the manifest was edited; choose another --out or delete the folder",
                    "{}: unreadable manifest: {e}",
                    dir.join("manifest.json").display()
                ));
            }
        },
        Err(e) if e.is_too_large() => return Err(miette!("{e}")),
        // No manifest yet: a new run folder.
        Err(_) => BTreeMap::new(),
    };
    let profile_text = profile.source_text.clone();
    let mut runner = Runner {
        dir: dir.clone(),
        manifest: RunManifest {
            tool: "ftfof".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            git_revision: git_revision(),
            argv: std::env::args().collect(),
            profile: profile.name.clone(),
            profile_sha256: sha256_hex(profile_text.as_bytes()),
            config: cfg.clone(),
            stages: Vec::new(),
            determinism: BTreeMap::from([
                (
                    "gemm_kernel".to_string(),
                    ftfof_model::gru::gemm_kernel().to_string(),
                ),
                ("threads".to_string(), "2".to_string()),
            ]),
            warnings: Vec::new(),
            started_unix_s: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0),
            wall_time_s: 0.0,
        },
        previous,
        force: a.force,
        json: a.json,
        record_while_running: true,
        failure: None,
    };
    write_atomic(&dir.join("profile.toml"), profile_text.as_bytes())?;
    say!("== profile and foot structure constraint policy");
    if !quiet {
        print_profile(&profile);
        if let Some(opt) = paper_optimum(&profile) {
            report_reference(&profile, &opt)?;
        }
    }
    let p = cfg.profile.clone();
    let seed = cfg.seed;
    let cfg_json = |v: serde_json::Value| v.to_string();

    // sample
    let fp_sample = fingerprint(&[
        "sample",
        &profile_text,
        &cfg_json(serde_json::json!({"n": cfg.sample_n, "seed": seed})),
    ]);
    let d = dir.clone();
    let pp = p.clone();
    runner.stage("sample", &fp_sample, &["sample"], |_| {
        crate::commands::sample(crate::commands::SampleArgs {
            profile: pp,
            n: cfg.sample_n,
            seed,
            out: Some(d.join("sample")),
            max_draws: None,
        })
    })?;

    // acquire
    let fp_acquire = fingerprint(&[
        "acquire",
        &fp_sample,
        &cfg_json(
            serde_json::json!({"surface": cfg.surface, "seed": seed, "platform_file_sha256": cfg.platform_file_sha256}),
        ),
    ]);
    let (d, pp) = (dir.clone(), p.clone());
    runner.stage("acquire", &fp_acquire, &["data"], |_| {
        crate::acquire::acquire(crate::acquire::AcquireArgs {
            platform: crate::acquire::PlatformKind::Virtual,
            surface: cfg.surface.clone(),
            set: Some(d.join("sample/trajectories.csv")),
            platform_file: cfg.platform_file.as_ref().map(PathBuf::from),
            trajectories: Vec::new(),
            out: d.join("data"),
            profile: pp,
            seed,
            baselines: false,
            threads: None,
            force: true,
            quiet,
        })
    })?;

    // train (DILATE pair, and the MSE pair for the comparison)
    let train_cfg = serde_json::json!({"hidden": cfg.hidden, "epochs": cfg.epochs, "patience": cfg.patience, "lr": cfg.lr, "batch": cfg.batch, "alpha": cfg.alpha, "gamma": cfg.gamma, "clip": cfg.clip, "mse": cfg.mse_comparison, "ensemble": cfg.ensemble, "seed": seed});
    // The body-acceleration model is trained only when the profile's objectives need it (f_b1,
    // f_b2): the paper's study keeps its cost, its outputs and its fingerprint.
    let body_model = crate::train::needs_body_model(&profile);
    let fp_train = if body_model {
        fingerprint(&["train", &fp_acquire, &cfg_json(train_cfg), "body model fb"])
    } else {
        fingerprint(&["train", &fp_acquire, &cfg_json(train_cfg)])
    };
    let (d, pp) = (dir.clone(), p.clone());
    let train_outputs: &[&str] = if cfg.mse_comparison {
        &["models", "models-mse"]
    } else {
        &["models"]
    };
    runner.stage("train", &fp_train, train_outputs, |resume| {
        let args = |loss: crate::train::LossArg, out: &str| crate::train::TrainArgs {
            data: vec![d.join("data")],
            target: crate::train::TrainTarget::Both,
            profile: pp.clone(),
            loss,
            hidden: cfg.hidden,
            epochs: cfg.epochs,
            patience: cfg.patience,
            lr: cfg.lr,
            batch: cfg.batch,
            alpha: cfg.alpha,
            gamma: cfg.gamma,
            clip: cfg.clip,
            rollbacks: Some(3),
            seed,
            threads: 2,
            skip_bad: true,
            out: d.join(out),
            resume,
            ensemble: 1,
            warm_start: None,
            quiet,
        };
        // One import of the recordings for both pairs (with the profile resolved above).
        let set = crate::train::load_training_set(&[d.join("data")], &profile, true)?;
        std::fs::create_dir_all(d.join("models"))
            .into_diagnostic()
            .wrap_err_with(|| format!("cannot create {}", d.join("models").display()))?;
        set.record_exclusions(&d.join("models"), json)?;
        crate::train::train_on(
            crate::train::TrainArgs {
                ensemble: cfg.ensemble,
                target: crate::train::study_target(&profile),
                ..args(crate::train::LossArg::Dilate, "models")
            },
            &profile,
            &set,
        )?;
        if cfg.mse_comparison {
            crate::train::train_on(
                args(crate::train::LossArg::Mse, "models-mse"),
                &profile,
                &set,
            )?;
        }
        Ok(())
    })?;

    // optimize (+ RHS selection)
    let fp_opt = fingerprint(&[
        "optimize",
        &fp_train,
        &profile_text,
        &cfg_json(
            serde_json::json!({"pop": cfg.population, "gens": cfg.generations, "seed": seed}),
        ),
    ]);
    let (d, pp) = (dir.clone(), p.clone());
    runner.stage("optimize", &fp_opt, &["optimize"], |resume| {
        let ckpt_exists = d.join("optimize/checkpoint.json").exists();
        crate::optimize::optimize(crate::optimize::OptimizeArgs {
            profile: pp,
            models: Some(d.join("models")),
            fd: None,
            fp: None,
            pop: Some(cfg.population),
            generations: Some(cfg.generations),
            hv_every: 10,
            seed: Some(seed),
            threads: 2,
            initial: None,
            out: d.join("optimize"),
            resume: resume && ckpt_exists,
            checkpoint_every: 50,
            quiet,
        })
    })?;

    // compare
    let fp_cmp = fingerprint(&[
        "compare",
        &fp_opt,
        &cfg_json(
            serde_json::json!({"surface": cfg.surface, "lift": cfg.lift_m, "seed": seed,
            "platform_file_sha256": cfg.compare_platform_file_sha256}),
        ),
    ]);
    let (d, pp) = (dir.clone(), p.clone());
    runner.stage("compare", &fp_cmp, &["compare"], |_| {
        crate::compare::compare(crate::compare::CompareArgs {
            profile: pp,
            trajectory: d.join("optimize/selected.trajectory.json"),
            surface: cfg.surface.clone(),
            lift: cfg.lift_m,
            seed,
            out: d.join("compare"),
            force: true,
            quiet,
            // The comparison runs on the platform the data were acquired on, unless the study
            // names another for it.
            platform_file: cfg
                .compare_platform_file
                .as_ref()
                .or(cfg.platform_file.as_ref())
                .map(PathBuf::from),
        })
    })?;

    // export (needs a leg model for the joint space)
    let fp_export = fingerprint(&[
        "export",
        &fp_opt,
        &cfg_json(serde_json::json!({"rate": cfg.rate_hz})),
    ]);
    if profile.leg.is_some() {
        let (d, pp) = (dir.clone(), p.clone());
        let r = runner.stage("export", &fp_export, &["export"], |_| {
            crate::kinematics::export(crate::kinematics::ExportArgs {
                profile: pp,
                decision: None,
                mm: false,
                trajectory: Some(d.join("optimize/selected.trajectory.json")),
                rate: cfg.rate_hz,
                out: Some(d.join("export")),
                allow_limit_violations: false,
                allow_other_profile: false,
            })
        });
        // A failed export is a failed run (recorded, reported, non-zero exit).
        r?;
    } else {
        say!("\n== export: the profile has no [leg], so there is no joint-space export");
        runner.manifest.stages.push(StageRecord {
            name: "export".into(),
            status: "not-applicable".into(),
            fingerprint: fp_export,
            wall_time_s: 0.0,
            skipped: false,
            outputs: BTreeMap::new(),
            message: Some("the profile has no [leg] table".into()),
        });
        runner.save()?;
    }

    // report: the page of the whole run (last, so it sees every stage's outputs and the manifest;
    // built also after a failed stage, whose failure it shows at the top)
    let stage_fps: Vec<String> = runner
        .manifest
        .stages
        .iter()
        .map(|s| format!("{} {}", s.fingerprint, s.status))
        .collect();
    let mut parts: Vec<&str> = vec!["report"];
    parts.extend(stage_fps.iter().map(String::as_str));
    let fp_report = fingerprint(&parts);
    // A pick that does not detach on the platform is a result, not a failed stage, but it must
    // never reach the user unsaid: the manifest, the end of the run and the report's top say it.
    let compare_done = runner
        .manifest
        .stages
        .iter()
        .any(|s| s.name == "compare" && s.status == "done");
    let pick_warning = if compare_done {
        pick_warning_of(&dir)
    } else {
        None
    };
    runner.manifest.warnings = pick_warning.iter().cloned().collect();
    // The manifest the report reads is final but for the report's own record and time.
    runner.manifest.wall_time_s = started.elapsed().as_secs_f64();
    runner.save()?;
    runner.record_while_running = false;
    let d = dir.clone();
    runner.stage("report", &fp_report, &["report.html"], |_| {
        crate::report::report(crate::report::ReportArgs { run: d, out: None })
    })?;
    runner.manifest.wall_time_s = started.elapsed().as_secs_f64();
    runner.save()?;
    let table_path = dir.join("compare/table.md");
    if quiet
        && !a.json
        && let Ok(t) = std::fs::read_to_string(&table_path)
    {
        print!("{t}");
    }
    say!("\nrun folder: {}", dir.display());
    let times: Vec<String> = runner
        .manifest
        .stages
        .iter()
        .map(|s| {
            format!(
                "{} {:.1} s{}",
                s.name,
                s.wall_time_s,
                if s.skipped {
                    " (skipped)"
                } else if s.status == "failed" {
                    " (FAILED)"
                } else {
                    ""
                }
            )
        })
        .collect();
    say!(
        "stages: {}; total {:.1} s",
        times.join(", "),
        runner.manifest.wall_time_s
    );
    if a.json {
        let table: serde_json::Value = std::fs::read_to_string(dir.join("compare/table.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or(serde_json::Value::Null);
        let failed = runner
            .manifest
            .stages
            .iter()
            .find(|s| s.status == "failed")
            .map(|s| s.name.clone());
        if let Some(w) = &pick_warning {
            runner.event(
                serde_json::json!({"event": "warning", "kind": "pick_invalid", "message": w}),
            );
        }
        runner.event(serde_json::json!({"event": "done", "run": dir.display().to_string(), "wall_time_s": runner.manifest.wall_time_s, "failed_stage": failed, "pick_valid": pick_warning.is_none(), "table": table}));
    }
    match runner.failure.take() {
        Some(e) => Err(e),
        None => match pick_warning {
            Some(w) => {
                // On stderr whatever --quiet says: this is the run's result.
                eprintln!("\nWARNING: {w}");
                Ok(RunOutcome::PickInvalid)
            }
            None => Ok(RunOutcome::Done),
        },
    }
}

/// How a run that finished every stage ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunOutcome {
    /// Every stage done and the pick gave a valid measurement on the platform (exit status 0).
    Done,
    /// Every stage done, but the pick gave no valid measurement on the platform (did not
    /// detach, …): exit status [`EXIT_PICK_INVALID`], so that a script never deploys it unseen.
    PickInvalid,
}

/// Exit status of `ftfof run` when every stage is done but the pick gave no valid measurement
/// on the platform (1 is a failed stage, 2 `ftfof evaluate`'s infeasible trajectory).
pub const EXIT_PICK_INVALID: i32 = 3;

/// The warning of a run whose pick gave no valid measurement in the comparison
/// (compare/table.json `pick_warning`), with what the optimiser knew about failures
/// (optimize/selected.uncertainty.json); `None` when the pick is fine or the table is absent.
fn pick_warning_of(dir: &Path) -> Option<String> {
    let read = |rel: &str| -> Option<serde_json::Value> {
        serde_json::from_str(&std::fs::read_to_string(dir.join(rel)).ok()?).ok()
    };
    let table = read("compare/table.json")?;
    let w = table.get("pick_warning").filter(|w| !w.is_null())?;
    let mut msg = w["message"].as_str().unwrap_or("").to_string();
    if let Some(u) = read("optimize/selected.uncertainty.json") {
        let known = u["failures_known"].as_u64().unwrap_or(0);
        let guard = u["failure_guard"].as_bool().unwrap_or(false);
        if let (Some(prob), Some(min)) = (
            u["detach_probability"].as_f64(),
            u["min_detach_probability"].as_f64(),
        ) {
            msg.push_str(&format!(
                " The detachability classifier gave the pick P(valid) = {prob:.2} (the constraint asks ≥ {min}): raise [uncertainty] min_detach_probability for more margin."
            ));
        }
        msg.push_str(&match (guard, known) {
            (_, 0) => " The training data held no failed trial, so the failure guard had nothing to learn from: more (or more varied) trajectories near the pick are needed.".to_string(),
            (true, n) => format!(" The failure guard was on ({n} failed trajectories known) and the pick is still nearer to a valid one: it is too coarse here; more data near the pick (`ftfof refine`) or a larger [sample] n is what helps."),
            (false, n) => format!(" The data held {n} failed trajectories but the failure guard was off ([uncertainty] failure_guard = false): remove that line to turn it on."),
        });
    }
    Some(format!(
        "{msg} (compare/table.json; report.html says it at the top; exit status {EXIT_PICK_INVALID})"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temp_files_of_dead_processes_are_removed_others_kept() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("models");
        std::fs::create_dir_all(out.join("sub")).unwrap();
        // PIDs above the kernel's maximum (4 194 304) never exist.
        let dead = out.join("sub/.fd.safetensors.tmp-999999999");
        let alive = out.join(format!(".fd.json.tmp-{}", std::process::id()));
        let output = out.join("fd.json");
        let odd = out.join(".notes.tmp-abc");
        for f in [&dead, &alive, &output, &odd] {
            std::fs::write(f, b"x").unwrap();
        }
        remove_stale_temp_files(tmp.path(), &["models"]);
        assert!(!dead.exists());
        assert!(alive.exists() && output.exists() && odd.exists());
    }
}
