//! What a model file records about how its model was made and how to use it: the
//! normalisation constants, the loss and the training configuration.
//!
//! These types are shared by the file format ([`crate::io`], which stores them in the sidecar) and
//! the trainer ([`crate::train`], which fills them in); they live here so that reading and
//! writing a model file needs none of the trainer's code. [`crate::train`] re-exports them under
//! their first paths (`ftfof_model::train::TrainConfig`, …).

use crate::adam::AdamConfig;
use crate::dilate::DilateConfig;
use crate::error::{Result, check_len, invalid};

/// The training loss.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum LossKind {
    /// DILATE with shape weight α and smoothing γ (paper defaults 0.5, 0.01).
    Dilate {
        /// Shape-term weight α.
        alpha: f64,
        /// Soft-min smoothing γ.
        gamma: f64,
    },
    /// Mean squared error over all time steps.
    Mse,
}

impl Default for LossKind {
    fn default() -> Self {
        let d = DilateConfig::default();
        LossKind::Dilate {
            alpha: d.alpha,
            gamma: d.gamma,
        }
    }
}

/// Z-score normalisation constants: `x_n = (x − mean)/std` per input feature, `y_n = (y − mean)/std`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Normalisation {
    /// Mean of each input feature.
    pub input_mean: Vec<f32>,
    /// Standard deviation of each input feature.
    pub input_std: Vec<f32>,
    /// Mean of the target series.
    pub output_mean: f32,
    /// Standard deviation of the target series.
    pub output_std: f32,
}

impl Normalisation {
    /// The identity normalisation for `n_features` inputs.
    pub fn identity(n_features: usize) -> Self {
        Self {
            input_mean: vec![0.0; n_features],
            input_std: vec![1.0; n_features],
            output_mean: 0.0,
            output_std: 1.0,
        }
    }

    /// Checks lengths against `n_features` and that every constant is finite with std > 0.
    pub fn validate(&self, n_features: usize) -> Result<()> {
        check_len(
            "normalisation input_mean",
            &[n_features],
            self.input_mean.len(),
        )?;
        check_len(
            "normalisation input_std",
            &[n_features],
            self.input_std.len(),
        )?;
        let finite = self
            .input_mean
            .iter()
            .chain(&self.input_std)
            .chain([&self.output_mean, &self.output_std])
            .all(|v| v.is_finite());
        let positive = self
            .input_std
            .iter()
            .chain([&self.output_std])
            .all(|&s| s > 0.0);
        if !(finite && positive) {
            return Err(invalid(
                "normalisation",
                "constants must be finite and every std > 0",
            ));
        }
        Ok(())
    }

    /// Normalises `[.., n_features]` rows in place (`x.len()` must be a multiple of the number
    /// of features, and the constants must be valid: see [`Normalisation::validate`]).
    pub fn normalise_inputs(&self, x: &mut [f32]) -> Result<()> {
        let f = self.input_mean.len();
        self.validate(f)?;
        if f == 0 || !x.len().is_multiple_of(f) {
            return Err(invalid(
                "x",
                format!("length {} is not a multiple of {f} features", x.len()),
            ));
        }
        for row in x.chunks_exact_mut(f) {
            for c in 0..f {
                row[c] = (row[c] - self.input_mean[c]) / self.input_std[c];
            }
        }
        Ok(())
    }

    /// Normalises target values in place.
    pub fn normalise_targets(&self, y: &mut [f32]) {
        for v in y {
            *v = (*v - self.output_mean) / self.output_std;
        }
    }

    /// Maps normalised outputs back to physical units in place.
    pub fn denormalise_outputs(&self, y: &mut [f32]) {
        for v in y {
            *v = *v * self.output_std + self.output_mean;
        }
    }
}

/// What to do when a loss or gradient becomes NaN or infinite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "policy", rename_all = "snake_case")]
pub enum NanPolicy {
    /// Stop with [`ModelError::Diverged`](crate::ModelError::Diverged) naming the epoch and batch.
    Stop,
    /// Restore the weights and Adam state of the start of the epoch, halve the learning rate and go
    /// on with the next epoch; after `max_rollbacks` roll-backs, stop as [`NanPolicy::Stop`].
    RollBack {
        /// Maximum number of roll-backs in a run.
        max_rollbacks: usize,
    },
}

/// Training configuration (all of it is recorded in the model's sidecar).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrainConfig {
    /// Hidden size H (64).
    pub hidden_size: usize,
    /// The loss (DILATE α = 0.5, γ = 0.01).
    pub loss: LossKind,
    /// Adam hyper-parameters (PyTorch defaults).
    pub adam: AdamConfig,
    /// Mini-batch size (32).
    pub batch_size: usize,
    /// Maximum number of epochs (500).
    pub max_epochs: usize,
    /// Early stopping: stop after this many epochs without a validation improvement (30).
    pub patience: usize,
    /// An epoch improves if its validation loss is below `best − min_delta` (0).
    pub min_delta: f64,
    /// Optional maximum global gradient norm (`clip_grad_norm_`).
    pub clip_grad_norm: Option<f64>,
    /// Fraction of samples held out for validation (0.15, the paper's).
    pub val_fraction: f64,
    /// Seed of all random streams.
    pub seed: u64,
    /// NaN/Inf guard.
    pub nan_policy: NanPolicy,
    /// Threads for DILATE (1); results do not depend on it.
    pub threads: usize,
    /// Seed of the train/validation split (`None`: [`seed`](Self::seed)). Ensemble members share
    /// one split, so their validation metrics are comparable, and differ in `seed`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub split_seed: Option<u64>,
    /// Bootstrap: train on a resample (with replacement, of the same size) of the training split,
    /// drawn from this seed (`None`: the training split as it is). The normalisation is still
    /// fitted on the split itself.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bootstrap_seed: Option<u64>,
    /// Keep these normalisation constants instead of fitting them on the training split: a warm
    /// start ([`Trainer::warm_start`](crate::train::Trainer::warm_start)) continues from weights that assume them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normalisation: Option<Normalisation>,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            hidden_size: 64,
            loss: LossKind::default(),
            adam: AdamConfig::default(),
            batch_size: 32,
            max_epochs: 500,
            patience: 30,
            min_delta: 0.0,
            clip_grad_norm: None,
            val_fraction: 0.15,
            seed: 0,
            nan_policy: NanPolicy::Stop,
            threads: 1,
            split_seed: None,
            bootstrap_seed: None,
            normalisation: None,
        }
    }
}

impl TrainConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        if self.hidden_size == 0 || self.batch_size == 0 || self.threads == 0 {
            return Err(invalid("hidden_size/batch_size/threads", "must all be ≥ 1"));
        }
        if self.threads > 256 {
            return Err(invalid(
                "threads",
                format!("{} is more than 256", self.threads),
            ));
        }
        if !(self.val_fraction > 0.0 && self.val_fraction < 1.0) {
            return Err(invalid(
                "val_fraction",
                format!("{} is not in (0, 1)", self.val_fraction),
            ));
        }
        if !(self.min_delta.is_finite() && self.min_delta >= 0.0) {
            return Err(invalid("min_delta", "must be finite and ≥ 0"));
        }
        if let Some(c) = self.clip_grad_norm
            && !(c.is_finite() && c > 0.0)
        {
            return Err(invalid(
                "clip_grad_norm",
                format!("{c} must be finite and > 0"),
            ));
        }
        if let LossKind::Dilate { alpha, gamma } = self.loss {
            DilateConfig { alpha, gamma }.validate()?;
        }
        self.adam.validate()
    }
}
