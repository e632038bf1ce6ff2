//! The training library: data set, normalisation, seeded split, mini-batch Adam, early stopping,
//! NaN/Inf guard, per-epoch records and checkpoint/resume.
//!
//! No printing and no progress bars: progress is reported through [`TrainObserver`], whose
//! `on_epoch` also receives the [`Trainer`] so that a caller can write a checkpoint
//! ([`Trainer::checkpoint`]) and a `loss.csv` line ([`EpochRecord::csv_row`]) every epoch.
//!
//! ## Determinism
//!
//! Everything is single-threaded except DILATE, which is spread over `threads` workers sample by
//! sample and summed in sample order, so the same seed gives bit-identical weights for any thread
//! count. Three independent ChaCha8 streams are derived from `seed`: stream 0 initialises the
//! weights ([`Gru::init`]), stream 1 draws the train/validation split, stream 2 shuffles the
//! mini-batches. The shuffling stream's position is part of the checkpoint, so a resumed run
//! continues exactly like an uninterrupted one.
//!
//! ## Split and normalisation
//!
//! The samples are permuted by Fisher–Yates on stream 1; the first `round((1 − val_fraction)·N)`
//! (at least 1, at most N − 1) are the training split, the rest the validation split. The z-score
//! constants are fitted on the training split only, over all its time steps (population standard
//! deviation; a constant feature gets std 1). Losses are computed on normalised targets.

use crate::adam::{Adam, AdamConfig, clip_grad_norm};
use crate::dilate::{DilateConfig, DilateWorkspace, GradientForm, dilate_loss, mse_loss};
use crate::error::{ModelError, Result, check_finite_f32, check_len, invalid};
use crate::gru::{Gru, GruTape, GruWorkspace, TENSOR_NAMES};
use crate::io::{ModelManifest, atomic_write, read_f32_tensor};
// The configuration and normalisation types are the model file's (`config`); re-exported here,
// where they were defined first, so that `ftfof_model::train::TrainConfig` keeps working.
pub use crate::config::{LossKind, NanPolicy, Normalisation, TrainConfig};
use crate::surrogate::{SeriesMetrics, series_metrics};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safetensors::{Dtype, SafeTensors, tensor::TensorView};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::time::Instant;

/// An in-memory data set: input sequences `[N, T, F]` and target series `[N, T]` (f32, row-major).
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    inputs: Vec<f32>,
    targets: Vec<f32>,
    n_samples: usize,
    n_steps: usize,
    n_features: usize,
}

impl Dataset {
    /// Checks the shapes and that every value is finite (the error names the sample row).
    pub fn new(
        inputs: Vec<f32>,
        targets: Vec<f32>,
        n_samples: usize,
        n_steps: usize,
        n_features: usize,
    ) -> Result<Self> {
        if n_samples < 2 || n_steps == 0 || n_features == 0 {
            return Err(invalid(
                "dataset",
                format!(
                    "needs ≥ 2 samples, ≥ 1 step and ≥ 1 feature (got {n_samples}, {n_steps}, {n_features})"
                ),
            ));
        }
        check_len(
            "inputs [N, T, F]",
            &[n_samples, n_steps, n_features],
            inputs.len(),
        )?;
        check_len("targets [N, T]", &[n_samples, n_steps], targets.len())?;
        check_finite_f32("inputs", &inputs, n_steps * n_features)?;
        check_finite_f32("targets", &targets, n_steps)?;
        Ok(Self {
            inputs,
            targets,
            n_samples,
            n_steps,
            n_features,
        })
    }

    /// Number of samples N.
    pub fn n_samples(&self) -> usize {
        self.n_samples
    }

    /// Number of time steps T.
    pub fn n_steps(&self) -> usize {
        self.n_steps
    }

    /// Number of input features F.
    pub fn n_features(&self) -> usize {
        self.n_features
    }

    /// Input sequence of sample `r`, `[T, F]`; `None` if `r ≥ N`.
    pub fn input(&self, r: usize) -> Option<&[f32]> {
        (r < self.n_samples).then(|| self.input_unchecked(r))
    }

    /// Target series of sample `r`, `[T]`; `None` if `r ≥ N`.
    pub fn target(&self, r: usize) -> Option<&[f32]> {
        (r < self.n_samples).then(|| self.target_unchecked(r))
    }

    fn input_unchecked(&self, r: usize) -> &[f32] {
        let len = self.n_steps * self.n_features;
        &self.inputs[r * len..(r + 1) * len]
    }

    fn target_unchecked(&self, r: usize) -> &[f32] {
        &self.targets[r * self.n_steps..(r + 1) * self.n_steps]
    }

