//! The acquire stage (`ftfof acquire`: run a trajectory set through the virtual platform and write a data set) and
//! `ftfof import` (validate recordings, derive and resample F_d / F_p).

use crate::events::Ctx;
use crate::output::write_atomic;
use crate::say;
use ftfof_core::{
    Baseline, BaselineKind, BezierTrajectory, ControlPoints, DECISION_VARIABLE_NAMES,
    DecisionVector, N_DECISION, Point3, SegmentDurations,
};
use ftfof_platform::reference::{PAPER_OPTIMUM_M3F_MM, PAPER_OPTIMUM_Q_MM, paper_optimum};
use ftfof_platform::{
    BuildOptions, FlagPolicy, ImportError, ImportOptions, PlatformParams, RobotInfo,
    TrajectoryType, TrialSpec, build_dataset, import_dataset,
};
use ftfof_profile::{Profile, ProfileOrigin};
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Which acquisition platform.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum PlatformKind {
    /// The virtual platform (physics-model.md §3). Real recordings come in through `ftfof import`.
    Virtual,
}

/// The settings of an acquisition (`ftfof acquire`, the study's acquire stage).
#[derive(Debug, Clone, PartialEq)]
pub struct AcquireSettings {
    /// Acquisition platform.
    pub platform: PlatformKind,
    /// Adhesion plate: glass, painted, rough, or custom (values in the profile's
    /// [platform.surface.custom]).
    pub surface: String,
    /// The climbable trajectory set (trajectories.csv written by `ftfof sample`).
    pub set: Option<PathBuf>,
    /// A [platform] table (e.g. `ftfof calibrate`'s CAL/platform.toml) that replaces the
    /// profile's own [platform] table.
    pub platform_file: Option<PathBuf>,
    /// Trajectory files (`*.trajectory.json`, as `optimize`, `refine --platform external` and
    /// `select` write them) to run, each a trial named by its file name.
    pub trajectories: Vec<PathBuf>,
    /// Output folder of the data set.
    pub out: PathBuf,
    /// Master seed: trial i uses a seed derived from (seed, i).
    pub seed: u64,
    /// Also run the profile's baselines (polynomial, cycloid, low-impact cycloid, MIT Cheetah at
    /// H = P_pl,z, and the paper's optimum for built-in profiles) at the same duration.
    pub baselines: bool,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Write into an output folder that already holds files.
    pub force: bool,
}

/// The settings of `ftfof import`.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportSettings {
    /// Data set folder (trial folders + manifest.json), or one trial folder.
    pub dir: PathBuf,
    /// Import the good trials of a data set with bad ones (the bad ones are listed).
    pub skip_bad: bool,
    /// Keep trials whose flags invalidate the measurement (no complete detachment, …).
    pub keep_flagged: bool,
    /// Where to write the derived series (default: DIR/derived).
    pub out: Option<PathBuf>,
}

fn num(row: &csv::StringRecord, idx: usize, name: &str, line: u64, path: &Path) -> Result<f64> {
    let raw = row.get(idx).unwrap_or("").trim();
    let v: f64 = raw.parse().map_err(|_| {
        miette!(
            "{}:{line}: column `{name}`: `{raw}` is not a number",
            path.display()
        )
    })?;
    if !v.is_finite() {
        return Err(miette!(
            "{}:{line}: column `{name}` is {v} (NaN and Inf are not allowed)",
            path.display()
        ));
    }
    Ok(v)
}

