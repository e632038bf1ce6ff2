//! The foot structure constraint policy, compiled, and the ordered reparametrisation (SPEC §2).
//!
//! Each decision variable is either free on an interval `[lower, upper]` whose ends are
//! expressions of profile constants and of variables decoded before it, or fixed/tied to an
//! expression. A unit-cube coordinate u ∈ [0, 1] decodes to `lower + u·(upper − lower)`, so
//! every point of the unit cube decodes to control points that meet every bound, order and
//! shape rule by construction. The decode order is the dependency order of the expressions
//! (ties broken by the paper's variable order), computed once at load.

use crate::error::{DecodeError, DecodeErrorKind};
use crate::expr::Expr;
use ftfof_core::{DECISION_VARIABLE_NAMES, DecisionVector, N_DECISION};
use std::ops::Range;

/// Tolerance (m) within which a lower bound above its upper bound is treated as a point
/// interval (rounding of equal expressions), never more.
pub const EMPTY_INTERVAL_TOLERANCE: f64 = 1e-12;

/// How one decision variable is determined.
#[derive(Debug, Clone, PartialEq)]
pub enum VariableKind {
    /// Free on `[lower, upper]`.
    Interval {
        /// Lower bound.
        lower: Expr,
        /// Upper bound.
        upper: Expr,
    },
    /// Fixed to an expression (a tie is a fixed expression reading one variable).
    Fixed(Expr),
}

/// The compiled rule of one decision variable.
#[derive(Debug, Clone, PartialEq)]
pub struct VariableSpec {
    /// Index in the paper's order (0 = P3x … 11 = P12z).
    pub index: usize,
    /// How it is determined.
    pub kind: VariableKind,
    /// The rule in words (from the profile, or generated).
    pub rule: String,
    /// Span of the variable's entry in the profile text.
    pub span: Option<Range<usize>>,
}

impl VariableSpec {
    /// The variable's name, e.g. "P10z".
    pub fn name(&self) -> &'static str {
        DECISION_VARIABLE_NAMES[self.index]
    }

    /// Whether the variable has a unit-cube degree of freedom.
    pub fn is_free(&self) -> bool {
        matches!(self.kind, VariableKind::Interval { .. })
    }
}

/// The compiled policy: constants, symbol table and the variables in decode order.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintPolicy {
    /// Symbol names of the environment, constants first, then the 12 decision variables.
    pub(crate) symbols: Vec<String>,
    /// Values of the constant slots.
    pub(crate) constants: Vec<f64>,
    /// Variables in decode order.
    pub(crate) order: Vec<VariableSpec>,
}

/// Bounds of every variable for one decoded point (for reports and encoding).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecodedBounds {
    /// Lower bound of each variable in the paper's order, m (the fixed value for fixed ones).
    pub lower: [f64; N_DECISION],
    /// Upper bound of each variable, m.
    pub upper: [f64; N_DECISION],
}

impl ConstraintPolicy {
    /// Number of constant slots in the environment.
    pub fn n_constants(&self) -> usize {
        self.constants.len()
    }

    /// Names of the environment symbols (constants, then the decision variables).
    pub fn symbols(&self) -> &[String] {
        &self.symbols
    }

    /// Value of a named constant.
    pub fn constant(&self, name: &str) -> Option<f64> {
        self.symbols
            .iter()
            .position(|s| s == name)
            .and_then(|i| self.constants.get(i).copied())
    }

    /// The variables in decode order.
    pub fn decode_order(&self) -> &[VariableSpec] {
        &self.order
    }

    /// The spec of a variable by paper index.
    pub fn variable(&self, index: usize) -> &VariableSpec {
        self.order
            .iter()
            .find(|v| v.index == index)
            .expect("all 12 variables are compiled")
    }

    /// Indices (paper order) of the variables that have a degree of freedom.
    pub fn free_indices(&self) -> Vec<usize> {
        let mut v: Vec<usize> = self
            .order
            .iter()
            .filter(|s| s.is_free())
            .map(|s| s.index)
            .collect();
        v.sort_unstable();
        v
    }

    fn context(&self, env: &[f64], slots: &[usize]) -> String {
        let k = self.constants.len();
        let parts: Vec<String> = slots
            .iter()
            .filter(|s| **s >= k)
            .map(|s| format!("{} = {}", self.symbols[*s], crate::error::Num(env[*s])))
            .collect();
        if parts.is_empty() {
            String::new()
        } else {
            format!(" (with {})", parts.join(", "))
        }
    }

    /// Decodes a unit-cube vector (12 coordinates in the paper's order; coordinates of fixed
    /// variables are ignored) into a decision vector that meets every rule.
    pub fn decode(&self, u: &[f64; N_DECISION]) -> Result<DecisionVector, DecodeError> {
        let mut env = Vec::with_capacity(self.symbols.len());
        self.decode_with(u, &mut env, None)
    }

