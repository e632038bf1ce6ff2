//! `ftfof compare`: the selected optimum against the baselines on the acquisition platform —
//! the paper's Table 2 (max detachment force, max pre-pressure, max body jitter, and the
//! reductions against the polynomial baseline).

use crate::commands::load_profile;
use crate::output::{num, write_atomic, write_csv, write_json};
use crate::progress;
use clap::Args;
use ftfof_core::{Baseline, BaselineKind, BezierTrajectory, FootCurve, Samples};
use ftfof_platform::{
    BuildOptions, FlagPolicy, ImportOptions, PlatformParams, RobotInfo, TrajectoryType, TrialSpec,
    build_dataset, import_dataset,
};
use ftfof_profile::trajectory_file::TrajectoryFile;
use ftfof_profile::{ConstraintValues, Profile, random_feasible_bezier};
use miette::{IntoDiagnostic, Result, WrapErr, miette};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Arguments of `ftfof compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Built-in profile name or path to a TOML profile.
    #[arg(long, default_value = "mst-m3f")]
    pub profile: String,
    /// The optimum as a trajectory file (`optimize/selected.trajectory.json`).
    #[arg(long)]
    pub trajectory: PathBuf,
    /// Adhesion plate of the virtual platform: glass, painted, rough or custom.
    #[arg(long, default_value = "painted")]
    pub surface: String,
    /// Lift height of the analytic baselines, m (default: the optimum's apex, a comparable lift).
    #[arg(long)]
    pub lift: Option<f64>,
    /// Seed of the platform and of the random feasible Bezier baseline.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output folder (recordings, table.json, table.csv, table.md).
    #[arg(long)]
    pub out: PathBuf,
    /// Overwrite an output folder that already holds recordings.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// A fitted `[platform]` table (`ftfof calibrate`'s `platform.toml`) instead of the
    /// profile's own.
    #[arg(long)]
    pub platform_file: Option<PathBuf>,
}

/// One trajectory of the comparison.
#[derive(Debug, Clone, Serialize)]
pub struct CompareRow {
    /// "optimal", "polynomial", "cycloid", "random-bezier", …
    pub trajectory: String,
    /// Whether the pad detached completely (the photo switch fired); without it there is no
    /// detachment window and no landing, so the force figures are absent.
    pub detached: bool,
    /// Max detachment force, N.
    pub max_detachment_force_n: Option<f64>,
    /// Max pre-pressure, N.
    pub max_prepressure_n: Option<f64>,
    /// Max body jitter |a| over the whole trial (detachment and landing), m/s².
    pub max_body_jitter_mps2: Option<f64>,
    /// Max body jitter during detachment only ([0, t_switch + 50 ms]), m/s².
    pub max_detachment_jitter_mps2: Option<f64>,
    /// Max body jitter in the landing window (model-grid instants t ≥ T2, the measured f_b2),
    /// m/s².
    pub max_landing_jitter_mps2: Option<f64>,
    /// Change of max F_d against the polynomial baseline, % (negative = lower; the sign
    /// convention of every file `compare` writes, and the paper's).
    pub fd_change_vs_polynomial_pct: Option<f64>,
    /// Change of max jitter against the polynomial baseline, % (negative = lower).
    pub jitter_change_vs_polynomial_pct: Option<f64>,
    /// Change of the detachment jitter against the polynomial baseline, % (negative = lower).
    pub detachment_jitter_change_vs_polynomial_pct: Option<f64>,
    /// Whether the trajectory meets the profile's curve constraints.
    pub meets_profile_constraints: bool,
    /// The constraints it breaks.
    pub violated: Vec<String>,
    /// Platform flags of the run.
    pub flags: Vec<String>,
    /// The film's smallest bend radius during the peel on the platform, m (the tensioned
    /// elastica of `ftfof_platform::sim::film_bend_radius`; compare with
    /// [`CompareTable::film_min_bend_radius_m`]).
    pub min_film_bend_radius_m: Option<f64>,
    /// Lift height used (analytic baselines), m.
    pub lift_height_m: Option<f64>,
}

/// The paper's Table 2 (MST-M3F, real hardware): polynomial, cycloidal, random Bezier, optimal.
#[derive(Debug, Clone, Serialize)]
pub struct PaperRow {
    /// Trajectory name.
    pub trajectory: &'static str,
    /// Max detachment force, N.
    pub max_detachment_force_n: f64,
    /// Max pre-pressure, N.
    pub max_prepressure_n: f64,
    /// Max body jitter, m/s².
    pub max_body_jitter_mps2: f64,
}

/// Everything `compare` found.
#[derive(Debug, Clone, Serialize)]
pub struct CompareTable {
    /// Profile name.
    pub profile: String,
    /// Surface of the virtual platform.
    pub surface: String,
    /// Duration of every trajectory, s.
    pub duration_s: f64,
    /// The film's minimum bend radius f_c of the profile's foot, m.
    pub film_min_bend_radius_m: f64,
    /// Rows, optimal first.
    pub rows: Vec<CompareRow>,
    /// The paper's figures for MST-M3F (measured on real hardware), when the profile is MST-M3F.
    pub paper: Option<Vec<PaperRow>>,
    /// How to read the figures.
    pub note: String,
}

const PAPER_M3F: [(&str, f64, f64, f64); 4] = [
    ("polynomial", 7.49, 5.41, 327.27),
    ("cycloid", 7.24, 5.21, 285.22),
    ("random-bezier", 6.11, 5.85, 141.30),
    ("optimal", 5.40, 5.85, 58.41),
];

fn constraints_of(
    p: &Profile,
    s: &Samples,
    cps: Option<&ftfof_core::ControlPoints>,
) -> Result<(bool, Vec<String>)> {
    let mut cv = ConstraintValues::default();
    p.constraints
        .evaluate_samples_into(s, cps, &mut cv)
        .map_err(|e| miette!("{e}"))?;
    let violated = p.constraints.violated(&cv);
    Ok((violated.is_empty(), violated))
}

/// Reads a trajectory file and checks it against the profile.
pub fn read_trajectory(path: &Path) -> Result<BezierTrajectory> {
    let file = TrajectoryFile::read(path).map_err(|e| miette!("{e}"))?;
    file.to_trajectory()
        .map_err(|e| miette!("{}: {e}", path.display()))
}

/// Runs the comparison and returns the table (also written to `out`).
pub fn run_compare(
    p: &Profile,
    optimum: &BezierTrajectory,
    a: &CompareArgs,
) -> Result<CompareTable> {
    let params = PlatformParams::from_profile(p, &a.surface).map_err(|e| miette!("{e}"))?;
    let duration = optimum.duration();
    let fine = optimum.sample(20_001).map_err(|e| miette!("{e}"))?;
    let lift = a.lift.unwrap_or(fine.max_z() - p.start.z);
    if !(lift.is_finite() && lift >= 0.0) {
        return Err(miette!("--lift must be a finite height >= 0 m, got {lift}"));
    }
    let mut specs = vec![TrialSpec::bezier(
        "optimal",
        optimum.clone(),
        None,
        TrajectoryType::FtfofBezier5x3,
    )];
    let mut checks = vec![(
        "optimal".to_string(),
        constraints_of(
            p,
            &optimum.sample(p.samples).map_err(|e| miette!("{e}"))?,
            Some(optimum.control_points()),
        )?,
        None,
    )];
    for kind in [
        BaselineKind::Polynomial,
        BaselineKind::Cycloid,
        BaselineKind::LowImpactCycloid,
        BaselineKind::MitCheetah,
    ] {
        let b =
            Baseline::new(kind, p.start, p.landing, lift, duration).map_err(|e| miette!("{e}"))?;
        let s = b.sample(p.samples).map_err(|e| miette!("{e}"))?;
        checks.push((
            kind.name().to_string(),
            constraints_of(p, &s, None)?,
            Some(lift),
        ));
        specs.push(TrialSpec::baseline(kind.name(), b));
    }
    // The random feasible Bezier baseline: the profile's own timing scaled to the optimum's duration.
    let mut q = p.clone();
    let k = duration / p.durations.total();
    q.durations = ftfof_core::SegmentDurations {
        detachment_s: p.durations.detachment_s * k,
        swing_s: p.durations.swing_s * k,
        adhesion_s: p.durations.adhesion_s * k,
    };
    match random_feasible_bezier(&q, a.seed) {
        Ok(t) => {
            let tr = q.trajectory(&t.decision).map_err(|e| miette!("{e}"))?;
            checks.push((
                "random-bezier".to_string(),
                constraints_of(
                    &q,
                    &tr.sample(q.samples).map_err(|e| miette!("{e}"))?,
                    Some(tr.control_points()),
                )?,
                None,
            ));
            specs.push(TrialSpec::bezier(
                "random-bezier",
                tr,
                Some(t.decision),
                TrajectoryType::RandomBezier,
            ));
        }
        Err(e) => crate::say!("random-bezier: no feasible draw ({e})"),
    }

    let rec_dir = a.out.join("recordings");
    if rec_dir.exists() {
        if !a.force {
            return Err(miette!(
                help = "pass --force to redo it",
                "{} already holds a comparison",
                rec_dir.display()
            ));
        }
        std::fs::remove_dir_all(&rec_dir)
            .into_diagnostic()
            .wrap_err_with(|| format!("cannot clear {}", rec_dir.display()))?;
    }
    let pb = progress::bar(specs.len() as u64, "compare", a.quiet);
    build_dataset(
        &rec_dir,
        &specs,
        &params,
        &RobotInfo::from_profile(p),
        BuildOptions {
            master_seed: a.seed,
            threads: 2,
        },
        &|done, _| pb.set_position(done as u64),
    )
    .map_err(|e| miette!("{e}"))?;
    pb.finish_and_clear();
    // A run whose pad never detached is a result of the comparison, not a broken recording:
    // import the others and report it as such.
    let opts = ImportOptions {
        skip_bad: true,
        n_steps: p.samples,
        jitter_sigma: p.jitter_threshold_sigma,
        flag_policy: FlagPolicy::KeepAll,
    };
    // Every run failing to detach (MST-Q's placeholder foot on a short lift) is a table of
    // non-detached rows, not an error.
    let (trials, skipped) = match import_dataset(&rec_dir, &opts) {
        Ok(r) => (r.dataset.trials, r.skipped),
        Err(ftfof_platform::ImportError::Empty { skipped, .. }) => (Vec::new(), skipped),
        Err(e) => return Err(miette!("{e}")),
    };

    let mut rows = Vec::new();
    for (name, (ok, violated), lift) in checks {
        let row = match trials.iter().find(|t| t.id == name) {
            Some(t) => CompareRow {
                trajectory: name,
                detached: true,
                max_detachment_force_n: Some(t.features.max_fd_n),
                max_prepressure_n: Some(t.features.max_fp_n),
                max_body_jitter_mps2: t.features.max_abs_accel_mps2,
                max_detachment_jitter_mps2: t.features.max_abs_accel_detachment_mps2,
                max_landing_jitter_mps2: t.features.max_abs_accel_landing_mps2,
                fd_change_vs_polynomial_pct: None,
                jitter_change_vs_polynomial_pct: None,
                detachment_jitter_change_vs_polynomial_pct: None,
                meets_profile_constraints: ok,
                violated,
                flags: t.flags.names().iter().map(|s| s.to_string()).collect(),
                min_film_bend_radius_m: t.features.min_film_bend_radius_m,
                lift_height_m: lift,
            },
            None => {
                let skipped = skipped
                    .iter()
                    .find(|s| s.dir.file_name().is_some_and(|n| n == name.as_str()));
                let Some(skipped) = skipped else {
                    return Err(miette!(
                        "the comparison run of {name} is missing from {}",
                        rec_dir.display()
                    ));
                };
                CompareRow {
                    trajectory: name,
                    detached: false,
                    max_detachment_force_n: None,
                    max_prepressure_n: None,
                    max_body_jitter_mps2: None,
                    max_detachment_jitter_mps2: None,
                    max_landing_jitter_mps2: None,
                    fd_change_vs_polynomial_pct: None,
                    jitter_change_vs_polynomial_pct: None,
                    detachment_jitter_change_vs_polynomial_pct: None,
                    meets_profile_constraints: ok,
                    violated,
                    // Paths relative to the comparison folder, so that the same study in two
                    // folders writes the same table.
                    flags: skipped
                        .problems
                        .iter()
                        .map(|p| {
                            let file = p.file.strip_prefix(&a.out).unwrap_or(&p.file);
                            match p.line {
                                Some(l) => format!("{}:{l}: {}", file.display(), p.message),
                                None => format!("{}: {}", file.display(), p.message),
                            }
                        })
                        .collect(),
                    min_film_bend_radius_m: None,
                    lift_height_m: lift,
                }
            }
        };
        rows.push(row);
    }
    if let Some(poly) = rows.iter().find(|r| r.trajectory == "polynomial").cloned() {
        let change = |base: Option<f64>, x: Option<f64>| match (base, x) {
            (Some(b), Some(v)) if b > 0.0 => Some(100.0 * (v - b) / b),
            _ => None,
        };
        for r in &mut rows {
            r.fd_change_vs_polynomial_pct =
                change(poly.max_detachment_force_n, r.max_detachment_force_n);
            r.jitter_change_vs_polynomial_pct =
                change(poly.max_body_jitter_mps2, r.max_body_jitter_mps2);
            r.detachment_jitter_change_vs_polynomial_pct = change(
                poly.max_detachment_jitter_mps2,
                r.max_detachment_jitter_mps2,
            );
        }
    }
    let paper = (p.name == "MST-M3F").then(|| {
        PAPER_M3F
            .iter()
            .map(|&(t, fd, fp, j)| PaperRow {
                trajectory: t,
                max_detachment_force_n: fd,
                max_prepressure_n: fp,
                max_body_jitter_mps2: j,
            })
            .collect()
    });
    let has_paper = paper.is_some();
    let table = CompareTable {
        profile: p.name.clone(),
        surface: params.surface.id.clone(),
        duration_s: duration,
        film_min_bend_radius_m: p.foot.min_bend_radius_m,
        rows,
        paper,
        note: format!(
            "ours: the virtual platform (physics-model.md), sensed force and IMU-mode acceleration of one run each \
(max jitter over the whole trial includes the landing impact; the detachment column stops 50 ms after the photo switch); {} \
Changes are against the polynomial baseline, in % (negative = lower). The film's smallest bend radius is the platform's \
elastica radius at the peel front (crates/ftfof-platform/README.md) against the foot's f_c.",
            if has_paper {
                "the paper's: MST-M3F on real hardware (force on the platform, jitter from the robot's body IMU while climbing)."
                    .to_string()
            } else {
                format!(
                    "the paper reports Table 2 for MST-M3F only, so there are no paper figures for {}.",
                    p.name
                )
            }
        ),
    };
    write_json(&a.out.join("table.json"), &table)?;
    let header: Vec<String> = [
        "trajectory",
        "detached",
        "max_fd_N",
        "max_fp_N",
        "max_jitter_mps2",
        "max_detachment_jitter_mps2",
        "fd_change_vs_polynomial_pct",
        "jitter_change_vs_polynomial_pct",
        "detachment_jitter_change_vs_polynomial_pct",
        "meets_constraints",
        "violated",
        "flags",
        "min_film_bend_radius_m",
        "f_c_m",
        "max_landing_jitter_mps2",
    ]
    .map(String::from)
    .to_vec();
    let opt = |v: Option<f64>| v.map(num).unwrap_or_default();
    let csv_rows: Vec<Vec<String>> = table
        .rows
        .iter()
        .map(|r| {
            vec![
                r.trajectory.clone(),
                r.detached.to_string(),
                opt(r.max_detachment_force_n),
                opt(r.max_prepressure_n),
                opt(r.max_body_jitter_mps2),
                opt(r.max_detachment_jitter_mps2),
                opt(r.fd_change_vs_polynomial_pct),
                opt(r.jitter_change_vs_polynomial_pct),
                opt(r.detachment_jitter_change_vs_polynomial_pct),
                r.meets_profile_constraints.to_string(),
                r.violated.join(" "),
                r.flags.join(" "),
                opt(r.min_film_bend_radius_m),
                num(table.film_min_bend_radius_m),
                opt(r.max_landing_jitter_mps2),
            ]
        })
        .collect();
    write_csv(&a.out.join("table.csv"), &header, &csv_rows)?;
    write_atomic(&a.out.join("table.md"), markdown(&table).as_bytes())?;
    Ok(table)
}

/// The table as Markdown (also what the terminal shows).
pub fn markdown(t: &CompareTable) -> String {
    let f = |v: Option<f64>, d: usize| v.map(|x| format!("{x:.d$}")).unwrap_or_else(|| "-".into());
    let mut s = format!(
        "Comparison on the virtual platform ({}, surface {}, T = {} s)\n\n",
        t.profile, t.surface, t.duration_s
    );
    let fc_mm = t.film_min_bend_radius_m * 1e3;
    s.push_str(&format!("| trajectory | max F_d (N) | max F_p (N) | max jitter (m/s²) | jitter in detachment (m/s²) | F_d change vs polynomial (%) | jitter change vs polynomial (%) | detachment jitter change vs polynomial (%) | film bend radius (mm) vs f_c = {fc_mm} mm | profile constraints |\n|---|---|---|---|---|---|---|---|---|---|\n"));
    for r in &t.rows {
        let pct = |v: Option<f64>| {
            // Signed change against the polynomial: −55 % means 55 % lower.
            v.map(|x| {
                if x.abs() < 0.5 {
                    "0 %".to_string()
                } else {
                    format!("{x:+.0} %")
                }
            })
            .unwrap_or_else(|| "-".into())
        };
        let cons = if r.meets_profile_constraints {
            "met".to_string()
        } else {
            format!("violated: {}", r.violated.join(", "))
        };
        let cons = if r.detached {
            cons
        } else {
            format!("did not detach completely; {cons}")
        };
        let film = match r.min_film_bend_radius_m {
            Some(v) if v < t.film_min_bend_radius_m => format!("{:.2} < f_c (over-bent)", v * 1e3),
            Some(v) => format!("{:.2} ≥ f_c", v * 1e3),
            None => "-".into(),
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            r.trajectory,
            f(r.max_detachment_force_n, 2),
            f(r.max_prepressure_n, 2),
            f(r.max_body_jitter_mps2, 1),
            f(r.max_detachment_jitter_mps2, 1),
            pct(r.fd_change_vs_polynomial_pct),
            pct(r.jitter_change_vs_polynomial_pct),
            pct(r.detachment_jitter_change_vs_polynomial_pct),
            film,
            cons
        ));
    }
    if let Some(paper) = &t.paper {
        s.push_str("\nThe paper's Table 2 (MST-M3F, real hardware):\n\n| trajectory | max F_d (N) | max F_p (N) | max jitter (m/s²) |\n|---|---|---|---|\n");
        for r in paper {
            s.push_str(&format!(
                "| {} | {:.2} | {:.2} | {:.2} |\n",
                r.trajectory, r.max_detachment_force_n, r.max_prepressure_n, r.max_body_jitter_mps2
            ));
        }
    }
    s.push_str(&format!("\n{}\n", t.note));
    s
}

/// `ftfof compare`.
pub fn compare(a: CompareArgs) -> Result<()> {
    let mut p = load_profile(&a.profile)?;
    if let Some(f) = &a.platform_file {
        crate::calibrate::apply_platform_file(&mut p, f, &a.surface)?;
    }
    let optimum = read_trajectory(&a.trajectory)?;
    let table = run_compare(&p, &optimum, &a)?;
    if !crate::output::is_quiet() {
        print!("{}", markdown(&table));
    }
    let unfit: Vec<&str> = table
        .rows
        .iter()
        .filter(|r| !r.meets_profile_constraints && r.trajectory != "optimal")
        .map(|r| r.trajectory.as_str())
        .collect();
    if !unfit.is_empty() {
        crate::say!(
            "baselines that cannot satisfy {}'s constraints: {}",
            p.name,
            unfit.join(", ")
        );
    }
    crate::say!(
        "wrote {}, {} and {}",
        a.out.join("table.md").display(),
        a.out.join("table.csv").display(),
        a.out.join("table.json").display()
    );
    Ok(())
}
