//! # ftfof-platform — the acquisition stage of FTFOF
//!
//! See the crate README for the model, the recording format and the calibration status.

pub mod error;
pub mod params;
pub mod reference;
pub mod sim;

pub use error::PlatformError;
pub use params::{BodyParams, FootParams, PlatformParams, SensorParams, SurfaceParams};
pub use sim::{
    Diagnostics, SIMULATOR_VERSION, SensorDraws, Simulation, TrialEvents, TrialFlags, simulate,
    trial_seed,
};
