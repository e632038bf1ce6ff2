//! Models: one surrogate file (`Model`: load, predict), a models folder as the optimiser loads
//! it (`Models`: the F_d/F_p pair or ensemble, the body model, the training and failure curves
//! and the detachability classifier), and `train` on arrays with the library's trainer.

use crate::arrays::{Dim, f32_input, vec2};
use crate::{ModelError, guarded, to_py};
use ftfof_model::GruWorkspace;
use ftfof_model::coverage::TrainingCurves;
use ftfof_model::features::FEATURE_NAMES;
use ftfof_model::folder::{self, TRAINING_CURVES_FILE, TrainSummary};
use ftfof_model::io::save_model;
use ftfof_model::surrogate::Surrogate;
use ftfof_model::train::{
    Dataset, EpochRecord, LossKind, NanPolicy, TrainConfig, TrainObserver, Trainer, write_loss_csv,
};

use ftfof_profile::Profile;
use numpy::PyArray2;
use pyo3::exceptions::{PyKeyboardInterrupt, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn merr(e: impl std::fmt::Display) -> PyErr {
    ModelError::new_err(e.to_string())
}

/// One trained surrogate model (a GRU with its read-out, in PyTorch's layout) and its sidecar.
#[pyclass(name = "Model", module = "ftfof", frozen)]
pub struct PyModel {
    inner: Arc<Surrogate>,
    path: Option<PathBuf>,
}

#[pymethods]
impl PyModel {
    /// Loads `NAME.safetensors` and its sidecar `NAME.json` (PyTorch tensor names
    /// `gru.weight_ih_l0` … `head.bias`; extra tensors are ignored, so a PyTorch state dict
    /// saved with safetensors loads as it is). Every tensor's presence, dtype and shape is
    /// checked; errors name the file and the tensor.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let s = Surrogate::load(&path).map_err(|e| merr(format!("{}: {e}", path.display())))?;
        Ok(PyModel {
            inner: Arc::new(s),
            path: Some(path),
        })
    }

    /// Number of input features per time step F.
    #[getter]
    fn input_size(&self) -> usize {
        self.inner.input_size()
    }

    /// Hidden size H.
    #[getter]
    fn hidden_size(&self) -> usize {
        self.inner.manifest().hidden_size
    }

    /// What the model predicts (`"detachment"`, `"prepressure"`, `"body"` or free text).
    #[getter]
    fn target(&self) -> &str {
        &self.inner.manifest().target
    }

    /// The names of the input features in column order.
    #[getter]
    fn input_features(&self) -> Vec<String> {
        self.inner.manifest().input_features.clone()
    }

    /// The file it was loaded from, if any.
    #[getter]
    fn path(&self) -> Option<PathBuf> {
        self.path.clone()
    }

    /// The sidecar as plain Python data (normalisation, loss, training config, metrics).
    fn manifest<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, self.inner.manifest())
    }

    /// Predicts physical outputs (B, T) float32 from raw (un-normalised) inputs
    /// `(B, T, input_size)` float32 (float64 is converted); the sidecar's normalisation is
    /// applied inside. `threads` splits the batch; the result does not depend on it.
    #[pyo3(signature = (inputs, threads=1))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        inputs: &Bound<'py, PyAny>,
        threads: usize,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let f = self.inner.input_size();
        let x = f32_input(
            inputs,
            "inputs",
            &[Dim::Any("B"), Dim::Any("T"), Dim::Fixed(f)],
        )?;
        let (b, t) = (x.shape[0], x.shape[1]);
        if b == 0 || t == 0 {
            return Err(PyValueError::new_err(format!(
                "inputs must have shape (B, T, {f}) with B, T >= 1, got {:?}",
                x.shape
            )));
        }
        if threads == 0 {
            return Err(PyValueError::new_err("threads must be at least 1"));
        }
        let model = &self.inner;
        let y = py.detach(|| {
            guarded(|| {
                let mut y = vec![0.0f32; b * t];
                let mut ws: Vec<GruWorkspace> = (0..threads).map(|_| GruWorkspace::new()).collect();
                model
                    .predict(&x.data, b, t, &mut y, &mut ws)
                    .map_err(merr)?;
                Ok(y)
            })
        })?;
        vec2(py, y, b, t)
    }

    fn __repr__(&self) -> String {
        format!(
            "Model(target={:?}, input_size={}, hidden_size={})",
            self.target(),
            self.input_size(),
            self.hidden_size()
        )
    }
}

