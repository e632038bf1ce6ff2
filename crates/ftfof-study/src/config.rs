//! A study's configuration: the study file, the overrides a front end passes (flags, Python
//! arguments), and the resolved [`RunConfig`] with the parsed profile — [`Study`].
//!
//! Resolution order: built-in defaults (the paper's, or `--quick`'s) → the study file → the
//! overrides. Every setting a later stage would refuse is refused here, before the first stage,
//! pointing at its line in the study file when the file sets it.

use crate::diagnostics::ProfileDiagnostic;
use crate::profile::load_profile;
use crate::run::sha256_hex;
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What a front end sets on top of the study file (the flags of `ftfof run`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StudyOverrides {
    /// Built-in profile name or path to a TOML profile (default: the study file's, else
    /// mst-m3f).
    pub profile: Option<String>,
    /// A first look in well under a minute: 200 trajectories, short training, a small
    /// population.
    pub quick: bool,
    /// Master seed (default: the study file's, else 1).
    pub seed: Option<u64>,
    /// Run folder (default: runs/<profile>, or runs/<profile>-quick with quick).
    pub out: Option<PathBuf>,
    /// A `[platform]` table file that replaces the profile's in acquisition (overrides the
    /// study file's `[acquire] platform_file`).
    pub platform_file: Option<PathBuf>,
}

/// A resolved study: its configuration, the parsed profile (parsed once; the stages use it and
/// the run folder keeps its text as `profile.toml`) and its run folder.
#[derive(Debug, Clone)]
pub struct Study {
    /// The resolved configuration (written into the manifest).
    pub config: RunConfig,
    /// The profile.
    pub profile: ftfof_profile::Profile,
    /// The run folder.
    pub out: PathBuf,
}

impl Study {
    /// Resolves defaults → `study_file` (if any) → `overrides`, loads the profile and refuses,
    /// before any work, every setting a stage would refuse.
    pub fn resolve(study_file: Option<&Path>, overrides: &StudyOverrides) -> Result<Study> {
        let file = match study_file {
            Some(p) => read_study_file(p)?,
            None => StudyFile::default(),
        };
        let (config, profile) = resolve(overrides, &file, study_file.and_then(Path::parent))?;
        check_settings(&config, &profile).map_err(|e| setting_diagnostic(&e, study_file))?;
        let out = overrides.out.clone().unwrap_or_else(|| {
            PathBuf::from("runs").join(format!(
                "{}{}",
                profile.name.to_ascii_lowercase(),
                if config.quick { "-quick" } else { "" }
            ))
        });
        Ok(Study {
            config,
            profile,
            out,
        })
    }
}

/// The study file (TOML): every key optional; unknown keys are errors.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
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

/// Reads and parses a study file (errors located in the file).
pub fn read_study_file(path: &Path) -> Result<StudyFile> {
    let text = ftfof_core::fileio::read_capped_to_string(
        path,
        ftfof_core::fileio::MAX_TEXT_BYTES,
        "a study TOML file",
    )
    .into_diagnostic()
    .wrap_err_with(|| format!("cannot read study file {}", path.display()))?;
    toml::from_str::<StudyFile>(&text).map_err(|e| {
        let err = ftfof_profile::ProfileError::at(
            format!("invalid study file: {}", e.message()),
            e.span(),
        );
        ProfileDiagnostic::new(err, &path.display().to_string(), &text).into()
    })
}

fn resolve(
    a: &StudyOverrides,
    study: &StudyFile,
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
        let table = crate::platform_file::read_platform_file(f)?;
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
        return ProfileDiagnostic::new(err, &path.display().to_string(), &text).into();
    }
    miette!(
        "invalid setting {key} (from the defaults{}): {}",
        study
            .map(|p| format!(" and study file {}", p.display()))
            .unwrap_or_default(),
        e.message
    )
}
