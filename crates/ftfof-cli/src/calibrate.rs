//! `ftfof calibrate`: flags → [`CalibrateSettings`] → `ftfof_study::calibrate`.

use crate::terminal;
use clap::Args;
use ftfof_study::calibrate::CalibrateSettings;
use ftfof_study::{Ctx, load_profile};
use miette::Result;
use std::path::PathBuf;

/// Arguments of `ftfof calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Built-in profile name or path to a TOML profile (its [platform] table is the start).
    #[arg(long, default_value = "mst-m3f")]
    pub profile: String,
    /// Data set folder (trial folders + manifest.json), real or virtual; repeatable.
    #[arg(long = "data", required_unless_present = "targets")]
    pub data: Vec<PathBuf>,
    /// Summary targets (CSV) for figures published without series: columns `trajectory`
    /// (a `*.trajectory.json` file relative to the CSV, `paper-optimum`, or a baseline
    /// `KIND@LIFT_M` such as `polynomial@0.064`), `surface`, and any of `max_fd_n`,
    /// `max_fp_n`, `max_jitter_mps2`, `detach_height_m`, each with its tolerance column
    /// (`max_fd_tol_n`, `max_fp_tol_n`, `max_jitter_tol_mps2`, `detach_height_tol_m`).
    #[arg(long)]
    pub targets: Option<PathBuf>,
    /// Free keys, comma separated, each `key` or `key=lo..hi` (SI units), e.g.
    /// `surface.g0_npm=20..120,foot.a0_m,body.natural_frequency_hz`.
    #[arg(long, value_delimiter = ',', required = true)]
    pub free: Vec<String>,
    /// Output folder: platform.toml, fit.json, residuals.csv, calibration.html.
    #[arg(long)]
    pub out: PathBuf,
    /// Surface the recordings were made on (default: the first trial's plate.surface_id);
    /// every trial must match.
    #[arg(long)]
    pub surface: Option<String>,
    /// Seed of the random starts and of the holdout split.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Optimiser (Levenberg–Marquardt) starts: the first at the preset, the others at the best
    /// points of a seeded Latin hypercube over the bounds.
    #[arg(long, default_value_t = 3)]
    pub starts: usize,
    /// Loss evaluations per start (a Jacobian of the search counts as p + 1, p the free keys).
    #[arg(long, default_value_t = 300)]
    pub max_evals: usize,
    /// Fraction of the trials held out of the fit and used to check it (0 = none).
    #[arg(long, default_value_t = 0.0)]
    pub holdout: f64,
    /// k-fold cross-validation after the fit: K more fits, each with one of K seeded folds of
    /// the trials held out; the held-out errors per fold are printed and go to fit.json (`folds`).
    #[arg(long)]
    pub folds: Option<usize>,
    /// Resume an interrupted fit from OUT/checkpoint.json (written on Ctrl-C): its loss
    /// evaluations are replayed, so the result is the uninterrupted fit's.
    #[arg(long)]
    pub resume: bool,
    /// Weight of the F_d window in the loss.
    #[arg(long, default_value_t = 1.0)]
    pub weight_fd: f64,
    /// Weight of the F_p window.
    #[arg(long, default_value_t = 1.0)]
    pub weight_fp: f64,
    /// Weight of the IMU series (where recorded; compared from the plate ready at the landing
    /// point to the end, the landing's ring-down). Low by default: the IMU is noisy (0.5 m/s²)
    /// and the default is the one the recovery tests measured.
    #[arg(long, default_value_t = 0.1)]
    pub weight_imu: f64,
    /// Weight of all summary targets together.
    #[arg(long, default_value_t = 1.0)]
    pub weight_targets: f64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write into an output folder that already holds files.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// `ftfof calibrate`.
pub fn calibrate(a: CalibrateArgs) -> Result<()> {
    let profile = load_profile(&a.profile)?;
    let (events, cancel) = terminal::with_bars(a.quiet);
    let settings = CalibrateSettings {
        data: a.data,
        targets: a.targets,
        free: a.free,
        out: a.out,
        surface: a.surface,
        seed: a.seed,
        starts: a.starts,
        max_evals: a.max_evals,
        holdout: a.holdout,
        folds: a.folds,
        resume: a.resume,
        weight_fd: a.weight_fd,
        weight_fp: a.weight_fp,
        weight_imu: a.weight_imu,
        weight_targets: a.weight_targets,
        threads: a.threads,
        force: a.force,
    };
    ftfof_study::calibrate::calibrate(&Ctx::new(&events, &cancel), &profile, &settings)
}
