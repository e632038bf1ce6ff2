//! Calibration (`ftfof calibrate`): fit named `[platform]` parameters of the virtual platform
//! to recordings (real or virtual) or to published figures. The fit is
//! `ftfof_platform::calibrate`; this is reading the data sets and targets, progress,
//! cancellation, resume, cross-validation and the output folder (platform.toml, fit.json,
//! residuals.csv, calibration.html).

use crate::events::Ctx;
use crate::output::{num, write_atomic, write_csv, write_json};
use crate::say;
use ftfof_platform::calibrate::{
    CalTrial, Calibration, Control, EvalCache, FreeKey, Options, SummaryTarget, Tolerance, Weights,
    base_params, calibrate_with as fit_with, fingerprint, fitted_table, folds, split,
};
use ftfof_platform::{FlagPolicy, ImportOptions, import_dataset, read_recording};
use ftfof_profile::Profile;
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The settings of a calibration (`ftfof calibrate`).
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrateSettings {
    /// Data set folder (trial folders + manifest.json), real or virtual; repeatable.
    pub data: Vec<PathBuf>,
    /// Summary targets (CSV) for figures published without series: columns `trajectory`
    /// (a `*.trajectory.json` file relative to the CSV, `paper-optimum`, or a baseline
    /// `KIND@LIFT_M` such as `polynomial@0.064`), `surface`, and any of `max_fd_n`,
    /// `max_fp_n`, `max_jitter_mps2`, `detach_height_m`, each with its tolerance column
    /// (`max_fd_tol_n`, `max_fp_tol_n`, `max_jitter_tol_mps2`, `detach_height_tol_m`).
    pub targets: Option<PathBuf>,
    /// Free keys, comma separated, each `key` or `key=lo..hi` (SI units), e.g.
    /// `surface.g0_npm=20..120,foot.a0_m,body.natural_frequency_hz`.
    pub free: Vec<String>,
    /// Output folder: platform.toml, fit.json, residuals.csv, calibration.html.
    pub out: PathBuf,
    /// Surface the recordings were made on (default: the first trial's plate.surface_id);
    /// every trial must match.
    pub surface: Option<String>,
    /// Seed of the random starts and of the holdout split.
    pub seed: u64,
    /// Optimiser (Levenberg–Marquardt) starts: the first at the preset, the others at the best
    /// points of a seeded Latin hypercube over the bounds.
    pub starts: usize,
    /// Loss evaluations per start (a Jacobian of the search counts as p + 1, p the free keys).
    pub max_evals: usize,
    /// Fraction of the trials held out of the fit and used to check it (0 = none).
    pub holdout: f64,
    /// k-fold cross-validation after the fit: K more fits, each with one of K seeded folds of
    /// the trials held out; the held-out errors per fold are printed and go to fit.json (`folds`).
    pub folds: Option<usize>,
    /// Resume an interrupted fit from OUT/checkpoint.json (written on Ctrl-C): its loss
    /// evaluations are replayed, so the result is the uninterrupted fit's.
    pub resume: bool,
    /// Weight of the F_d window in the loss.
    pub weight_fd: f64,
    /// Weight of the F_p window.
    pub weight_fp: f64,
    /// Weight of the IMU series (where recorded; compared from the plate ready at the landing
    /// point to the end, the landing's ring-down). Low by default: the IMU is noisy (0.5 m/s²)
    /// and the default is the one the recovery tests measured.
    pub weight_imu: f64,
    /// Weight of all summary targets together.
    pub weight_targets: f64,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Write into an output folder that already holds files.
    pub force: bool,
}

