//! `ftfof.Study`: the whole study from Python — the same configuration (defaults → study file →
//! overrides), run folder, manifest and report as `ftfof run`, with events to a callback and
//! Ctrl-C ending the run at its next checkpoint with `KeyboardInterrupt`.

use crate::{FtfofError, InternalError, guarded, json_to_py, to_py};
use ftfof_study::{
    Cancel, Ctx, Event, Progress, RunOptions, RunOutcome, Study, StudyEvents, StudyOverrides,
};
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// An error and its causes on one line (`outer: cause: cause`, a cause repeating its outer
/// message said once).
pub(crate) fn chain(e: &miette::Report) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut cur: Option<&dyn std::error::Error> = Some(e.as_ref());
    while let Some(err) = cur {
        let s = err.to_string();
        if !parts.last().is_some_and(|l| l.contains(&s)) {
            parts.push(s);
        }
        cur = err.source();
    }
    parts.join(": ")
}

/// A study's error as one message: [`chain`], the line of a refused setting in its file, and
/// the help text.
pub(crate) fn report_err(e: &miette::Report) -> PyErr {
    let mut msg = chain(e);
    if let (Some(src), Some(mut labels)) = (e.source_code(), e.labels())
        && let Some(label) = labels.next()
        && let Ok(span) = src.read_span(label.inner(), 0, 0)
    {
        msg.push_str(&format!(" (line {})", span.line() + 1));
    }
    if let Some(help) = e.help() {
        msg.push_str(&format!(" (help: {help})"));
    }
    FtfofError::new_err(msg)
}

/// The study's events as dicts to a Python callable (`{"event": "stage", ...}`, the `--json`
/// stream of `ftfof run`, plus `message`, `warning` and `progress` events).
struct PyEvents {
    callback: Option<Py<PyAny>>,
    /// The first exception the callback raised (the run is cancelled and it is re-raised).
    error: Mutex<Option<PyErr>>,
    cancel: Cancel,
}

impl PyEvents {
    fn send(&self, value: serde_json::Value) {
        let Some(cb) = &self.callback else { return };
        let r = Python::attach(|py| -> PyResult<()> {
            let v = json_to_py(py, &value)?;
            cb.call1(py, (v,))?;
            Ok(())
        });
        if let Err(e) = r {
            let mut slot = self.error.lock().unwrap_or_else(|p| p.into_inner());
            if slot.is_none() {
                *slot = Some(e);
            }
            self.cancel.cancel();
        }
    }
}

impl StudyEvents for PyEvents {
    fn message(&self, text: &str) {
        self.send(serde_json::json!({"event": "message", "text": text}));
    }
    fn warning(&self, text: &str) {
        self.send(
            serde_json::json!({"event": "warning", "kind": "message", "message": text.trim()}),
        );
    }
    fn event(&self, event: &Event) {
        self.send(event.to_json());
    }
    fn wants_estimate(&self) -> bool {
        self.callback.is_some()
    }
    fn progress(&self, task: &str, len: u64) -> Box<dyn Progress + '_> {
        Box::new(PyProgress {
            events: self,
            task: task.to_string(),
            state: Mutex::new((len, 0, None)),
        })
    }
}

/// Progress as throttled `progress` events (at most every 0.2 s, and at the end).
struct PyProgress<'a> {
    events: &'a PyEvents,
    task: String,
    state: Mutex<(u64, u64, Option<Instant>)>,
}

impl PyProgress<'_> {
    fn report(&self, force: bool) {
        let (len, pos, due) = {
            let mut s = self.state.lock().unwrap_or_else(|p| p.into_inner());
            let due = force
                || s.2
                    .is_none_or(|t| t.elapsed() >= Duration::from_millis(200));
            if due {
                s.2 = Some(Instant::now());
            }
            (s.0, s.1, due)
        };
        if due {
            self.events.send(serde_json::json!({
                "event": "progress", "task": self.task, "position": pos, "length": len
            }));
        }
    }
}

impl Progress for PyProgress<'_> {
    fn set_length(&self, len: u64) {
        self.state.lock().unwrap_or_else(|p| p.into_inner()).0 = len;
    }
    fn set_position(&self, pos: u64) {
        self.state.lock().unwrap_or_else(|p| p.into_inner()).1 = pos;
        self.report(false);
    }
    fn inc(&self, n: u64) {
        self.state.lock().unwrap_or_else(|p| p.into_inner()).1 += n;
        self.report(false);
    }
    fn finish(&self) {
        self.report(true);
    }
}

