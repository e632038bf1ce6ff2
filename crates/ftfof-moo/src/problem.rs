//! The [`Problem`] trait (pymoo's `Problem` with a batched `_evaluate`) and constraint violation.

use crate::error::{MooError, Result, shape_err};
use crate::matrix::Matrix;

/// Tolerance on equality constraints, as pymoo's `calc_cv`: `|h| ≤ 1e-4` counts as satisfied.
pub const EQ_TOLERANCE: f64 = 1e-4;

/// The output buffers of one batched evaluation, pymoo's `out` dictionary.
///
/// Before [`Problem::evaluate`] is called, `f`, `g` and `h` are `rows × n_obj`,
/// `rows × n_ieq_constr` and `rows × n_eq_constr` matrices filled with NaN; the problem fills
/// them in. A value left at NaN marks that row as invalid (see [`crate::Nsga2`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Objective values, minimised; `rows × n_obj`.
    pub f: Matrix,
    /// Inequality constraints, feasible when `g ≤ 0`; `rows × n_ieq_constr`.
    pub g: Matrix,
    /// Equality constraints, feasible when `|h| ≤ 1e-4`; `rows × n_eq_constr`.
    pub h: Matrix,
}

impl Evaluation {
    /// NaN-filled buffers for `rows` individuals of `problem`.
    pub fn for_problem<P: Problem + ?Sized>(problem: &P, rows: usize) -> Self {
        Self {
            f: Matrix::filled(rows, problem.n_obj(), f64::NAN),
            g: Matrix::filled(rows, problem.n_ieq_constr(), f64::NAN),
            h: Matrix::filled(rows, problem.n_eq_constr(), f64::NAN),
        }
    }
}

/// Error type a problem may return from [`Problem::evaluate`].
pub type EvalError = Box<dyn std::error::Error + Send + Sync>;

/// A multi-objective minimisation problem with box bounds, evaluated a whole batch at a time.
///
/// Mirrors pymoo's `Problem(n_var, n_obj, n_ieq_constr, n_eq_constr, xl, xu)` with a vectorised
/// `_evaluate(X, out)`. `evaluate` takes `&self`, so a `Sync` problem can be shared between
/// threads and may parallelise inside the call; the optimiser calls it once per generation with
/// the offspring only.
pub trait Problem {
    /// Number of decision variables.
    fn n_var(&self) -> usize;
    /// Number of objectives (all minimised).
    fn n_obj(&self) -> usize;
    /// Number of inequality constraints `g ≤ 0`.
    fn n_ieq_constr(&self) -> usize {
        0
    }
    /// Number of equality constraints `h = 0` (satisfied when `|h| ≤ 1e-4`).
    fn n_eq_constr(&self) -> usize {
        0
    }
    /// Lower bound of every variable (length `n_var`).
    fn xl(&self) -> Vec<f64>;
    /// Upper bound of every variable (length `n_var`).
    fn xu(&self) -> Vec<f64>;
    /// Evaluates every row of `x` (`rows × n_var`) and fills `out.f`, `out.g` and `out.h`.
    fn evaluate(&self, x: &Matrix, out: &mut Evaluation) -> std::result::Result<(), EvalError>;
}

/// Validated bounds of a problem.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Bounds {
    pub xl: Vec<f64>,
    pub xu: Vec<f64>,
}

impl Bounds {
    /// Checks the problem's dimensions and bounds.
    pub(crate) fn of<P: Problem + ?Sized>(problem: &P) -> Result<Self> {
        let n = problem.n_var();
        if n == 0 {
            return Err(MooError::Empty {
                what: "problem has n_var = 0".into(),
            });
        }
        if problem.n_obj() == 0 {
            return Err(MooError::Empty {
                what: "problem has n_obj = 0".into(),
            });
        }
        let (xl, xu) = (problem.xl(), problem.xu());
        if xl.len() != n {
            return Err(shape_err("xl", format!("{n} values"), xl.len().to_string()));
        }
        if xu.len() != n {
            return Err(shape_err("xu", format!("{n} values"), xu.len().to_string()));
        }
        for (i, (&l, &u)) in xl.iter().zip(&xu).enumerate() {
            if !(l.is_finite() && u.is_finite() && l <= u) {
                return Err(MooError::InvalidBounds {
                    index: i,
                    xl: l,
                    xu: u,
                });
            }
        }
        Ok(Self { xl, xu })
    }

    /// Fails unless every value of `x` is within the bounds.
    pub(crate) fn check(&self, what: &str, x: &Matrix) -> Result<()> {
        x.expect_shape(what, x.rows(), self.xl.len())?;
        for (r, row) in x.iter_rows().enumerate() {
            for (c, &v) in row.iter().enumerate() {
                if !(v >= self.xl[c] && v <= self.xu[c]) {
                    return Err(MooError::OutOfBounds {
                        what: what.to_string(),
                        row: r,
                        col: c,
                        value: v,
                        xl: self.xl[c],
                        xu: self.xu[c],
                    });
                }
            }
        }
        Ok(())
    }
}

/// Constraint violation of one individual, pymoo's `calc_cv`:
/// `CV = Σ max(0, g_i) + Σ max(0, |h_j| − 1e-4)`. Feasible iff `CV ≤ 0`.
///
/// NaN constraint values give NaN; [`constraint_violation`] rejects them instead.
pub fn cv_of(g: &[f64], h: &[f64]) -> f64 {
    // Folded from +0.0: `Iterator::sum` of an empty f64 iterator is −0.0, which an
    // unconstrained problem would then print as "-0".
    let ieq = g.iter().fold(0.0, |acc, &v| acc + v.max(0.0));
    let eq = h
        .iter()
        .fold(0.0, |acc, &v| acc + (v.abs() - EQ_TOLERANCE).max(0.0));
    // `f64::max` ignores NaN; restore it so invalid input is visible.
    if g.iter().chain(h).any(|v| v.is_nan()) {
        return f64::NAN;
    }
    ieq + eq
}

/// Constraint violation of every row: `g` is `rows × n_ieq`, `h` is `rows × n_eq` (either may
/// have zero columns). Errors on mismatched row counts or NaN values.
pub fn constraint_violation(g: &Matrix, h: &Matrix) -> Result<Vec<f64>> {
    if g.rows() != h.rows() {
        return Err(shape_err(
            "H rows (must equal G rows)",
            g.rows().to_string(),
            h.rows().to_string(),
        ));
    }
    g.expect_finite("G", true)?;
    h.expect_finite("H", true)?;
    Ok((0..g.rows()).map(|i| cv_of(g.row(i), h.row(i))).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An unconstrained individual's violation is +0, not the −0 an empty `sum` gives (it was
    /// printed as "-0" in summaries and history files).
    #[test]
    fn unconstrained_violation_is_positive_zero() {
        let cv = cv_of(&[], &[]);
        assert_eq!(cv.to_bits(), 0.0f64.to_bits());
        assert_eq!(format!("{cv}"), "0");
        let cv = cv_of(&[-1.0, -0.5], &[5e-5]);
        assert_eq!(cv.to_bits(), 0.0f64.to_bits());
        assert_eq!(cv_of(&[0.25, -1.0], &[1e-4 + 0.5]), 0.75);
    }
}
