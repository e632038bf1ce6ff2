//! A study run (`ftfof run`): the paper's whole study, stage by stage, in a run folder with a
//! manifest.
//!
//! Stages: sample → acquire → train → optimize → compare → export → report. Each stage is also
//! a function of its own module (and a subcommand of the CLI); the run calls the same code with
//! the resolved configuration and records, in `manifest.json`, a fingerprint of each stage's
//! inputs (its settings, the profile text and the fingerprints of the stages it reads) and a
//! hash of every file it wrote. A rerun skips a stage whose fingerprint and outputs are
//! unchanged (`force` redoes everything); a stage that was interrupted is redone, and training
//! and optimisation continue from their checkpoints.

use crate::compare::CompareTable;
use crate::config::Study;
use crate::events::{Ctx, Event};
use crate::manifest::{RunManifest, StageRecord, StageStatus};
use crate::optimize::PickUncertainty;
use crate::output::write_atomic;
use crate::profile::{describe_profile, paper_optimum, report_reference};
use crate::say;
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How a run is driven (what the front end knows that the configuration does not).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunOptions {
    /// Redo every stage, even those whose inputs are unchanged.
    pub force: bool,
    /// The command line (or call) that started the run, for the manifest.
    pub argv: Vec<String>,
    /// Git revision the front end was built from, if known, for the manifest.
    pub git_revision: Option<String>,
}

/// SHA-256 of `bytes` as lowercase hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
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
        let pid = ftfof_core::fileio::temp_file_pid(&name);
        if let Some(pid) = pid
            && !Path::new(&format!("/proc/{pid}")).exists()
            && std::fs::remove_file(&p).is_ok()
        {
            tracing::info!(file = %p.display(), "removed a temporary file of a killed run");
        }
    }
}

struct Runner<'a> {
    ctx: Ctx<'a>,
    dir: PathBuf,
    manifest: RunManifest,
    previous: BTreeMap<String, StageRecord>,
    force: bool,
    record_while_running: bool,
    /// The first stage that failed (not interrupted): later stages are not run, the report is
    /// still built (it says which stage failed and why), and `run` then exits with this error.
    failure: Option<miette::Report>,
}

