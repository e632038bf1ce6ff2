//! The leg-model interface: joints with limits, forward kinematics, the Jacobian and
//! damped-least-squares inverse kinematics.

use crate::error::{KinError, fmt_vec};
use nalgebra::{Matrix3, Matrix3xX, Vector3};
use serde::{Deserialize, Serialize};

/// What a joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// Rotation about the joint axis; values in rad, rates in rad/s.
    Revolute,
    /// Translation along the joint axis; values in m, rates in m/s.
    Prismatic,
}

impl JointKind {
    /// Unit of the joint value ("rad" or "m").
    pub fn unit(self) -> &'static str {
        match self {
            JointKind::Revolute => "rad",
            JointKind::Prismatic => "m",
        }
    }
}

/// One actuated joint and its limits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Joint {
    /// Name (echoed in exports as `joint_names`).
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Lower position limit, rad (revolute) or m (prismatic).
    pub lower: f64,
    /// Upper position limit, rad or m.
    pub upper: f64,
    /// Largest |rate|, rad/s or m/s (the box −max_rate ≤ q̇ ≤ max_rate).
    pub max_rate: f64,
}

impl Joint {
    /// Checks that the limits are finite, ordered and the rate limit positive.
    pub fn validate(&self) -> Result<(), KinError> {
        let bad = |message: String| {
            Err(KinError::InvalidJoint {
                joint: self.name.clone(),
                message,
            })
        };
        if self.name.is_empty() {
            return Err(KinError::InvalidChain("a joint has an empty name".into()));
        }
        if !(self.lower.is_finite() && self.upper.is_finite()) {
            return bad(format!(
                "position limits must be finite, got [{}, {}] {}",
                self.lower,
                self.upper,
                self.kind.unit()
            ));
        }
        if self.lower >= self.upper {
            return bad(format!(
                "lower limit {} {u} must be below upper limit {} {u}",
                self.lower,
                self.upper,
                u = self.kind.unit()
            ));
        }
        if !(self.max_rate.is_finite() && self.max_rate > 0.0) {
            return bad(format!(
                "rate limit must be finite and positive, got {} {}/s",
                self.max_rate,
                self.kind.unit()
            ));
        }
        Ok(())
    }

    /// Whether `q` lies within [lower, upper] (with an absolute tolerance `tol`).
    pub fn contains(&self, q: f64, tol: f64) -> bool {
        q >= self.lower - tol && q <= self.upper + tol
    }
}

/// Foot position and Jacobian at one joint vector, both in the leg's base frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FootKinematics {
    /// Foot position, m.
    pub position: Vector3<f64>,
    /// Linear Jacobian ∂p/∂q (3 × dof), m/rad or m/m per column.
    pub jacobian: Matrix3xX<f64>,
}

/// Settings of the damped-least-squares inverse kinematics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Converged when |FK(q) − target| is below this, m.
    pub tolerance_m: f64,
    /// Iterations per seed.
    pub max_iterations: usize,
    /// Initial damping λ, m (adapted Levenberg–Marquardt style per step).
    pub damping_m: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            tolerance_m: 1e-11,
            max_iterations: 200,
            damping_m: 1e-3,
        }
    }
}

/// A converged inverse-kinematics solution.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint vector within the limits, rad or m.
    pub joints: Vec<f64>,
    /// |FK(q) − target|, m.
    pub residual_m: f64,
    /// Index of the seed that converged (caller seeds first, then the default ones).
    pub seed_index: usize,
    /// Iterations used from that seed.
    pub iterations: usize,
}

/// A kinematic leg: joints with limits, forward kinematics and the linear Jacobian of the foot
/// point in the base frame. Inverse kinematics and the acceleration term come for free.
pub trait LegModel {
    /// The actuated joints, base to foot.
    fn joints(&self) -> &[Joint];

    /// Foot position and Jacobian at `q` (base frame).
    fn kinematics(&self, q: &[f64]) -> Result<FootKinematics, KinError>;

    /// The velocity-product term J̇(q, q̇)·q̇ of the foot acceleration a = J q̈ + J̇ q̇, m/s².
    fn jacobian_dot_times_rate(&self, q: &[f64], qdot: &[f64]) -> Result<Vector3<f64>, KinError>;

    /// Degrees of freedom.
    fn dof(&self) -> usize {
        self.joints().len()
    }

    /// Joint names, base to foot.
    fn joint_names(&self) -> Vec<String> {
        self.joints().iter().map(|j| j.name.clone()).collect()
    }

