//! Errors of leg construction, kinematics and the workspace search.

use thiserror::Error;

/// Everything that can go wrong when building a leg or evaluating its kinematics. Every
/// variant names the joint, link or value concerned; none of them is a panic.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum KinError {
    /// A joint vector has the wrong number of entries.
    #[error("expected {expected} joint values ({names}), got {got}")]
    WrongDof {
        /// Degrees of freedom of the leg.
        expected: usize,
        /// Length given.
        got: usize,
        /// The joint names, comma-separated.
        names: String,
    },
    /// A joint value is NaN or infinite.
    #[error("joint `{joint}`: value {value} is not finite")]
    NonFiniteJoint {
        /// Joint name.
        joint: String,
        /// The value.
        value: f64,
    },
    /// A joint's limits or geometry are unusable.
    #[error("joint `{joint}`: {message}")]
    InvalidJoint {
        /// Joint name.
        joint: String,
        /// What is wrong.
        message: String,
    },
    /// The chain as a whole is unusable (no joints, duplicate names, bad numbers).
    #[error("{0}")]
    InvalidChain(String),
    /// Inverse kinematics found no joint vector within the limits that reaches the target.
    #[error(
        "foot position ({x:.6}, {y:.6}, {z:.6}) m (base frame) is not reachable within the joint limits: best residual {residual_m:.3e} m after {seeds} seeds, at joints [{best}] rad"
    )]
    Unreachable {
        /// Target x, m.
        x: f64,
        /// Target y, m.
        y: f64,
        /// Target z, m.
        z: f64,
        /// Smallest distance between the foot and the target over all seeds, m.
        residual_m: f64,
        /// The joint vector with that residual, formatted.
        best: String,
        /// Number of seeds tried.
        seeds: usize,
    },
    /// The Jacobian is singular where a pseudo-inverse is needed.
    #[error(
        "the leg Jacobian is singular at joints [{joints}] (smallest singular value {sigma_min:.3e})"
    )]
    Singular {
        /// The joint vector, formatted.
        joints: String,
        /// Smallest singular value of J, m/rad.
        sigma_min: f64,
    },
    /// Consecutive IK solutions of a sampled trajectory are on different branches.
    #[error(
        "inverse kinematics jumped to another branch: joint `{joint}` moved from {from:.6} to {to:.6} in one sample, but its rates predict a change of {predicted:.6}"
    )]
    BranchJump {
        /// Joint name.
        joint: String,
        /// Value at the previous sample.
        from: f64,
        /// Value at this sample.
        to: f64,
        /// Change predicted by the trapezoid rule on the joint rates.
        predicted: f64,
    },
    /// No configuration in the joint box meets the paper's z ≤ x condition.
    #[error(
        "no joint configuration within the limits puts the foot at z <= x in the trajectory frame ({points} grid points); check stance_foot_m and the joint limits"
    )]
    NoFeasibleConfiguration {
        /// Grid points evaluated.
        points: usize,
    },
    /// A link named in the leg description (foot or base) does not exist.
    #[error("{role} link `{name}` is not in the URDF; links: {available}")]
    UnknownLink {
        /// "foot" or "base".
        role: &'static str,
        /// The name given.
        name: String,
        /// The links that exist, comma-separated.
        available: String,
    },
    /// A joint named in an override does not exist in the chain.
    #[error("no joint `{name}` in the chain; joints: {available}")]
    UnknownJoint {
        /// The name given.
        name: String,
        /// The joints of the chain, comma-separated.
        available: String,
    },
    /// A URDF joint needs a limit that the file does not give.
    #[error(
        "URDF joint `{joint}` ({kind}) has no usable <limit {attribute}> ({detail}); add it to the URDF or override it in the profile's [leg.overrides.{joint}]"
    )]
    MissingLimit {
        /// Joint name.
        joint: String,
        /// Joint type.
        kind: String,
        /// `lower/upper` or `velocity`.
        attribute: &'static str,
        /// What was found.
        detail: String,
    },
    /// A URDF joint type the serial-chain model does not handle.
    #[error(
        "URDF joint `{joint}` has type `{kind}`, which a leg chain cannot use (supported: revolute, continuous with limits overridden, prismatic, fixed)"
    )]
    UnsupportedJointType {
        /// Joint name.
        joint: String,
        /// The type.
        kind: String,
    },
    /// The URDF could not be read or parsed.
    #[error("URDF {path}: {message}")]
    Urdf {
        /// File (or `<string>`).
        path: String,
        /// The parser's message, or what is wrong with the tree.
        message: String,
    },
}

/// Formats a joint vector for messages.
pub(crate) fn fmt_vec(q: &[f64]) -> String {
    q.iter()
        .map(|v| format!("{v:.6}"))
        .collect::<Vec<_>>()
        .join(", ")
}