    /// [`decode`](Self::decode) reusing an environment buffer, optionally recording bounds.
    pub fn decode_with(
        &self,
        u: &[f64; N_DECISION],
        env: &mut Vec<f64>,
        mut bounds: Option<&mut DecodedBounds>,
    ) -> Result<DecisionVector, DecodeError> {
        let k = self.constants.len();
        env.clear();
        env.extend_from_slice(&self.constants);
        env.resize(k + N_DECISION, f64::NAN);
        for spec in &self.order {
            let i = spec.index;
            let value = match &spec.kind {
                VariableKind::Fixed(e) => {
                    let v = self.eval_finite(spec, e, env)?;
                    if let Some(b) = bounds.as_deref_mut() {
                        b.lower[i] = v;
                        b.upper[i] = v;
                    }
                    v
                }
                VariableKind::Interval { lower, upper } => {
                    let ui = u[i];
                    if !(0.0..=1.0).contains(&ui) {
                        return Err(DecodeErrorKind::OutOfUnitCube {
                            index: i,
                            name: spec.name(),
                            value: ui,
                        }
                        .into());
                    }
                    let (lo, hi) = self.interval(spec, lower, upper, env)?;
                    if let Some(b) = bounds.as_deref_mut() {
                        b.lower[i] = lo;
                        b.upper[i] = hi;
                    }
                    // u = 1 lands exactly on the upper bound.
                    if ui == 1.0 { hi } else { lo + ui * (hi - lo) }
                }
            };
            env[k + i] = value;
        }
        let mut dv = [0.0; N_DECISION];
        dv.copy_from_slice(&env[k..k + N_DECISION]);
        Ok(DecisionVector(dv))
    }

    /// Evaluates a bound or fixed value of `spec`; NaN or ±∞ is an error naming the expression
    /// and the values it read.
    fn eval_finite(&self, spec: &VariableSpec, e: &Expr, env: &[f64]) -> Result<f64, DecodeError> {
        let v = e.eval(env);
        if v.is_finite() {
            return Ok(v);
        }
        Err(DecodeErrorKind::NonFinite {
            name: spec.name(),
            expr: e.source().to_string(),
            value: v,
            context: self.context(env, e.slots()),
        }
        .into())
    }

    fn interval(
        &self,
        spec: &VariableSpec,
        lower: &Expr,
        upper: &Expr,
        env: &[f64],
    ) -> Result<(f64, f64), DecodeError> {
        let lo = self.eval_finite(spec, lower, env)?;
        let hi = self.eval_finite(spec, upper, env)?;
        if lo > hi + EMPTY_INTERVAL_TOLERANCE {
            let mut slots: Vec<usize> =
                lower.slots().iter().chain(upper.slots()).copied().collect();
            slots.sort_unstable();
            slots.dedup();
            return Err(DecodeErrorKind::EmptyInterval {
                rule: spec.rule.clone(),
                name: spec.name(),
                lower_expr: lower.source().to_string(),
                lower: lo,
                upper_expr: upper.source().to_string(),
                upper: hi,
                context: self.context(env, &slots),
            }
            .into());
        }
        Ok((lo, hi.max(lo)))
    }

    /// The inverse of [`decode`](Self::decode): checks that a decision vector meets every rule
    /// and returns its unit-cube coordinates (0 for fixed variables). Values may sit outside
    /// their interval by at most `tolerance` m (e.g. rounding of printed values).
    pub fn encode(
        &self,
        dv: &DecisionVector,
        tolerance: f64,
    ) -> Result<[f64; N_DECISION], DecodeError> {
        let k = self.constants.len();
        let mut env = self.constants.clone();
        env.resize(k + N_DECISION, f64::NAN);
        let mut u = [0.0; N_DECISION];
        for spec in &self.order {
            let i = spec.index;
            let x = dv.0[i];
            match &spec.kind {
                VariableKind::Fixed(e) => {
                    let v = e.eval(&env);
                    if (x - v).abs() > tolerance.max(1e-12) {
                        return Err(DecodeErrorKind::NotFixedValue {
                            name: spec.name(),
                            value: x,
                            expr: e.source().to_string(),
                            expected: v,
                        }
                        .into());
                    }
                }
                VariableKind::Interval { lower, upper } => {
                    let (lo, hi) = self.interval(spec, lower, upper, &env)?;
                    if !(x.is_finite() && x >= lo - tolerance && x <= hi + tolerance) {
                        return Err(DecodeErrorKind::OutsideInterval {
                            name: spec.name(),
                            value: x,
                            lower: lo,
                            upper: hi,
                            rule: spec.rule.clone(),
                        }
                        .into());
                    }
                    u[i] = if hi > lo {
                        ((x - lo) / (hi - lo)).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                }
            }
            env[k + i] = x;
        }
        Ok(u)
    }
}