/// Reads the climbable set CSV of `ftfof sample` into trial specifications.
fn read_set(path: &Path, p: &Profile) -> Result<Vec<TrialSpec>> {
    // Read whole under the series limit: the CSV reader would otherwise grow one endless record
    // (a /dev/zero path) until memory runs out.
    let bytes = ftfof_core::fileio::read_capped(
        path,
        ftfof_core::fileio::MAX_SERIES_BYTES,
        "a trajectory set CSV file",
    )
    .into_diagnostic()
    .wrap_err_with(|| format!("cannot read the trajectory set {}", path.display()))?;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(bytes.as_slice());
    let header = rdr
        .headers()
        .into_diagnostic()
        .wrap_err_with(|| format!("{}:1: cannot read the header", path.display()))?
        .clone();
    let col = |name: &str| -> Result<usize> {
        header.iter().position(|h| h == name).ok_or_else(|| {
            miette!(
                help = "the set is the trajectories.csv that `ftfof sample` writes",
                "{}:1: missing column `{name}`",
                path.display()
            )
        })
    };
    let id_col = col("id")?;
    let profile_col = col("profile")?;
    let dv_cols: Vec<usize> = DECISION_VARIABLE_NAMES
        .iter()
        .map(|n| col(&format!("{n}_m")))
        .collect::<Result<_>>()?;
    let mut cp_cols = Vec::with_capacity(48);
    for i in 0..16 {
        for a in ["x", "y", "z"] {
            cp_cols.push(col(&format!("P{i}{a}_m"))?);
        }
    }
    let d_cols = [col("d1_s")?, col("d2_s")?, col("d3_s")?];
    let mut specs = Vec::new();
    for (k, row) in rdr.records().enumerate() {
        let line = k as u64 + 2;
        let row = row
            .into_diagnostic()
            .wrap_err_with(|| format!("{}:{line}: malformed row", path.display()))?;
        if row.len() != header.len() {
            return Err(miette!(
                "{}:{line}: {} fields, expected {}",
                path.display(),
                row.len(),
                header.len()
            ));
        }
        let prof = row.get(profile_col).unwrap_or("");
        if !prof.eq_ignore_ascii_case(&p.name) {
            return Err(miette!(
                help = "pass the set's profile with --profile",
                "{}:{line}: the trajectory was drawn for profile `{prof}`, but the profile is `{}`",
                path.display(),
                p.name
            ));
        }
        let id: usize = row.get(id_col).unwrap_or("").trim().parse().map_err(|_| {
            miette!(
                "{}:{line}: column `id` is not a non-negative integer",
                path.display()
            )
        })?;
        let mut dv = [0.0; N_DECISION];
        for (j, &c) in dv_cols.iter().enumerate() {
            dv[j] = num(
                &row,
                c,
                &format!("{}_m", DECISION_VARIABLE_NAMES[j]),
                line,
                path,
            )?;
        }
        let mut pts = [Point3::ZERO; 16];
        for (i, pt) in pts.iter_mut().enumerate() {
            let v: Vec<f64> = (0..3)
                .map(|a| {
                    num(
                        &row,
                        cp_cols[3 * i + a],
                        &format!("P{i}{}_m", ["x", "y", "z"][a]),
                        line,
                        path,
                    )
                })
                .collect::<Result<_>>()?;
            *pt = Point3::new(v[0], v[1], v[2]);
        }
        let d: Vec<f64> = ["d1_s", "d2_s", "d3_s"]
            .iter()
            .zip(d_cols)
            .map(|(n, c)| num(&row, c, n, line, path))
            .collect::<Result<_>>()?;
        let durations = SegmentDurations {
            detachment_s: d[0],
            swing_s: d[1],
            adhesion_s: d[2],
        };
        // The set's durations must be the profile's: the set was drawn for it, the trials are
        // resampled onto the profile's grid, and a silently different duration (a 1-s set under
        // a 0.6-s profile) would record trials the models then misread. Both are written in
        // shortest round-trip form, so they compare exactly.
        let expected = p.durations.as_array();
        if let Some(j) = (0..3).find(|&j| d[j] != expected[j]) {
            let name = ["d1_s", "d2_s", "d3_s"][j];
            return Err(miette!(
                help = "draw the set again with this profile (`ftfof sample --profile …`), or \
                        acquire it with the profile it was drawn for",
                "{}:{line}: column `{name}` is {} s, but the profile `{}` (duration_s = {} s) \
                 has segment durations {:?} s: the set was drawn with another duration",
                path.display(),
                d[j],
                p.name,
                p.durations.total(),
                expected,
            ));
        }
        let tr = BezierTrajectory::new(ControlPoints(pts), durations)
            .map_err(|e| miette!("{}:{line}: {e}", path.display()))?;
        specs.push(TrialSpec::bezier(
            format!("sample-{id:05}"),
            tr,
            Some(DecisionVector(dv)),
            TrajectoryType::RandomBezier,
        ));
    }
    if specs.is_empty() {
        return Err(miette!("{}: the set holds no trajectory", path.display()));
    }
    Ok(specs)
}

fn baseline_specs(p: &Profile, duration: f64) -> Result<Vec<TrialSpec>> {
    let lift = p.limits.position_m[1];
    let mut v = Vec::new();
    for kind in BaselineKind::ALL {
        let b = Baseline::new(kind, p.start, p.landing, lift, duration).into_diagnostic()?;
        v.push(TrialSpec::baseline(
            format!("{}{}", ftfof_platform::BASELINE_TRIAL_PREFIX, kind.name()),
            b,
        ));
    }
    let opt = match &p.origin {
        ProfileOrigin::Builtin(n) if n == "mst-m3f" => Some(PAPER_OPTIMUM_M3F_MM),
        ProfileOrigin::Builtin(n) if n == "mst-q" => Some(PAPER_OPTIMUM_Q_MM),
        _ => None,
    };
    if let Some(mm) = opt {
        let mut q = p.clone();
        let scale = duration / p.durations.total();
        q.durations = SegmentDurations {
            detachment_s: p.durations.detachment_s * scale,
            swing_s: p.durations.swing_s * scale,
            adhesion_s: p.durations.adhesion_s * scale,
        };
        let tr = paper_optimum(&q, mm).into_diagnostic()?;
        v.push(TrialSpec::bezier(
            format!("{}paper-optimum", ftfof_platform::BASELINE_TRIAL_PREFIX),
            tr,
            Some(DecisionVector::from_mm(mm)),
            TrajectoryType::FtfofBezier5x3,
        ));
    }
    Ok(v)
}

