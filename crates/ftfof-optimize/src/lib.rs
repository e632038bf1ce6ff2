//! # ftfof-optimize — the FTFOF multi-objective problem and the choice of one trajectory
//!
//! This crate connects the pieces of the paper's Sec. IV: a unit-cube decision vector (the free
//! variables of a robot profile) → profile decode → sampled trajectories → **one batched call**
//! of the force models (F_d and F_p) → the profile's objectives in priority order and its curve
//! constraints, as an [`ftfof_moo::Problem`] for NSGA-II ([`FtfofProblem`]); and the redundancy
//! hierarchical strategy on the final front ([`select`]).
//!
//! Force models sit behind the [`ForceModel`] trait: the GRU surrogates
//! ([`SurrogateForces`]), or anything else that maps trajectories to force series (a closed-form
//! model in tests, the virtual platform).

pub mod error;
pub mod force;
pub mod objectives;
pub mod problem;
pub mod select;

pub use error::OptimizeError;
pub use force::{ForceModel, ForceSeries, SurrogateForces};
pub use objectives::objective_values;
pub use problem::{DATA_DISTANCE_OBJECTIVE, DecodedRow, FtfofProblem};
pub use select::{Selection, select};
