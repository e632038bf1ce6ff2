//! # ftfof-optimize — the FTFOF multi-objective problem and the choice of one trajectory
//!
//! This crate connects the pieces of the paper's Sec. IV: a unit-cube decision vector (the free
//! variables of a robot profile) → profile decode → sampled trajectories → **one batched call**
//! of the force models (F_d and F_p) → the profile's objectives in priority order and its curve
//! constraints, as an [`ftfof_moo::Problem`] for NSGA-II ([`FtfofProblem`]); and the redundancy
//! hierarchical strategy on the final front ([`select()`]).
//!
//! Force models sit behind the [`ForceModel`] trait: the GRU surrogates
//! ([`SurrogateForces`], one pair or an ensemble of pairs), or anything else that maps
//! trajectories to force series (a closed-form model in tests, the virtual platform).
//!
//! Beyond the paper, the problem can distrust its models: with an ensemble each objective is
//! `mean + κ·spread` over the members ([`objectives::ensemble_objective_values`]); with the
//! training curves ([`ftfof_model::coverage::TrainingCurves`]) the distance of a candidate to the
//! nearest one is a constraint (`data_distance`) or a last objective, and with the curves of
//! trajectories that failed on the platform, `failure_nearest` keeps candidates nearer to ones
//! that gave a valid measurement (see [`FtfofProblem`]).

pub mod detach;
pub mod error;
pub mod force;
pub mod objectives;
pub mod problem;
pub mod select;

pub use detach::DetachClassifier;
pub use error::OptimizeError;
pub use force::{ForceModel, ForceSeries, SurrogateForces};
pub use objectives::objective_values;
pub use problem::{
    DATA_DISTANCE_OBJECTIVE, DecodedRow, FtfofProblem, SKIPPED_OBJECTIVE, decode_free_row,
};
pub use select::{Selection, select};
