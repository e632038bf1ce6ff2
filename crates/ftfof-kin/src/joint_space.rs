//! A foot trajectory in joint space: inverse kinematics per sample, joint rates through the
//! Jacobian pseudo-inverse and joint accelerations from the differentiated velocity relation.
//!
//! For each sample (t, p, v, a) in the trajectory frame:
//!
//! * q(t) = IK(p(t)) in the base frame, seeded with the previous sample's q (the first sample
//!   with the caller's seed, e.g. the stance configuration), so the solution stays on one
//!   branch; IK respects the joint limits, and when it cannot, it is solved again without them
//!   so that the joint and value that break the limit can be named;
//! * q̇(t) = J⁺(q) v(t);
//! * q̈(t) = J⁺(q) (a(t) − J̇(q, q̇) q̇), since a = J q̈ + J̇ q̇ (J̇ q̇ is analytic, see
//!   [`LegModel::jacobian_dot_times_rate`]);
//! * a change of q between samples that the trapezoid rule on q̇ does not explain (by more
//!   than 0.05 + half the predicted change) is a branch switch of the IK and an error.
//!
//! q̇ and q̈ are therefore consistent with the analytic foot velocity and acceleration, not
//! finite differences of q.

use crate::error::KinError;
use crate::model::{IkOptions, LegModel, pseudo_inverse_apply, solve_ik};
use crate::workspace::TrajectoryFrame;
use nalgebra::Vector3;
use serde::Serialize;

/// One Cartesian sample in the trajectory frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianSample {
    /// Time, s.
    pub t: f64,
    /// Foot position, m.
    pub position: [f64; 3],
    /// Foot velocity, m/s.
    pub velocity: [f64; 3],
    /// Foot acceleration, m/s².
    pub acceleration: [f64; 3],
}

/// One joint-space sample.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointSample {
    /// Time, s.
    pub t: f64,
    /// Joint values, rad or m.
    pub positions: Vec<f64>,
    /// Joint rates, rad/s or m/s.
    pub velocities: Vec<f64>,
    /// Joint accelerations, rad/s² or m/s².
    pub accelerations: Vec<f64>,
}

/// Which limit a sample breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LimitKind {
    /// Joint position outside [lower, upper].
    Position,
    /// |joint rate| above the rate limit.
    Rate,
}

/// A joint limit broken at one sample.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LimitViolation {
    /// Time, s.
    pub t: f64,
    /// Joint name.
    pub joint: String,
    /// Position or rate.
    pub kind: LimitKind,
    /// The value, rad, m, rad/s or m/s.
    pub value: f64,
    /// Lower bound of the allowed interval.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
}

impl std::fmt::Display for LimitViolation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let what = match self.kind {
            LimitKind::Position => "position",
            LimitKind::Rate => "rate",
        };
        write!(
            f,
            "t = {:.6} s: joint `{}` {what} {:.6} is outside [{:.6}, {:.6}]",
            self.t, self.joint, self.value, self.lower, self.upper
        )
    }
}

/// The joint-space trajectory and every limit it breaks.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointTrajectory {
    /// Joint names, base to foot.
    pub joint_names: Vec<String>,
    /// One entry per Cartesian sample.
    pub samples: Vec<JointSample>,
    /// Limit violations in time order (empty when the trajectory is within limits).
    pub violations: Vec<LimitViolation>,
    /// Largest IK residual over the samples, m.
    pub max_ik_residual_m: f64,
}

/// Why a Cartesian trajectory cannot be mapped to joint space.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("at t = {t:.6} s (foot at ({x:.6}, {y:.6}, {z:.6}) m, trajectory frame): {source}")]
pub struct JointSpaceError {
    /// Time of the sample, s.
    pub t: f64,
    /// Foot x, trajectory frame, m.
    pub x: f64,
    /// Foot y, m.
    pub y: f64,
    /// Foot z, m.
    pub z: f64,
    /// The kinematic failure.
    pub source: KinError,
}

/// Maps Cartesian samples to joint space (see the module docs). `first_seed` is tried first
/// for the first sample (e.g. the stance joint configuration).
pub fn to_joint_space<L: LegModel + ?Sized>(
    leg: &L,
    frame: &TrajectoryFrame,
    samples: &[CartesianSample],
    first_seed: Option<&[f64]>,
    ik: &IkOptions,
) -> Result<JointTrajectory, JointSpaceError> {
    let joints = leg.joints();
    let mut out: Vec<JointSample> = Vec::with_capacity(samples.len());
    let mut violations = Vec::new();
    let mut prev: Option<Vec<f64>> = first_seed.map(<[f64]>::to_vec);
    let mut max_res: f64 = 0.0;
    for s in samples {
        let wrap = |source: KinError| JointSpaceError {
            t: s.t,
            x: s.position[0],
            y: s.position[1],
            z: s.position[2],
            source,
        };
        let target = frame.to_base(Vector3::from(s.position));
        let seeds: Vec<Vec<f64>> = prev.iter().cloned().collect();
        let sol = match solve_ik(leg, target, &seeds, ik, true) {
            Ok(sol) => sol,
            Err(bounded_err) => match solve_ik(leg, target, &seeds, ik, false) {
                Ok(sol) => sol,
                Err(_) => return Err(wrap(bounded_err)),
            },
        };
        max_res = max_res.max(sol.residual_m);
        let q = sol.joints;
        for (j, v) in joints.iter().zip(&q) {
            if !j.contains(*v, 1e-12) {
                violations.push(LimitViolation {
                    t: s.t,
                    joint: j.name.clone(),
                    kind: crate::joint_space::LimitKind::Position,
                    value: *v,
                    lower: j.lower,
                    upper: j.upper,
                });
            }
        }
        let k = leg.kinematics(&q).map_err(wrap)?;
        let v = Vector3::from(s.velocity);
        let qd = pseudo_inverse_apply(&k.jacobian, v, &q).map_err(wrap)?;
        let qd: Vec<f64> = qd.iter().copied().collect();
        let bias = leg.jacobian_dot_times_rate(&q, &qd).map_err(wrap)?;
        let a = Vector3::from(s.acceleration) - bias;
        let qdd: Vec<f64> = pseudo_inverse_apply(&k.jacobian, a, &q)
            .map_err(wrap)?
            .iter()
            .copied()
            .collect();
        for (j, r) in joints.iter().zip(&qd) {
            if r.abs() > j.max_rate * (1.0 + 1e-12) {
                violations.push(LimitViolation {
                    t: s.t,
                    joint: j.name.clone(),
                    kind: LimitKind::Rate,
                    value: *r,
                    lower: -j.max_rate,
                    upper: j.max_rate,
                });
            }
        }
        // A branch switch shows as a joint change the rates do not explain.
        if let Some(last) = out.last() {
            let dt = s.t - last.t;
            for (i, j) in joints.iter().enumerate() {
                let predicted = 0.5 * (last.velocities[i] + qd[i]) * dt;
                let actual = q[i] - last.positions[i];
                if (actual - predicted).abs() > 0.05 + 0.5 * predicted.abs() {
                    return Err(wrap(KinError::BranchJump {
                        joint: j.name.clone(),
                        from: last.positions[i],
                        to: q[i],
                        predicted,
                    }));
                }
            }
        }
        prev = Some(q.clone());
        out.push(JointSample {
            t: s.t,
            positions: q,
            velocities: qd,
            accelerations: qdd,
        });
    }
    Ok(JointTrajectory {
        joint_names: leg.joint_names(),
        samples: out,
        violations,
        max_ik_residual_m: max_res,
    })
}
