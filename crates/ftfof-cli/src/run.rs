//! `ftfof run`: flags → [`Study`] → [`Study::run`], with the terminal's events.

use crate::terminal;
use clap::Args;
use ftfof_study::{Ctx, RunOptions, RunOutcome, Study, StudyOverrides};
use miette::Result;
use std::path::PathBuf;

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

/// `ftfof run`.
pub fn run(a: RunArgs) -> Result<RunOutcome> {
    let study = Study::resolve(
        a.study.as_deref(),
        &StudyOverrides {
            profile: a.profile.clone(),
            quick: a.quick,
            seed: a.seed,
            out: a.out.clone(),
            platform_file: a.platform_file.clone(),
        },
    )?;
    let (events, cancel) = terminal::run_events(a.quiet, a.json);
    let outcome = study.run(
        &Ctx::new(&events, &cancel),
        &RunOptions {
            force: a.force,
            argv: std::env::args().collect(),
            git_revision: option_env!("FTFOF_GIT_REVISION")
                .map(str::to_string)
                .filter(|s| !s.is_empty()),
        },
    );
    // Under --quiet the run says nothing but the final table.
    if a.quiet
        && !a.json
        && let Ok(t) = std::fs::read_to_string(study.out.join("compare/table.md"))
    {
        print!("{t}");
    }
    outcome
}