    /// Foot position (returned) and the Jacobian columns (written to `cols`, one per joint) at
    /// `q`, base frame. Implementations may avoid allocating once `cols` has capacity; the
    /// workspace search calls this in its inner loop.
    fn position_and_columns(
        &self,
        q: &[f64],
        cols: &mut Vec<Vector3<f64>>,
    ) -> Result<Vector3<f64>, KinError> {
        let k = self.kinematics(q)?;
        cols.clear();
        cols.extend(k.jacobian.column_iter().map(|c| c.into_owned()));
        Ok(k.position)
    }

    /// Foot position at `q`, base frame, m.
    fn forward(&self, q: &[f64]) -> Result<Vector3<f64>, KinError> {
        Ok(self.kinematics(q)?.position)
    }

    /// Checks the length and finiteness of a joint vector.
    fn check_joints(&self, q: &[f64]) -> Result<(), KinError> {
        let joints = self.joints();
        if q.len() != joints.len() {
            return Err(KinError::WrongDof {
                expected: joints.len(),
                got: q.len(),
                names: joints
                    .iter()
                    .map(|j| j.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        for (j, v) in joints.iter().zip(q) {
            if !v.is_finite() {
                return Err(KinError::NonFiniteJoint {
                    joint: j.name.clone(),
                    value: *v,
                });
            }
        }
        Ok(())
    }

    /// The default IK seeds: the centre of the joint box, the 2^dof points at ¼ and ¾ of every
    /// range (at most 16), then for dof ≤ 4 the 3^dof lattice at 1/6, 1/2 and 5/6.
    fn default_seeds(&self) -> Vec<Vec<f64>> {
        let joints = self.joints();
        let n = joints.len();
        let at = |j: &Joint, f: f64| j.lower + f * (j.upper - j.lower);
        let mut seeds = vec![joints.iter().map(|j| at(j, 0.5)).collect::<Vec<_>>()];
        let corners = 1usize << n.min(4);
        for mask in 0..corners {
            seeds.push(
                joints
                    .iter()
                    .enumerate()
                    .map(|(i, j)| {
                        let hi = i < 4 && (mask >> i) & 1 == 1;
                        at(j, if hi { 0.75 } else { 0.25 })
                    })
                    .collect(),
            );
        }
        // Then the 3^dof lattice at 1/6, 1/2 and 5/6 of every range (dof ≤ 4).
        if n <= 4 {
            for code in 0..3usize.pow(n as u32) {
                let mut c = code;
                let seed: Vec<f64> = joints
                    .iter()
                    .map(|j| {
                        let f = [1.0 / 6.0, 0.5, 5.0 / 6.0][c % 3];
                        c /= 3;
                        at(j, f)
                    })
                    .collect();
                seeds.push(seed);
            }
        }
        seeds
    }

    /// Damped-least-squares inverse kinematics for the foot position `target` (base frame, m).
    /// Every iterate is projected onto the joint box, so a solution always respects the limits.
    /// The caller's `seeds` are tried first, in order (use the previous sample of a trajectory
    /// to stay on one branch), then [`LegModel::default_seeds`]; the first seed that converges
    /// wins. Failure reports the smallest residual found.
    fn inverse(
        &self,
        target: Vector3<f64>,
        seeds: &[Vec<f64>],
        opts: &IkOptions,
    ) -> Result<IkSolution, KinError> {
        solve_ik(self, target, seeds, opts, true)
    }

    /// Joint rates for a foot velocity: q̇ = J⁺ v with the Moore–Penrose pseudo-inverse
    /// (J⁺ = Jᵀ(JJᵀ)⁻¹ for dof ≥ 3, (JᵀJ)⁻¹Jᵀ for dof < 3, a least-squares fit). Fails when the
    /// matrix to invert is singular (smallest singular value below `1e-9` m/rad).
    fn joint_rates(&self, q: &[f64], v: Vector3<f64>) -> Result<Vec<f64>, KinError> {
        let j = self.kinematics(q)?.jacobian;
        Ok(pseudo_inverse_apply(&j, v, q)?.iter().copied().collect())
    }
}

/// Applies the pseudo-inverse of `j` (3 × n) to `v`.
pub(crate) fn pseudo_inverse_apply(
    j: &Matrix3xX<f64>,
    v: Vector3<f64>,
    q: &[f64],
) -> Result<nalgebra::DVector<f64>, KinError> {
    let sv = j.clone().svd(false, false).singular_values;
    let n = j.ncols();
    let rank_needed = n.min(3);
    let mut s: Vec<f64> = sv.iter().copied().collect();
    s.sort_by(|a, b| b.total_cmp(a));
    let sigma_min = s.get(rank_needed.saturating_sub(1)).copied().unwrap_or(0.0);
    if sigma_min < 1e-9 {
        return Err(KinError::Singular {
            joints: fmt_vec(q),
            sigma_min,
        });
    }
    if n >= 3 {
        let jjt: Matrix3<f64> = j * j.transpose();
        let y = jjt.lu().solve(&v).ok_or_else(|| KinError::Singular {
            joints: fmt_vec(q),
            sigma_min,
        })?;
        Ok(j.transpose() * y)
    } else {
        let jtj = j.transpose() * j;
        let rhs = j.transpose() * v;
        jtj.lu().solve(&rhs).ok_or_else(|| KinError::Singular {
            joints: fmt_vec(q),
            sigma_min,
        })
    }
}

/// Damped-least-squares IK (see [`LegModel::inverse`]); with `bounded = false` the joint
/// limits are ignored (used to name the joint that a trajectory would push past its limit).
pub fn solve_ik<L: LegModel + ?Sized>(
    leg: &L,
    target: Vector3<f64>,
    seeds: &[Vec<f64>],
    opts: &IkOptions,
    bounded: bool,
) -> Result<IkSolution, KinError> {
    if !(target.iter().all(|v| v.is_finite())) {
        return Err(KinError::InvalidChain(format!(
            "IK target ({}, {}, {}) is not finite",
            target.x, target.y, target.z
        )));
    }
    for s in seeds {
        leg.check_joints(s)?;
    }
    let joints = leg.joints();
    let project = |q: &mut [f64]| {
        for (v, j) in q.iter_mut().zip(joints) {
            if bounded {
                *v = v.clamp(j.lower, j.upper);
            }
        }
    };
    let all: Vec<Vec<f64>> = seeds.iter().cloned().chain(leg.default_seeds()).collect();
    let mut best: Option<(f64, Vec<f64>)> = None;
    for (k, seed) in all.iter().enumerate() {
        let mut q = seed.clone();
        project(&mut q);
        let mut fk = leg.kinematics(&q)?;
        let mut err = (target - fk.position).norm();
        let mut lambda = opts.damping_m;
        let mut it = 0;
        while err > opts.tolerance_m && it < opts.max_iterations {
            it += 1;
            let e = target - fk.position;
            // Active set: a joint at a limit whose gradient step pushes outwards is frozen
            // (its column removed) so that the other joints can still make progress.
            let mut j = fk.jacobian.clone();
            if bounded {
                let grad = j.transpose() * e;
                for (i, jt) in joints.iter().enumerate() {
                    if (q[i] <= jt.lower && grad[i] < 0.0) || (q[i] >= jt.upper && grad[i] > 0.0) {
                        j.column_mut(i).fill(0.0);
                    }
                }
            }
            let j = &j;
            let jjt: Matrix3<f64> = j * j.transpose();
            let mut improved = false;
            // Adapt λ until a step reduces the error (or λ becomes useless).
            while lambda < 1e3 {
                let a = jjt + Matrix3::identity() * (lambda * lambda);
                let Some(y) = a.lu().solve(&e) else {
                    lambda *= 4.0;
                    continue;
                };
                let dq = j.transpose() * y;
                let mut cand: Vec<f64> = q.iter().zip(dq.iter()).map(|(a, b)| a + b).collect();
                project(&mut cand);
                let fk2 = leg.kinematics(&cand)?;
                let err2 = (target - fk2.position).norm();
                if err2 < err {
                    q = cand;
                    fk = fk2;
                    err = err2;
                    lambda = (lambda * 0.25).max(1e-12);
                    improved = true;
                    break;
                }
                lambda *= 4.0;
            }
            if !improved {
                break;
            }
        }
        if err <= opts.tolerance_m {
            return Ok(IkSolution {
                joints: q,
                residual_m: err,
                seed_index: k,
                iterations: it,
            });
        }
        if best.as_ref().is_none_or(|(b, _)| err < *b) {
            best = Some((err, q));
        }
    }
    let (residual_m, q) = best.unwrap_or((f64::INFINITY, Vec::new()));
    Err(KinError::Unreachable {
        x: target.x,
        y: target.y,
        z: target.z,
        residual_m,
        best: fmt_vec(&q),
        seeds: all.len(),
    })
}
