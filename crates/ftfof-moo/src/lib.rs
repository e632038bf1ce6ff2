//! # ftfof-moo
//!
//! A general multi-objective optimisation library. It is not tied to FTFOF: it knows nothing
//! about trajectories or force models, only about problems with box-bounded real variables,
//! several minimised objectives and optional constraints.
//!
//! The crate owns:
//!
//! * the [`Problem`] trait: pymoo-style, with per-variable bounds and **one batched evaluate
//!   call** for a whole population that fills objectives `F`, inequality constraints `G`
//!   (`≤ 0` feasible) and equality constraints `H`;
//! * [`Nsga2`], an NSGA-II that follows pymoo 0.6.2 step by step (sampling, repair, duplicate
//!   elimination, binary tournament, SBX, PM, feasible-first rank-and-crowding survival,
//!   generation counting), seeded with `ChaCha8Rng`, with a per-generation [`Callback`] and a
//!   serialisable [`Nsga2State`] for checkpoint and resume, driven by [`minimize`];
//! * non-dominated sorting, crowding distance and constraint violation exactly as pymoo
//!   computes them ([`non_dominated_sort`], [`crowding_distance`], [`constraint_violation`]);
//! * quality indicators: [`hypervolume`] (exact) and [`igd`];
//! * standard test problems in [`problems`] (ZDT1–3, DTLZ2, BNH, SRN) with their analytic
//!   Pareto fronts;
//! * the redundancy hierarchical strategy ([`rhs::redundancy_hierarchical_strategy`]) that picks
//!   one solution from a front by objective priority;
//! * the star-coordinate projection used by pymoo's `StarCoordinate` plot
//!   ([`star_coordinates`]).
//!
//! All randomness comes from a seeded `ChaCha8Rng`; the same seed gives bit-identical results.
//! Bad input is reported as [`MooError`], never by panicking.
//!
//! ```
//! use ftfof_moo::{minimize, problems::Zdt1, Nsga2, NoCallback, Termination};
//!
//! let problem = Zdt1::new(30);
//! let algorithm = Nsga2::new().with_pop_size(40);
//! let res = minimize(&problem, &algorithm, Termination::NGen(20), 1, NoCallback).unwrap();
//! assert_eq!(res.n_gen, 20);
//! assert_eq!(res.n_evals, 40 * 20);
//! assert!(res.f.rows() > 0);
//! ```

#![deny(missing_docs)]
#![deny(rustdoc::broken_intra_doc_links)]

mod error;
pub mod indicators;
mod lossless;
mod matrix;
mod nds;
mod nsga2;
pub mod operators;
mod problem;
pub mod problems;
pub mod rhs;
mod starcoord;

pub use error::{MooError, Result};
pub use indicators::{hypervolume, igd, normalisation_bounds, normalised_hypervolume};
pub use matrix::Matrix;
pub use nds::{Dominance, crowding_distance, dominance, non_dominated_sort, ranks};
pub use nsga2::{
    Callback, Control, MinimizeResult, NoCallback, Nsga2, Nsga2Params, Nsga2State, Population,
    Repair, Sampling, Termination, Warning, minimize,
};
pub use problem::{EQ_TOLERANCE, EvalError, Evaluation, Problem, constraint_violation, cv_of};
pub use starcoord::{star_coordinates, star_coordinates_with_bounds};
