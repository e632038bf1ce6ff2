//! Checked numpy input and numpy output.
//!
//! Every array that comes from Python goes through [`f64_input`] / [`f32_input`]: the dtype,
//! the number of dimensions, the sizes that are fixed, C-contiguity and finiteness are checked
//! here, so bad input is a `TypeError`/`ValueError` that names the argument and the expected
//! shape, never a panic or a silent copy in the library below.

use numpy::{
    Element, PyArray1, PyArray2, PyArray3, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods,
    PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

/// One expected dimension: a fixed size or any size (named, for the message).
#[derive(Clone, Copy)]
pub enum Dim {
    /// Exactly this many.
    Fixed(usize),
    /// Any size, shown by this name (`n`, `T`, …).
    Any(&'static str),
}

fn shape_text(dims: &[Dim]) -> String {
    let parts: Vec<String> = dims
        .iter()
        .map(|d| match d {
            Dim::Fixed(n) => n.to_string(),
            Dim::Any(s) => s.to_string(),
        })
        .collect();
    if parts.len() == 1 {
        format!("({},)", parts[0])
    } else {
        format!("({})", parts.join(", "))
    }
}

/// A checked, owned copy of a numpy array (the copy is cheap next to the work done on it and
/// lets the caller release the GIL).
pub struct Input<T> {
    /// The shape.
    pub shape: Vec<usize>,
    /// The values, row-major.
    pub data: Vec<T>,
}

fn untyped<'a, 'py>(
    obj: &'a Bound<'py, PyAny>,
    name: &str,
    dtype: &str,
    dims: &[Dim],
) -> PyResult<&'a Bound<'py, PyUntypedArray>> {
    obj.cast::<PyUntypedArray>().map_err(|_| {
        let ty = obj
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_else(|_| "?".into());
        PyTypeError::new_err(format!(
            "{name} must be a numpy.ndarray of dtype {dtype} and shape {}, got a {ty} (use numpy.asarray({name}, dtype=numpy.{dtype}))",
            shape_text(dims)
        ))
    })
}

fn check_shape(shape: &[usize], name: &str, dims: &[Dim]) -> PyResult<()> {
    let ok = shape.len() == dims.len()
        && shape.iter().zip(dims).all(|(s, d)| match d {
            Dim::Fixed(n) => s == n,
            Dim::Any(_) => true,
        });
    if ok {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "{name} must have shape {}, got {:?}",
            shape_text(dims),
            shape
        )))
    }
}

fn typed<T: Element + Copy>(
    arr: &Bound<'_, PyUntypedArray>,
    name: &str,
    dtype: &str,
    dims: &[Dim],
) -> PyResult<Input<T>> {
    let py = arr.py();
    if !arr.dtype().is_equiv_to(&numpy::dtype::<T>(py)) {
        return Err(PyTypeError::new_err(format!(
            "{name} must have dtype {dtype}, got {} (shape {}; use {name}.astype(numpy.{dtype}))",
            arr.dtype(),
            shape_text(dims)
        )));
    }
    let shape = arr.shape().to_vec();
    check_shape(&shape, name, dims)?;
    if !arr.is_c_contiguous() {
        return Err(PyValueError::new_err(format!(
            "{name} must be C-contiguous (shape {}); pass numpy.ascontiguousarray({name})",
            shape_text(dims)
        )));
    }
    let typed = arr
        .cast::<PyArrayDyn<T>>()
        .map_err(|e| PyTypeError::new_err(format!("{name}: {e}")))?;
    let ro = typed.try_readonly().map_err(|e| {
        PyValueError::new_err(format!("{name} cannot be read (it is being written): {e}"))
    })?;
    let data = ro
        .as_slice()
        .map_err(|e| PyValueError::new_err(format!("{name}: {e}")))?
        .to_vec();
    Ok(Input { shape, data })
}

/// Position of the first non-finite value, as an index tuple.
fn non_finite_at<T: Copy>(
    data: &[T],
    shape: &[usize],
    finite: impl Fn(T) -> bool,
) -> Option<(String, usize)> {
    let i = data.iter().position(|v| !finite(*v))?;
    let mut rest = i;
    let mut idx = vec![0; shape.len()];
    for (k, s) in shape.iter().enumerate().rev() {
        if *s > 0 {
            idx[k] = rest % s;
            rest /= s;
        }
    }
    let parts: Vec<String> = idx.iter().map(|v| v.to_string()).collect();
    Some((parts.join(", "), i))
}

/// A float64 array of the given shape with only finite values.
pub fn f64_input(obj: &Bound<'_, PyAny>, name: &str, dims: &[Dim]) -> PyResult<Input<f64>> {
    let arr = untyped(obj, name, "float64", dims)?;
    let input = typed::<f64>(arr, name, "float64", dims)?;
    if let Some((at, i)) = non_finite_at(&input.data, &input.shape, f64::is_finite) {
        return Err(PyValueError::new_err(format!(
            "{name}[{at}] = {} is not finite (shape {})",
            input.data[i],
            shape_text(dims)
        )));
    }
    Ok(input)
}

/// A float32 (or float64, converted) array of the given shape with only finite values.
pub fn f32_input(obj: &Bound<'_, PyAny>, name: &str, dims: &[Dim]) -> PyResult<Input<f32>> {
    let arr = untyped(obj, name, "float32", dims)?;
    let py = arr.py();
    let input = if arr.dtype().is_equiv_to(&numpy::dtype::<f64>(py)) {
        let wide = typed::<f64>(arr, name, "float64", dims)?;
        Input {
            shape: wide.shape,
            data: wide.data.iter().map(|v| *v as f32).collect(),
        }
    } else {
        typed::<f32>(arr, name, "float32", dims)?
    };
    if let Some((at, i)) = non_finite_at(&input.data, &input.shape, f32::is_finite) {
        return Err(PyValueError::new_err(format!(
            "{name}[{at}] = {} is not finite (shape {})",
            input.data[i],
            shape_text(dims)
        )));
    }
    Ok(input)
}

/// A 1-D numpy array that owns `v`.
pub fn vec1<'py, T: Element>(py: Python<'py>, v: Vec<T>) -> Bound<'py, PyArray1<T>> {
    PyArray1::from_vec(py, v)
}

/// A `rows × cols` numpy array that owns `v` (row-major).
pub fn vec2<'py, T: Element>(
    py: Python<'py>,
    v: Vec<T>,
    rows: usize,
    cols: usize,
) -> PyResult<Bound<'py, PyArray2<T>>> {
    debug_assert_eq!(v.len(), rows * cols);
    PyArray1::from_vec(py, v).reshape([rows, cols])
}

/// An `a × b × c` numpy array that owns `v` (row-major).
pub fn vec3<'py, T: Element>(
    py: Python<'py>,
    v: Vec<T>,
    dims: [usize; 3],
) -> PyResult<Bound<'py, PyArray3<T>>> {
    PyArray1::from_vec(py, v).reshape(dims)
}
