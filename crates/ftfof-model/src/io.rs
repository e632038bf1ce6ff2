//! Model files: safetensors under PyTorch's names plus a JSON sidecar.
//!
//! [`save_model`] writes `NAME.safetensors` (the six F32 tensors of [`crate::TENSOR_NAMES`]) and
//! `NAME.json` (a [`ModelManifest`]: input feature names, normalisation constants, sizes, loss,
//! training configuration, data-set hash, metrics). Both writes are atomic: a temporary file in the
//! same directory, flushed, then renamed over the target.
//!
//! [`Gru::from_safetensors`] accepts any safetensors file that contains the six tensors (extra
//! tensors are ignored, so a PyTorch state dict saved with `gru.`/`head.` prefixes loads as is),
//! infers `H` from `gru.weight_hh_l0` and the input size from `gru.weight_ih_l0`, and checks the
//! presence, dtype and shape of every tensor, naming the first one that is wrong.

use crate::config::{LossKind, Normalisation, TrainConfig};
use crate::error::{ModelError, Result};
use crate::gru::{Gru, TENSOR_NAMES};
use ftfof_core::fileio::{
    MAX_MODEL_BYTES, MAX_TEXT_BYTES, WriteOptions, read_capped, write_atomic_with,
};
use safetensors::{Dtype, SafeTensors, tensor::TensorView};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Format tag written into every sidecar.
pub const MANIFEST_FORMAT: &str = "ftfof-model/1";

/// The JSON sidecar of a model file.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModelManifest {
    /// Always [`MANIFEST_FORMAT`].
    pub format: String,
    /// What the model predicts, e.g. `"detachment"` or `"prepressure"` (free text).
    pub target: String,
    /// Number of input features per time step (must equal the tensors' `in`).
    pub input_size: usize,
    /// Hidden size H (must equal the tensors' H).
    pub hidden_size: usize,
    /// Names of the input features, in column order (length `input_size`).
    pub input_features: Vec<String>,
    /// Number of time steps of the training series (informative; the GRU accepts any length).
    pub n_steps: usize,
    /// Normalisation constants fitted on the training split.
    pub normalisation: Normalisation,
    /// The loss the model was trained with.
    pub loss: LossKind,
    /// The full training configuration, if the model was trained by this crate.
    pub training: Option<TrainConfig>,
    /// Hash identifying the training data set (free text, e.g. a hex digest), if known.
    pub dataset_hash: Option<String>,
    /// Validation metrics, by name (e.g. `"val_loss"`, `"mse"`, `"dtw"`, `"tdi"`).
    pub metrics: BTreeMap<String, f64>,
}

impl ModelManifest {
    /// A manifest for a model on this project's trajectory features
    /// ([`crate::features::FEATURE_NAMES`]), with no training record, data-set hash or metrics
    /// yet (e.g. a freshly initialised model, or one imported from PyTorch).
    pub fn for_trajectory_features(
        target: &str,
        hidden_size: usize,
        n_steps: usize,
        normalisation: Normalisation,
        loss: LossKind,
    ) -> Self {
        let names = crate::features::FEATURE_NAMES;
        Self {
            format: MANIFEST_FORMAT.into(),
            target: target.into(),
            input_size: names.len(),
            hidden_size,
            input_features: names.iter().map(|s| s.to_string()).collect(),
            n_steps,
            normalisation,
            loss,
            training: None,
            dataset_hash: None,
            metrics: BTreeMap::new(),
        }
    }

    /// Checks internal consistency and agreement with `model`; `path` is only used in errors.
    pub fn check_against(&self, model: &Gru, path: &Path) -> Result<()> {
        let err = |why: String| ModelError::Sidecar {
            path: path.to_path_buf(),
            why,
        };
        if self.format != MANIFEST_FORMAT {
            return Err(err(format!(
                "format is {:?}, expected {MANIFEST_FORMAT:?}",
                self.format
            )));
        }
        if self.input_size != model.input_size() || self.hidden_size != model.hidden_size() {
            return Err(err(format!(
                "says input_size {} / hidden_size {}, tensors have {} / {}",
                self.input_size,
                self.hidden_size,
                model.input_size(),
                model.hidden_size()
            )));
        }
        if self.input_features.len() != self.input_size {
            return Err(err(format!(
                "{} input feature names for input_size {}",
                self.input_features.len(),
                self.input_size
            )));
        }
        self.normalisation
            .validate(self.input_size)
            .map_err(|e| err(e.to_string()))?;
        Ok(())
    }
}