/// Reads every trial of a data set that the importer accepts (validated, not excluded by the
/// flag policy), in folder order.
fn read_trials(
    ctx: &Ctx<'_>,
    dir: &Path,
    profile: &ftfof_profile::Profile,
    surface: &mut Option<String>,
) -> Result<Vec<CalTrial>> {
    let report = import_dataset(
        dir,
        &ImportOptions::for_profile(profile, false, FlagPolicy::ExcludeInvalid),
    )
    .map_err(|e| miette!("{}: {e}", dir.display()))?;
    let keep: std::collections::BTreeSet<String> =
        report.dataset.trials.iter().map(|t| t.id.clone()).collect();
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot read {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("meta.json").is_file())
        .collect();
    if dir.join("meta.json").is_file() {
        dirs = vec![dir.to_path_buf()];
    }
    dirs.sort();
    let mut out = Vec::new();
    for d in dirs {
        let rec = read_recording(&d).map_err(|problems| {
            let first = problems.first().map(|p| p.to_string()).unwrap_or_default();
            miette!("{first}")
        })?;
        if !keep.contains(&rec.meta.recording_id) {
            continue;
        }
        let s = surface
            .get_or_insert_with(|| rec.meta.plate.surface_id.clone())
            .clone();
        out.push(CalTrial::from_recording(&rec, d.clone(), &profile.name, &s).into_diagnostic()?);
    }
    if !report.excluded_flagged.is_empty() {
        say!(
            ctx,
            "{}: {} trial(s) left out by the flag policy (no complete detachment, …)",
            dir.display(),
            report.excluded_flagged.len()
        );
    }
    Ok(out)
}

/// The figure columns of a targets file: (value column, tolerance column).
const TARGET_COLUMNS: [(&str, &str); 4] = [
    ("max_fd_n", "max_fd_tol_n"),
    ("max_fp_n", "max_fp_tol_n"),
    ("max_jitter_mps2", "max_jitter_tol_mps2"),
    ("detach_height_m", "detach_height_tol_m"),
];

/// Reads a `--targets` CSV; every problem names the file and row (line).
fn read_targets(
    path: &Path,
    surface: &str,
    profile: &ftfof_profile::Profile,
) -> Result<Vec<SummaryTarget>> {
    let bytes = ftfof_core::fileio::read_capped(
        path,
        ftfof_core::fileio::MAX_TEXT_BYTES,
        "a targets CSV file",
    )
    .into_diagnostic()
    .wrap_err_with(|| format!("cannot read the targets file {}", path.display()))?;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(bytes.as_slice());
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| miette!("{}:1: {e}", path.display()))?
        .iter()
        .map(|h| h.to_string())
        .collect();
    let known: Vec<&str> = ["trajectory", "surface"]
        .into_iter()
        .chain(TARGET_COLUMNS.iter().flat_map(|(a, b)| [*a, *b]))
        .collect();
    for h in &header {
        if !known.contains(&h.as_str()) {
            return Err(miette!(
                "{}:1: unknown column `{h}`; columns: {}",
                path.display(),
                known.join(", ")
            ));
        }
    }
    for need in ["trajectory", "surface"] {
        if !header.iter().any(|h| h == need) {
            return Err(miette!("{}:1: missing column `{need}`", path.display()));
        }
    }
    let col = |name: &str| header.iter().position(|h| h == name);
    let base_dir = path.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    for (i, row) in rdr.records().enumerate() {
        let line = i + 2;
        let at = format!("{}:{line}", path.display());
        let row = row.map_err(|e| miette!("{at}: {e}"))?;
        let cell = |name: &str| col(name).and_then(|c| row.get(c)).unwrap_or("").trim();
        let traj = cell("trajectory");
        if traj.is_empty() {
            return Err(miette!("{at}: empty `trajectory`"));
        }
        let row_surface = cell("surface");
        if !row_surface.eq_ignore_ascii_case(surface) {
            return Err(miette!(
                "{at}: surface `{row_surface}`, but the calibration is for `{surface}` (one calibration per surface)"
            ));
        }
        let curve = target_curve(traj, base_dir, profile).map_err(|e| miette!("{at}: {e}"))?;
        let mut figs: [Option<Tolerance>; 4] = [None; 4];
        for (k, (vname, tname)) in TARGET_COLUMNS.iter().enumerate() {
            let (v, t) = (cell(vname), cell(tname));
            if v.is_empty() && t.is_empty() {
                continue;
            }
            let parse = |name: &str, s: &str| -> Result<f64> {
                let x: f64 = s
                    .parse()
                    .map_err(|_| miette!("{at}: column `{name}`: `{s}` is not a number"))?;
                if !x.is_finite() {
                    return Err(miette!("{at}: column `{name}` is {x}"));
                }
                Ok(x)
            };
            if v.is_empty() || t.is_empty() {
                return Err(miette!(
                    "{at}: `{vname}` and `{tname}` go together (a target needs its tolerance)"
                ));
            }
            let (value, tol) = (parse(vname, v)?, parse(tname, t)?);
            if tol <= 0.0 {
                return Err(miette!("{at}: `{tname}` = {tol} must be > 0"));
            }
            figs[k] = Some(Tolerance { value, tol });
        }
        if figs.iter().all(|f| f.is_none()) {
            return Err(miette!("{at}: no target figure in this row"));
        }
        out.push(SummaryTarget {
            source: at,
            trajectory: traj.to_string(),
            curve,
            max_fd_n: figs[0],
            max_fp_n: figs[1],
            max_jitter_mps2: figs[2],
            detach_height_m: figs[3],
        });
    }
    if out.is_empty() {
        return Err(miette!("{}: no target rows", path.display()));
    }
    Ok(out)
}

