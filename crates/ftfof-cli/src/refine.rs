//! `ftfof refine`: flags → [`RefineSettings`] → `ftfof_study::refine`.

use crate::terminal;
use clap::Args;
use ftfof_study::Ctx;
use ftfof_study::refine::{RefinePlatform, RefineSettings};
use miette::Result;
use std::path::PathBuf;

/// Arguments of `ftfof refine`.
#[derive(Debug, Args)]
pub struct RefineArgs {
    /// The run folder of `ftfof run`.
    #[arg(long)]
    pub run: PathBuf,
    /// Refinement rounds.
    #[arg(long, default_value_t = 3)]
    pub rounds: usize,
    /// Candidates run on the platform per round (the RHS pick included).
    #[arg(long, default_value_t = 8)]
    pub batch: usize,
    /// Maximum epochs of each warm-started retraining (default: a quarter of the run's, ≥ 10).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Generations of each re-optimisation (default: the run's).
    #[arg(long, visible_alias = "gens")]
    pub generations: Option<usize>,
    /// Where the candidates are run.
    #[arg(long, value_enum, default_value = "virtual")]
    pub platform: RefinePlatform,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

/// `ftfof refine`.
pub fn refine(a: RefineArgs) -> Result<()> {
    // --quiet silences the stages' lines as well as the bars (as `ftfof run --quiet`).
    let (events, cancel) = terminal::run_events(a.quiet, false);
    let settings = RefineSettings {
        run: a.run,
        rounds: a.rounds,
        batch: a.batch,
        epochs: a.epochs,
        generations: a.generations,
        platform: a.platform,
    };
    ftfof_study::refine::refine(&Ctx::new(&events, &cancel), &settings)
}
