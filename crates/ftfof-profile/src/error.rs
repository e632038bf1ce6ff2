//! Errors of profile loading, decoding and sampling.

use std::ops::Range;
use thiserror::Error;

/// A number for a message: shortest round-trip decimal, in exponent form when it is very large
/// or very small (a `1e300` in a profile is printed as `1e300`, not as 301 digits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a.is_finite() && a != 0.0 && !(1e-6..1e9).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// A problem with a robot profile, with the byte span in the profile text it refers to (when
/// known) so that a front end can show file, line and column.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{message}")]
pub struct ProfileError {
    /// What is wrong, naming the rule and the numbers that clash.
    pub message: String,
    /// Byte range in the profile source text.
    pub span: Option<Range<usize>>,
    /// A hint on how to fix it, when there is one.
    pub help: Option<String>,
}

impl ProfileError {
    /// An error without a location.
    pub fn new(message: impl Into<String>) -> Self {
        ProfileError {
            message: message.into(),
            span: None,
            help: None,
        }
    }

    /// An error located at `span`.
    pub fn at(message: impl Into<String>, span: Option<Range<usize>>) -> Self {
        ProfileError {
            message: message.into(),
            span,
            help: None,
        }
    }

    /// Adds a hint.
    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
}

/// Why a unit-cube vector could not be decoded, or a decision vector encoded (boxed, so the
/// hot decode path returns a small `Result`).
#[derive(Debug, Clone, PartialEq, Error)]
#[error(transparent)]
pub struct DecodeError(Box<DecodeErrorKind>);

impl DecodeError {
    /// What went wrong.
    pub fn kind(&self) -> &DecodeErrorKind {
        &self.0
    }
}

impl From<DecodeErrorKind> for DecodeError {
    fn from(k: DecodeErrorKind) -> Self {
        DecodeError(Box::new(k))
    }
}

impl From<ftfof_core::CoreError> for DecodeError {
    fn from(e: ftfof_core::CoreError) -> Self {
        DecodeErrorKind::Core(e).into()
    }
}

/// The kinds of [`DecodeError`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DecodeErrorKind {
    /// The unit-cube vector has the wrong length or a coordinate outside [0, 1] / not finite.
    #[error("unit-cube coordinate {index} ({name}) = {value} is not in [0, 1]")]
    OutOfUnitCube {
        /// Coordinate index.
        index: usize,
        /// Decision variable name.
        name: &'static str,
        /// Offending value.
        value: f64,
    },
    /// A variable's interval is empty or not finite for the values decoded before it.
    #[error(
        "{name}: interval is empty — lower bound `{lower_expr}` = {lo} m exceeds upper bound `{upper_expr}` = {hi} m{context} (rule: {rule})",
        lo = Num(*.lower),
        hi = Num(*.upper)
    )]
    EmptyInterval {
        /// The rule text of the profile.
        rule: String,
        /// Decision variable name.
        name: &'static str,
        /// Lower bound expression.
        lower_expr: String,
        /// Its value, m.
        lower: f64,
        /// Upper bound expression.
        upper_expr: String,
        /// Its value, m.
        upper: f64,
        /// The values the bounds read, formatted as " (with P5x = …, …)".
        context: String,
    },
    /// A bound or fixed value evaluated to NaN or infinity.
    #[error("{name}: `{expr}` evaluates to {}{context}", Num(*.value))]
    NonFinite {
        /// Decision variable name.
        name: &'static str,
        /// The expression.
        expr: String,
        /// Its value.
        value: f64,
        /// The values it read.
        context: String,
    },
    /// A decision vector breaks a bound, order or shape rule (when encoding).
    #[error("{name} = {value} m is outside its interval [{lower}, {upper}] m (rule: {rule})")]
    OutsideInterval {
        /// Decision variable name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
        /// The rule text of the profile.
        rule: String,
    },
    /// A fixed or tied variable does not have its prescribed value (when encoding).
    #[error("{name} = {value} m but the profile fixes it to `{expr}` = {expected} m")]
    NotFixedValue {
        /// Decision variable name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The fixing expression.
        expr: String,
        /// The prescribed value.
        expected: f64,
    },
    /// The trajectory could not be built.
    #[error(transparent)]
    Core(ftfof_core::CoreError),
}

/// Why the climbable set could not be drawn.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SampleError {
    /// Too few draws passed every constraint within the draw budget (boxed: see [`Exhausted`]).
    #[error(transparent)]
    Exhausted(Box<Exhausted>),
    /// Decoding failed.
    #[error(transparent)]
    Decode(#[from] DecodeError),
}

/// Too few draws passed every constraint within the draw budget.
#[derive(Debug, Clone, PartialEq, Error)]
#[error(
    "only {kept} of {wanted} climbable trajectories found in {draws} draws; most frequent rejection: {top_rule} ({top_count} draws)"
)]
pub struct Exhausted {
    /// Kept so far.
    pub kept: usize,
    /// Requested.
    pub wanted: usize,
    /// Draws made.
    pub draws: usize,
    /// Most frequently violated rule.
    pub top_rule: String,
    /// How many draws broke it.
    pub top_count: usize,
}

#[cfg(test)]
mod num_tests {
    use super::*;

    #[test]
    fn huge_and_tiny_numbers_are_printed_in_exponent_form() {
        assert_eq!(Num(1e300).to_string(), "1e300");
        assert_eq!(Num(-2.5e-9).to_string(), "-2.5e-9");
        assert_eq!(Num(0.064).to_string(), "0.064");
        assert_eq!(Num(0.0).to_string(), "0");
        assert_eq!(Num(f64::NAN).to_string(), "NaN");
        let e = DecodeErrorKind::EmptyInterval {
            rule: "r".into(),
            name: "P10x",
            lower_expr: "l_f".into(),
            lower: 1e300,
            upper_expr: "P_pl_x".into(),
            upper: 0.16,
            context: String::new(),
        };
        assert_eq!(
            e.to_string(),
            "P10x: interval is empty — lower bound `l_f` = 1e300 m exceeds upper bound `P_pl_x` = 0.16 m (rule: r)"
        );
    }
}