/// What a models folder holds for the optimiser (the CLI's `--models DIR`).
pub(crate) type Loaded = ftfof_study::optimize::LoadedModels;

/// Loads a models folder as `ftfof optimize --models DIR` does: the same code
/// ([`ftfof_study::optimize::load_models`]), files, checks and messages, with `threads` for the
/// forward pass.
pub(crate) fn load_folder(dir: &Path, profile: &Profile, threads: usize) -> PyResult<Loaded> {
    if !dir.is_dir() {
        return Err(merr(format!(
            "the models folder {} does not exist (train with `ftfof train --out DIR` or ftfof.train)",
            dir.display()
        )));
    }
    ftfof_study::optimize::load_models(Some(dir), None, None, profile, threads)
        .map_err(|e| ModelError::new_err(crate::study::chain(&e)))
}

/// One F_d / F_p pair of model files, as `ftfof optimize --fd F --fp P` loads it.
pub(crate) fn load_pair(
    fd: &Path,
    fp: &Path,
    profile: &Profile,
    threads: usize,
) -> PyResult<Loaded> {
    ftfof_study::optimize::load_models(None, Some(fd), Some(fp), profile, threads)
        .map_err(|e| ModelError::new_err(crate::study::chain(&e)))
}

/// Stops training at the next epoch when Python has a pending signal (Ctrl-C), so the
/// interrupt surfaces as `KeyboardInterrupt` after a finished epoch.
struct SignalObserver {
    interrupted: bool,
}

impl TrainObserver for SignalObserver {
    fn on_epoch(&mut self, _: &EpochRecord, _: &Trainer) -> ftfof_model::train::Control {
        let pending = Python::attach(|py| py.check_signals().is_err());
        if pending {
            self.interrupted = true;
            ftfof_model::train::Control::Stop
        } else {
            ftfof_model::train::Control::Continue
        }
    }
}

/// Trains one model on `inputs` (N, T, 5) and `targets` (N, T) with ftfof's trainer (seeded
/// 85/15 split, normalisation fitted on the training split, Adam, early stopping, DILATE or
/// MSE) and writes `out/NAME.safetensors`, `out/NAME.json` and `out/NAME.loss.csv` (and, with
/// `curves`, `training-curves.safetensors`), the files `ftfof train` writes. `dt` (s) is the
/// grid step for the validation metrics (default 1/(T − 1), a 1 s trajectory). Returns the
/// model and a summary dict (`records`, `stop`, `epochs`, `best_val_loss`, `metrics`,
/// `train`, `validation`, `path`). Ctrl-C stops after the current epoch with
/// `KeyboardInterrupt`, the best model so far written.
#[pyfunction]
#[pyo3(signature = (inputs, targets, out, name="fd", target="detachment", loss="dilate",
    hidden=64, epochs=500, patience=30, lr=1e-3, batch=32, alpha=0.5, gamma=0.01, clip=None,
    seed=1, threads=1, dt=None, curves=true))]