/// `ftfof acquire`.
pub fn acquire(ctx: &Ctx<'_>, profile: &Profile, a: &AcquireSettings) -> Result<()> {
    let mut p = profile.clone();
    if let Some(f) = &a.platform_file {
        crate::platform_file::apply_platform_file(ctx, &mut p, f, &a.surface)?;
    }
    let params = PlatformParams::from_profile(&p, &a.surface).map_err(|e| {
        miette!(
            help = "surfaces: glass, painted, rough, custom (values in the profile's \
                    [platform.surface.custom]); the [platform] keys are listed in the \
                    ftfof-platform README",
            "{e}"
        )
    })?;
    let mut specs = match &a.set {
        Some(set) => read_set(set, &p)?,
        None => Vec::new(),
    };
    for path in &a.trajectories {
        let tr = crate::compare::read_trajectory(path)?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let id = name
            .strip_suffix(".trajectory.json")
            .or_else(|| name.strip_suffix(".json"))
            .unwrap_or(&name)
            .to_string();
        specs.push(TrialSpec::bezier(
            id,
            tr,
            None,
            ftfof_platform::recording::TrajectoryType::FtfofBezier5x3,
        ));
    }
    if a.baselines {
        let duration = specs
            .first()
            .map(|s| s.trajectory.duration_s)
            .unwrap_or_else(|| p.durations.total());
        specs.extend(baseline_specs(&p, duration)?);
    }
    if specs.is_empty() {
        return Err(miette!(
            help = "draw a set with `ftfof sample`, then `ftfof acquire --set runs/…/trajectories.csv`",
            "nothing to acquire: give --set SAMPLES.csv, --trajectory FILE… and/or --baselines"
        ));
    }
    if a.out.exists() {
        let non_empty = std::fs::read_dir(&a.out)
            .into_diagnostic()
            .wrap_err_with(|| format!("cannot read {}", a.out.display()))?
            .next()
            .is_some();
        if non_empty && !a.force {
            return Err(miette!(
                help = "choose a new folder, or pass --force to write into it",
                "the output folder {} already holds files",
                a.out.display()
            ));
        }
    }
    let threads = a.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    if threads == 0 {
        return Err(miette!("--threads must be at least 1"));
    }
    let pb = ctx.progress("acquire", specs.len() as u64);
    let summary = build_dataset(
        &a.out,
        &specs,
        &params,
        &RobotInfo::from_profile(&p),
        BuildOptions {
            master_seed: a.seed,
            threads,
        },
        &|done, _| pb.set_position(done as u64),
    )
    .into_diagnostic()?;
    pb.finish();
    say!(
        ctx,
        "acquired {} trials on the virtual platform ({}, surface {}, seed {}) into {}",
        specs.len(),
        p.name,
        params.surface.id,
        a.seed,
        a.out.display()
    );
    let mut counts: std::collections::BTreeMap<&str, usize> = Default::default();
    for (_, flags) in &summary.flagged {
        for f in flags {
            *counts.entry(f.as_str()).or_default() += 1;
        }
    }
    if counts.is_empty() {
        say!(ctx, "no trial is flagged");
    } else {
        for (f, n) in &counts {
            say!(ctx, "  {n:5} trial(s) flagged {f}");
        }
        say!(
            ctx,
            "flag policy: {}",
            ftfof_platform::recording::FLAG_POLICY
        );
    }
    if a.baselines {
        say_comparison(ctx, &a.out, &p)?;
    }
    Ok(())
}

/// Prints max F_d, max F_p and max |a| of the baseline runs of a fresh data set.
fn say_comparison(ctx: &Ctx<'_>, dir: &Path, p: &Profile) -> Result<()> {
    let opts = ImportOptions::for_profile(p, true, FlagPolicy::KeepAll);
    let report = match import_dataset(dir, &opts) {
        Ok(r) => r,
        Err(e) => {
            say!(ctx, "comparison not available: {e}");
            return Ok(());
        }
    };
    say!(ctx, "comparison runs (from the sensed recordings):");
    say!(
        ctx,
        "  {:28} {:>10} {:>10} {:>14}",
        "trajectory",
        "max F_d N",
        "max F_p N",
        "max |a| m/s2"
    );
    for t in report
        .dataset
        .trials
        .iter()
        .filter(|t| t.id.starts_with(ftfof_platform::BASELINE_TRIAL_PREFIX))
    {
        let f = &t.features;
        say!(
            ctx,
            "  {:28} {:>10.3} {:>10.3} {:>14.1}",
            &t.id[ftfof_platform::BASELINE_TRIAL_PREFIX.len()..],
            f.max_fd_n,
            f.max_fp_n,
            f.max_abs_accel_mps2.unwrap_or(f64::NAN)
        );
    }
    for s in &report.skipped {
        say!(ctx, "  {} could not be derived:", s.dir.display());
        for pr in &s.problems {
            say!(ctx, "    {pr}");
        }
    }
    Ok(())
}