/// Writes `bytes` to `path` atomically with the toolkit's one writer
/// ([`ftfof_core::fileio::write_atomic_with`]): a temporary file `.NAME.tmp-PID` in the same
/// directory, synced to disk, renamed over `path`. The directory must exist (a model lands in a
/// folder its caller made); on error the temporary file is removed and `path` is untouched.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(write_atomic_with(
        path,
        bytes,
        WriteOptions::DURABLE.without_create_dirs(),
    )?)
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// Reads an F32 tensor of a safetensors container, checking presence, dtype and (if given) shape.
pub fn read_f32_tensor(
    st: &SafeTensors<'_>,
    name: &str,
    expected_shape: Option<&[usize]>,
) -> Result<(Vec<usize>, Vec<f32>)> {
    let t = st.tensor(name).map_err(|_| ModelError::MissingTensor {
        name: name.to_string(),
    })?;
    if t.dtype() != Dtype::F32 {
        return Err(ModelError::WrongDtype {
            name: name.to_string(),
            got: format!("{:?}", t.dtype()),
        });
    }
    if let Some(shape) = expected_shape
        && t.shape() != shape
    {
        return Err(ModelError::WrongShape {
            name: name.to_string(),
            expected: shape.to_vec(),
            got: t.shape().to_vec(),
        });
    }
    let data = t
        .data()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok((t.shape().to_vec(), data))
}

impl Gru {
    /// Serialises the six tensors to safetensors bytes under PyTorch's names.
    pub fn to_safetensors(&self) -> Result<Vec<u8>> {
        let shapes = self.shapes();
        let bytes: Vec<Vec<u8>> = self.tensors().iter().map(|t| f32_bytes(t)).collect();
        let mut views = Vec::with_capacity(6);
        for ((name, shape), b) in TENSOR_NAMES.iter().zip(shapes).zip(&bytes) {
            views.push((name.to_string(), TensorView::new(Dtype::F32, shape, b)?));
        }
        Ok(safetensors::serialize(views, None)?)
    }

    /// Parses a model from safetensors bytes (see the module doc for the checks).
    pub fn from_safetensors(bytes: &[u8]) -> Result<Self> {
        let st = SafeTensors::deserialize(bytes)?;
        for name in TENSOR_NAMES {
            if st.tensor(name).is_err() {
                return Err(ModelError::MissingTensor {
                    name: name.to_string(),
                });
            }
        }
        let (hh_shape, _) = read_f32_tensor(&st, TENSOR_NAMES[1], None)?;
        let hidden = match hh_shape.as_slice() {
            [g, h] if *h > 0 && *g == 3 * *h => *h,
            _ => {
                let h = hh_shape.get(1).copied().unwrap_or(0);
                return Err(ModelError::WrongShape {
                    name: TENSOR_NAMES[1].to_string(),
                    expected: vec![3 * h, h],
                    got: hh_shape,
                });
            }
        };
        let (ih_shape, _) = read_f32_tensor(&st, TENSOR_NAMES[0], None)?;
        let input = match ih_shape.as_slice() {
            [g, i] if *i > 0 && *g == 3 * hidden => *i,
            _ => {
                return Err(ModelError::WrongShape {
                    name: TENSOR_NAMES[0].to_string(),
                    expected: vec![3 * hidden, ih_shape.get(1).copied().unwrap_or(0)],
                    got: ih_shape,
                });
            }
        };
        let proto = Gru::zeros(input, hidden)?;
        let shapes = proto.shapes();
        let mut data: Vec<Vec<f32>> = Vec::with_capacity(6);
        for (name, shape) in TENSOR_NAMES.iter().zip(shapes.iter()) {
            data.push(read_f32_tensor(&st, name, Some(shape))?.1);
        }
        let mut it = data.into_iter();
        let mut next = || it.next().unwrap_or_default();
        Gru::from_tensors(
            input,
            hidden,
            next(),
            next(),
            next(),
            next(),
            next(),
            next(),
        )
    }
}

/// Path of the JSON sidecar belonging to a weights file (`model.safetensors` → `model.json`).
pub fn sidecar_path(weights: &Path) -> PathBuf {
    weights.with_extension("json")
}

/// Saves `model` to `weights` (safetensors) and its manifest next to it (see [`sidecar_path`]),
/// after checking that the manifest agrees with the model. Both writes are atomic.
pub fn save_model(weights: &Path, model: &Gru, manifest: &ModelManifest) -> Result<()> {
    let side = sidecar_path(weights);
    manifest.check_against(model, &side)?;
    atomic_write(weights, &model.to_safetensors()?)?;
    let json = serde_json::to_vec_pretty(manifest)?;
    atomic_write(&side, &json)
}

/// Loads a model and its sidecar, checking every tensor and the agreement of the two files.
/// A weights file over [`MAX_MODEL_BYTES`] or a sidecar over [`MAX_TEXT_BYTES`] is refused
/// ([`ModelError::TooLarge`]) before it is read whole.
pub fn load_model(weights: &Path) -> Result<(Gru, ModelManifest)> {
    let bytes = read_capped(weights, MAX_MODEL_BYTES, "a model weights file")?;
    let model = Gru::from_safetensors(&bytes)?;
    let side = sidecar_path(weights);
    let text = read_capped(&side, MAX_TEXT_BYTES, "a model sidecar JSON file")?;
    let manifest: ModelManifest =
        serde_json::from_slice(&text).map_err(|e| ModelError::Sidecar {
            path: side.clone(),
            why: e.to_string(),
        })?;
    manifest.check_against(&model, &side)?;
    Ok((model, manifest))
}
