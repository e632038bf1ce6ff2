//! `ftfof train`: flags → [`TrainSettings`] → `ftfof_study::train`.

use crate::terminal;
use clap::Args;
use ftfof_study::Ctx;
use ftfof_study::load_profile;
use ftfof_study::train::{Loss, TrainSettings, TrainTarget};
use miette::Result;
use std::path::PathBuf;

/// Arguments of `ftfof train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// The data set folder (written by `ftfof acquire`, or real recordings); repeat it to train on
    /// several folders at once (trial ids must be unique across them).
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Which model(s) to train.
    #[arg(long, value_enum, default_value = "both")]
    pub target: TrainTarget,
    /// Built-in profile name or path (sets the model grid: trajectory.samples).
    #[arg(long, default_value = "mst-m3f")]
    pub profile: String,
    /// Loss.
    #[arg(long, value_enum, default_value = "dilate")]
    pub loss: Loss,
    /// Hidden size H.
    #[arg(long, default_value_t = 64)]
    pub hidden: usize,
    /// Maximum epochs.
    #[arg(long, default_value_t = 500)]
    pub epochs: usize,
    /// Early stopping patience (epochs without a validation improvement).
    #[arg(long, default_value_t = 30)]
    pub patience: usize,
    /// Adam learning rate.
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Mini-batch size.
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    /// DILATE shape weight α.
    #[arg(long, default_value_t = 0.5)]
    pub alpha: f64,
    /// DILATE smoothing γ.
    #[arg(long, default_value_t = 0.01)]
    pub gamma: f64,
    /// Clip the global gradient norm to this value.
    #[arg(long)]
    pub clip: Option<f64>,
    /// On NaN/Inf: roll back to the last good weights (halving the learning rate) up to this many
    /// times, instead of stopping.
    #[arg(long)]
    pub rollbacks: Option<usize>,
    /// Seed (split, initial weights, shuffling).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Threads: the models (targets and ensemble members) train concurrently, one thread each
    /// while there are at least as many models, the rest go to DILATE (the models do not depend
    /// on it).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Skip trials that fail validation (they are listed) instead of refusing the data set.
    #[arg(long)]
    pub skip_bad: bool,
    /// Output folder for the models (fd/fp .safetensors + .json, loss CSV, checkpoints).
    #[arg(long)]
    pub out: PathBuf,
    /// Continue from the checkpoint in --out (same data; --epochs may be raised).
    #[arg(long)]
    pub resume: bool,
    /// Train an ensemble of K models per target: member 0 is the plain model (fd.safetensors),
    /// members 1..K-1 (fd.m1.safetensors, ...) use seed + k and a bootstrap resample of the same
    /// training split. `ftfof optimize` then scores mean + kappa * spread over the members.
    #[arg(long, default_value_t = 1)]
    pub ensemble: usize,
    /// Start every member from the weights (and normalisation) of the same member in this models
    /// folder instead of random weights (closed-loop refinement retrains this way).
    #[arg(long)]
    pub warm_start: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

impl TrainArgs {
    /// The settings these flags ask for.
    pub fn settings(&self) -> TrainSettings {
        TrainSettings {
            data: self.data.clone(),
            target: self.target,
            loss: self.loss,
            hidden: self.hidden,
            epochs: self.epochs,
            patience: self.patience,
            lr: self.lr,
            batch: self.batch,
            alpha: self.alpha,
            gamma: self.gamma,
            clip: self.clip,
            rollbacks: self.rollbacks,
            seed: self.seed,
            threads: self.threads,
            skip_bad: self.skip_bad,
            out: self.out.clone(),
            resume: self.resume,
            ensemble: self.ensemble,
            warm_start: self.warm_start.clone(),
        }
    }
}

/// `ftfof train`.
pub fn train(a: TrainArgs) -> Result<()> {
    let profile = load_profile(&a.profile)?;
    let (events, cancel) = terminal::with_bars(a.quiet);
    ftfof_study::train::train(&Ctx::new(&events, &cancel), &profile, &a.settings())
}
