//! `ftfof optimize` and `ftfof select`: flags → settings → `ftfof_study::optimize`.

use crate::terminal;
use clap::Args;
use ftfof_study::optimize::{OptimizeSettings, SelectSettings};
use ftfof_study::{Ctx, load_profile};
use miette::Result;
use std::path::PathBuf;

/// Arguments of `ftfof optimize`.
#[derive(Debug, Args)]
pub struct OptimizeArgs {
    /// Built-in profile name or path to a TOML profile.
    #[arg(long, default_value = "mst-m3f")]
    pub profile: String,
    /// Folder holding the two models as `fd.safetensors` and `fp.safetensors` (each with its
    /// `.json` sidecar), as `ftfof train` writes them.
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// The F_d (detachment force) model file (overrides --models).
    #[arg(long)]
    pub fd: Option<PathBuf>,
    /// The F_p (pre-pressure) model file (overrides --models).
    #[arg(long)]
    pub fp: Option<PathBuf>,
    /// Population size (default: the profile's, the paper's 200).
    #[arg(long)]
    pub pop: Option<usize>,
    /// Generations, counted as pymoo's n_gen (default: the profile's, the paper's 2000).
    #[arg(long, visible_alias = "gens")]
    pub generations: Option<usize>,
    /// Compute the hypervolume of the front every this many generations (history.csv).
    #[arg(long, default_value_t = 10)]
    pub hv_every: usize,
    /// Seed (default: the profile's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Threads for the model forward pass and for decoding, sampling and constraining the
    /// rows (the results do not depend on it).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Start from the rows of a climbable set (trajectories.csv of `ftfof sample`).
    #[arg(long)]
    pub initial: Option<PathBuf>,
    /// Output folder (pareto.csv, selected.json, history.csv, pareto_star.svg, optimize.json,
    /// checkpoint.json).
    #[arg(long)]
    pub out: PathBuf,
    /// Continue from out/checkpoint.json (it must come from the same inputs and settings).
    #[arg(long)]
    pub resume: bool,
    /// Write a checkpoint every this many generations.
    #[arg(long, default_value_t = 50)]
    pub checkpoint_every: usize,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Arguments of `ftfof select`.
#[derive(Debug, Args)]
pub struct SelectArgs {
    /// Built-in profile name or path to a TOML profile (the one the front was optimised for).
    #[arg(long, default_value = "mst-m3f")]
    pub profile: String,
    /// The Pareto front (pareto.csv of `ftfof optimize`).
    #[arg(long)]
    pub pareto: PathBuf,
    /// Redundancy factor α (default: the profile's).
    #[arg(long)]
    pub alpha: Option<f64>,
    /// Decay coefficient β (default: the profile's).
    #[arg(long)]
    pub beta: Option<f64>,
    /// Where to write the chosen trajectory (JSON).
    #[arg(long)]
    pub out: PathBuf,
}

/// `ftfof optimize`.
pub fn optimize(a: OptimizeArgs) -> Result<()> {
    let profile = load_profile(&a.profile)?;
    let (events, cancel) = terminal::with_bars(a.quiet);
    let settings = OptimizeSettings {
        models: a.models,
        fd: a.fd,
        fp: a.fp,
        pop: a.pop,
        generations: a.generations,
        hv_every: a.hv_every,
        seed: a.seed,
        threads: a.threads,
        initial: a.initial,
        out: a.out,
        resume: a.resume,
        checkpoint_every: a.checkpoint_every,
    };
    ftfof_study::optimize::optimize(&Ctx::new(&events, &cancel), &profile, &settings)
}

/// `ftfof select`.
pub fn select_cmd(a: SelectArgs) -> Result<()> {
    let profile = load_profile(&a.profile)?;
    let (events, cancel) = terminal::plain();
    let settings = SelectSettings {
        pareto: a.pareto,
        alpha: a.alpha,
        beta: a.beta,
        out: a.out,
    };
    ftfof_study::optimize::select(&Ctx::new(&events, &cancel), &profile, &settings)
}
