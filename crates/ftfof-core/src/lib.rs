//! # ftfof-core — the FTFOF trajectory core
//!
//! This crate owns the geometry and the scoring of a foot trajectory, with no I/O except
//! [`fileio`], the file I/O every crate shares (the bounded reader for outside input with its
//! size limits, and the one atomic writer):
//!
//! * [`BezierTrajectory`]: three C2-continuous quintic Bezier segments (detachment, swing,
//!   adhesion) over 16 control points, P0 = P1 = P2 and P13 = P14 = P15, the 12 decision
//!   variables in the paper's order ([`DecisionVector`]), P6..P9 derived by C2 continuity **in
//!   time** for any segment durations ([`swing_points_c2`]), analytic position, velocity and
//!   acceleration ([`FootCurve`]) and uniform-in-time sampling ([`Samples`]).
//! * [`objectives`]: the paper's seven fundamental strategies f_s1..f_s7 as pure functions.
//! * [`baselines`]: polynomial, cycloid, low-impact cycloid and MIT-Cheetah swing trajectories
//!   with the same start, landing point and duration.
//!
//! Units are SI throughout (m, s, N); the paper prints control points in mm, see
//! [`DecisionVector::from_mm`].

pub mod baselines;
pub mod bezier;
pub mod curve;
pub mod error;
pub mod fileio;
pub mod objectives;
pub mod point;

pub use baselines::{Baseline, BaselineKind};
pub use bezier::{
    BezierTrajectory, ControlPoints, DECISION_VARIABLE_NAMES, DecisionVector, N_CONTROL_POINTS,
    N_DECISION, SegmentDurations, swing_points_c2, swing_points_paper,
};
pub use curve::{FootCurve, KinematicState, Samples};
pub use error::CoreError;
pub use objectives::Objective;
pub use point::Point3;
