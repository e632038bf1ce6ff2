//! Typed errors of the crate.

use std::path::PathBuf;

/// Every failure this crate can report. No public function panics on bad input; it returns one
/// of these instead, naming the offending tensor, shape, row or epoch.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// A buffer has the wrong length for the shape it is supposed to hold.
    #[error("{what}: expected {expected} values (shape {shape}), got {got}")]
    Shape {
        /// Which argument or tensor.
        what: String,
        /// The shape that was expected, e.g. `[3, 30, 4]`.
        shape: String,
        /// Number of values expected.
        expected: usize,
        /// Number of values given.
        got: usize,
    },
    /// A configuration or argument value is out of its allowed range.
    #[error("invalid argument {what}: {why}")]
    InvalidArgument {
        /// Which argument.
        what: String,
        /// Why it is rejected.
        why: String,
    },
    /// NaN or ±Inf found in input data.
    #[error("non-finite value ({value}) in {what} at row {row}, index {index}")]
    NonFiniteData {
        /// Which array (e.g. "inputs", "targets", "prediction").
        what: String,
        /// Row (sample) number.
        row: usize,
        /// Flat index inside the row.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A tensor is missing from a model file.
    #[error("model file: tensor `{name}` is missing")]
    MissingTensor {
        /// The PyTorch name of the tensor.
        name: String,
    },
    /// A tensor of a model file has the wrong dtype.
    #[error("model file: tensor `{name}` has dtype {got}, expected F32")]
    WrongDtype {
        /// The PyTorch name of the tensor.
        name: String,
        /// The dtype found.
        got: String,
    },
    /// A tensor of a model file has the wrong shape.
    #[error("model file: tensor `{name}` has shape {got:?}, expected {expected:?}")]
    WrongShape {
        /// The PyTorch name of the tensor.
        name: String,
        /// The shape expected.
        expected: Vec<usize>,
        /// The shape found.
        got: Vec<usize>,
    },
    /// The JSON sidecar disagrees with the tensors or is malformed.
    #[error("model sidecar {path}: {why}")]
    Sidecar {
        /// Path of the sidecar.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// The safetensors container could not be parsed or written.
    #[error("safetensors: {0}")]
    Safetensors(#[from] safetensors::SafeTensorError),
    /// JSON (de)serialisation failed.
    #[error("json: {0}")]
    Json(#[from] serde_json::Error),
    /// File-system error.
    #[error("io error on {path}: {source}")]
    Io {
        /// The path involved.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A model, sidecar or checkpoint file is larger than its limit ([`ftfof_core::fileio`]).
    #[error("{0}")]
    TooLarge(ftfof_core::fileio::ReadError),
    /// An atomic write of a model, sidecar, checkpoint or coverage file failed (the target is
    /// left as it was).
    #[error(transparent)]
    Write(#[from] ftfof_core::fileio::WriteError),
    /// Training produced a NaN or infinite loss or gradient.
    #[error("training diverged at epoch {epoch}, batch {batch}: non-finite {what}")]
    Diverged {
        /// Epoch (0-based) in which it happened.
        epoch: usize,
        /// Mini-batch index inside the epoch.
        batch: usize,
        /// "loss" or "gradient" or "validation loss".
        what: String,
    },
    /// A checkpoint does not fit the data set or configuration it is resumed with.
    #[error("checkpoint mismatch: {0}")]
    Checkpoint(String),
}

impl From<ftfof_core::fileio::ReadError> for ModelError {
    fn from(e: ftfof_core::fileio::ReadError) -> Self {
        match e {
            ftfof_core::fileio::ReadError::Io { path, source } => ModelError::Io { path, source },
            too_large => ModelError::TooLarge(too_large),
        }
    }
}

/// Crate-wide result alias.
pub type Result<T> = std::result::Result<T, ModelError>;

/// Checks that `got == expected`, otherwise returns [`ModelError::Shape`].
pub(crate) fn check_len(what: &str, shape: &[usize], got: usize) -> Result<()> {
    let expected: usize = shape.iter().product();
    if got != expected {
        return Err(ModelError::Shape {
            what: what.to_string(),
            shape: format!("{shape:?}"),
            expected,
            got,
        });
    }
    Ok(())
}

/// Returns an error naming the first non-finite value, with rows of length `row_len`.
pub(crate) fn check_finite_f32(what: &str, data: &[f32], row_len: usize) -> Result<()> {
    if let Some(k) = data.iter().position(|v| !v.is_finite()) {
        let row_len = row_len.max(1);
        return Err(ModelError::NonFiniteData {
            what: what.to_string(),
            row: k / row_len,
            index: k % row_len,
            value: f64::from(data[k]),
        });
    }
    Ok(())
}

/// f64 variant of [`check_finite_f32`].
pub(crate) fn check_finite_f64(what: &str, data: &[f64], row_len: usize) -> Result<()> {
    if let Some(k) = data.iter().position(|v| !v.is_finite()) {
        let row_len = row_len.max(1);
        return Err(ModelError::NonFiniteData {
            what: what.to_string(),
            row: k / row_len,
            index: k % row_len,
            value: data[k],
        });
    }
    Ok(())
}

/// Shorthand for an [`ModelError::InvalidArgument`].
pub(crate) fn invalid(what: &str, why: impl Into<String>) -> ModelError {
    ModelError::InvalidArgument {
        what: what.to_string(),
        why: why.into(),
    }
}
