//! # ftfof-profile — robot profiles and the foot structure constraint policy
//!
//! This crate owns everything a robot profile says and what follows from it, with no terminal
//! or CLI code:
//!
//! * [`schema`]: the TOML file format (unknown keys are errors, spans kept for diagnostics);
//! * [`Profile`]: a validated profile — start and landing point, timing, sample count, limits
//!   P_pl / V_pl, foot constants, objectives in priority order, RHS α/β, NSGA-II settings;
//! * [`expr`]: the bound expressions of the declarative constraint policy;
//! * [`policy`]: the ordered reparametrisation — a unit-cube vector decodes to control points
//!   that meet every bound, order and shape rule by construction ([`ConstraintPolicy::decode`]),
//!   and the inverse check ([`ConstraintPolicy::encode`]);
//! * [`constraints`]: curve-level constraints as g ≤ 0 values and the equality f_s6 = 0;
//! * [`climbable`]: the seeded climbable trajectory set and the random feasible Bezier baseline;
//! * [`leg`]: the optional `[leg]` table — a DH, link-table or URDF chain (ftfof-kin) and its
//!   stance foot — and P_pl / V_pl computed from it for `limits.source = "leg"`;
//! * [`origin`]: where a profile came from ([`ProfileOrigin`], shared by the profile and the leg);
//! * [`trajectory_file`]: one selected trajectory (control points and durations) as JSON;
//! * [`builtin`]: the MST-M3F and MST-Q profiles of the paper, embedded.

pub mod builtin;
pub mod climbable;
pub mod constraints;
pub mod error;
pub mod expr;
pub mod leg;
pub mod origin;
pub mod policy;
pub mod profile;
pub mod schema;
pub mod trajectory_file;

pub use builtin::{BUILTIN_PROFILES, builtin, builtin_text};
pub use climbable::{
    ClimbableSet, ClimbableTrajectory, Evaluator, random_feasible_bezier, sample_climbable,
};
pub use constraints::{
    ConstraintValues, CurveConstraints, EQUALITY_TOLERANCE, JOINT_POSITION_MARGIN,
    JOINT_RATE_MARGIN, JOINT_TRACK_FAILED_G, JointLimitCheck, Phase, equality_met,
};
pub use error::{DecodeError, DecodeErrorKind, ProfileError, SampleError};
pub use leg::{LegSource, ProfileLeg};
pub use policy::{ConstraintPolicy, VariableKind, VariableSpec};
pub use profile::{
    CompareSettings, DEFAULT_MIN_DETACH_PROBABILITY, FootConstants, FootLimits, OptimizerSettings,
    Profile, ProfileOrigin, UncertaintySettings,
};
pub use trajectory_file::{TRAJECTORY_FORMAT, TRAJECTORY_VERSION, TrajectoryFile};

#[cfg(test)]
mod tests;