#[derive(Serialize)]
struct ImportSummary<'a> {
    dir: String,
    profile: &'a str,
    n_steps: usize,
    imported: Vec<&'a str>,
    skipped: Vec<SkippedJson>,
    excluded_flagged: Vec<ExcludedJson<'a>>,
    warnings: &'a [String],
    flag_policy: &'static str,
}

#[derive(Serialize)]
struct SkippedJson {
    dir: String,
    problems: Vec<String>,
}

#[derive(Serialize)]
struct ExcludedJson<'a> {
    id: &'a str,
    flags: &'a [&'static str],
}

/// `ftfof import`.
pub fn import(ctx: &Ctx<'_>, profile: &Profile, a: &ImportSettings) -> Result<()> {
    let p = profile;
    let opts = ImportOptions::for_profile(
        p,
        a.skip_bad,
        if a.keep_flagged {
            FlagPolicy::KeepAll
        } else {
            FlagPolicy::ExcludeInvalid
        },
    );
    let report = import_dataset(&a.dir, &opts).map_err(|e| match e {
        ImportError::Refused(_) => miette!(
            help = "fix the files, or pass --skip-bad to import the good trials (the bad ones are listed)",
            "{e}"
        ),
        other => miette!("{other}"),
    })?;
    for w in &report.warnings {
        say!(ctx, "warning: {w}");
    }
    let ds = &report.dataset;
    say!(
        ctx,
        "imported {} trial(s) from {} onto a {}-sample grid over [0, T]",
        ds.len(),
        a.dir.display(),
        ds.n_steps
    );
    if !report.skipped.is_empty() {
        say!(ctx, "skipped {} bad trial(s):", report.skipped.len());
        for s in &report.skipped {
            say!(ctx, "  {}", s.dir.display());
            for pr in &s.problems {
                say!(ctx, "    {pr}");
            }
        }
    }
    if !report.excluded_flagged.is_empty() {
        say!(
            ctx,
            "excluded {} flagged trial(s) (not valid force measurements; --keep-flagged keeps them):",
            report.excluded_flagged.len()
        );
        for (id, flags) in &report.excluded_flagged {
            say!(ctx, "  {id}: {}", flags.join(", "));
        }
    }
    let out = a.out.clone().unwrap_or_else(|| a.dir.join("derived"));
    write_atomic(&out.join("series.csv"), ds.series_csv().as_bytes())?;
    write_atomic(&out.join("features.csv"), ds.features_csv().as_bytes())?;
    let summary = ImportSummary {
        dir: a.dir.display().to_string(),
        profile: &p.name,
        n_steps: ds.n_steps,
        imported: ds.trials.iter().map(|t| t.id.as_str()).collect(),
        skipped: report
            .skipped
            .iter()
            .map(|s| SkippedJson {
                dir: s.dir.display().to_string(),
                problems: s.problems.iter().map(|p| p.to_string()).collect(),
            })
            .collect(),
        excluded_flagged: report
            .excluded_flagged
            .iter()
            .map(|(id, f)| ExcludedJson { id, flags: f })
            .collect(),
        warnings: &report.warnings,
        flag_policy: ftfof_platform::recording::FLAG_POLICY,
    };
    crate::output::write_json(&out.join("import_report.json"), &summary)?;
    let fd: Vec<f64> = ds.trials.iter().map(|t| t.features.max_fd_n).collect();
    let fp: Vec<f64> = ds.trials.iter().map(|t| t.features.max_fp_n).collect();
    let q = |v: &[f64], f: f64| {
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        s[((s.len() - 1) as f64 * f).round() as usize]
    };
    say!(
        ctx,
        "max F_d 10/50/90 %: {:.2} / {:.2} / {:.2} N; max F_p 10/50/90 %: {:.2} / {:.2} / {:.2} N",
        q(&fd, 0.1),
        q(&fd, 0.5),
        q(&fd, 0.9),
        q(&fp, 0.1),
        q(&fp, 0.5),
        q(&fp, 0.9)
    );
    say!(
        ctx,
        "wrote {} (F_d, F_p on the grid), {} and {}",
        out.join("series.csv").display(),
        out.join("features.csv").display(),
        out.join("import_report.json").display()
    );
    Ok(())
}
