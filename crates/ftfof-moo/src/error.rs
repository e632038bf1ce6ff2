//! The crate's error type.

use thiserror::Error;

/// Everything that can go wrong in this crate. Bad input is always reported through this type;
/// no function in the crate panics on user data.
#[derive(Debug, Error)]
pub enum MooError {
    /// A matrix or vector had the wrong size.
    #[error("shape mismatch in {what}: expected {expected}, found {found}")]
    ShapeMismatch {
        /// Which argument or field was wrong.
        what: String,
        /// The expected shape, as text (e.g. `"100 x 2"`).
        expected: String,
        /// The shape that was given.
        found: String,
    },
    /// A value that must be finite (or at least not NaN) was not.
    #[error("non-finite value {value} in {what} at row {row}, column {col}")]
    NonFinite {
        /// Which argument or field held the value.
        what: String,
        /// Row of the offending value.
        row: usize,
        /// Column of the offending value.
        col: usize,
        /// The value itself.
        value: f64,
    },
    /// Per-variable bounds are invalid: `xl > xu` or not finite.
    #[error("invalid bounds for variable {index}: xl = {xl}, xu = {xu} (need finite xl <= xu)")]
    InvalidBounds {
        /// Index of the variable.
        index: usize,
        /// Its lower bound.
        xl: f64,
        /// Its upper bound.
        xu: f64,
    },
    /// A decision vector lies outside the problem's box.
    #[error("{what}: row {row}, variable {col} = {value} lies outside the bounds [{xl}, {xu}]")]
    OutOfBounds {
        /// Where the row came from (e.g. `"initial rows"`, `"repair output"`).
        what: String,
        /// Row index.
        row: usize,
        /// Variable index.
        col: usize,
        /// The value.
        value: f64,
        /// Lower bound of the variable.
        xl: f64,
        /// Upper bound of the variable.
        xu: f64,
    },
    /// A parameter is out of its allowed range.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: String,
        /// The rejected value, as text.
        value: String,
        /// What the allowed range is.
        reason: String,
    },
    /// An input that must not be empty was empty.
    #[error("empty input: {what}")]
    Empty {
        /// What was empty.
        what: String,
    },
    /// The user's problem returned an error from `evaluate`.
    #[error("problem evaluation failed: {0}")]
    Evaluation(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// A checkpointed state does not fit the algorithm or problem it is resumed with.
    #[error("state mismatch: {0}")]
    StateMismatch(String),
}

/// Shorthand for `Result<T, MooError>`.
pub type Result<T> = std::result::Result<T, MooError>;

pub(crate) fn shape_err(what: &str, expected: String, found: String) -> MooError {
    MooError::ShapeMismatch {
        what: what.to_string(),
        expected,
        found,
    }
}

pub(crate) fn param_err(name: &str, value: impl ToString, reason: &str) -> MooError {
    MooError::InvalidParameter {
        name: name.to_string(),
        value: value.to_string(),
        reason: reason.to_string(),
    }
}