impl Runner<'_> {
    fn save(&self) -> Result<()> {
        let mut s = serde_json::to_string_pretty(&self.manifest).into_diagnostic()?;
        s.push('\n');
        write_atomic(&self.dir.join("manifest.json"), s.as_bytes())
    }

    fn event(
        &self,
        stage: &str,
        status: &'static str,
        resume: Option<bool>,
        wall_time_s: Option<f64>,
        error: Option<String>,
    ) {
        self.ctx.events.event(&Event::Stage {
            stage: stage.into(),
            status,
            resume,
            wall_time_s,
            error,
        });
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
        if self.ctx.cancelled() {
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
            && p.status == StageStatus::Done
            && p.fingerprint == fingerprint
            && hash_outputs(&self.dir, outputs)? == p.outputs
        {
            say!(self.ctx, "== {name}: inputs and outputs unchanged, skipped");
            tracing::info!(stage = name, "stage skipped: inputs and outputs unchanged");
            self.event(name, "skipped", None, None, None);
            self.manifest.stages.push(StageRecord {
                skipped: true,
                ..p.clone()
            });
            return self.save();
        }
        let resume = !self.force
            && prev
                .as_ref()
                .is_some_and(|p| p.status == StageStatus::Running && p.fingerprint == fingerprint);
        remove_stale_temp_files(&self.dir, outputs);
        tracing::info!(stage = name, resume, fingerprint, "stage started");
        say!(
            self.ctx,
            "\n== {name}{}",
            if resume {
                " (continuing the interrupted stage)"
            } else {
                ""
            }
        );
        self.event(name, "started", Some(resume), None, None);
        self.manifest.stages.push(StageRecord {
            name: name.into(),
            status: StageStatus::Running,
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
                rec.status = StageStatus::Done;
                rec.outputs = hash_outputs(&self.dir, outputs)?;
                let wall = rec.wall_time_s;
                tracing::info!(
                    stage = name,
                    wall_time_s = wall,
                    files = rec.outputs.len(),
                    "stage done"
                );
                self.event(name, "done", None, Some(wall), None);
                self.save()
            }
            Err(e) => {
                // An interrupted stage stays "running" so that the next run continues it; a
                // failed one is "failed", with its error (and the causes) as the message.
                let interrupted = self.ctx.cancelled();
                let wall = rec.wall_time_s;
                let message = error_chain(&e);
                rec.status = if interrupted {
                    StageStatus::Running
                } else {
                    StageStatus::Failed
                };
                rec.message = Some(message.clone());
                self.save()?;
                let status = if interrupted { "interrupted" } else { "failed" };
                self.event(name, status, None, Some(wall), Some(message));
                if interrupted {
                    return Err(e.wrap_err(format!(
                        "stage `{name}` interrupted (rerun `ftfof run` with the same options to continue)"
                    )));
                }
                let e = e.wrap_err(format!("stage `{name}` failed"));
                if self.failure.is_none() {
                    self.failure = Some(e);
                } else {
                    self.ctx.events.warning(&format!("error: {e:?}"));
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

/// SHA-256 of length-prefixed parts: a stage's input fingerprint.
fn fingerprint(parts: &[&str]) -> String {
    let mut h = Sha256::new();
    for p in parts {
        h.update((p.len() as u64).to_le_bytes());
        h.update(p.as_bytes());
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

impl Study {
    /// Runs the study in its run folder (`ftfof run`): every stage in order, skipping those
    /// whose inputs and outputs are unchanged, continuing an interrupted one, and building the
    /// report also after a failed stage (whose error is then returned).
    pub fn run(&self, ctx: &Ctx<'_>, opts: &RunOptions) -> Result<RunOutcome> {
        run_study(self, ctx, opts)
    }
}

fn run_study(study: &Study, ctx: &Ctx<'_>, opts: &RunOptions) -> Result<RunOutcome> {
    let started = Instant::now();
    let ctx = &Ctx {
        in_run: true,
        ..*ctx
    };
    let cfg = study.config.clone();
    let profile = &study.profile;
    // How long the study will take and whether training fits in memory, before any stage runs
    // (and before the run folder is created).
    crate::estimate::announce(ctx, &cfg, profile)?;
    let dir = study.out.clone();
    std::fs::create_dir_all(&dir)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot create run folder {}", dir.display()))?;
    // One process per run folder, released when `run` returns (also on errors and Ctrl-C).
    let _lock = crate::lock::acquire(ctx, &dir, "run")?;
    let previous: BTreeMap<String, StageRecord> = match ftfof_core::fileio::read_capped_to_string(
        &dir.join("manifest.json"),
        ftfof_core::fileio::MAX_TEXT_BYTES,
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
        ctx: *ctx,
        dir: dir.clone(),
        manifest: RunManifest {
            tool: "ftfof".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            git_revision: opts.git_revision.clone(),
            argv: opts.argv.clone(),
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
        force: opts.force,
        record_while_running: true,
        failure: None,
    };
    write_atomic(&dir.join("profile.toml"), profile_text.as_bytes())?;
    say!(ctx, "== profile and foot structure constraint policy");
    describe_profile(ctx, profile);
    if let Some(opt) = paper_optimum(profile) {
        report_reference(ctx, profile, &opt)?;
    }
    let seed = cfg.seed;
    let cfg_json = |v: serde_json::Value| v.to_string();

    // sample
    let fp_sample = fingerprint(&[
        "sample",
        &profile_text,
        &cfg_json(serde_json::json!({"n": cfg.sample_n, "seed": seed})),
    ]);
    let d = dir.clone();
    runner.stage("sample", &fp_sample, &["sample"], |_| {
        crate::sample::sample(
            ctx,
            profile,
            &crate::sample::SampleSettings {
                n: cfg.sample_n,
                seed,
                max_draws: None,
            },
            &d.join("sample"),
        )
    })?;

    // acquire
    let fp_acquire = fingerprint(&[
        "acquire",
        &fp_sample,
        &cfg_json(
            serde_json::json!({"surface": cfg.surface, "seed": seed, "platform_file_sha256": cfg.platform_file_sha256}),
        ),
    ]);
    let d = dir.clone();
    runner.stage("acquire", &fp_acquire, &["data"], |_| {
        crate::acquire::acquire(
            ctx,
            profile,
            &crate::acquire::AcquireSettings {
                platform: crate::acquire::PlatformKind::Virtual,
                surface: cfg.surface.clone(),
                set: Some(d.join("sample/trajectories.csv")),
                platform_file: cfg.platform_file.as_ref().map(PathBuf::from),
                trajectories: Vec::new(),
                out: d.join("data"),
                seed,
                baselines: false,
                threads: None,
                force: true,
            },
        )
    })?;

    // train (DILATE pair, and the MSE pair for the comparison)
    let train_cfg = serde_json::json!({"hidden": cfg.hidden, "epochs": cfg.epochs, "patience": cfg.patience, "lr": cfg.lr, "batch": cfg.batch, "alpha": cfg.alpha, "gamma": cfg.gamma, "clip": cfg.clip, "mse": cfg.mse_comparison, "ensemble": cfg.ensemble, "seed": seed});
    // The body-acceleration model is trained only when the profile's objectives need it (f_b1,
    // f_b2): the paper's study keeps its cost, its outputs and its fingerprint.
    let body_model = crate::train::needs_body_model(profile);
    let fp_train = if body_model {
        fingerprint(&["train", &fp_acquire, &cfg_json(train_cfg), "body model fb"])
    } else {
        fingerprint(&["train", &fp_acquire, &cfg_json(train_cfg)])
    };
    let d = dir.clone();
    let train_outputs: &[&str] = if cfg.mse_comparison {
        &["models", "models-mse"]
    } else {
        &["models"]
    };
    runner.stage("train", &fp_train, train_outputs, |resume| {
        let args = |loss: crate::train::Loss, out: &str| crate::train::TrainSettings {
            data: vec![d.join("data")],
            target: crate::train::TrainTarget::Both,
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
        };
        // One import of the recordings for both pairs (with the profile resolved above).
        let set = crate::train::load_training_set(ctx, &[d.join("data")], profile, true)?;
        std::fs::create_dir_all(d.join("models"))
            .into_diagnostic()
            .wrap_err_with(|| format!("cannot create {}", d.join("models").display()))?;
        set.record_exclusions(ctx, &d.join("models"))?;
        // The DILATE models and the MSE comparison pair share one pool of threads.
        let dilate = crate::train::TrainSettings {
            ensemble: cfg.ensemble,
            target: crate::train::study_target(profile),
            ..args(crate::train::Loss::Dilate, "models")
        };
        let mse = args(crate::train::Loss::Mse, "models-mse");
        let runs: Vec<&crate::train::TrainSettings> = if cfg.mse_comparison {
            vec![&dilate, &mse]
        } else {
            vec![&dilate]
        };
        crate::train::train_many(ctx, &runs, profile, &set)?;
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
    let d = dir.clone();
    runner.stage("optimize", &fp_opt, &["optimize"], |resume| {
        let ckpt_exists = d.join("optimize/checkpoint.json").exists();
        crate::optimize::optimize(
            ctx,
            profile,
            &crate::optimize::OptimizeSettings {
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
            },
        )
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
    let d = dir.clone();
    runner.stage("compare", &fp_cmp, &["compare"], |_| {
        crate::compare::compare(
            ctx,
            profile,
            &crate::compare::CompareSettings {
                trajectory: d.join("optimize/selected.trajectory.json"),
                surface: cfg.surface.clone(),
                lift: cfg.lift_m,
                seed,
                out: d.join("compare"),
                force: true,
                // The comparison runs on the platform the data were acquired on, unless the study
                // names another for it.
                platform_file: cfg
                    .compare_platform_file
                    .as_ref()
                    .or(cfg.platform_file.as_ref())
                    .map(PathBuf::from),
            },
        )
    })?;

    // export (needs a leg model for the joint space)
    let fp_export = fingerprint(&[
        "export",
        &fp_opt,
        &cfg_json(serde_json::json!({"rate": cfg.rate_hz})),
    ]);
    if profile.leg.is_some() {
        let d = dir.clone();
        let r = runner.stage("export", &fp_export, &["export"], |_| {
            crate::export::export(
                ctx,
                profile,
                &crate::export::ExportSettings {
                    profile_arg: cfg.profile.clone(),
                    source: crate::export::ExportSource::TrajectoryFile(
                        d.join("optimize/selected.trajectory.json"),
                    ),
                    rate_hz: cfg.rate_hz,
                    out: Some(d.join("export")),
                    allow_limit_violations: false,
                    allow_other_profile: false,
                },
            )
        });
        // A failed export is a failed run (recorded, reported, non-zero exit).
        r?;
    } else {
        say!(
            ctx,
            "\n== export: the profile has no [leg], so there is no joint-space export"
        );
        runner.manifest.stages.push(StageRecord {
            name: "export".into(),
            status: StageStatus::NotApplicable,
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
        .any(|s| s.name == "compare" && s.status == StageStatus::Done);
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
        crate::report::report(ctx, &d, None).map(|_| ())
    })?;
    runner.manifest.wall_time_s = started.elapsed().as_secs_f64();
    runner.save()?;
    say!(ctx, "\nrun folder: {}", dir.display());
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
                } else if s.status == StageStatus::Failed {
                    " (FAILED)"
                } else {
                    ""
                }
            )
        })
        .collect();
    say!(
        ctx,
        "stages: {}; total {:.1} s",
        times.join(", "),
        runner.manifest.wall_time_s
    );
    {
        let table: serde_json::Value = std::fs::read_to_string(dir.join("compare/table.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or(serde_json::Value::Null);
        let failed = runner
            .manifest
            .stages
            .iter()
            .find(|s| s.status == StageStatus::Failed)
            .map(|s| s.name.clone());
        if let Some(w) = &pick_warning {
            ctx.events.event(&Event::Warning {
                kind: "pick_invalid",
                message: w.clone(),
            });
        }
        ctx.events.event(&Event::Done(serde_json::json!({"run": dir.display().to_string(), "wall_time_s": runner.manifest.wall_time_s, "failed_stage": failed, "pick_valid": pick_warning.is_none(), "table": table})));
    }
    match runner.failure.take() {
        Some(e) => Err(e),
        None => match pick_warning {
            Some(w) => {
                // Whatever the verbosity: this is the run's result.
                ctx.events.warning(&format!("\nWARNING: {w}"));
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
    let read = |rel: &str| std::fs::read_to_string(dir.join(rel)).ok();
    let table: CompareTable = serde_json::from_str(&read("compare/table.json")?).ok()?;
    let mut msg = table.pick_warning?.message;
    if let Some(u) = read("optimize/selected.uncertainty.json")
        .and_then(|t| serde_json::from_str::<PickUncertainty>(&t).ok())
    {
        let known = u.failures_known;
        let guard = u.failure_guard;
        if let (Some(prob), Some(min)) = (u.detach_probability, u.min_detach_probability) {
            msg.push_str(&format!(
                " The detachability classifier gave the pick P(valid and released before its apex) = {prob:.2} (the constraint asks ≥ {min}): raise [uncertainty] min_detach_probability for more margin."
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