    /// A 64-bit FNV-1a fingerprint of shapes and values (used to check a checkpoint's data set).
    pub fn fingerprint(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |b: u8| {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        };
        for d in [self.n_samples, self.n_steps, self.n_features] {
            (d as u64).to_le_bytes().into_iter().for_each(&mut eat);
        }
        for v in self.inputs.iter().chain(&self.targets) {
            v.to_bits().to_le_bytes().into_iter().for_each(&mut eat);
        }
        h
    }
}

/// Fitting lives with the trainer (it reads a [`Dataset`]); the constants themselves belong to the
/// model file's format, [`crate::config`].
impl Normalisation {
    /// Fits the constants on the samples `rows` of `data` (all time steps), in f64.
    pub fn fit(data: &Dataset, rows: &[usize]) -> Result<Self> {
        if rows.is_empty() {
            return Err(invalid("rows", "cannot fit a normalisation on no samples"));
        }
        if let Some(&r) = rows.iter().find(|&&r| r >= data.n_samples) {
            return Err(invalid(
                "rows",
                format!("sample {r} is out of range (N = {})", data.n_samples),
            ));
        }
        let (t, f) = (data.n_steps, data.n_features);
        let mut sum = vec![0.0f64; f];
        let mut sq = vec![0.0f64; f];
        let (mut ys, mut ysq) = (0.0f64, 0.0f64);
        for &r in rows {
            for v in data.input_unchecked(r).chunks_exact(f) {
                for c in 0..f {
                    let x = f64::from(v[c]);
                    sum[c] += x;
                    sq[c] += x * x;
                }
            }
            for &y in data.target_unchecked(r) {
                let y = f64::from(y);
                ys += y;
                ysq += y * y;
            }
        }
        let count = (rows.len() * t) as f64;
        let stat = |s: f64, q: f64| {
            let mean = s / count;
            let var = (q / count - mean * mean).max(0.0);
            let std = var.sqrt();
            let std = if std > 1e-12 * mean.abs().max(1.0) {
                std
            } else {
                1.0
            };
            (mean as f32, std as f32)
        };
        let (mut input_mean, mut input_std) = (Vec::with_capacity(f), Vec::with_capacity(f));
        for c in 0..f {
            let (m, s) = stat(sum[c], sq[c]);
            input_mean.push(m);
            input_std.push(s);
        }
        let (output_mean, output_std) = stat(ys, ysq);
        Ok(Self {
            input_mean,
            input_std,
            output_mean,
            output_std,
        })
    }
}

/// One line of the training log.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpochRecord {
    /// Epoch number, 1-based.
    pub epoch: usize,
    /// Mean training loss over the epoch's mini-batches (weighted by batch size); NaN if the epoch
    /// was rolled back (serialised as JSON `null`).
    #[serde(with = "non_finite_as_null")]
    pub train_loss: f64,
    /// Validation loss after the epoch.
    #[serde(with = "non_finite_as_null")]
    pub val_loss: f64,
    /// Best validation loss so far (+∞ until an epoch improves; serialised as `null`).
    #[serde(with = "non_finite_as_null")]
    pub best_val_loss: f64,
    /// Learning rate used in the epoch.
    pub lr: f64,
    /// Wall time of the epoch, s (not deterministic, informative only). Kept in memory for
    /// progress reports, but neither serialised nor written to `loss.csv`, so that checkpoints
    /// and logs are byte-identical for the same inputs and seed.
    #[serde(skip)]
    pub wall_time_s: f64,
    /// True if this epoch gave the best validation loss so far.
    pub improved: bool,
    /// True if the epoch diverged and was rolled back ([`NanPolicy::RollBack`]).
    pub rolled_back: bool,
}

impl EpochRecord {
    /// Header line of `loss.csv`.
    pub const CSV_HEADER: &'static str =
        "epoch,train_loss,val_loss,best_val_loss,lr,improved,rolled_back";

    /// This record as a `loss.csv` line (no newline).
    pub fn csv_row(&self) -> String {
        format!(
            "{},{},{},{},{},{},{}",
            self.epoch,
            self.train_loss,
            self.val_loss,
            self.best_val_loss,
            self.lr,
            u8::from(self.improved),
            u8::from(self.rolled_back)
        )
    }
}

/// JSON has no NaN or ∞: they are written as `null` and read back as NaN
/// ([`Checkpoint::from_bytes`] maps a `null` best validation loss back to +∞).
mod non_finite_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else {
            s.serialize_none()
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// Writes `records` as `loss.csv` (header [`EpochRecord::CSV_HEADER`], one line per epoch),
/// atomically.
pub fn write_loss_csv(path: &Path, records: &[EpochRecord]) -> Result<()> {
    let mut text = String::from(EpochRecord::CSV_HEADER);
    text.push('\n');
    for r in records {
        text.push_str(&r.csv_row());
        text.push('\n');
    }
    atomic_write(path, text.as_bytes())
}

/// Whether training should go on (returned by [`TrainObserver::on_epoch`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Go on.
    Continue,
    /// Stop after this epoch (e.g. the user pressed Ctrl-C); the trainer can still be checkpointed.
    Stop,
}

