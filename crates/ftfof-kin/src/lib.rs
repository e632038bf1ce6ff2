//! # ftfof-kin — leg kinematics for FTFOF
//!
//! Everything the pipeline needs from a leg, with no I/O beyond reading a URDF:
//!
//! * [`LegModel`]: joints with position and rate limits, forward kinematics and the linear
//!   Jacobian of the foot point in the base frame, the acceleration term J̇q̇, damped-least-squares
//!   inverse kinematics that respects the joint limits ([`LegModel::inverse`]) and q̇ = J⁺v;
//! * [`SerialChain`]: a chain of revolute/prismatic joints built from standard DH rows
//!   ([`SerialChain::from_dh`]), a URDF-like link table ([`SerialChain::from_links`]) or, with
//!   the default feature `urdf`, a URDF file ([`SerialChain::from_urdf_file`]);
//! * [`foot_limits`]: the paper's maximum foot position P_pl and velocity V_pl over the joint
//!   box (dense grid plus compass-search refinement; see [`workspace`] for the exact
//!   definitions) in the [`TrajectoryFrame`];
//! * [`to_joint_space`]: a sampled foot trajectory mapped to joint positions, rates and
//!   accelerations, checked against the limits;
//! * [`limit_peaks`]: the worst joint position and rate along a sampled foot curve by IK
//!   continuation, fast enough for a curve constraint of the optimiser, and
//!   [`limit_peaks_closed_form`], the same figures by the closed-form IK of a yaw–pitch–pitch
//!   leg ([`YawPitchPitch`], the illustrative MST-M3F leg's structure), several times faster.
//!
//! Units: SI and radians; positions in m, rates in rad/s or m/s.

#![deny(missing_docs)]

pub mod chain;
pub mod closed_form;
pub mod error;
pub mod illustrative;
pub mod joint_space;
pub mod model;
pub mod tracking;
#[cfg(feature = "urdf")]
pub mod urdf;
pub mod workspace;

/// The nalgebra version of this crate's public types.
pub use nalgebra;

pub use chain::{DhRow, Frame, JointOverride, LinkRow, SerialChain};
pub use closed_form::{Branch, ClosedFormSample, YawPitchPitch};
pub use error::KinError;
pub use joint_space::{
    CartesianSample, JointSample, JointSpaceError, JointTrajectory, LimitKind, LimitViolation,
    to_joint_space,
};
pub use model::{FootKinematics, IkOptions, IkSolution, Joint, JointKind, LegModel, solve_ik};
pub use tracking::{LimitPeaks, TrackScratch, limit_peaks, limit_peaks_closed_form};
#[cfg(feature = "urdf")]
pub use urdf::UrdfChainSpec;
pub use workspace::{Attained, FootLimitsReport, LimitOptions, TrajectoryFrame, foot_limits};