/// The commanded trajectory of a target row: a `*.trajectory.json` file (relative to the
/// targets file), `paper-optimum` (the paper's published optimum P_f of the profile's robot, with
/// the profile's start, landing point and durations), or `KIND@LIFT` — an analytic baseline of
/// `ftfof compare` (`polynomial`, `cycloid`, `low-impact-cycloid`, `mit-cheetah`) with lift
/// height LIFT in metres and the profile's start, landing point and duration.
fn target_curve(
    spec: &str,
    base_dir: &Path,
    profile: &ftfof_profile::Profile,
) -> Result<Box<dyn ftfof_core::FootCurve + Send + Sync>> {
    if spec == "paper-optimum" {
        let mm = ftfof_platform::reference::paper_optimum_mm(profile).ok_or_else(|| {
            miette!(
                "`paper-optimum`: the paper publishes optima for MST-M3F and MST-Q only, not for `{}`",
                profile.name
            )
        })?;
        let tr = ftfof_platform::reference::paper_optimum(profile, mm).into_diagnostic()?;
        return Ok(Box::new(tr));
    }
    if let Some((kind, lift)) = spec.split_once('@') {
        let kind = ftfof_core::BaselineKind::ALL
            .into_iter()
            .find(|k| k.name() == kind)
            .ok_or_else(|| {
                miette!(
                    "`{spec}`: unknown baseline `{kind}`; baselines: {}",
                    ftfof_core::BaselineKind::ALL.map(|k| k.name()).join(", ")
                )
            })?;
        let lift: f64 = lift
            .parse()
            .ok()
            .filter(|h: &f64| h.is_finite() && *h > 0.0)
            .ok_or_else(|| {
                miette!("`{spec}`: the lift height after `@` must be a number > 0 (m)")
            })?;
        let b = ftfof_core::Baseline::new(
            kind,
            profile.start,
            profile.landing,
            lift,
            profile.durations.total(),
        )
        .map_err(|e| miette!("`{spec}`: {e}"))?;
        return Ok(Box::new(b));
    }
    let tpath = base_dir.join(spec);
    if !tpath.is_file() {
        return Err(miette!(
            "trajectory file `{spec}` not found ({}); a target's trajectory is a file, `paper-optimum` or `KIND@LIFT_M` (e.g. `polynomial@0.064`)",
            tpath.display()
        ));
    }
    Ok(Box::new(crate::compare::read_trajectory(&tpath)?))
}

