//! A small row-major `f64` matrix used for populations, objective values and constraints.

use serde::{Deserialize, Serialize};

use crate::error::{MooError, Result, shape_err};

/// A dense row-major matrix of `f64`: row `i` is `data[i * cols..(i + 1) * cols]`.
///
/// Rows are individuals (solutions), columns are variables, objectives or constraints. A matrix
/// may have zero columns (e.g. the inequality constraints of an unconstrained problem) and keeps
/// its row count in that case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawMatrix")]
pub struct Matrix {
    rows: usize,
    cols: usize,
    #[serde(with = "crate::lossless::vec")]
    data: Vec<f64>,
}

/// The serialised form, checked by [`Matrix::new`] when read back.
#[derive(Deserialize)]
struct RawMatrix {
    rows: usize,
    cols: usize,
    #[serde(with = "crate::lossless::vec")]
    data: Vec<f64>,
}

impl TryFrom<RawMatrix> for Matrix {
    type Error = MooError;
    fn try_from(raw: RawMatrix) -> Result<Self> {
        Matrix::new(raw.rows, raw.cols, raw.data)
    }
}

impl Matrix {
    /// Builds a matrix from row-major data; fails unless `data.len() == rows * cols`.
    pub fn new(rows: usize, cols: usize, data: Vec<f64>) -> Result<Self> {
        let expected = rows.checked_mul(cols).ok_or_else(|| {
            shape_err(
                "matrix",
                "rows * cols to fit in usize".into(),
                format!("{rows} x {cols}"),
            )
        })?;
        if data.len() != expected {
            return Err(shape_err(
                "matrix data",
                format!("{rows} x {cols} = {expected} values"),
                format!("{} values", data.len()),
            ));
        }
        Ok(Self { rows, cols, data })
    }

    /// A `rows × cols` matrix filled with `value`.
    pub fn filled(rows: usize, cols: usize, value: f64) -> Self {
        Self {
            rows,
            cols,
            data: vec![value; rows * cols],
        }
    }

    /// A `rows × cols` matrix of zeros.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self::filled(rows, cols, 0.0)
    }

    /// Builds a matrix from a slice of rows; all rows must have the same length. An empty slice
    /// gives a `0 × 0` matrix.
    pub fn from_rows<R: AsRef<[f64]>>(rows: &[R]) -> Result<Self> {
        let cols = rows.first().map_or(0, |r| r.as_ref().len());
        let mut data = Vec::with_capacity(rows.len() * cols);
        for (i, r) in rows.iter().enumerate() {
            let r = r.as_ref();
            if r.len() != cols {
                return Err(shape_err(
                    &format!("row {i}"),
                    format!("{cols} columns"),
                    format!("{} columns", r.len()),
                ));
            }
            data.extend_from_slice(r);
        }
        Ok(Self {
            rows: rows.len(),
            cols,
            data,
        })
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// `true` when the matrix has no rows.
    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// Row `i` as a slice. Panics if `i >= rows()` (an indexing bug, not bad data).
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// Row `i` as a mutable slice. Panics if `i >= rows()`.
    pub fn row_mut(&mut self, i: usize) -> &mut [f64] {
        &mut self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// Element `(i, j)`. Panics if out of range.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        assert!(
            j < self.cols,
            "column {j} out of range ({} columns)",
            self.cols
        );
        self.data[i * self.cols + j]
    }

    /// Sets element `(i, j)`. Panics if out of range.
    pub fn set(&mut self, i: usize, j: usize, value: f64) {
        assert!(
            j < self.cols,
            "column {j} out of range ({} columns)",
            self.cols
        );
        self.data[i * self.cols + j] = value;
    }

    /// Iterates over the rows.
    pub fn iter_rows(&self) -> impl ExactSizeIterator<Item = &[f64]> + '_ {
        (0..self.rows).map(move |i| self.row(i))
    }

    /// Column `j` copied into a vector.
    pub fn column(&self, j: usize) -> Vec<f64> {
        (0..self.rows).map(|i| self.get(i, j)).collect()
    }

    /// The row-major data.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// The row-major data, mutable.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.data
    }

    /// Consumes the matrix and returns its row-major data.
    pub fn into_vec(self) -> Vec<f64> {
        self.data
    }

    /// A new matrix made of the given rows, in the given order.
    pub fn select_rows(&self, idx: &[usize]) -> Self {
        let mut data = Vec::with_capacity(idx.len() * self.cols);
        for &i in idx {
            data.extend_from_slice(self.row(i));
        }
        Self {
            rows: idx.len(),
            cols: self.cols,
            data,
        }
    }

    /// Appends the rows of `other` (which must have the same number of columns).
    pub fn append_rows(&mut self, other: &Matrix) -> Result<()> {
        if other.cols != self.cols {
            return Err(shape_err(
                "appended rows",
                format!("{} columns", self.cols),
                format!("{} columns", other.cols),
            ));
        }
        self.data.extend_from_slice(&other.data);
        self.rows += other.rows;
        Ok(())
    }

    /// Appends one row (which must have `cols()` values).
    pub fn push_row(&mut self, row: &[f64]) -> Result<()> {
        if row.len() != self.cols {
            return Err(shape_err(
                "pushed row",
                format!("{} columns", self.cols),
                format!("{} columns", row.len()),
            ));
        }
        self.data.extend_from_slice(row);
        self.rows += 1;
        Ok(())
    }

    /// Keeps only the first `n` rows (no-op if `n >= rows()`).
    pub fn truncate_rows(&mut self, n: usize) {
        if n < self.rows {
            self.rows = n;
            self.data.truncate(n * self.cols);
        }
    }

    /// Fails unless the matrix is `rows × cols`; `what` names the argument in the error.
    pub(crate) fn expect_shape(&self, what: &str, rows: usize, cols: usize) -> Result<()> {
        if self.rows != rows || self.cols != cols {
            return Err(shape_err(
                what,
                format!("{rows} x {cols}"),
                format!("{} x {}", self.rows, self.cols),
            ));
        }
        Ok(())
    }

    /// Fails with [`MooError::Empty`] unless the matrix has at least one row and one column.
    pub(crate) fn expect_nonempty(&self, what: &str) -> Result<()> {
        if self.rows == 0 || self.cols == 0 {
            return Err(MooError::Empty {
                what: format!("{what} ({} x {})", self.rows, self.cols),
            });
        }
        Ok(())
    }

    /// Fails with [`MooError::NonFinite`] on the first NaN (and, if `allow_inf` is false, the
    /// first infinity).
    pub(crate) fn expect_finite(&self, what: &str, allow_inf: bool) -> Result<()> {
        for (k, &v) in self.data.iter().enumerate() {
            if v.is_nan() || (!allow_inf && v.is_infinite()) {
                return Err(MooError::NonFinite {
                    what: what.to_string(),
                    row: k / self.cols.max(1),
                    col: k % self.cols.max(1),
                    value: v,
                });
            }
        }
        Ok(())
    }
}
