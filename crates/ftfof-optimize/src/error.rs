//! Errors of the FTFOF problem.

use thiserror::Error;

/// What can go wrong setting up or running the FTFOF problem.
#[derive(Debug, Error)]
pub enum OptimizeError {
    /// A force model does not fit the problem (features, steps, target).
    #[error("force model {model}: {why}")]
    ModelMismatch {
        /// Which model (e.g. the file name).
        model: String,
        /// What does not fit.
        why: String,
    },
    /// The model library failed.
    #[error(transparent)]
    Model(#[from] ftfof_model::ModelError),
    /// The optimiser failed.
    #[error(transparent)]
    Moo(#[from] ftfof_moo::MooError),
    /// A decision vector could not be decoded.
    #[error(transparent)]
    Decode(#[from] ftfof_profile::DecodeError),
    /// A trajectory computation failed.
    #[error(transparent)]
    Core(#[from] ftfof_core::CoreError),
    /// Bad input to a function of this crate.
    #[error("{0}")]
    Invalid(String),
}