#[allow(clippy::too_many_arguments)]
fn train<'py>(
    py: Python<'py>,
    inputs: &Bound<'py, PyAny>,
    targets: &Bound<'py, PyAny>,
    out: PathBuf,
    name: &str,
    target: &str,
    loss: &str,
    hidden: usize,
    epochs: usize,
    patience: usize,
    lr: f64,
    batch: usize,
    alpha: f64,
    gamma: f64,
    clip: Option<f64>,
    seed: u64,
    threads: usize,
    dt: Option<f64>,
    curves: bool,
) -> PyResult<(PyModel, Bound<'py, PyDict>)> {
    let x = f32_input(
        inputs,
        "inputs",
        &[
            Dim::Any("N"),
            Dim::Any("T"),
            Dim::Fixed(FEATURE_NAMES.len()),
        ],
    )?;
    let (n, t) = (x.shape[0], x.shape[1]);
    let y = f32_input(targets, "targets", &[Dim::Fixed(n), Dim::Fixed(t)])?;
    if name.is_empty() || name.contains(['/', '\\']) || name.starts_with('.') {
        return Err(PyValueError::new_err(format!(
            "name must be a file stem such as \"fd\", got {name:?}"
        )));
    }
    let loss = match loss {
        "dilate" => LossKind::Dilate { alpha, gamma },
        "mse" => LossKind::Mse,
        other => {
            return Err(PyValueError::new_err(format!(
                "loss must be \"dilate\" or \"mse\", got {other:?}"
            )));
        }
    };
    let dt = dt.unwrap_or(if t > 1 { 1.0 / (t - 1) as f64 } else { 1.0 });
    let config = TrainConfig {
        hidden_size: hidden,
        loss,
        adam: ftfof_model::adam::AdamConfig {
            lr,
            ..Default::default()
        },
        batch_size: batch,
        max_epochs: epochs,
        patience,
        clip_grad_norm: clip,
        seed,
        nan_policy: NanPolicy::Stop,
        threads: threads.max(1),
        ..TrainConfig::default()
    };
    let target = target.to_string();
    let name = name.to_string();
    let (model, summary, interrupted) = py.detach(|| {
        guarded(|| {
            std::fs::create_dir_all(&out)
                .map_err(|e| merr(format!("cannot create {}: {e}", out.display())))?;
            // The sidecar's data-set hash, computed as `ftfof train` computes it.
            let hash = folder::dataset_hash(&x.data, &y.data);
            let xz = curves.then(|| x.data.clone());
            let data = Dataset::new(x.data, y.data, n, t, FEATURE_NAMES.len()).map_err(merr)?;
            let mut trainer = Trainer::new(&data, config).map_err(merr)?;
            let mut obs = SignalObserver { interrupted: false };
            let stop = trainer.run(&mut obs).map_err(merr)?;
            let mut manifest = trainer.manifest(&target, &FEATURE_NAMES);
            manifest.dataset_hash = Some(hash.clone());
            trainer
                .validation_metrics(dt, gamma)
                .map_err(merr)?
                .insert_into(&mut manifest.metrics);
            let model_path = out.join(folder::model_file_name(&name));
            save_model(&model_path, trainer.best_model(), &manifest).map_err(merr)?;
            write_loss_csv(
                &out.join(folder::loss_csv_file_name(&name)),
                trainer.records(),
            )
            .map_err(merr)?;
            TrainSummary {
                target: target.clone(),
                model: folder::model_file_name(&name),
                trials: n,
                train: trainer.split().0.len(),
                validation: trainer.split().1.len(),
                epochs: trainer.epoch(),
                stop: format!("{stop:?}"),
                best_val_loss: trainer.best_val_loss(),
                metrics: manifest.metrics.clone(),
                dataset_hash: hash,
            }
            .write(&out.join(folder::train_summary_file_name(&name)))
            .map_err(merr)?;
            // The foot curves the model saw, for the optimiser's distance-to-data guard
            // (the file `ftfof train` writes next to the models).
            if let Some(xz) = xz {
                let ids = (0..n).map(|i| format!("row-{i}")).collect();
                TrainingCurves::from_features(&xz, n, t, FEATURE_NAMES.len(), ids)
                    .and_then(|c| c.save(&out.join(TRAINING_CURVES_FILE)))
                    .map_err(merr)?;
            }
            let surrogate = Surrogate::new(trainer.best_model(), manifest.clone()).map_err(merr)?;
            let records: Vec<EpochRecord> = trainer.records().to_vec();
            Ok((
                (surrogate, model_path),
                (
                    records,
                    format!("{stop:?}"),
                    trainer.epoch(),
                    trainer.best_val_loss(),
                    manifest.metrics,
                    trainer.split().0.len(),
                    trainer.split().1.len(),
                ),
                obs.interrupted,
            ))
        })
    })?;
    if interrupted {
        return Err(PyKeyboardInterrupt::new_err(format!(
            "training interrupted after epoch {}; the best model so far was written to {}",
            summary.2,
            model.1.display()
        )));
    }
    let d = PyDict::new(py);
    d.set_item("records", to_py(py, &summary.0)?)?;
    d.set_item("stop", summary.1)?;
    d.set_item("epochs", summary.2)?;
    d.set_item("best_val_loss", summary.3)?;
    d.set_item("metrics", to_py(py, &summary.4)?)?;
    d.set_item("train", summary.5)?;
    d.set_item("validation", summary.6)?;
    d.set_item("path", model.1.clone())?;
    Ok((
        PyModel {
            inner: Arc::new(model.0),
            path: Some(model.1),
        },
        d,
    ))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModel>()?;
    m.add_class::<crate::problem::PyModels>()?;
    m.add_function(wrap_pyfunction!(train, m)?)?;
    Ok(())
}
