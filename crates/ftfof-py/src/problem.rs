//! `ftfof.Models` (a models folder for the optimiser), `ftfof.Problem` (the FTFOF problem with a
//! vectorised evaluate) and `ftfof.select` (the redundancy hierarchical strategy).

use crate::arrays::{Dim, f64_input, vec1, vec2};
use crate::models::{Loaded, load_folder, load_pair};
use crate::profile::PyProfile;
use crate::traj::PyTrajectory;
use crate::{OptimizeError, guarded, to_py};
use ftfof_moo::{Evaluation, Matrix, Problem as _};
use ftfof_optimize::FtfofProblem;
use ftfof_profile::Profile;
use numpy::PyArray2;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

fn oerr(e: impl std::fmt::Display) -> PyErr {
    OptimizeError::new_err(e.to_string())
}

/// The surrogates of a models folder, loaded for one profile as `ftfof optimize --models DIR`
/// loads them: every F_d / F_p ensemble member, the body model when an objective needs it, and
/// the training curves, failure curves and detachability classifier when the folder has them.
#[pyclass(name = "Models", module = "ftfof", frozen)]
pub struct PyModels {
    pub(crate) inner: Arc<Loaded>,
    /// The profile name they were checked against.
    profile: String,
}

#[pymethods]
impl PyModels {
    /// Loads the models folder `path` for `profile` (the models must have been trained on the
    /// profile's grid); `threads` for the batched forward pass.
    #[staticmethod]
    #[pyo3(signature = (path, profile, threads=1))]
    fn load(py: Python<'_>, path: PathBuf, profile: &PyProfile, threads: usize) -> PyResult<Self> {
        let p = &profile.inner;
        let inner = py.detach(|| guarded(|| load_folder(&path, p, threads.max(1))))?;
        Ok(PyModels {
            inner: Arc::new(inner),
            profile: p.name.clone(),
        })
    }

    /// One F_d / F_p pair from model files (e.g. written by PyTorch with a sidecar), without a
    /// folder's curves or classifier.
    #[staticmethod]
    #[pyo3(signature = (fd, fp, profile, threads=1))]
    fn from_files(
        py: Python<'_>,
        fd: PathBuf,
        fp: PathBuf,
        profile: &PyProfile,
        threads: usize,
    ) -> PyResult<Self> {
        let inner =
            py.detach(|| guarded(|| load_pair(&fd, &fp, &profile.inner, threads.max(1))))?;
        Ok(PyModels {
            inner: Arc::new(inner),
            profile: profile.inner.name.clone(),
        })
    }

    /// Number of ensemble members (1 for a plain pair).
    #[getter]
    fn members(&self) -> usize {
        self.inner.forces.members()
    }

    /// Every file that was read, in the CLI's order.
    #[getter]
    fn files(&self) -> Vec<PathBuf> {
        self.inner.files.clone()
    }

    /// Whether the folder had training curves (the distance-to-data guard is available).
    #[getter]
    fn has_training_curves(&self) -> bool {
        self.inner.curves.is_some()
    }

    fn __repr__(&self) -> String {
        format!(
            "Models(profile={:?}, members={}, files={})",
            self.profile,
            self.members(),
            self.inner.files.len()
        )
    }
}

/// The FTFOF problem of a profile scored by a models folder, with a vectorised evaluate.
#[pyclass(name = "Problem", module = "ftfof", frozen)]
pub struct PyProblem {
    profile: Arc<Profile>,
    models: Arc<Loaded>,
    threads: usize,
    /// Why the first unscorable row of the last `evaluate` got NaN objectives.
    last_error: std::sync::Mutex<Option<String>>,
}

