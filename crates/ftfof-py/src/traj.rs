//! `ftfof.Trajectory`: a commanded foot curve (the FTFOF three-segment Bezier, an analytic
//! baseline or the vertical-lift reference), sampled into numpy arrays.

use crate::arrays::{Dim, f64_input, vec1, vec2};
use crate::{FtfofError, guarded};
use ftfof_core::{
    Baseline, BezierTrajectory, ControlPoints, DecisionVector, FootCurve, N_CONTROL_POINTS, Point3,
    Samples, SegmentDurations,
};
use ftfof_platform::TrialSpec;
use ftfof_platform::recording::TrajectoryType;
use ftfof_platform::reference::VerticalLift;
use ftfof_profile::TrajectoryFile;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::path::PathBuf;

/// The curve behind a `Trajectory`. (The Bezier variant is the large one and the common one;
/// boxing it would buy nothing for a handful of Python objects.)
#[derive(Clone)]
#[allow(clippy::large_enum_variant)]
pub enum Curve {
    /// The FTFOF trajectory (or a random feasible Bezier).
    Bezier {
        /// The curve.
        tr: BezierTrajectory,
        /// Its decision vector, when known.
        decision: Option<DecisionVector>,
        /// `ftfof-bezier5x3` or `random-bezier`.
        random: bool,
    },
    /// An analytic baseline.
    Baseline(Baseline),
    /// The vertical-lift reference.
    Lift(VerticalLift),
}

impl Curve {
    pub(crate) fn foot(&self) -> &dyn FootCurve {
        match self {
            Curve::Bezier { tr, .. } => tr,
            Curve::Baseline(b) => b,
            Curve::Lift(v) => v,
        }
    }

    /// The platform's trial for this curve, with its metadata.
    pub(crate) fn spec(&self, id: &str) -> TrialSpec {
        match self {
            Curve::Bezier {
                tr,
                decision,
                random,
            } => TrialSpec::bezier(
                id,
                tr.clone(),
                *decision,
                if *random {
                    TrajectoryType::RandomBezier
                } else {
                    TrajectoryType::FtfofBezier5x3
                },
            ),
            Curve::Baseline(b) => TrialSpec::baseline(id, *b),
            Curve::Lift(v) => TrialSpec::vertical_lift(id, *v),
        }
    }
}

/// A commanded foot trajectory: the FTFOF three-segment quintic Bezier (16 control points and
/// three segment durations), an analytic baseline, or the vertical-lift reference.
///
/// Build one with `Trajectory.from_control_points`, `Trajectory.load`, `Profile.trajectory`,
/// `Profile.baselines`, `Profile.paper_optimum` or `Problem.trajectory`.
#[pyclass(name = "Trajectory", module = "ftfof", frozen, from_py_object)]
#[derive(Clone)]
pub struct PyTrajectory {
    pub(crate) curve: Curve,
}

pub(crate) fn core_err(e: impl std::fmt::Display) -> PyErr {
    FtfofError::new_err(e.to_string())
}

fn pts<'py>(py: Python<'py>, p: &[Point3]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let v: Vec<f64> = p.iter().flat_map(|q| [q.x, q.y, q.z]).collect();
    vec2(py, v, p.len(), 3)
}

impl PyTrajectory {
    pub(crate) fn bezier(tr: BezierTrajectory, decision: Option<DecisionVector>) -> Self {
        PyTrajectory {
            curve: Curve::Bezier {
                tr,
                decision,
                random: false,
            },
        }
    }
}

/// The tuple `sample` returns: t (n,), position (n, 3), velocity (n, 3), acceleration (n, 3).
type SampleArrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
);

pub(crate) fn sample_arrays<'py>(py: Python<'py>, s: &Samples) -> PyResult<SampleArrays<'py>> {
    Ok((
        vec1(py, s.t.clone()),
        pts(py, &s.position)?,
        pts(py, &s.velocity)?,
        pts(py, &s.acceleration)?,
    ))
}

#[pymethods]
impl PyTrajectory {
    /// A three-segment Bezier trajectory from its 16 control points P0..P15 (float64 array
    /// of shape (16, 3), m: x along the wall, y lateral, z out of the wall) and its segment
    /// durations (detachment, swing, adhesion) in s.
    #[staticmethod]
    #[pyo3(signature = (control_points, durations))]
    fn from_control_points(
        control_points: &Bound<'_, PyAny>,
        durations: (f64, f64, f64),
    ) -> PyResult<Self> {
        let cp = f64_input(
            control_points,
            "control_points",
            &[Dim::Fixed(N_CONTROL_POINTS), Dim::Fixed(3)],
        )?;
        let mut p = [Point3::ZERO; N_CONTROL_POINTS];
        for (i, q) in p.iter_mut().enumerate() {
            *q = Point3::new(cp.data[3 * i], cp.data[3 * i + 1], cp.data[3 * i + 2]);
        }
        let d = SegmentDurations {
            detachment_s: durations.0,
            swing_s: durations.1,
            adhesion_s: durations.2,
        };
        let tr = BezierTrajectory::new(ControlPoints(p), d)
            .map_err(|e| PyValueError::new_err(format!("durations: {e}")))?;
        Ok(Self::bezier(tr, None))
    }

