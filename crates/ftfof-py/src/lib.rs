//! # ftfof-py — ftfof from Python
//!
//! The extension module `ftfof._ftfof` of the Python package `ftfof` (built by maturin from
//! `crates/ftfof-py/pyproject.toml`). It binds the libraries of the workspace — profiles and
//! their constraint policy, trajectories and baselines, the virtual platform and the recording
//! format, the GRU surrogates and their trainer, the FTFOF problem and the RHS — with numpy
//! arrays in and out. The Python-facing documentation is in `python/ftfof/_ftfof.pyi` and in
//! the docstrings below.
//!
//! Conventions of the whole binding:
//! * arrays in are checked by [`arrays`] (dtype, shape, C-contiguity, finiteness) and copied
//!   once, so the GIL can be released for the work;
//! * library errors become `ftfof.FtfofError` subclasses with the library's message (file, line
//!   and rule where the library gives them); bad arguments become `TypeError`/`ValueError`;
//! * every long call runs under [`guarded`], which turns a panic into `ftfof.InternalError`
//!   instead of letting it cross into Python.

use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

mod arrays;
mod models;
mod platform;
mod problem;
mod profile;
mod study;
mod traj;

pyo3::create_exception!(
    ftfof,
    FtfofError,
    PyException,
    "Base class of every error ftfof's libraries report (the message is the library's)."
);
pyo3::create_exception!(
    ftfof,
    ProfileError,
    FtfofError,
    "A profile that cannot be read or validated; the message names the file, line and column."
);
pyo3::create_exception!(
    ftfof,
    RuleError,
    FtfofError,
    "A decision vector or unit-cube point that breaks a rule of the profile (named in the message)."
);
pyo3::create_exception!(
    ftfof,
    PlatformError,
    FtfofError,
    "The virtual platform, the recording format or the importer refused its input."
);
pyo3::create_exception!(
    ftfof,
    ModelError,
    FtfofError,
    "A model file, its sidecar, a prediction or a training run failed."
);
pyo3::create_exception!(
    ftfof,
    OptimizeError,
    FtfofError,
    "The FTFOF problem or the RHS selection failed."
);
pyo3::create_exception!(
    ftfof,
    InternalError,
    FtfofError,
    "A bug in ftfof: a panic in the library, caught before it reached Python."
);

/// Runs `f`, turning a panic into `InternalError` (with the panic's message) so that no panic
/// unwinds into the interpreter. Used inside `py.detach` for every long call.
pub(crate) fn guarded<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic without a message".into());
            Err(InternalError::new_err(format!(
                "internal error in ftfof (please report it): {msg}"
            )))
        }
    }
}

/// A serde value as plain Python objects (dict, list, float, int, str, bool, None).
pub(crate) fn to_py<'py>(
    py: Python<'py>,
    v: &impl serde::Serialize,
) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(v)
        .map_err(|e| InternalError::new_err(format!("cannot convert a result: {e}")))?;
    json_to_py(py, &value)
}

pub(crate) fn json_to_py<'py>(
    py: Python<'py>,
    v: &serde_json::Value,
) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let list = PyList::empty(py);
            for x in a {
                list.append(json_to_py(py, x)?)?;
            }
            list.into_any()
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// Panics inside the guard, to test that a library panic becomes `InternalError` (not part of
/// the public API).
#[pyfunction]
fn _panic_for_test(py: Python<'_>) -> PyResult<()> {
    py.detach(|| guarded(|| -> PyResult<()> { panic!("deliberate panic for the guard test") }))
}

/// Times `reps` calls of the FTFOF problem's batched evaluate on `x` entirely in Rust (no
/// Python in the loop) and returns the seconds of each call: the reference of the binding's
/// overhead benchmark (not part of the public API).
#[pyfunction]
fn _rust_evaluate_seconds(
    py: Python<'_>,
    problem: &problem::PyProblem,
    x: &Bound<'_, PyAny>,
    reps: usize,
) -> PyResult<Vec<f64>> {
    problem.rust_evaluate_seconds(py, x, reps)
}

#[pymodule]
fn _ftfof(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("FtfofError", py.get_type::<FtfofError>())?;
    m.add("ProfileError", py.get_type::<ProfileError>())?;
    m.add("RuleError", py.get_type::<RuleError>())?;
    m.add("PlatformError", py.get_type::<PlatformError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("OptimizeError", py.get_type::<OptimizeError>())?;
    m.add("InternalError", py.get_type::<InternalError>())?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    m.add_function(wrap_pyfunction!(_rust_evaluate_seconds, m)?)?;
    profile::register(m)?;
    traj::register(m)?;
    platform::register(m)?;
    models::register(m)?;
    problem::register(m)?;
    study::register(m)?;
    Ok(())
}