#[derive(Serialize)]
struct FitFile<'a> {
    tool: &'static str,
    profile: &'a str,
    surface: &'a str,
    data: &'a [PathBuf],
    seed: u64,
    holdout_fraction: f64,
    elapsed_s: f64,
    noise_handling: &'static str,
    identifiability_rule: String,
    /// k-fold cross-validation (`--folds`), per fold.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    folds: Vec<FoldResult>,
    #[serde(flatten)]
    fit: &'a Calibration,
}

/// One fold of `--folds`: its held-out trials and what the fit without them predicts there.
#[derive(Serialize)]
struct FoldResult {
    fold: usize,
    held_out: Vec<String>,
    values: Vec<f64>,
    fit_loss: f64,
    holdout_loss: Option<f64>,
    holdout_errors: Option<ftfof_platform::calibrate::SummaryErrors>,
}

/// `ftfof calibrate`: the fit of the free keys, from `profile`'s `[platform]` table.
pub fn calibrate(ctx: &Ctx<'_>, profile: &Profile, a: &CalibrateSettings) -> Result<()> {
    let started = Instant::now();
    if !(0.0..1.0).contains(&a.holdout) {
        return Err(miette!(
            "--holdout {} must be in [0, 1): the fraction of trials kept out of the fit",
            a.holdout
        ));
    }
    let free: Vec<FreeKey> = a
        .free
        .iter()
        .filter(|s| !s.trim().is_empty())
        .map(|s| FreeKey::parse(s).map_err(|e| miette!(help = "see `ftfof calibrate --help` and the Calibration section of crates/ftfof-platform/README.md", "--free: {e}")))
        .collect::<Result<_>>()?;
    if a.out.is_dir()
        && !a.force
        && !a.resume
        && std::fs::read_dir(&a.out)
            .into_diagnostic()?
            .next()
            .is_some()
    {
        return Err(miette!(
            help = "pass --force to overwrite it",
            "output folder {} already holds files",
            a.out.display()
        ));
    }
    let mut surface = a.surface.clone();
    let mut trials = Vec::new();
    for d in &a.data {
        trials.extend(read_trials(ctx, d, profile, &mut surface)?);
    }
    let surface = surface.unwrap_or_else(|| "painted".into());
    let targets = match &a.targets {
        Some(f) => read_targets(f, &surface, profile)?,
        None => Vec::new(),
    };
    if trials.len() < 2 && targets.is_empty() {
        return Err(miette!(
            "{} usable trial(s) in {}: a calibration needs at least 2",
            trials.len(),
            a.data
                .iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let base = base_params(profile, &surface).into_diagnostic()?;
    ftfof_platform::calibrate::check_free(&base, &free).map_err(|e| miette!("--free: {e}"))?;
    let threads = a.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let opts = Options {
        free,
        weights: Weights {
            fd: a.weight_fd,
            fp: a.weight_fp,
            imu: a.weight_imu,
            targets: a.weight_targets,
        },
        seed: a.seed,
        starts: a.starts.max(1),
        max_evals_per_start: a.max_evals.max(10),
        holdout: a.holdout,
        threads,
    };
    say!(
        ctx,
        "calibrating {} key(s) on {} trial(s) and {} target row(s) ({}, surface {}), {} start(s) x {} evaluations at most",
        opts.free.len(),
        trials.len(),
        targets.len(),
        profile.name,
        surface,
        opts.starts,
        opts.max_evals_per_start
    );
    if let Some(k) = a.folds {
        folds(trials.len(), k, a.seed).map_err(|e| miette!("--folds: {e}"))?;
    }
    // The checkpoint: every loss evaluation of the fit, keyed by its point (see
    // `ftfof_platform::calibrate::Control`); written on Ctrl-C, replayed by --resume.
    let checkpoint = a.out.join("checkpoint.json");
    let holdout_idx = split(trials.len(), opts.holdout, opts.seed).1;
    let expected = fingerprint(&base, &trials, &targets, &opts, &holdout_idx);
    let mut cache = if a.resume {
        let text = std::fs::read_to_string(&checkpoint)
            .into_diagnostic()
            .wrap_err_with(|| format!("--resume: cannot read {}", checkpoint.display()))?;
        let mut c: EvalCache = serde_json::from_str(&text)
            .into_diagnostic()
            .wrap_err_with(|| format!("--resume: {} is not a checkpoint", checkpoint.display()))?;
        if c.fingerprint != expected {
            return Err(miette!(
                help = "resume with the same data, profile, keys, bounds, weights, seed, starts, --max-evals and --holdout, or start afresh with --force",
                "--resume: {} was written for other inputs or settings",
                checkpoint.display()
            ));
        }
        say!(
            ctx,
            "resuming: {} loss evaluation(s) from {}",
            c.len(),
            checkpoint.display()
        );
        c.fingerprint = expected;
        c
    } else {
        EvalCache::default()
    };
    let pb = ctx.progress(
        "calibrate",
        (opts.max_evals_per_start * (opts.starts + 1)) as u64,
    );
    let cal = fit_with(
        &base,
        &trials,
        &targets,
        &opts,
        Control {
            holdout: None,
            cache: Some(&mut cache),
        },
        &mut |p| {
            pb.set_length(p.max_evals as u64);
            pb.set_position(p.evals as u64);
            pb.set_prefix(format!("loss {:.5} start {}", p.best_loss, p.start));
            !ctx.cancelled()
        },
    )
    .into_diagnostic()?;
    pb.finish();
    let mut fold_results = Vec::new();
    if let (Some(k), false) = (a.folds, cal.interrupted) {
        for (f, held) in folds(trials.len(), k, a.seed)
            .map_err(|e| miette!("--folds: {e}"))?
            .into_iter()
            .enumerate()
        {
            if ctx.cancelled() {
                break;
            }
            say!(ctx, "fold {}/{k}: {} trial(s) held out", f + 1, held.len());
            let c = fit_with(
                &base,
                &trials,
                &targets,
                &opts,
                Control {
                    holdout: Some(held.clone()),
                    cache: None,
                },
                &mut |_| !ctx.cancelled(),
            )
            .map_err(|e| miette!("fold {}: {e}", f + 1))?;
            if c.interrupted {
                break;
            }
            if let (Some(l), Some(e)) = (c.holdout_loss, &c.holdout_errors) {
                say!(
                    ctx,
                    "fold {}: fit loss {:.5}, held-out loss {:.5}; held-out max F_d error {:.1} % mean, {:.1} % worst",
                    f + 1,
                    c.fit_loss,
                    l,
                    100.0 * e.max_fd_rel,
                    100.0 * e.max_fd_rel_worst
                );
            }
            fold_results.push(FoldResult {
                fold: f + 1,
                held_out: held.iter().map(|&i| trials[i].id.clone()).collect(),
                values: c.values.clone(),
                fit_loss: c.fit_loss,
                holdout_loss: c.holdout_loss,
                holdout_errors: c.holdout_errors,
            });
        }
    }
    let elapsed = started.elapsed().as_secs_f64();

    std::fs::create_dir_all(&a.out)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot create {}", a.out.display()))?;
    let table = fitted_table(profile.platform.as_ref(), &base, &cal.keys);
    write_platform_toml(
        &a.out.join("platform.toml"),
        &table,
        &cal,
        &surface,
        profile,
    )?;
    write_json(
        &a.out.join("fit.json"),
        &FitFile {
            tool: concat!("ftfof ", env!("CARGO_PKG_VERSION")),
            profile: &profile.name,
            surface: &surface,
            data: &a.data,
            seed: a.seed,
            holdout_fraction: a.holdout,
            elapsed_s: elapsed,
            noise_handling: "noise-free platform (no sensor noise, bias, drift or heterogeneity field; delay estimated per trial) against the recorded series",
            folds: fold_results,
            identifiability_rule: format!(
                "not identifiable: |correlation| > {} with another key, or loading > 0.3 on a flat direction: an eigen-direction of J'J with eigenvalue < {} of the largest, or a weak one (eigenvalue < {} of the largest, or the weakest) along which the profile loss (the other directions re-fitted) rises by less than {} sigma^2 over a step of {} of the bounds; J by central differences with step {} in the unit cube; standard errors from sigma^2 (J'J)^-1 with sigma^2 inflated by (1 + rho)/(1 - rho) for the lag-1 autocorrelation rho of the residuals",
                ftfof_platform::calibrate::CORRELATION_LIMIT,
                ftfof_platform::calibrate::FLAT_EIGEN_RATIO,
                ftfof_platform::calibrate::PROFILE_SUSPECT_RATIO,
                ftfof_platform::calibrate::PROFILE_CHI2,
                ftfof_platform::calibrate::PROFILE_STEP,
                ftfof_platform::calibrate::JACOBIAN_STEP
            ),
            fit: &cal,
        },
    )?;
    write_residuals(&a.out.join("residuals.csv"), &cal)?;
    write_atomic(
        &a.out.join("calibration.html"),
        html(&cal, &profile.name, &surface).as_bytes(),
    )?;

    say!(
        ctx,
        "key                              start        fitted       std.error    identifiable"
    );
    for k in &cal.keys {
        say!(
            ctx,
            "{:<32} {:<12.6} {:<12.6} {:<12} {}",
            k.key,
            k.start,
            k.fitted,
            k.std_error
                .map(|s| format!("{s:.3e}"))
                .unwrap_or_else(|| "-".into()),
            match &k.why_not {
                None if k.at_bound => "yes (at a bound)".to_string(),
                None => "yes".to_string(),
                Some(w) => format!("NO: {w}"),
            }
        );
    }
    say!(
        ctx,
        "loss {:.5} -> {:.5} on {} fit trial(s); max F_d error {:.1} % mean, {:.1} % worst",
        cal.start_loss,
        cal.fit_loss,
        cal.fit_errors.trials,
        100.0 * cal.fit_errors.max_fd_rel,
        100.0 * cal.fit_errors.max_fd_rel_worst
    );
    if let (Some(l), Some(e)) = (cal.holdout_loss, &cal.holdout_errors) {
        say!(
            ctx,
            "held out: loss {:.5} on {} trial(s); max F_d error {:.1} % mean, {:.1} % worst",
            l,
            e.trials,
            100.0 * e.max_fd_rel,
            100.0 * e.max_fd_rel_worst
        );
    }
    if let Some(w) = &cal.holdout_warning {
        say!(ctx, "WARNING: {w}");
    }
    for t in &cal.targets {
        say!(
            ctx,
            "target {} {} {}: {} ± {} -> simulated {}{}",
            t.source,
            t.trajectory,
            t.figure,
            t.target,
            t.tol,
            t.simulated
                .map(|v| format!("{v:.4}"))
                .unwrap_or_else(|| "none (no detachment)".into()),
            if t.within {
                ""
            } else {
                "  OUTSIDE the tolerance"
            }
        );
    }
    if cal.keys.iter().any(|k| !k.identifiable) {
        say!(
            ctx,
            "WARNING: some keys are not identifiable from these data; their fitted values are one of many equally good ones"
        );
    }
    say!(
        ctx,
        "{} evaluations in {:.1} s; wrote {}",
        cal.evals,
        elapsed,
        a.out.display()
    );
    if cal.interrupted {
        write_json(&checkpoint, &cache)?;
        return Err(miette!(
            "interrupted: {} holds the best point found so far (fit.json says \"interrupted\": true); rerun with --resume to fit to the end from {}",
            a.out.display(),
            checkpoint.display()
        ));
    }
    if checkpoint.exists() {
        std::fs::remove_file(&checkpoint)
            .into_diagnostic()
            .wrap_err_with(|| format!("cannot remove {}", checkpoint.display()))?;
    }
    Ok(())
}

fn write_platform_toml(
    path: &Path,
    table: &toml::Table,
    cal: &Calibration,
    surface: &str,
    profile: &ftfof_profile::Profile,
) -> Result<()> {
    let mut root = toml::Table::new();
    root.insert("platform".into(), toml::Value::Table(table.clone()));
    let body = toml::to_string(&root).into_diagnostic()?;
    let surface_note = if cal.keys.iter().any(|k| k.key.starts_with("surface.")) {
        format!(
            "# Surface keys were fitted: the calibrated `{surface}` plate is [platform.surface.custom];\n# use it with --surface custom.\n"
        )
    } else {
        format!("# Fitted on surface `{surface}`.\n")
    };
    let text = format!(
        "# The [platform] table fitted by `ftfof calibrate` for {} (see fit.json).\n# Paste it into the profile, or pass it as `ftfof acquire --platform-file`.\n{surface_note}{body}",
        profile.name
    );
    write_atomic(path, text.as_bytes())
}

fn write_residuals(path: &Path, cal: &Calibration) -> Result<()> {
    let header: Vec<String> = [
        "trial",
        "path",
        "split",
        "series",
        "n",
        "rms",
        "max_abs",
        "delay_s",
        "rec_max_fd_n",
        "sim_max_fd_n",
        "rec_max_fp_n",
        "sim_max_fp_n",
        "rec_max_jitter_mps2",
        "sim_max_jitter_mps2",
        "rec_t_detach_s",
        "sim_t_detach_s",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let opt = |v: Option<f64>| v.map(num).unwrap_or_default();
    let mut rows = Vec::new();
    for t in &cal.trials {
        for r in &t.residuals {
            rows.push(vec![
                t.id.clone(),
                t.path.display().to_string(),
                t.split.to_string(),
                r.series.to_string(),
                r.n.to_string(),
                num(r.rms),
                num(r.max_abs),
                num(t.delay_s),
                num(t.recorded.max_fd_n),
                num(t.simulated.max_fd_n),
                num(t.recorded.max_fp_n),
                num(t.simulated.max_fp_n),
                opt(t.recorded.max_jitter_mps2),
                opt(t.simulated.max_jitter_mps2),
                opt(t.recorded.t_detach_s),
                opt(t.simulated.t_detach_s),
            ]);
        }
    }
    write_csv(path, &header, &rows)
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// An inline SVG of recorded vs simulated F_z.
fn svg(series: &ftfof_platform::calibrate::TrialSeries) -> String {
    let (w, h) = (560.0, 200.0);
    let t_max = series.t_s.last().copied().unwrap_or(1.0).max(1e-9);
    let all = series.recorded_fz_n.iter().chain(&series.simulated_fz_n);
    let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
        (a.min(v), b.max(v))
    });
    let span = (hi - lo).max(1e-9);
    let line = |v: &[f64], colour: &str| {
        let pts: Vec<String> = series
            .t_s
            .iter()
            .zip(v)
            .map(|(t, y)| {
                format!(
                    "{:.1},{:.1}",
                    40.0 + (w - 50.0) * t / t_max,
                    h - 20.0 - (h - 30.0) * (y - lo) / span
                )
            })
            .collect();
        format!(
            "<polyline fill=\"none\" stroke=\"{colour}\" stroke-width=\"1\" points=\"{}\"/>",
            pts.join(" ")
        )
    };
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\"><text x=\"4\" y=\"12\" font-size=\"10\">{} — F_z (N) {:.2}..{:.2} over 0..{:.2} s; black recorded, red simulated</text>{}{}</svg>",
        esc(&series.id),
        lo,
        hi,
        t_max,
        line(&series.recorded_fz_n, "black"),
        line(&series.simulated_fz_n, "red")
    )
}

fn html(cal: &Calibration, profile: &str, surface: &str) -> String {
    let mut s = String::new();
    s.push_str("<!doctype html><html><head><meta charset=\"utf-8\"><title>ftfof calibration</title><style>body{font-family:sans-serif;max-width:1000px;margin:auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px;font-size:13px}</style></head><body>");
    s.push_str(&format!(
        "<h1>Calibration: {} on {}</h1><p>{}</p><p>Loss {:.5} at the start, {:.5} fitted ({} evaluations){}</p>",
        esc(profile),
        esc(surface),
        esc(&cal.optimiser),
        cal.start_loss,
        cal.fit_loss,
        cal.evals,
        cal.holdout_loss
            .map(|l| format!("; held out {l:.5}"))
            .unwrap_or_default()
    ));
    if let Some(w) = &cal.holdout_warning {
        s.push_str(&format!("<p><b>Warning:</b> {}</p>", esc(w)));
    }
    s.push_str("<h2>Parameters</h2><table><tr><th>key</th><th>start</th><th>fitted</th><th>bounds</th><th>std. error</th><th>identifiable</th></tr>");
    for k in &cal.keys {
        s.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>{:.6}</td><td>{}..{}</td><td>{}</td><td>{}</td></tr>",
            esc(&k.key),
            k.start,
            k.fitted,
            k.lower,
            k.upper,
            k.std_error
                .map(|v| format!("{v:.3e}"))
                .unwrap_or_else(|| "-".into()),
            esc(k
                .why_not
                .as_deref()
                .map(|w| format!("NO: {w}"))
                .as_deref()
                .unwrap_or("yes"))
        ));
    }
    s.push_str("</table><h2>Correlations</h2><table><tr><th></th>");
    for k in &cal.keys {
        s.push_str(&format!("<th>{}</th>", esc(&k.key)));
    }
    s.push_str("</tr>");
    for (k, row) in cal.keys.iter().zip(&cal.correlation) {
        s.push_str(&format!("<tr><th>{}</th>", esc(&k.key)));
        for v in row {
            s.push_str(&format!("<td>{v:.3}</td>"));
        }
        s.push_str("</tr>");
    }
    s.push_str("</table><h2>Recorded vs simulated</h2>");
    for ser in &cal.series {
        s.push_str(&svg(ser));
        s.push_str("<br>");
    }
    s.push_str("<h2>Residuals</h2><table><tr><th>trial</th><th>split</th><th>delay (ms)</th><th>series</th><th>RMS</th><th>max |r|</th><th>max F_d rec / sim (N)</th><th>max jitter rec / sim (m/s²)</th></tr>");
    for t in &cal.trials {
        for r in &t.residuals {
            s.push_str(&format!(
                "<tr><td>{}</td><td>{}</td><td>{:.2}</td><td>{}</td><td>{:.4}</td><td>{:.4}</td><td>{:.3} / {:.3}</td><td>{} / {}</td></tr>",
                esc(&t.id),
                t.split,
                1e3 * t.delay_s,
                r.series,
                r.rms,
                r.max_abs,
                t.recorded.max_fd_n,
                t.simulated.max_fd_n,
                t.recorded.max_jitter_mps2.map(|v| format!("{v:.1}")).unwrap_or_else(|| "-".into()),
                t.simulated.max_jitter_mps2.map(|v| format!("{v:.1}")).unwrap_or_else(|| "-".into()),
            ));
        }
    }
    s.push_str("</table>");
    if !cal.targets.is_empty() {
        s.push_str("<h2>Summary targets</h2><table><tr><th>row</th><th>trajectory</th><th>figure</th><th>target ± tol</th><th>simulated</th><th>within</th></tr>");
        for t in &cal.targets {
            s.push_str(&format!(
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{} ± {}</td><td>{}</td><td>{}</td></tr>",
                esc(&t.source),
                esc(&t.trajectory),
                t.figure,
                t.target,
                t.tol,
                t.simulated
                    .map(|v| format!("{v:.4}"))
                    .unwrap_or_else(|| "no detachment".into()),
                if t.within { "yes" } else { "NO" }
            ));
        }
        s.push_str("</table>");
    }
    s.push_str("</body></html>\n");
    s
}