/// Receives progress reports. Every method has a no-op default; `()` is the silent observer.
pub trait TrainObserver {
    /// After every mini-batch: epoch (1-based), batch index, number of batches, batch loss.
    fn on_batch(&mut self, epoch: usize, batch: usize, n_batches: usize, loss: f64) {
        let _ = (epoch, batch, n_batches, loss);
    }
    /// After every epoch, with the trainer (e.g. to write a checkpoint).
    fn on_epoch(&mut self, record: &EpochRecord, trainer: &Trainer) -> Control {
        let _ = (record, trainer);
        Control::Continue
    }
}

impl TrainObserver for () {}

/// An estimate of the peak memory, in bytes, of training one model on `n_trials` series of
/// `n_steps` steps with `n_features` inputs (so a data set too large for memory is refused up
/// front, not discovered by the allocator). It counts what scales with the problem:
///
/// * the data set, twice (the caller's [`Dataset`] and the trainer's normalised copy):
///   `n_trials · n_steps · (n_features + 1)` f32 each;
/// * the BPTT tape and gradient buffers of one mini-batch: about `batch · n_steps · 20 H` f32;
/// * with DILATE, per thread, the 9 soft-DTW / TDI matrices of one series pair:
///   `9 · (n_steps + 2)²` f64 (this dominates long series: 100 000 steps need ≈ 0.7 TB);
/// * the model, its best copy, gradients and two Adam moments: 5 × the GRU's parameters, f32.
///
/// It saturates at `u64::MAX` instead of overflowing.
pub fn training_memory_bytes(
    n_trials: usize,
    n_steps: usize,
    n_features: usize,
    hidden: usize,
    batch: usize,
    threads: usize,
    dilate: bool,
) -> u64 {
    // In f64: an estimate, and it cannot overflow (the cast saturates).
    let (n, t, f, h) = (
        n_trials as f64,
        n_steps as f64,
        n_features as f64,
        hidden as f64,
    );
    let b = batch.min(n_trials.max(1)) as f64;
    let data = 2.0 * n * t * (f + 1.0) * 4.0;
    let tape = b * t * 20.0 * h * 4.0;
    let dilate = if dilate {
        threads.max(1) as f64 * 9.0 * (t + 2.0) * (t + 2.0) * 8.0
    } else {
        0.0
    };
    let params = 3.0 * h * (f + h + 2.0) + h + 1.0;
    let model = 5.0 * params * 4.0;
    (data + tape + dilate + model) as u64
}

/// Why [`Trainer::run`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// `patience` epochs without improvement.
    EarlyStopping,
    /// `max_epochs` reached.
    MaxEpochs,
    /// The observer asked to stop.
    Observer,
}

/// The serialisable state of a [`Trainer`]: enough to resume bit-identically.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// The configuration (the resumed run uses it unchanged).
    pub config: TrainConfig,
    /// Fingerprint of the data set ([`Dataset::fingerprint`]).
    pub dataset_fingerprint: u64,
    /// Epochs completed.
    pub epoch: usize,
    /// Current weights.
    pub model: Gru,
    /// Best weights so far.
    pub best_model: Gru,
    /// Best validation loss so far (+∞ before the first epoch).
    pub best_val_loss: f64,
    /// Epochs since the best one.
    pub epochs_since_best: usize,
    /// Adam state (moments, step count, current learning rate).
    pub adam: Adam,
    /// Word position of the shuffling stream (stream 2 of `seed`).
    pub rng_word_pos: u128,
    /// Roll-backs so far.
    pub rollbacks: usize,
    /// Per-epoch records so far.
    pub records: Vec<EpochRecord>,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct CheckpointMeta {
    format: String,
    config: TrainConfig,
    dataset_fingerprint: String,
    epoch: usize,
    input_size: usize,
    best_val_loss: Option<f64>,
    epochs_since_best: usize,
    adam_config: AdamConfig,
    adam_step: u64,
    rng_word_pos: String,
    rollbacks: usize,
    records: Vec<EpochRecord>,
}

const CHECKPOINT_FORMAT: &str = "ftfof-checkpoint/1";
const META_KEY: &str = "ftfof_checkpoint";

