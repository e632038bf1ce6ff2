//! Errors of the trajectory core.

use thiserror::Error;

/// What can go wrong building or sampling a trajectory, or computing an objective.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CoreError {
    /// A segment or total duration is not a finite positive number.
    #[error("{what} must be a finite positive number of seconds, got {value}")]
    InvalidDuration {
        /// Which duration.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// The phase split weights are not all finite and positive.
    #[error("phase split weights must be finite and positive, got {weights:?}")]
    InvalidPhaseSplit {
        /// The offending weights.
        weights: [f64; 3],
    },
    /// A control point has a NaN or infinite coordinate.
    #[error("control point P{index} has a non-finite coordinate")]
    NonFiniteControlPoint {
        /// Index 0..15 of the control point.
        index: usize,
    },
    /// A decision variable is NaN or infinite.
    #[error("decision variable {name} is not finite")]
    NonFiniteDecision {
        /// Name of the variable, e.g. "P3x".
        name: &'static str,
    },
    /// Fewer than two samples were requested.
    #[error("sampling needs at least 2 instants, got {n}")]
    TooFewSamples {
        /// Requested count.
        n: usize,
    },
    /// A series given to an objective is empty, too short, or holds NaN/Inf.
    #[error("{what}: {why}")]
    BadSeries {
        /// Which input.
        what: &'static str,
        /// What is wrong with it.
        why: String,
    },
    /// A baseline parameter is out of range.
    #[error("baseline parameter {name} = {value} is invalid: {why}")]
    InvalidBaseline {
        /// Parameter name.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// Rule broken.
        why: &'static str,
    },
}
