//! # ftfof-platform — the acquisition stage of FTFOF
//!
//! This crate owns everything between a commanded foot trajectory and the force series the
//! models learn from, with no terminal or CLI code:
//!
//! * [`sim`]: the **virtual platform** of physics-model.md §3 — hinged-strip peel with Kendall's
//!   elastic term and a stiff-film initiation term, a rate-, preload- and position-dependent
//!   adhesion energy with a seeded surface heterogeneity, snap-off, photo switch and plate
//!   transfer, sub-stepped landing / pre-pressure dynamics, the body / IMU mode and the sensor
//!   chain. Deterministic for a seed; f64 throughout. Every modelling choice is marked as such
//!   in the doc comments (physics-model.md §3.12).
//! * [`params`]: foot presets (MST-M3F, MST-Q), surface presets (glass, painted, rough, custom),
//!   body, sensor and timing parameters, and the profile's `[platform]` table.
//! * [`reference`]: the paper's optima and the vertical-lift reference trajectory.
//! * [`recording`]: the recording format of physics-model.md §3.13 (`meta.json`, `traj.csv`,
//!   `force.csv`, `imu.csv`; a data set with `manifest.json` and SHA-256 content hashes) and
//!   its writer (atomic, through [`ftfof_core::fileio`]).
//! * [`import`]: the validating importer (file and line in every problem), the derivation of
//!   F_d(t) and F_p(t) and their resampling onto the model grid.
//! * [`dataset`]: the in-memory [`Dataset`] handed to model training.
//! * [`acquire`]: building a data set from many trajectories in parallel, deterministically.

#![deny(missing_docs)]

pub mod acquire;
pub mod calibrate;
pub mod dataset;
pub mod error;
pub mod import;
pub mod params;
pub mod recording;
pub mod reference;
pub mod sim;

pub use acquire::{BuildOptions, BuildSummary, TrialSpec, build_dataset, record_trial};
pub use dataset::{Dataset, DatasetTrial, ScalarFeatures, Target};
pub use error::PlatformError;
pub use import::{
    BASELINE_TRIAL_PREFIX, CurveError, DeriveError, FlagPolicy, ImportError, ImportOptions,
    ImportReport, Problem, ProblemKind, SkippedTrial, body_envelope, curve_of, derive,
    import_dataset, is_baseline_trial, read_meta, read_recording,
};
pub use params::{
    BodyParams, FootParams, PlatformParams, ReleaseModel, SensorParams, SurfaceParams,
};
pub use recording::{Manifest, Meta, Recording, RobotInfo, Source, TrajectoryMeta, TrajectoryType};
pub use sim::{
    Diagnostics, SIMULATOR_VERSION, SensorDraws, Simulation, TrialEvents, TrialFlags, simulate,
    trial_seed,
};