impl Checkpoint {
    /// Serialises to one safetensors container: tensors `model.<name>`, `best.<name>`, `adam.m`,
    /// `adam.v`, and the scalar state as JSON in the header metadata.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let meta = CheckpointMeta {
            format: CHECKPOINT_FORMAT.to_string(),
            config: self.config.clone(),
            dataset_fingerprint: format!("{:016x}", self.dataset_fingerprint),
            epoch: self.epoch,
            input_size: self.model.input_size(),
            best_val_loss: self.best_val_loss.is_finite().then_some(self.best_val_loss),
            epochs_since_best: self.epochs_since_best,
            adam_config: self.adam.config,
            adam_step: self.adam.step,
            rng_word_pos: self.rng_word_pos.to_string(),
            rollbacks: self.rollbacks,
            records: self.records.clone(),
        };
        let mut info = HashMap::new();
        info.insert(META_KEY.to_string(), serde_json::to_string(&meta)?);
        let mut owned: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
        for (prefix, m) in [("model", &self.model), ("best", &self.best_model)] {
            for ((name, shape), t) in TENSOR_NAMES.iter().zip(m.shapes()).zip(m.tensors()) {
                owned.push((format!("{prefix}.{name}"), shape, bytes_of(t)));
            }
        }
        owned.push((
            "adam.m".into(),
            vec![self.adam.m.len()],
            bytes_of(&self.adam.m),
        ));
        owned.push((
            "adam.v".into(),
            vec![self.adam.v.len()],
            bytes_of(&self.adam.v),
        ));
        let mut views = Vec::with_capacity(owned.len());
        for (name, shape, b) in &owned {
            views.push((name.clone(), TensorView::new(Dtype::F32, shape.clone(), b)?));
        }
        Ok(safetensors::serialize(views, Some(info))?)
    }

    /// Parses [`Checkpoint::to_bytes`] output.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let st = SafeTensors::deserialize(bytes)?;
        let (_, header) = SafeTensors::read_metadata(bytes)?;
        let text = header
            .metadata()
            .as_ref()
            .and_then(|m| m.get(META_KEY))
            .ok_or_else(|| ModelError::Checkpoint(format!("no `{META_KEY}` metadata")))?;
        let meta: CheckpointMeta = serde_json::from_str(text)?;
        if meta.format != CHECKPOINT_FORMAT {
            return Err(ModelError::Checkpoint(format!("format {:?}", meta.format)));
        }
        let h = meta.config.hidden_size;
        let proto = Gru::zeros(meta.input_size, h)?;
        let load = |prefix: &str| -> Result<Gru> {
            let mut ts = Vec::with_capacity(6);
            for (name, shape) in TENSOR_NAMES.iter().zip(proto.shapes()) {
                ts.push(read_f32_tensor(&st, &format!("{prefix}.{name}"), Some(&shape))?.1);
            }
            let mut it = ts.into_iter();
            let mut n = || it.next().unwrap_or_default();
            Gru::from_tensors(meta.input_size, h, n(), n(), n(), n(), n(), n())
        };
        let model = load("model")?;
        let best_model = load("best")?;
        let np = proto.num_params();
        let m = read_f32_tensor(&st, "adam.m", Some(&[np]))?.1;
        let v = read_f32_tensor(&st, "adam.v", Some(&[np]))?.1;
        let parse_err = |what: &str| ModelError::Checkpoint(format!("cannot parse {what}"));
        Ok(Self {
            dataset_fingerprint: u64::from_str_radix(&meta.dataset_fingerprint, 16)
                .map_err(|_| parse_err("dataset_fingerprint"))?,
            epoch: meta.epoch,
            model,
            best_model,
            best_val_loss: meta.best_val_loss.unwrap_or(f64::INFINITY),
            epochs_since_best: meta.epochs_since_best,
            adam: Adam {
                config: meta.adam_config,
                step: meta.adam_step,
                m,
                v,
            },
            rng_word_pos: meta
                .rng_word_pos
                .parse()
                .map_err(|_| parse_err("rng_word_pos"))?,
            rollbacks: meta.rollbacks,
            records: meta
                .records
                .into_iter()
                .map(|mut r| {
                    if r.best_val_loss.is_nan() {
                        r.best_val_loss = f64::INFINITY;
                    }
                    r
                })
                .collect(),
            config: meta.config,
        })
    }

    /// Writes the checkpoint atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        atomic_write(path, &self.to_bytes()?)
    }

    /// Reads a checkpoint file.
    pub fn load(path: &Path) -> Result<Self> {
        let bytes = ftfof_core::fileio::read_capped(
            path,
            ftfof_core::fileio::MAX_MODEL_BYTES,
            "a training checkpoint",
        )?;
        Self::from_bytes(&bytes)
    }
}

