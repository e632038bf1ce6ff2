//! What a study tells its front end while it runs, and how the front end stops it.
//!
//! The library never prints: every human-readable line, progress count, machine-readable event
//! and warning goes through [`StudyEvents`], which the CLI implements with a terminal (indicatif
//! bars, `--quiet`, `--json`) and the Python package with a callback. A [`Cancel`] token replaces
//! a process-global interrupt flag: the long loops (training epochs, NSGA-II generations, the
//! stages of a run) check it, write their checkpoint and stop with an error that says how to
//! continue.

use serde::Serialize;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A long task's progress (a training member's batches, a comparison's trials, generations).
///
/// Every method has a no-op default, so a front end implements only what it shows.
pub trait Progress: Send + Sync {
    /// The number of steps (it may change, e.g. batches per epoch).
    fn set_length(&self, _len: u64) {}
    /// Steps done so far.
    fn set_position(&self, _pos: u64) {}
    /// One more step (or `n`).
    fn inc(&self, _n: u64) {}
    /// A short status after the count (the epoch's losses, the generation's hypervolume).
    fn set_prefix(&self, _prefix: String) {}
    /// The task ended (the bar disappears).
    fn finish(&self) {}
}

/// A [`Progress`] that shows nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct NoProgress;

impl Progress for NoProgress {}

/// A machine-readable event of a run (`ftfof run --json` prints each as one JSON line).
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    /// The up-front estimate of the stages' wall time and training memory.
    Estimate(serde_json::Value),
    /// A stage started, was skipped, finished, failed or was interrupted.
    Stage {
        /// Stage name (`sample`, `acquire`, …).
        stage: String,
        /// `started`, `skipped`, `done`, `failed` or `interrupted`.
        status: &'static str,
        /// With `started`: whether it continues an interrupted execution.
        #[serde(skip_serializing_if = "Option::is_none")]
        resume: Option<bool>,
        /// With `done`, `failed`, `interrupted`: the stage's wall time, s.
        #[serde(skip_serializing_if = "Option::is_none")]
        wall_time_s: Option<f64>,
        /// With `failed`, `interrupted`: the error and its causes on one line.
        #[serde(skip_serializing_if = "Option::is_none")]
        error: Option<String>,
    },
    /// Trials of the climbable set the flag policy left out of the models' data.
    ExcludedTrials(serde_json::Value),
    /// A warning about the result (today: a pick with no valid measurement).
    Warning {
        /// What kind (`pick_invalid`).
        kind: &'static str,
        /// The warning, with its cause and what to do.
        message: String,
    },
    /// The run ended.
    Done(serde_json::Value),
}

impl Event {
    /// The event as one JSON object (`{"event": "stage", …}`), keys sorted; a payload
    /// variant's object gets the `event` key added to its own keys.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }
}

/// Receives what a study reports. Every method has a default that drops it.
pub trait StudyEvents: Sync {
    /// A human-readable line about what a stage did or found.
    fn message(&self, _text: &str) {}
    /// A warning that must reach the user whatever the verbosity (the CLI prints it on stderr).
    fn warning(&self, _text: &str) {}
    /// A machine-readable event.
    fn event(&self, _event: &Event) {}
    /// Whether anyone reads the up-front estimate (`false` skips its calibration, ~1 s).
    fn wants_estimate(&self) -> bool {
        false
    }
    /// Starts showing a task of `len` steps named `task`.
    fn progress(&self, _task: &str, _len: u64) -> Box<dyn Progress> {
        Box::new(NoProgress)
    }
}

/// [`StudyEvents`] that drops everything (a quiet library call, a test).
#[derive(Debug, Default, Clone, Copy)]
pub struct NoEvents;

impl StudyEvents for NoEvents {}

/// Forwards everything to the inner [`StudyEvents`] but the progress bars (a stage run inside
/// another one's, e.g. refinement's comparison of its best trajectory).
pub struct WithoutProgress<'a>(pub &'a dyn StudyEvents);

impl StudyEvents for WithoutProgress<'_> {
    fn message(&self, text: &str) {
        self.0.message(text);
    }
    fn warning(&self, text: &str) {
        self.0.warning(text);
    }
    fn event(&self, event: &Event) {
        self.0.event(event);
    }
    fn wants_estimate(&self) -> bool {
        self.0.wants_estimate()
    }
}

/// A cancellation request shared between a front end and a running study (clones share it).
///
/// The CLI sets it from SIGINT/SIGTERM, the Python package from `KeyboardInterrupt`; the study's
/// long loops check it between units of work, write their checkpoint and stop.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// A token that is not cancelled.
    pub fn new() -> Self {
        Self::default()
    }

    /// A token backed by `flag` (e.g. the flag a signal handler sets).
    pub fn from_flag(flag: Arc<AtomicBool>) -> Self {
        Cancel(flag)
    }

    /// The flag behind the token (to register with a signal handler).
    pub fn flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.0)
    }

    /// Asks the study to stop at the next checkpoint.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether a stop was asked.
    pub fn is_cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// What every stage function gets besides its settings: where to report and when to stop.
#[derive(Clone, Copy)]
pub struct Ctx<'a> {
    /// Where messages, progress and events go.
    pub events: &'a dyn StudyEvents,
    /// The cancellation token.
    pub cancel: &'a Cancel,
    /// Whether the stage runs inside a whole study (`ftfof run`, [`crate::Study::run`]) rather
    /// than as a subcommand of its own: advice then names what works for a study (which
    /// continues by itself) instead of a subcommand's `--resume`.
    pub in_run: bool,
}

impl Ctx<'static> {
    /// A context that reports nothing and is never cancelled (tests, quiet library calls).
    pub fn silent() -> Ctx<'static> {
        static NEVER: std::sync::OnceLock<Cancel> = std::sync::OnceLock::new();
        Ctx {
            events: &NoEvents,
            cancel: NEVER.get_or_init(Cancel::new),
            in_run: false,
        }
    }
}

impl<'a> Ctx<'a> {
    /// A context for a stage run on its own.
    pub fn new(events: &'a dyn StudyEvents, cancel: &'a Cancel) -> Self {
        Ctx {
            events,
            cancel,
            in_run: false,
        }
    }

    /// A human-readable line.
    pub fn say(&self, text: impl AsRef<str>) {
        self.events.message(text.as_ref());
    }

    /// Whether a stop was asked.
    pub fn cancelled(&self) -> bool {
        self.cancel.is_cancelled()
    }

    /// Starts a progress task.
    pub fn progress(&self, task: &str, len: u64) -> Box<dyn Progress> {
        self.events.progress(task, len)
    }

    /// Advice after an interrupt with a checkpoint: a study continues by itself, a subcommand
    /// needs `--resume`.
    pub fn resume_help(&self) -> &'static str {
        if self.in_run {
            "rerun `ftfof run` with the same options to continue from the checkpoint"
        } else {
            "rerun the same command with --resume to continue"
        }
    }
}

/// `ctx.say(format!(…))`.
#[macro_export]
macro_rules! say {
    ($ctx:expr, $($arg:tt)*) => {
        $ctx.say(format!($($arg)*))
    };
}
