//! `ftfof.Profile`: a robot profile, its free variables, the ordered reparametrisation
//! (decode / encode / bounds), the curve constraints and the climbable set.

use crate::arrays::{Dim, f64_input, vec1, vec2, vec3};
use crate::traj::{Curve, PyTrajectory, core_err};
use crate::{ProfileError, RuleError, guarded, to_py};
use ftfof_core::{Baseline, BaselineKind, DECISION_VARIABLE_NAMES, DecisionVector, N_DECISION};
use ftfof_profile::policy::DecodedBounds;
use ftfof_profile::{BUILTIN_PROFILES, Profile, ProfileOrigin, builtin_text};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// `source:line:column: message` (and the library's help), the CLI's diagnostic in one line.
fn profile_error(e: &ftfof_profile::ProfileError, source: &str, text: &str) -> PyErr {
    let at = match &e.span {
        Some(span) => {
            let start = span.start.min(text.len());
            let before = &text[..start];
            let line = before.matches('\n').count() + 1;
            let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            format!("{source}:{line}:{col}")
        }
        None => source.to_string(),
    };
    let mut msg = format!("{at}: {}", e.message);
    if let Some(h) = &e.help {
        msg.push_str(&format!("\n  help: {h}"));
    }
    ProfileError::new_err(msg)
}

/// Loads a built-in name or a TOML file, as the CLI's `--profile` does.
pub(crate) fn load_profile(arg: &str) -> PyResult<Profile> {
    let path = Path::new(arg);
    if path.exists() || arg.ends_with(".toml") || arg.contains(std::path::MAIN_SEPARATOR) {
        let text = ftfof_core::fileio::read_capped_to_string(
            path,
            ftfof_core::fileio::MAX_TEXT_BYTES,
            "a profile TOML file",
        )
        .map_err(|e| {
            ProfileError::new_err(format!("cannot read profile file {}: {e}", path.display()))
        })?;
        let source = path.display().to_string();
        return Profile::from_toml(&text, ProfileOrigin::File(source.clone()))
            .map_err(|e| profile_error(&e, &source, &text));
    }
    match builtin_text(arg) {
        Some(text) => Profile::from_toml(
            text,
            ProfileOrigin::Builtin(arg.to_ascii_lowercase().replace('_', "-")),
        )
        .map_err(|e| profile_error(&e, &format!("built-in {arg}"), text)),
        None => {
            let names: Vec<&str> = BUILTIN_PROFILES.iter().map(|(n, _)| *n).collect();
            Err(ProfileError::new_err(format!(
                "no built-in profile `{arg}` and no such file; built-in profiles: {}",
                names.join(", ")
            )))
        }
    }
}

/// Two (n, 12) arrays: lower and upper bounds.
type Pair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// A validated robot profile: start and landing point, timing, sample count, limits, foot
/// constants, the constraint policy, the curve constraints and the objectives in priority
/// order. Immutable; share it freely between `Problem`s and threads.
#[pyclass(name = "Profile", module = "ftfof", frozen)]
pub struct PyProfile {
    pub(crate) inner: Arc<Profile>,
}

