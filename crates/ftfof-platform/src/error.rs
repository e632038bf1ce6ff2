//! Errors of the platform crate.

use std::path::PathBuf;
use thiserror::Error;

/// What can go wrong configuring or running the virtual platform, or writing recordings.
#[derive(Debug, Error)]
pub enum PlatformError {
    /// A preset name is not known.
    #[error("unknown {what} preset `{name}`; known presets: {known}")]
    UnknownPreset {
        /// "foot" or "surface".
        what: &'static str,
        /// The name given.
        name: String,
        /// The names that exist.
        known: &'static str,
    },
    /// A key of the profile's `[platform]` table is not known.
    #[error("unknown key `{key}` in the profile's [platform] table; known keys here: {known}")]
    UnknownKey {
        /// Full dotted key, e.g. `platform.foot.a0`.
        key: String,
        /// The keys allowed at that level.
        known: String,
    },
    /// A value of the profile's `[platform]` table has the wrong type or is not finite.
    #[error("profile key `{key}`: {why}")]
    ProfileValue {
        /// Full dotted key.
        key: String,
        /// What is wrong.
        why: String,
    },
    /// A parameter is out of its range.
    #[error("platform parameter {name} = {value}: {why}")]
    InvalidParameter {
        /// Parameter name.
        name: String,
        /// Offending value.
        value: f64,
        /// Rule broken.
        why: &'static str,
    },
    /// The trajectory cannot be used (too short, non-finite state).
    #[error("trajectory: {0}")]
    Trajectory(String),
    /// The simulation produced a NaN or infinite value (parameters at the edge of their range,
    /// a trajectory the model cannot follow): caught where it arises, never written.
    #[error(
        "virtual platform: {quantity} is {value} {at} of the trial with seed {seed}; the parameters or the trajectory drive the model outside its numerical range"
    )]
    NonFinite {
        /// The simulated quantity, e.g. "true normal force fz_true_n".
        quantity: &'static str,
        /// The offending value.
        value: f64,
        /// Where: "at sample 12 (t = 0.012 s)", or "in the trial's summary".
        at: String,
        /// The trial's seed.
        seed: u64,
    },
    /// An error of one trial, with the trial's id.
    #[error("trial `{id}`: {source}")]
    InTrial {
        /// The trial id.
        id: String,
        /// What went wrong.
        source: Box<PlatformError>,
    },
    /// A trajectory-core error.
    #[error(transparent)]
    Core(#[from] ftfof_core::CoreError),
    /// An output file could not be written (atomically: the old file, if any, is left as it
    /// was).
    #[error(transparent)]
    Write(#[from] ftfof_core::fileio::WriteError),
    /// A file could not be written or read.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// JSON serialisation failed.
    #[error("{path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The serde_json error.
        source: serde_json::Error,
    },
}

impl PlatformError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        PlatformError::Io {
            path: path.into(),
            source,
        }
    }
}