impl PyProblem {
    /// The library's problem, built as `ftfof optimize` builds it. `FtfofProblem` borrows the
    /// profile and models, so it is rebuilt per call (a few allocations next to the
    /// evaluation itself; see the overhead benchmark).
    fn build(&self) -> PyResult<FtfofProblem<'_>> {
        let p = &*self.profile;
        let l = &*self.models;
        let mut problem = FtfofProblem::new(p, &l.forces)
            .map_err(oerr)?
            .with_threads(self.threads);
        if let Some(c) = &l.curves {
            problem = problem.with_training_curves(c).map_err(oerr)?;
        }
        if let Some(f) = &l.failures {
            problem = problem.with_failure_curves(f).map_err(oerr)?;
        }
        if let Some(c) = &l.detach
            && p.uncertainty.min_detach_probability > 0.0
        {
            problem = problem
                .with_detach_classifier(c, p.uncertainty.min_detach_probability)
                .map_err(oerr)?;
        }
        Ok(problem)
    }

    fn rows(&self, x: &Bound<'_, PyAny>, name: &str) -> PyResult<Matrix> {
        let n_var = self.profile.free_variables().len();
        let x = f64_input(x, name, &[Dim::Any("n"), Dim::Fixed(n_var)])?;
        Matrix::new(x.shape[0], n_var, x.data)
            .map_err(|e| PyValueError::new_err(format!("{name}: {e}")))
    }

    pub(crate) fn rust_evaluate_seconds(
        &self,
        py: Python<'_>,
        x: &Bound<'_, PyAny>,
        reps: usize,
    ) -> PyResult<Vec<f64>> {
        let m = self.rows(x, "x")?;
        py.detach(|| {
            guarded(|| {
                // One problem for every call, as NSGA-II in Rust keeps it.
                let problem = self.build()?;
                let mut times = Vec::with_capacity(reps);
                for _ in 0..reps {
                    let t0 = Instant::now();
                    let mut out = Evaluation::for_problem(&problem, m.rows());
                    problem.evaluate(&m, &mut out).map_err(oerr)?;
                    std::hint::black_box(&out);
                    times.push(t0.elapsed().as_secs_f64());
                }
                Ok(times)
            })
        })
    }
}

/// The tuple `evaluate` returns: F, G, H.
type Fgh<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
);

#[pymethods]
impl PyProblem {
    /// The problem of `profile` scored by `models`; `threads` for decoding, sampling and
    /// constraining the rows (the results do not depend on it).
    #[new]
    #[pyo3(signature = (profile, models, threads=1))]
    fn new(profile: &PyProfile, models: &PyModels, threads: usize) -> PyResult<Self> {
        let me = PyProblem {
            profile: profile.inner.clone(),
            models: models.inner.clone(),
            threads: threads.max(1),
            last_error: std::sync::Mutex::new(None),
        };
        me.build()?;
        Ok(me)
    }

    /// Number of decision variables (the profile's free variables, unit-cube coordinates).
    #[getter]
    fn n_var(&self) -> PyResult<usize> {
        Ok(self.build()?.n_var())
    }

    /// Number of objectives.
    #[getter]
    fn n_obj(&self) -> PyResult<usize> {
        Ok(self.build()?.n_obj())
    }

    /// Number of inequality constraints (g ≤ 0 feasible).
    #[getter]
    fn n_ieq_constr(&self) -> PyResult<usize> {
        Ok(self.build()?.n_ieq_constr())
    }

    /// Number of equality constraints (feasible when |h| ≤ 1e-4, pymoo's tolerance).
    #[getter]
    fn n_eq_constr(&self) -> PyResult<usize> {
        Ok(self.build()?.n_eq_constr())
    }