fn bytes_of(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// Fisher–Yates shuffle with `random_range` (explicit, so the order is stable across rand versions
/// that keep `random_range`'s sampling).
fn shuffle(v: &mut [usize], rng: &mut ChaCha8Rng) {
    for i in (1..v.len()).rev() {
        let j = rng.random_range(0..=i);
        v.swap(i, j);
    }
}

fn stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// The seeded train/validation split of `n` samples: `(train, validation)` indices (see the module
/// doc). The validation indices are sorted; the training ones are in permutation order.
pub fn split_indices(n: usize, val_fraction: f64, seed: u64) -> Result<(Vec<usize>, Vec<usize>)> {
    if n < 2 {
        return Err(invalid("n", "need at least 2 samples to split"));
    }
    if !(val_fraction > 0.0 && val_fraction < 1.0) {
        return Err(invalid(
            "val_fraction",
            format!("{val_fraction} is not in (0, 1)"),
        ));
    }
    let mut perm: Vec<usize> = (0..n).collect();
    shuffle(&mut perm, &mut stream(seed, 1));
    let n_train = (((1.0 - val_fraction) * n as f64).round() as usize).clamp(1, n - 1);
    let mut val = perm.split_off(n_train);
    val.sort_unstable();
    Ok((perm, val))
}

/// A resample with replacement of `rows`, of the same length, drawn from `seed` (the bootstrap of
/// an ensemble member), sorted so that the epoch shuffle alone decides the batch order.
pub fn bootstrap_resample(rows: &[usize], seed: u64) -> Vec<usize> {
    let mut rng = stream(seed, 3);
    let mut out: Vec<usize> = (0..rows.len())
        .map(|_| rows[rng.random_range(0..rows.len())])
        .collect();
    out.sort_unstable();
    out
}

/// Mini-batch trainer of one model.
pub struct Trainer {
    config: TrainConfig,
    fingerprint: u64,
    norm: Normalisation,
    n_steps: usize,
    n_features: usize,
    train_idx: Vec<usize>,
    val_idx: Vec<usize>,
    /// Normalised inputs and targets of all samples.
    x: Vec<f32>,
    y: Vec<f32>,
    model: Gru,
    best_model: Gru,
    best_val: f64,
    since_best: usize,
    adam: Adam,
    epoch: usize,
    rng: ChaCha8Rng,
    rollbacks: usize,
    records: Vec<EpochRecord>,
    stop: Option<StopReason>,
    // Buffers.
    tape: GruTape,
    ws: GruWorkspace,
    grads: Gru,
    bx: Vec<f32>,
    by: Vec<f32>,
    out: Vec<f32>,
    p64: Vec<f64>,
    t64: Vec<f64>,
    g64: Vec<f64>,
    dy: Vec<f32>,
    dilate_ws: Vec<DilateWorkspace>,
    order: Vec<usize>,
}

impl std::fmt::Debug for Trainer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trainer")
            .field("epoch", &self.epoch)
            .field("best_val", &self.best_val)
            .field("config", &self.config)
            .finish_non_exhaustive()
    }
}

impl Trainer {
    /// A fresh trainer: split, normalisation and initial weights from `config.seed`.
    pub fn new(data: &Dataset, config: TrainConfig) -> Result<Self> {
        config.validate()?;
        let model = Gru::init(data.n_features, config.hidden_size, config.seed)?;
        Self::start(data, config, model)
    }

    /// A trainer at epoch 0 from the weights `model`, with fresh Adam state.
    fn start(data: &Dataset, config: TrainConfig, model: Gru) -> Result<Self> {
        let adam = Adam::new(config.adam, model.num_params())?;
        let checkpoint = Checkpoint {
            dataset_fingerprint: data.fingerprint(),
            epoch: 0,
            best_model: model.clone(),
            model,
            best_val_loss: f64::INFINITY,
            epochs_since_best: 0,
            adam,
            rng_word_pos: stream(config.seed, 2).get_word_pos(),
            rollbacks: 0,
            records: Vec::new(),
            config,
        };
        Self::resume(data, checkpoint)
    }

    /// A trainer that starts from the weights `init` instead of random ones (closed-loop
    /// refinement retrains on a grown data set). `init` must match the data set's features and
    /// `config.hidden_size`; `config.normalisation` should hold the constants `init` was trained
    /// with, or its weights start out of scale. Adam starts afresh.
    pub fn warm_start(data: &Dataset, config: TrainConfig, init: &Gru) -> Result<Self> {
        config.validate()?;
        if init.input_size() != data.n_features || init.hidden_size() != config.hidden_size {
            return Err(invalid(
                "warm start",
                format!(
                    "the initial model has {} inputs and H = {}, the data set {} features and the configuration H = {}",
                    init.input_size(),
                    init.hidden_size(),
                    data.n_features,
                    config.hidden_size
                ),
            ));
        }
        Self::start(data, config, init.clone())
    }

