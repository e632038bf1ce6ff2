//! `ftfof-study`: the FTFOF study as a library.
//!
//! This crate owns the application above the numeric crates: the study's resolved configuration
//! ([`Study`], built from defaults → study file → overrides), the run folder and its manifest
//! ([`manifest`], with a typed [`manifest::StageStatus`]), the stage runner (fingerprints, skip
//! and redo, resume), each stage as a function of typed settings and the parsed profile
//! ([`sample`], [`acquire`], [`train`], [`optimize`], [`compare`], [`export`], [`report`]), the
//! closed loop ([`refine`]), the platform's [`calibrate`] and the up-front [`estimate`]. It never
//! prints and reads no global state: what it has to say goes through [`StudyEvents`], and a
//! [`Cancel`] token stops it at the next checkpoint. Front ends (the `ftfof` CLI, the Python package) turn flags into
//! settings, render the events and the errors.
//!
//! ```no_run
//! use ftfof_study::{Cancel, Ctx, NoEvents, RunOptions, Study, StudyOverrides};
//! let study = Study::resolve(None, &StudyOverrides { quick: true, ..Default::default() })?;
//! // `cancel.cancel()` from another thread stops the run at its next checkpoint.
//! let cancel = Cancel::new();
//! let outcome = study.run(&Ctx::new(&NoEvents, &cancel), &RunOptions::default())?;
//! println!("{outcome:?}: {}", study.out.join("report.html").display());
//! # Ok::<(), miette::Report>(())
//! ```
//!
//! Errors are [`miette::Report`]s built from the libraries' typed errors: each keeps its source
//! chain and, where it has one, the file, line and help text for the front end to render.

pub mod acquire;
pub mod calibrate;
pub mod compare;
pub mod config;
pub mod diagnostics;
pub mod estimate;
pub mod events;
pub mod export;
pub mod lock;
pub mod manifest;
pub mod optimize;
pub mod output;
pub mod platform_file;
pub mod profile;
pub mod refine;
pub mod report;
pub mod run;
pub mod sample;
pub mod train;

pub use config::{RunConfig, Study, StudyFile, StudyOverrides};
pub use events::{Cancel, Ctx, Event, NoEvents, NoProgress, Progress, StudyEvents};
pub use manifest::{RunManifest, StageRecord, StageStatus};
pub use profile::load_profile;
pub use run::{EXIT_PICK_INVALID, RunOptions, RunOutcome};

/// The result type of the study's functions.
pub type Result<T, E = miette::Report> = std::result::Result<T, E>;