/// A resolved study (`ftfof run`'s configuration): defaults → `study_file` → the keyword
/// overrides. `run()` runs it in its run folder.
#[pyclass(name = "Study", module = "ftfof")]
pub struct PyStudy {
    inner: Study,
}

#[pymethods]
impl PyStudy {
    /// Resolves a study as `ftfof run` does: `profile` (built-in name or TOML path, default the
    /// study file's, else "mst-m3f"), `study_file` (TOML), `quick`, `seed`, `out` (the run
    /// folder, default runs/<profile>), `platform_file` (a calibrated `[platform]` table).
    /// A refused setting raises `FtfofError` naming its key and line.
    #[new]
    #[pyo3(signature = (profile=None, *, study_file=None, quick=false, seed=None, out=None, platform_file=None))]
    fn new(
        py: Python<'_>,
        profile: Option<String>,
        study_file: Option<PathBuf>,
        quick: bool,
        seed: Option<u64>,
        out: Option<PathBuf>,
        platform_file: Option<PathBuf>,
    ) -> PyResult<Self> {
        let overrides = StudyOverrides {
            profile,
            quick,
            seed,
            out,
            platform_file,
        };
        let inner = py.detach(|| {
            guarded(|| {
                Study::resolve(study_file.as_deref(), &overrides).map_err(|e| report_err(&e))
            })
        })?;
        Ok(PyStudy { inner })
    }

    /// The resolved configuration (the manifest's `config`), as a dict.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.config)
    }

    /// The profile's name.
    #[getter]
    fn profile_name(&self) -> String {
        self.inner.profile.name.clone()
    }

    /// The run folder.
    #[getter]
    fn out(&self) -> String {
        self.inner.out.display().to_string()
    }

    /// Runs the study in its run folder (`out`, if given, replaces it): every stage in order,
    /// skipping those whose inputs and outputs are unchanged (`force` redoes them), continuing
    /// an interrupted one. `on_event(dict)` receives every event (`stage`, `estimate`,
    /// `excluded_trials`, `warning`, `done`, `message`, `progress`); an exception it raises
    /// stops the run and is re-raised. Returns "done", or "pick-invalid" when every stage is
    /// done but the pick gave no valid measurement on the platform (the warning event and the
    /// manifest's `warnings` say why). A failed stage raises `FtfofError` (the report is still
    /// written); Ctrl-C raises `KeyboardInterrupt` once the running stage has written its
    /// checkpoint (rerunning continues).
    #[pyo3(signature = (out=None, *, on_event=None, force=false))]
    fn run(
        &mut self,
        py: Python<'_>,
        out: Option<PathBuf>,
        on_event: Option<Py<PyAny>>,
        force: bool,
    ) -> PyResult<&'static str> {
        if let Some(o) = out {
            self.inner.out = o;
        }
        let cancel = Cancel::new();
        let events = PyEvents {
            callback: on_event,
            error: Mutex::new(None),
            cancel: cancel.clone(),
        };
        let opts = RunOptions {
            force,
            argv: vec!["python".into(), "ftfof.Study.run".into()],
            git_revision: None,
        };
        let study = &self.inner;
        let (result, interrupt) = py.detach(|| {
            std::thread::scope(|s| {
                let worker = s.spawn(|| {
                    guarded(|| {
                        study
                            .run(&Ctx::new(&events, &cancel), &opts)
                            .map_err(|e| report_err(&e))
                    })
                });
                // Python runs signal handlers on the main thread only: this thread (the
                // caller's) checks them while the study works on the worker.
                let mut interrupt = None;
                while !worker.is_finished() {
                    std::thread::sleep(Duration::from_millis(50));
                    if interrupt.is_none()
                        && let Err(e) = Python::attach(|py| py.check_signals())
                    {
                        cancel.cancel();
                        interrupt = Some(e);
                    }
                }
                let result = worker.join().unwrap_or_else(|_| {
                    Err(InternalError::new_err(
                        "internal error in ftfof: the study thread panicked",
                    ))
                });
                (result, interrupt)
            })
        });
        if let Some(e) = interrupt {
            return Err(e);
        }
        if let Some(e) = events
            .error
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
        {
            return Err(e);
        }
        Ok(match result? {
            RunOutcome::Done => "done",
            RunOutcome::PickInvalid => "pick-invalid",
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Study(profile={:?}, out={:?}, seed={}, quick={})",
            self.inner.profile.name,
            self.inner.out.display().to_string(),
            self.inner.config.seed,
            if self.inner.config.quick {
                "True"
            } else {
                "False"
            }
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyStudy>()?;
    Ok(())
}