    /// Resumes from a checkpoint taken on the same data set (checked by fingerprint).
    pub fn resume(data: &Dataset, ck: Checkpoint) -> Result<Self> {
        let config = ck.config.clone();
        config.validate()?;
        if ck.dataset_fingerprint != data.fingerprint() {
            return Err(ModelError::Checkpoint(
                "the data set differs from the one the checkpoint was trained on".into(),
            ));
        }
        if ck.model.input_size() != data.n_features
            || ck.model.hidden_size() != config.hidden_size
            || ck.best_model.input_size() != data.n_features
            || ck.best_model.hidden_size() != config.hidden_size
            || ck.adam.m.len() != ck.model.num_params()
            || ck.adam.v.len() != ck.model.num_params()
        {
            return Err(ModelError::Checkpoint(
                "model, best model or Adam state do not match the data set / configuration".into(),
            ));
        }
        let (mut train_idx, val_idx) = split_indices(
            data.n_samples,
            config.val_fraction,
            config.split_seed.unwrap_or(config.seed),
        )?;
        let norm = match &config.normalisation {
            Some(n) => {
                n.validate(data.n_features)?;
                n.clone()
            }
            None => Normalisation::fit(data, &train_idx)?,
        };
        if let Some(b) = config.bootstrap_seed {
            train_idx = bootstrap_resample(&train_idx, b);
        }
        let mut x = data.inputs.clone();
        let mut y = data.targets.clone();
        norm.normalise_inputs(&mut x)?;
        norm.normalise_targets(&mut y);
        let mut rng = stream(config.seed, 2);
        rng.set_word_pos(ck.rng_word_pos);
        let grads = Gru::zeros(data.n_features, config.hidden_size)?;
        let threads = config.threads;
        let mut t = Self {
            fingerprint: ck.dataset_fingerprint,
            norm,
            n_steps: data.n_steps,
            n_features: data.n_features,
            train_idx,
            val_idx,
            x,
            y,
            model: ck.model,
            best_model: ck.best_model,
            best_val: ck.best_val_loss,
            since_best: ck.epochs_since_best,
            adam: ck.adam,
            epoch: ck.epoch,
            rng,
            rollbacks: ck.rollbacks,
            records: ck.records,
            stop: None,
            tape: GruTape::new(),
            ws: GruWorkspace::new(),
            grads,
            bx: Vec::new(),
            by: Vec::new(),
            out: Vec::new(),
            p64: Vec::new(),
            t64: Vec::new(),
            g64: Vec::new(),
            dy: Vec::new(),
            dilate_ws: (0..threads)
                .map(|_| DilateWorkspace::new(data.n_steps))
                .collect(),
            order: Vec::new(),
            config,
        };
        t.stop = t.finished_reason();
        Ok(t)
    }

    fn finished_reason(&self) -> Option<StopReason> {
        if self.epoch > 0 && self.since_best >= self.config.patience {
            Some(StopReason::EarlyStopping)
        } else if self.epoch >= self.config.max_epochs {
            Some(StopReason::MaxEpochs)
        } else {
            None
        }
    }

