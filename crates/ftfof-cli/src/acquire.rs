//! `ftfof acquire` and `ftfof import`: flags → settings → `ftfof_study::acquire`.

use crate::terminal;
use clap::Args;
use ftfof_study::acquire::{AcquireSettings, ImportSettings, PlatformKind};
use ftfof_study::{Ctx, load_profile};
use miette::Result;
use std::path::PathBuf;

/// Arguments of `ftfof acquire`.
#[derive(Debug, Args)]
pub struct AcquireArgs {
    /// Acquisition platform.
    #[arg(long, value_enum, default_value = "virtual")]
    pub platform: PlatformKind,
    /// Adhesion plate: glass, painted, rough, or custom (values in the profile's
    /// [platform.surface.custom]).
    #[arg(long, default_value = "painted")]
    pub surface: String,
    /// The climbable trajectory set (trajectories.csv written by `ftfof sample`).
    #[arg(long)]
    pub set: Option<PathBuf>,
    /// A [platform] table (e.g. `ftfof calibrate`'s CAL/platform.toml) that replaces the
    /// profile's own [platform] table.
    #[arg(long)]
    pub platform_file: Option<PathBuf>,
    /// Trajectory files (`*.trajectory.json`, as `optimize`, `refine --platform external` and
    /// `select` write them) to run, each a trial named by its file name.
    #[arg(long = "trajectory", num_args = 1..)]
    pub trajectories: Vec<PathBuf>,
    /// Output folder of the data set.
    #[arg(long)]
    pub out: PathBuf,
    /// Built-in profile name or path to a TOML profile.
    #[arg(long, default_value = "mst-m3f")]
    pub profile: String,
    /// Master seed: trial i uses a seed derived from (seed, i).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also run the profile's baselines (polynomial, cycloid, low-impact cycloid, MIT Cheetah at
    /// H = P_pl,z, and the paper's optimum for built-in profiles) at the same duration.
    #[arg(long)]
    pub baselines: bool,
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

/// Arguments of `ftfof import`.
#[derive(Debug, Args)]
pub struct ImportArgs {
    /// Data set folder (trial folders + manifest.json), or one trial folder.
    pub dir: PathBuf,
    /// Import the good trials of a data set with bad ones (the bad ones are listed).
    #[arg(long)]
    pub skip_bad: bool,
    /// Built-in profile name or path to a TOML profile (sets the model grid and f_s7's m).
    #[arg(long, default_value = "mst-m3f")]
    pub profile: String,
    /// Keep trials whose flags invalidate the measurement (no complete detachment, …).
    #[arg(long)]
    pub keep_flagged: bool,
    /// Where to write the derived series (default: DIR/derived).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// `ftfof acquire`.
pub fn acquire(a: AcquireArgs) -> Result<()> {
    let profile = load_profile(&a.profile)?;
    let (events, cancel) = terminal::with_bars(a.quiet);
    let settings = AcquireSettings {
        platform: a.platform,
        surface: a.surface,
        set: a.set,
        platform_file: a.platform_file,
        trajectories: a.trajectories,
        out: a.out,
        seed: a.seed,
        baselines: a.baselines,
        threads: a.threads,
        force: a.force,
    };
    ftfof_study::acquire::acquire(&Ctx::new(&events, &cancel), &profile, &settings)
}

/// `ftfof import`.
pub fn import(a: ImportArgs) -> Result<()> {
    let profile = load_profile(&a.profile)?;
    let (events, cancel) = terminal::plain();
    let settings = ImportSettings {
        dir: a.dir,
        skip_bad: a.skip_bad,
        keep_flagged: a.keep_flagged,
        out: a.out,
    };
    ftfof_study::acquire::import(&Ctx::new(&events, &cancel), &profile, &settings)
}