/// Rows of `u` as 12-coordinate unit vectors: `(n, 12)`, or `(n, n_free)` rows of the free
/// variables only (the optimiser's rows; fixed coordinates are ignored by decode anyway).
fn unit_rows(p: &Profile, u: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<[f64; N_DECISION]>> {
    let free = p.free_variables();
    let cols = u
        .getattr("shape")
        .ok()
        .and_then(|s| s.extract::<Vec<usize>>().ok())
        .and_then(|s| s.get(1).copied());
    let k = if cols == Some(free.len()) {
        free.len()
    } else {
        N_DECISION
    };
    let arr = f64_input(u, name, &[Dim::Any("n"), Dim::Fixed(k)]).map_err(|e| {
        if k != free.len() {
            PyValueError::new_err(format!(
                "{} (or ({}, n_free = {}) rows of the free variables {:?})",
                e.value(u.py()),
                "n",
                free.len(),
                free
            ))
        } else {
            e
        }
    })?;
    Ok(arr
        .data
        .chunks_exact(k)
        .map(|row| {
            if k == N_DECISION {
                row.try_into().expect("12 columns")
            } else {
                let mut full = [0.0; N_DECISION];
                for (j, &i) in free.iter().enumerate() {
                    full[i] = row[j];
                }
                full
            }
        })
        .collect())
}

fn decision_rows(d: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<DecisionVector>> {
    let arr = f64_input(d, name, &[Dim::Any("n"), Dim::Fixed(N_DECISION)])?;
    Ok(arr
        .data
        .chunks_exact(N_DECISION)
        .map(|r| DecisionVector(r.try_into().expect("12 columns")))
        .collect())
}

fn one_decision(d: &Bound<'_, PyAny>, name: &str) -> PyResult<DecisionVector> {
    let arr = f64_input(d, name, &[Dim::Fixed(N_DECISION)])?;
    Ok(DecisionVector(arr.data.try_into().expect("12 values")))
}

fn rule_err(row: usize, e: impl std::fmt::Display) -> PyErr {
    RuleError::new_err(format!("row {row}: {e}"))
}

impl PyProfile {
    pub(crate) fn new(p: Profile) -> Self {
        PyProfile { inner: Arc::new(p) }
    }
}

#[pymethods]
impl PyProfile {
    /// A built-in profile by name (`"mst-m3f"`, `"mst-q"`; see `Profile.builtin_names()`).
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        // Only built-in names: a file of that name in the working directory is not looked at.
        let text = builtin_text(name).ok_or_else(|| {
            ProfileError::new_err(format!(
                "no built-in profile `{name}`; built-in profiles: {}",
                Self::builtin_names().join(", ")
            ))
        })?;
        Profile::from_toml(
            text,
            ProfileOrigin::Builtin(name.to_ascii_lowercase().replace('_', "-")),
        )
        .map(Self::new)
        .map_err(|e| profile_error(&e, &format!("built-in {name}"), text))
    }

    /// The names of the built-in profiles.
    #[staticmethod]
    fn builtin_names() -> Vec<&'static str> {
        BUILTIN_PROFILES.iter().map(|(n, _)| *n).collect()
    }

    /// The commented TOML text of a built-in profile (a template for your own robot).
    #[staticmethod]
    fn builtin_text(name: &str) -> PyResult<&'static str> {
        builtin_text(name)
            .ok_or_else(|| ProfileError::new_err(format!("no built-in profile `{name}`")))
    }

    /// Reads and validates a TOML profile file; errors name the file, line and column.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let s = path.display().to_string();
        if !path.exists() {
            return Err(ProfileError::new_err(format!(
                "cannot read profile file {s}: no such file"
            )));
        }
        load_profile(&s).map(Self::new)
    }

    /// Parses a profile from TOML text; `source` names it in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, source="<string>"))]
    fn from_toml(text: &str, source: &str) -> PyResult<Self> {
        Profile::from_toml(text, ProfileOrigin::File(source.to_string()))
            .map(Self::new)
            .map_err(|e| profile_error(&e, source, text))
    }

    /// The robot's name (e.g. `"MST-M3F"`).
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// One-line description.
    #[getter]
    fn description(&self) -> &str {
        &self.inner.description
    }

    /// The profile's TOML text.
    #[getter]
    fn source_text(&self) -> &str {
        &self.inner.source_text
    }

    /// Samples per trajectory on the model grid (the models' T).
    #[getter]
    fn samples(&self) -> usize {
        self.inner.samples
    }

    /// Segment durations (detachment, swing, adhesion), s.
    #[getter]
    fn durations(&self) -> (f64, f64, f64) {
        let [a, b, c] = self.inner.durations.as_array();
        (a, b, c)
    }

    /// Start point P0 (3,), m.
    #[getter]
    fn start<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let p = self.inner.start;
        vec1(py, vec![p.x, p.y, p.z])
    }

    /// Landing point P15 (3,), m.
    #[getter]
    fn landing<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let p = self.inner.landing;
        vec1(py, vec![p.x, p.y, p.z])
    }

    /// P_pl (x, z) after the safety factor, m.
    #[getter]
    fn position_limit(&self) -> (f64, f64) {
        let [x, z] = self.inner.limits.position_m;
        (x, z)
    }

    /// V_pl (x, z) after the safety factor, m/s.
    #[getter]
    fn velocity_limit(&self) -> (f64, f64) {
        let [x, z] = self.inner.limits.velocity_mps;
        (x, z)
    }

    /// The optimal pre-pressure a, N.
    #[getter]
    fn optimal_prepressure_n(&self) -> f64 {
        self.inner.optimal_prepressure_n
    }

    /// RHS redundancy factor α and decay β of the profile.
    #[getter]
    fn rhs(&self) -> (f64, f64) {
        (self.inner.rhs_alpha, self.inner.rhs_beta)
    }

    /// Objective codes in priority order (e.g. `["f_s1", "f_s3", "f_s7", "f_s2", "f_s5"]`).
    #[getter]
    fn objectives(&self) -> Vec<&'static str> {
        self.inner.objectives.iter().map(|o| o.code()).collect()
    }

    /// The names of the 12 decision variables in the paper's order.
    #[getter]
    fn variable_names(&self) -> Vec<&'static str> {
        DECISION_VARIABLE_NAMES.to_vec()
    }

    /// Paper-order indices of the free variables (the ones the optimiser moves).
    #[getter]
    fn free_variables(&self) -> Vec<usize> {
        self.inner.free_variables()
    }

    /// Names of the free variables.
    #[getter]
    fn free_names(&self) -> Vec<&'static str> {
        self.inner
            .free_variables()
            .iter()
            .map(|&i| DECISION_VARIABLE_NAMES[i])
            .collect()
    }

    /// The rule text of every variable in the paper's order (`"fixed: …"` for fixed ones).
    #[getter]
    fn rules(&self) -> Vec<String> {
        (0..N_DECISION)
            .map(|i| self.inner.policy.variable(i).rule.clone())
            .collect()
    }

    /// Names of the inequality curve constraints (columns of `check(...)["g"]`).
    #[getter]
    fn inequality_names(&self) -> Vec<String> {
        self.inner
            .constraints
            .inequality_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    /// Names of the equality constraints (columns of `check(...)["h"]`).
    #[getter]
    fn equality_names(&self) -> Vec<String> {
        self.inner
            .constraints
            .equality_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    /// Decodes unit-cube points into decision vectors that meet every bound, order and shape
    /// rule by construction. `u`: float64 (n, 12) in the paper's order (fixed coordinates are
    /// ignored), or (n, n_free) rows of the free variables. Returns (n, 12) decision vectors in
    /// m. A coordinate outside [0, 1] is a `RuleError` naming the row and the variable.
    fn decode<'py>(
        &self,
        py: Python<'py>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows = unit_rows(&self.inner, u, "u")?;
        let p = &self.inner;
        let out = py.detach(|| {
            guarded(|| {
                let mut out = Vec::with_capacity(rows.len() * N_DECISION);
                let mut env = Vec::new();
                for (r, row) in rows.iter().enumerate() {
                    let dv = p
                        .policy
                        .decode_with(row, &mut env, None)
                        .map_err(|e| rule_err(r, e))?;
                    out.extend_from_slice(&dv.0);
                }
                Ok(out)
            })
        })?;
        let n = out.len() / N_DECISION;
        vec2(py, out, n, N_DECISION)
    }

    /// The interval of every variable at the decoded points: `(lower, upper)`, each (n, 12)
    /// in m (a fixed variable's value for both). Each variable's interval depends on the
    /// variables decoded before it, so the bounds are per point. `u` as for `decode`.
    fn bounds<'py>(&self, py: Python<'py>, u: &Bound<'py, PyAny>) -> PyResult<Pair<'py>> {
        let rows = unit_rows(&self.inner, u, "u")?;
        let p = &self.inner;
        let (lo, hi) = py.detach(|| {
            guarded(|| {
                let (mut lo, mut hi) = (Vec::new(), Vec::new());
                let mut env = Vec::new();
                for (r, row) in rows.iter().enumerate() {
                    let mut b = DecodedBounds {
                        lower: [0.0; N_DECISION],
                        upper: [0.0; N_DECISION],
                    };
                    p.policy
                        .decode_with(row, &mut env, Some(&mut b))
                        .map_err(|e| rule_err(r, e))?;
                    lo.extend_from_slice(&b.lower);
                    hi.extend_from_slice(&b.upper);
                }
                Ok((lo, hi))
            })
        })?;
        let n = lo.len() / N_DECISION;
        Ok((vec2(py, lo, n, N_DECISION)?, vec2(py, hi, n, N_DECISION)?))
    }

    /// The inverse of `decode`: checks that each decision vector (float64 (n, 12), m) meets
    /// every rule and returns its unit-cube coordinates (n, 12) (0 for fixed variables).
    /// Values may sit outside their interval by `tolerance` m. A broken rule is a `RuleError`
    /// naming the row, the variable, its interval and the rule.
    #[pyo3(signature = (decision, tolerance=1e-9))]
    fn encode<'py>(
        &self,
        py: Python<'py>,
        decision: &Bound<'py, PyAny>,
        tolerance: f64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        if !(tolerance.is_finite() && tolerance >= 0.0) {
            return Err(PyValueError::new_err(format!(
                "tolerance must be finite and >= 0, got {tolerance}"
            )));
        }
        let rows = decision_rows(decision, "decision")?;
        let p = &self.inner;
        let out = py.detach(|| {
            guarded(|| {
                let mut out = Vec::with_capacity(rows.len() * N_DECISION);
                for (r, dv) in rows.iter().enumerate() {
                    out.extend_from_slice(
                        &p.policy.encode(dv, tolerance).map_err(|e| rule_err(r, e))?,
                    );
                }
                Ok(out)
            })
        })?;
        let n = out.len() / N_DECISION;
        vec2(py, out, n, N_DECISION)
    }

    /// Checks one decision vector (float64 (12,), m) against every rule and curve constraint
    /// and returns a dict: `feasible` (bool), `rules_ok` (bool) and `rule_error` (the first
    /// broken bound/order/shape rule, or None), `g` (inequality values, ≤ 0 feasible),
    /// `h` (equality values), `inequality_names`, `equality_names`, and `violated` (the names
    /// of the constraints that fail). `tolerance` as for `encode`.
    #[pyo3(signature = (decision, tolerance=1e-9))]
    fn check<'py>(
        &self,
        py: Python<'py>,
        decision: &Bound<'py, PyAny>,
        tolerance: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let dv = one_decision(decision, "decision")?;
        let p = &self.inner;
        let (rule, cv) = py.detach(|| {
            guarded(|| {
                let rule = p.policy.encode(&dv, tolerance).err().map(|e| e.to_string());
                let tr = p.trajectory(&dv).map_err(core_err)?;
                let (_, cv) = p.check(&tr).map_err(core_err)?;
                Ok((rule, cv))
            })
        })?;
        let d = PyDict::new(py);
        let violated = p.constraints.violated(&cv);
        d.set_item("feasible", rule.is_none() && cv.is_feasible())?;
        d.set_item("rules_ok", rule.is_none())?;
        d.set_item("rule_error", rule)?;
        d.set_item("g", vec1(py, cv.g.clone()))?;
        d.set_item("h", vec1(py, cv.h.clone()))?;
        d.set_item("inequality_names", self.inequality_names())?;
        d.set_item("equality_names", self.equality_names())?;
        d.set_item("violated", violated)?;
        Ok(d)
    }

    /// The trajectory of one decision vector (float64 (12,), m) with this profile's start,
    /// landing point and durations (P6..P9 by C2 continuity in time).
    fn trajectory(&self, decision: &Bound<'_, PyAny>) -> PyResult<PyTrajectory> {
        let dv = one_decision(decision, "decision")?;
        let tr = self.inner.trajectory(&dv).map_err(core_err)?;
        Ok(PyTrajectory::bezier(tr, Some(dv)))
    }

    /// Draws `n` climbable trajectories (uniform unit-cube draws kept when they meet every
    /// curve constraint; seeded, deterministic) and returns a dict: `unit` (n, 12),
    /// `decision` (n, 12) m, `control_points` (n, 16, 3) m, `draws`, `rejected` and
    /// `rejections_by_rule` ({rule: count}). Raises `FtfofError` when fewer than `n` are
    /// found in `max_draws` draws (naming the most frequent rejection).
    #[pyo3(signature = (n, seed=1, max_draws=None))]
    fn sample_climbable<'py>(
        &self,
        py: Python<'py>,
        n: usize,
        seed: u64,
        max_draws: Option<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = &self.inner;
        let max_draws = max_draws.unwrap_or_else(|| n.saturating_mul(1000).max(100_000));
        let set = py.detach(|| {
            guarded(|| ftfof_profile::sample_climbable(p, n, seed, max_draws).map_err(core_err))
        })?;
        let k = set.trajectories.len();
        let mut unit = Vec::with_capacity(k * N_DECISION);
        let mut dec = Vec::with_capacity(k * N_DECISION);
        let mut cps = Vec::with_capacity(k * 48);
        for t in &set.trajectories {
            unit.extend_from_slice(&t.unit);
            dec.extend_from_slice(&t.decision.0);
            cps.extend(t.control_points.0.iter().flat_map(|q| [q.x, q.y, q.z]));
        }
        let d = PyDict::new(py);
        d.set_item("unit", vec2(py, unit, k, N_DECISION)?)?;
        d.set_item("decision", vec2(py, dec, k, N_DECISION)?)?;
        d.set_item("control_points", vec3(py, cps, [k, 16, 3])?)?;
        d.set_item("draws", set.draws)?;
        d.set_item("rejected", set.rejected)?;
        let by_rule = PyDict::new(py);
        for (rule, c) in &set.rejections_by_rule {
            by_rule.set_item(rule, c)?;
        }
        d.set_item("rejections_by_rule", by_rule)?;
        Ok(d)
    }

    /// The random feasible Bezier baseline: the first climbable draw of `seed`.
    #[pyo3(signature = (seed=1))]
    fn random_bezier(&self, py: Python<'_>, seed: u64) -> PyResult<PyTrajectory> {
        let p = &self.inner;
        let t = py.detach(|| {
            guarded(|| ftfof_profile::random_feasible_bezier(p, seed).map_err(core_err))
        })?;
        let tr = p.trajectory(&t.decision).map_err(core_err)?;
        Ok(PyTrajectory {
            curve: Curve::Bezier {
                tr,
                decision: Some(t.decision),
                random: true,
            },
        })
    }

    /// The paper's published optimum P_f of MST-M3F or MST-Q as a trajectory of this profile
    /// (a `FtfofError` for other robots).
    fn paper_optimum(&self) -> PyResult<PyTrajectory> {
        let p = &self.inner;
        let mm = ftfof_platform::reference::paper_optimum_mm(p).ok_or_else(|| {
            crate::FtfofError::new_err(format!(
                "the paper publishes optima for MST-M3F and MST-Q only, not {}",
                p.name
            ))
        })?;
        let tr = ftfof_platform::reference::paper_optimum(p, mm).map_err(core_err)?;
        Ok(PyTrajectory::bezier(tr, Some(DecisionVector::from_mm(mm))))
    }

    /// The analytic baselines (polynomial, cycloid, low-impact cycloid, MIT Cheetah) from the
    /// profile's start to its landing point, as {name: Trajectory}. `lift` (m) defaults to the
    /// profile's `[compare] reference_lift_m`, else P_pl,z; `duration` (s) to the profile's.
    #[pyo3(signature = (lift=None, duration=None))]
    fn baselines<'py>(
        &self,
        py: Python<'py>,
        lift: Option<f64>,
        duration: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = &self.inner;
        let lift = lift
            .or(p.compare.reference_lift_m)
            .unwrap_or(p.limits.position_m[1]);
        let duration = duration.unwrap_or_else(|| p.durations.total());
        let d = PyDict::new(py);
        for k in BaselineKind::ALL {
            let b = Baseline::new(k, p.start, p.landing, lift, duration)
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            d.set_item(
                k.name(),
                PyTrajectory {
                    curve: Curve::Baseline(b),
                },
            )?;
        }
        Ok(d)
    }

    /// The vertical-lift reference (30 mm straight lift, 50 mm apex) of this profile.
    fn vertical_lift(&self) -> PyTrajectory {
        PyTrajectory {
            curve: Curve::Lift(ftfof_platform::reference::VerticalLift::reference(
                &self.inner,
            )),
        }
    }

    /// The profile's settings that are not exposed as attributes, as plain Python data
    /// (`limits`, `foot`, `optimizer`, `uncertainty`).
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = &self.inner;
        let d = PyDict::new(py);
        d.set_item("optimizer", to_py(py, &p.optimizer)?)?;
        d.set_item("uncertainty", to_py(py, &p.uncertainty)?)?;
        d.set_item("foot", to_py(py, &p.foot)?)?;
        d.set_item("position_limit_m", p.limits.position_m.to_vec())?;
        d.set_item("velocity_limit_mps", p.limits.velocity_mps.to_vec())?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "Profile(name={:?}, free={}, objectives={:?})",
            self.inner.name,
            self.inner.free_variables().len(),
            self.objectives()
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyProfile>()
}