    /// The serialisable state (see [`Checkpoint`]).
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            config: self.config.clone(),
            dataset_fingerprint: self.fingerprint,
            epoch: self.epoch,
            model: self.model.clone(),
            best_model: self.best_model.clone(),
            best_val_loss: self.best_val,
            epochs_since_best: self.since_best,
            adam: self.adam.clone(),
            rng_word_pos: self.rng.get_word_pos(),
            rollbacks: self.rollbacks,
            records: self.records.clone(),
        }
    }

    /// Epochs completed.
    pub fn epoch(&self) -> usize {
        self.epoch
    }

    /// `Some` once early stopping or `max_epochs` ended the run.
    pub fn finished(&self) -> Option<StopReason> {
        self.stop
    }

    /// Per-epoch records so far.
    pub fn records(&self) -> &[EpochRecord] {
        &self.records
    }

    /// Current weights.
    pub fn model(&self) -> &Gru {
        &self.model
    }

    /// Weights of the best validation epoch (the model to keep).
    pub fn best_model(&self) -> &Gru {
        &self.best_model
    }

    /// Best validation loss so far.
    pub fn best_val_loss(&self) -> f64 {
        self.best_val
    }

    /// The normalisation fitted on the training split.
    pub fn normalisation(&self) -> &Normalisation {
        &self.norm
    }

    /// The configuration.
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }

    /// Training and validation sample indices.
    pub fn split(&self) -> (&[usize], &[usize]) {
        (&self.train_idx, &self.val_idx)
    }

    /// Validation metrics of the best model in physical units (outputs de-normalised, compared
    /// with the de-normalised validation targets); `dt` is the sample spacing in s and `gamma` the
    /// soft-DTW smoothing used for the TDI.
    pub fn validation_metrics(&self, dt: f64, gamma: f64) -> Result<SeriesMetrics> {
        let (t, f) = (self.n_steps, self.n_features);
        let b = self.val_idx.len();
        let mut x = Vec::with_capacity(b * t * f);
        let mut y = Vec::with_capacity(b * t);
        for &r in &self.val_idx {
            x.extend_from_slice(&self.x[r * t * f..(r + 1) * t * f]);
            y.extend_from_slice(&self.y[r * t..(r + 1) * t]);
        }
        let mut pred = vec![0.0; b * t];
        self.best_model
            .forward(&x, b, t, &mut pred, &mut GruWorkspace::new())?;
        self.norm.denormalise_outputs(&mut pred);
        self.norm.denormalise_outputs(&mut y);
        series_metrics(&pred, &y, b, t, dt, gamma)
    }

    /// A sidecar for the best model, with `val_loss` (and `epochs`) as metrics; the caller may add
    /// more metrics (e.g. [`SeriesMetrics::insert_into`]) and the data-set hash.
    pub fn manifest(&self, target: &str, input_features: &[&str]) -> ModelManifest {
        let mut metrics = BTreeMap::new();
        if self.best_val.is_finite() {
            metrics.insert("val_loss".to_string(), self.best_val);
        }
        metrics.insert("epochs".to_string(), self.epoch as f64);
        ModelManifest {
            format: crate::io::MANIFEST_FORMAT.to_string(),
            target: target.to_string(),
            input_size: self.n_features,
            hidden_size: self.config.hidden_size,
            input_features: input_features.iter().map(|s| s.to_string()).collect(),
            n_steps: self.n_steps,
            normalisation: self.norm.clone(),
            loss: self.config.loss,
            training: Some(self.config.clone()),
            dataset_hash: None,
            metrics,
        }
    }

    fn gather(&mut self, rows: &[usize]) {
        let (t, f) = (self.n_steps, self.n_features);
        self.bx.clear();
        self.by.clear();
        for &r in rows {
            self.bx
                .extend_from_slice(&self.x[r * t * f..(r + 1) * t * f]);
            self.by.extend_from_slice(&self.y[r * t..(r + 1) * t]);
        }
    }

    /// Loss of `self.out` against `self.by` for `b` samples; gradient into `self.dy` if asked.
    fn loss(&mut self, b: usize, with_grad: bool) -> Result<f64> {
        let t = self.n_steps;
        self.p64.clear();
        self.p64
            .extend(self.out[..b * t].iter().map(|&v| f64::from(v)));
        self.t64.clear();
        self.t64
            .extend(self.by[..b * t].iter().map(|&v| f64::from(v)));
        self.g64.resize(b * t, 0.0);
        if !self.p64.iter().all(|v| v.is_finite()) {
            return Ok(f64::NAN);
        }
        let loss = match self.config.loss {
            LossKind::Mse => mse_loss(
                &self.p64,
                &self.t64,
                b,
                t,
                with_grad.then_some(&mut self.g64[..]),
            )?,
            LossKind::Dilate { alpha, gamma } => {
                dilate_loss(
                    &self.p64,
                    &self.t64,
                    b,
                    t,
                    DilateConfig { alpha, gamma },
                    with_grad.then_some((&mut self.g64[..], GradientForm::True)),
                    &mut self.dilate_ws,
                )?
                .loss
            }
        };
        if with_grad {
            self.dy.clear();
            self.dy.extend(self.g64.iter().map(|&g| g as f32));
        }
        Ok(loss)
    }

    /// Mean loss of the current weights over the validation split (normalised units; the same loss
    /// as training). Does not change the training state.
    pub fn validation_loss(&mut self) -> Result<f64> {
        let val = std::mem::take(&mut self.val_idx);
        let mut total = 0.0;
        let bs = self.config.batch_size;
        let mut result = Ok(());
        for rows in val.chunks(bs) {
            self.gather(rows);
            let b = rows.len();
            self.out.resize(b * self.n_steps, 0.0);
            if let Err(e) = self.model.forward(
                &self.bx,
                b,
                self.n_steps,
                &mut self.out[..b * self.n_steps],
                &mut self.ws,
            ) {
                result = Err(e);
                break;
            }
            match self.loss(b, false) {
                Ok(l) => total += l * b as f64,
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
        }
        self.val_idx = val;
        result?;
        Ok(total / self.val_idx.len() as f64)
    }

    /// Runs one epoch; returns its record. Errors if the run is already finished or diverged.
    pub fn run_epoch(&mut self, observer: &mut dyn TrainObserver) -> Result<EpochRecord> {
        if let Some(reason) = self.stop {
            return Err(invalid(
                "trainer",
                format!("training already finished ({reason:?})"),
            ));
        }
        let start = Instant::now();
        let epoch = self.epoch + 1;
        let rollback = match self.config.nan_policy {
            NanPolicy::RollBack { .. } => Some((self.model.clone(), self.adam.clone())),
            NanPolicy::Stop => None,
        };
        let lr = self.adam.config.lr;
        let mut order = std::mem::take(&mut self.order);
        order.clear();
        order.extend_from_slice(&self.train_idx);
        shuffle(&mut order, &mut self.rng);
        let bs = self.config.batch_size;
        let n_batches = order.len().div_ceil(bs);
        let mut sum = 0.0;
        let mut diverged: Option<(usize, &'static str)> = None;
        for (bi, rows) in order.chunks(bs).enumerate() {
            let b = rows.len();
            self.gather(rows);
            self.out.resize(b * self.n_steps, 0.0);
            let step = self.train_step(b);
            match step {
                Ok(Some(loss)) => {
                    sum += loss * b as f64;
                    observer.on_batch(epoch, bi, n_batches, loss);
                }
                Ok(None) => {
                    diverged = Some((bi, "loss or gradient"));
                    break;
                }
                Err(e) => {
                    self.order = order;
                    return Err(e);
                }
            }
        }
        let n_train = order.len();
        self.order = order;
        let mut train_loss = sum / n_train as f64;
        let mut val_loss = f64::NAN;
        if diverged.is_none() {
            val_loss = self.validation_loss()?;
            if !val_loss.is_finite() {
                diverged = Some((n_batches, "validation loss"));
            }
        }
        let mut rolled_back = false;
        if let Some((batch, what)) = diverged {
            match (self.config.nan_policy, rollback) {
                (NanPolicy::RollBack { max_rollbacks }, Some((m, a)))
                    if self.rollbacks < max_rollbacks =>
                {
                    self.model = m;
                    self.adam = a;
                    self.adam.config.lr *= 0.5;
                    self.rollbacks += 1;
                    rolled_back = true;
                    train_loss = f64::NAN;
                    val_loss = self.validation_loss()?;
                }
                _ => {
                    self.stop = None;
                    return Err(ModelError::Diverged {
                        epoch,
                        batch,
                        what: what.to_string(),
                    });
                }
            }
        }
        let improved = !rolled_back && val_loss < self.best_val - self.config.min_delta;
        if improved {
            self.best_val = val_loss;
            self.best_model = self.model.clone();
            self.since_best = 0;
        } else {
            self.since_best += 1;
        }
        self.epoch = epoch;
        let record = EpochRecord {
            epoch,
            train_loss,
            val_loss,
            best_val_loss: self.best_val,
            lr,
            wall_time_s: start.elapsed().as_secs_f64(),
            improved,
            rolled_back,
        };
        self.records.push(record.clone());
        self.stop = self.finished_reason();
        Ok(record)
    }

    /// Forward, loss, backward, clipping and Adam on the gathered batch of `b` samples.
    /// `Ok(None)` if the loss or a gradient is not finite (no update is made then).
    fn train_step(&mut self, b: usize) -> Result<Option<f64>> {
        let t = self.n_steps;
        self.model
            .forward_train(&self.bx, b, t, &mut self.out[..b * t], &mut self.tape)?;
        let loss = self.loss(b, true)?;
        if !loss.is_finite() || !self.dy.iter().all(|g| g.is_finite()) {
            return Ok(None);
        }
        self.model
            .backward(&self.bx, &self.dy, &mut self.tape, &mut self.grads)?;
        if !self.grads.all_finite() {
            return Ok(None);
        }
        if let Some(max) = self.config.clip_grad_norm {
            clip_grad_norm(&mut self.grads, max)?;
        }
        self.adam.step_gru(&mut self.model, &self.grads)?;
        Ok(Some(loss))
    }

    /// Runs epochs until early stopping, `max_epochs`, or the observer says stop.
    pub fn run(&mut self, observer: &mut dyn TrainObserver) -> Result<StopReason> {
        loop {
            if let Some(reason) = self.stop {
                return Ok(reason);
            }
            let record = self.run_epoch(observer)?;
            if observer.on_epoch(&record, self) == Control::Stop {
                return Ok(self.stop.unwrap_or(StopReason::Observer));
            }
        }
    }
}