    /// Lower bounds (n_var,): zeros.
    #[getter]
    fn xl<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        Ok(vec1(py, self.build()?.xl()))
    }

    /// Upper bounds (n_var,): ones.
    #[getter]
    fn xu<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        Ok(vec1(py, self.build()?.xu()))
    }

    /// Objective codes in column order of F.
    #[getter]
    fn objective_names(&self) -> PyResult<Vec<String>> {
        Ok(self.build()?.objective_codes())
    }

    /// Inequality constraint names in column order of G.
    #[getter]
    fn inequality_names(&self) -> PyResult<Vec<String>> {
        Ok(self.build()?.inequality_names())
    }

    /// Equality constraint names in column order of H.
    #[getter]
    fn equality_names(&self) -> Vec<String> {
        self.profile
            .constraints
            .equality_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    /// Paper-order indices of the decision variables (columns of X).
    #[getter]
    fn free_variables(&self) -> Vec<usize> {
        self.profile.free_variables()
    }

    /// Evaluates every row of `x` (float64 (n, n_var) in [0, 1]) in one batched call: decode →
    /// sample → one forward pass of the force models → objectives and constraints. Returns
    /// `(F, G, H)`, float64 arrays of shape (n, n_obj), (n, n_ieq_constr), (n, n_eq_constr). A
    /// row that cannot be decoded or scored (e.g. a value outside [0, 1]) gets NaN in F, as in
    /// the Rust problem; `first_error()` says why.
    fn evaluate<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Fgh<'py>> {
        let m = self.rows(x, "x")?;
        let out = py.detach(|| {
            guarded(|| {
                let problem = self.build()?;
                let mut out = Evaluation::for_problem(&problem, m.rows());
                problem.evaluate(&m, &mut out).map_err(oerr)?;
                if let Ok(mut slot) = self.last_error.lock() {
                    *slot = problem.first_error();
                }
                Ok(out)
            })
        })?;
        let (n, f, g, h) = (out.f.rows(), out.f.cols(), out.g.cols(), out.h.cols());
        Ok((
            vec2(py, out.f.into_vec(), n, f)?,
            vec2(py, out.g.into_vec(), n, g)?,
            vec2(py, out.h.into_vec(), n, h)?,
        ))
    }

    /// The trajectory of one row (float64 (n_var,) in [0, 1]).
    fn trajectory(&self, x: &Bound<'_, PyAny>) -> PyResult<PyTrajectory> {
        let n_var = self.profile.free_variables().len();
        let row = f64_input(x, "x", &[Dim::Fixed(n_var)])?;
        let d = self.build()?.decode_row(&row.data).map_err(oerr)?;
        Ok(PyTrajectory::bezier(d.trajectory, Some(d.decision)))
    }

    /// Picks one row of a front with the redundancy hierarchical strategy (`x`: (n, n_var)
    /// rows, `f`: (n, n_obj) objectives in priority order; α, β default to the profile's) and
    /// decodes it. Returns a dict: `row`, `objectives`, `unit`, `decision`, `control_points`,
    /// `durations`, `rhs` (every level: V_mi, V_ma, V_r, α, rows kept/removed) and
    /// `trajectory` (a `Trajectory`).
    #[pyo3(signature = (x, f, alpha=None, beta=None))]
    fn select<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        f: &Bound<'py, PyAny>,
        alpha: Option<f64>,
        beta: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let xm = self.rows(x, "x")?;
        let problem = self.build()?;
        let fi = f64_input(
            f,
            "f",
            &[Dim::Fixed(xm.rows()), Dim::Fixed(problem.n_obj())],
        )?;
        let fm = Matrix::new(xm.rows(), problem.n_obj(), fi.data)
            .map_err(|e| PyValueError::new_err(format!("f: {e}")))?;
        let alpha = alpha.unwrap_or(self.profile.rhs_alpha);
        let beta = beta.unwrap_or(self.profile.rhs_beta);
        let sel = ftfof_optimize::select(&self.profile, &xm, &fm, alpha, beta).map_err(oerr)?;
        let d = to_py(py, &sel)?.cast_into::<PyDict>()?;
        let tr =
            ftfof_core::BezierTrajectory::new(sel.control_points, sel.durations).map_err(oerr)?;
        d.set_item("trajectory", PyTrajectory::bezier(tr, Some(sel.decision)))?;
        Ok(d)
    }

    /// Why the first row of the last `evaluate` that got NaN objectives could not be scored
    /// (decoding, sampling, a constraint or an objective), or None when every row was scored.
    fn first_error(&self) -> Option<String> {
        self.last_error.lock().ok().and_then(|e| e.clone())
    }

    fn __repr__(&self) -> PyResult<String> {
        let p = self.build()?;
        Ok(format!(
            "Problem(profile={:?}, n_var={}, n_obj={}, n_ieq_constr={}, n_eq_constr={})",
            self.profile.name,
            p.n_var(),
            p.n_obj(),
            p.n_ieq_constr(),
            p.n_eq_constr()
        ))
    }
}

/// The redundancy hierarchical strategy on a front `f` (float64 (n, m), columns in priority
/// order, minimised) with α, β in (0, 1). Returns a dict: `chosen` (the row), `levels` (each
/// with V_mi, V_ma, V_r, α and the rows kept/removed) and `stop` (how it ended).
#[pyfunction]
#[pyo3(signature = (f, alpha=0.9, beta=0.9))]
fn select<'py>(
    py: Python<'py>,
    f: &Bound<'py, PyAny>,
    alpha: f64,
    beta: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let fi = f64_input(f, "f", &[Dim::Any("n"), Dim::Any("m")])?;
    let m = Matrix::new(fi.shape[0], fi.shape[1], fi.data)
        .map_err(|e| PyValueError::new_err(format!("f: {e}")))?;
    // Large fronts take a while: off the GIL like every other long call.
    let out = py.detach(|| {
        guarded(|| ftfof_moo::rhs::redundancy_hierarchical_strategy(&m, alpha, beta).map_err(oerr))
    })?;
    to_py(py, &out)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyProblem>()?;
    m.add_function(wrap_pyfunction!(select, m)?)?;
    Ok(())
}