    /// Reads a trajectory file (`*.trajectory.json`, as `ftfof optimize` writes
    /// `selected.trajectory.json`).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let f = TrajectoryFile::read(&path).map_err(core_err)?;
        let tr = f
            .to_trajectory()
            .map_err(|e| FtfofError::new_err(format!("{}: {e}", path.display())))?;
        Ok(Self::bezier(tr, f.decision_m.map(DecisionVector)))
    }

    /// Writes the trajectory file of a Bezier trajectory (the format `Trajectory.load` and
    /// `ftfof compare --trajectory` read), atomically; `profile` is recorded in it.
    #[pyo3(signature = (path, profile=None))]
    fn save(&self, path: PathBuf, profile: Option<String>) -> PyResult<()> {
        let Curve::Bezier { tr, decision, .. } = &self.curve else {
            return Err(PyValueError::new_err(
                "only a Bezier trajectory has a trajectory file; this is a baseline",
            ));
        };
        let f = TrajectoryFile::new(tr, profile.as_deref(), decision.as_ref());
        ftfof_platform::recording::write_atomic(&path, f.to_json().as_bytes()).map_err(core_err)
    }

    /// `"ftfof-bezier5x3"`, `"random-bezier"`, a baseline's name (`"polynomial"`, `"cycloid"`,
    /// `"low-impact-cycloid"`, `"mit-cheetah"`) or `"vertical-lift"`.
    #[getter]
    fn kind(&self) -> &'static str {
        match &self.curve {
            Curve::Bezier { random: false, .. } => "ftfof-bezier5x3",
            Curve::Bezier { random: true, .. } => "random-bezier",
            Curve::Baseline(b) => b.kind.name(),
            Curve::Lift(_) => "vertical-lift",
        }
    }

    /// Total duration T, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.curve.foot().duration()
    }

    /// Segment end times (T1, T2, T3) in s, or None for a curve without phases.
    #[getter]
    fn end_times(&self) -> Option<(f64, f64, f64)> {
        self.curve
            .foot()
            .phase_end_times()
            .map(|e| (e[0], e[1], e[2]))
    }

    /// The 16 control points (16, 3) in m, or None for a baseline.
    #[getter]
    fn control_points<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        match &self.curve {
            Curve::Bezier { tr, .. } => Ok(Some(pts(py, &tr.control_points().0)?)),
            _ => Ok(None),
        }
    }

    /// The 12 decision variables (m, paper order) when the trajectory came from a decision
    /// vector, else None.
    #[getter]
    fn decision<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        match &self.curve {
            Curve::Bezier {
                decision: Some(d), ..
            } => Some(vec1(py, d.0.to_vec())),
            _ => None,
        }
    }

    /// Segment durations (detachment, swing, adhesion) in s, or None for a baseline.
    #[getter]
    fn durations(&self) -> Option<(f64, f64, f64)> {
        match &self.curve {
            Curve::Bezier { tr, .. } => {
                let [a, b, c] = tr.durations().as_array();
                Some((a, b, c))
            }
            _ => None,
        }
    }

    /// Samples the curve at `n` ≥ 2 uniform instants over [0, T] (segment ends land exactly on
    /// T1, T2) and returns `(t, position, velocity, acceleration)`: t of shape (n,) in s, the
    /// others (n, 3) in m, m/s, m/s² — analytic values, not finite differences.
    fn sample<'py>(&self, py: Python<'py>, n: usize) -> PyResult<SampleArrays<'py>> {
        let curve = &self.curve;
        let s = py.detach(|| {
            guarded(|| {
                let mut s = Samples::default();
                curve
                    .foot()
                    .sample_into(n, &mut s)
                    .map_err(|e| PyValueError::new_err(format!("n: {e}")))?;
                Ok(s)
            })
        })?;
        sample_arrays(py, &s)
    }

    fn __repr__(&self) -> String {
        format!(
            "Trajectory(kind={:?}, duration={} s)",
            self.kind(),
            self.duration()
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyTrajectory>()
}
