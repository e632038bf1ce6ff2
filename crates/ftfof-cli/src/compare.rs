//! `ftfof compare`: flags → [`CompareSettings`] → `ftfof_study::compare`.

use crate::terminal;
use clap::Args;
use ftfof_study::compare::CompareSettings;
use ftfof_study::{Ctx, load_profile};
use miette::Result;
use std::path::PathBuf;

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
    /// Lift height of the fixed reference baselines, m (default: the profile's `[compare]
    /// reference_lift_m` — 64 mm for MST-M3F, 22.9 mm for MST-Q, the apex of the paper's
    /// optimum — else the optimum's apex). A like-for-like set at the optimum's apex is always
    /// measured as well.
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

/// `ftfof compare`.
pub fn compare(a: CompareArgs) -> Result<()> {
    let profile = load_profile(&a.profile)?;
    let (events, cancel) = terminal::with_bars(a.quiet);
    let settings = CompareSettings {
        trajectory: a.trajectory,
        surface: a.surface,
        lift: a.lift,
        seed: a.seed,
        out: a.out,
        force: a.force,
        platform_file: a.platform_file,
    };
    ftfof_study::compare::compare(&Ctx::new(&events, &cancel), &profile, &settings)
}
