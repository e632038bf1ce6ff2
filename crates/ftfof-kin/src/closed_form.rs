//! Closed-form inverse kinematics of a yaw–pitch–pitch leg (the illustrative MST-M3F leg and
//! any chain of the same structure), for the `joint_limits` curve constraint.
//!
//! A chain qualifies when it has three revolute joints whose axes at q = 0 satisfy
//! z₀ ⊥ z₁ and z₁ ∥ z₂ (parallel or antiparallel); link offsets, a lateral sprawl and any base
//! orientation are allowed. Then, with X = z₁, Z = z₀, Y = Z × X at q = 0 and every vector taken
//! from the yaw joint's origin o₀:
//!
//! * the foot's X component c (the lateral offset of the pitch plane) does not depend on q₁, q₂,
//!   and the yaw rotates (c, s) in the X–Y plane: e^{iq₀} = (p_x + i p_y)/(c + i s) with
//!   s = ±√(p_x² + p_y² − c²);
//! * in the pitch plane (Y, Z) the chain is a planar two-link arm from o₁ with links
//!   a₂ = o₂ − o₁ and a₃ = foot − o₂: the law of cosines gives the angle γ between them and
//!   q₂ = σ₂(γ − ∠a₃ + ∠a₂) (σ₂ = z₁·z₂ = ±1), then q₁ = ∠d − ∠(l₂ + l₃e^{iγ}) − ∠a₂.
//!
//! The branch (the sign of s: which side of the yaw axis the foot is on; the sign of sin γ:
//! knee up or down) is taken from a seed configuration and kept, and each angle is unwrapped to
//! the nearest 2π-equivalent of the previous one: the same branch and values the export's IK
//! follows from the stance configuration, without iterations. Rates come from the same
//! decomposition (q̇₀ from the tangential foot velocity, q̇₁ and q̇₂ from a 2 × 2 Cramer solve),
//! which equals J⁻¹v, the export's J⁺v for a 3 × 3 Jacobian.

use crate::chain::SerialChain;
use crate::error::{KinError, fmt_vec};
use crate::model::{Joint, JointKind, LegModel};
use nalgebra::Vector3;
use std::f64::consts::{PI, TAU};

/// Axes count as perpendicular / parallel when the cosine / sine of their angle is below this
/// (rounding of a DH or URDF chain built from π/2 twists is ~1e-16).
const AXIS_TOLERANCE: f64 = 1e-9;

/// A yaw–pitch–pitch chain's closed-form inverse kinematics (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct YawPitchPitch {
    joints: Vec<Joint>,
    /// Yaw joint origin, base frame, m.
    o0: Vector3<f64>,
    /// The X (first pitch axis), Y and Z (yaw axis) directions at q = 0, base frame.
    x: Vector3<f64>,
    y: Vector3<f64>,
    z: Vector3<f64>,
    /// Lateral offset of the foot along X, m.
    c: f64,
    /// First pitch joint origin in the pitch plane (Y, Z components from o₀), m.
    o1: [f64; 2],
    /// Link lengths and their angles in the pitch plane at q = 0.
    l2: f64,
    l3: f64,
    alpha2: f64,
    alpha3: f64,
    /// z₁·z₂ (±1): the knee turns with or against the hip pitch.
    sigma2: f64,
}

/// The branch of a [`YawPitchPitch`] solution: signs of s and of sin γ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Branch {
    /// +1 or −1: the side of the yaw axis the foot is on (in the yaw-rotated frame).
    pub side: i8,
    /// +1 or −1: knee bent one way or the other.
    pub knee: i8,
}

/// One closed-form solution: joint positions and rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedFormSample {
    /// Joint positions, rad.
    pub q: [f64; 3],
    /// Joint rates, rad/s.
    pub qd: [f64; 3],
}

/// `a` plus the multiple of 2π that brings it nearest to `near` (the continuation's unwrapping).
#[inline]
fn angle_near(a: f64, near: f64) -> f64 {
    let d = near - a;
    // The usual case (consecutive samples a few mrad apart) needs no rounding.
    if d.abs() < PI {
        a
    } else {
        a + TAU * (d / TAU).round()
    }
}

impl YawPitchPitch {
    /// The closed form of `chain` when it is a yaw–pitch–pitch chain (three revolute joints,
    /// z₀ ⊥ z₁, z₁ ∥ z₂ at q = 0, non-degenerate links); `None` otherwise.
    pub fn of(chain: &SerialChain) -> Option<Self> {
        let joints = chain.joints();
        if joints.len() != 3 || joints.iter().any(|j| j.kind != JointKind::Revolute) {
            return None;
        }
        let mut buf = Vec::new();
        let foot = chain.frames_into(&[0.0; 3], &mut buf);
        let (z0, z1, z2) = (buf[0], buf[1], buf[2]);
        let (o0, o1, o2) = (buf[3], buf[4], buf[5]);
        if z0.dot(&z1).abs() > AXIS_TOLERANCE || z1.cross(&z2).norm() > AXIS_TOLERANCE {
            return None;
        }
        let (x, z) = (z1.normalize(), z0.normalize());
        let y = z.cross(&x);
        let plane = |v: Vector3<f64>| [v.dot(&y), v.dot(&z)];
        let a2 = plane(o2 - o1);
        let a3 = plane(foot - o2);
        let (l2, l3) = (a2[0].hypot(a2[1]), a3[0].hypot(a3[1]));
        if !(l2 > 1e-9 && l3 > 1e-9) {
            return None;
        }
        Some(YawPitchPitch {
            joints: joints.to_vec(),
            o0,
            x,
            y,
            z,
            c: (foot - o0).dot(&x),
            o1: plane(o1 - o0),
            l2,
            l3,
            alpha2: a2[1].atan2(a2[0]),
            alpha3: a3[1].atan2(a3[0]),
            sigma2: z1.dot(&z2).signum(),
        })
    }

    /// The joints, base to foot.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The branch a configuration is on (`None` on a branch boundary: the foot over the yaw
    /// axis' offset circle, or the knee straight or folded).
    pub fn branch_of(&self, q: &[f64]) -> Option<Branch> {
        if q.len() != 3 || q.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let gamma = self.sigma2 * q[2] + self.alpha3 - self.alpha2;
        // The planar arm's foot coordinate s (along Y after undoing the yaw).
        let s = self.o1[0]
            + self.l2 * (q[1] + self.alpha2).cos()
            + self.l3 * (q[1] + self.alpha2 + gamma).cos();
        let k = gamma.sin();
        let sign = |v: f64| -> Option<i8> {
            if v > 0.0 {
                Some(1)
            } else if v < 0.0 {
                Some(-1)
            } else {
                None
            }
        };
        Some(Branch {
            side: sign(s)?,
            knee: sign(k)?,
        })
    }

    /// Joint positions (unwrapped to the nearest 2π-equivalents of `near`) and rates for the
    /// foot at `target` moving at `velocity` (base frame), on `branch`.
    ///
    /// Fails when the target is out of reach of the branch (`Unreachable`, with the distance
    /// it misses by) or on a branch boundary where the Jacobian is singular (`Singular`).
    pub fn solve(
        &self,
        target: Vector3<f64>,
        velocity: Vector3<f64>,
        branch: Branch,
        near: &[f64; 3],
    ) -> Result<ClosedFormSample, KinError> {
        let p = target - self.o0;
        let (px, py, pw) = (p.dot(&self.x), p.dot(&self.y), p.dot(&self.z));
        let r2 = px * px + py * py;
        let c = self.c;
        let unreachable = |residual_m: f64| KinError::Unreachable {
            x: target.x,
            y: target.y,
            z: target.z,
            residual_m,
            best: fmt_vec(near),
            seeds: 1,
        };
        let singular = |q: &[f64]| KinError::Singular {
            joints: fmt_vec(q),
            sigma_min: 0.0,
        };
        let h2 = r2 - c * c;
        // NaN (a non-finite target) fails these tests too.
        if h2.is_nan() || h2 < 0.0 {
            return Err(unreachable(c.abs() - r2.sqrt()));
        }
        let s = f64::from(branch.side) * h2.sqrt();
        // e^{iq₀} = (px + i py)(c − i s)/r².
        let (cr, sr) = (px * c + py * s, py * c - px * s);
        let q0 = angle_near(sr.atan2(cr), near[0]);
        let (cos0, sin0) = (cr / r2, sr / r2);
        // Planar arm: d from o₁ to the foot in (Y, Z).
        let (dx, dy) = (s - self.o1[0], pw - self.o1[1]);
        let d2 = dx * dx + dy * dy;
        let (l2, l3) = (self.l2, self.l3);
        let cg = (d2 - l2 * l2 - l3 * l3) / (2.0 * l2 * l3);
        if cg.is_nan() || cg.abs() > 1.0 {
            let d = d2.sqrt();
            return Err(unreachable((d - (l2 + l3)).max((l2 - l3).abs() - d)));
        }
        let sg = f64::from(branch.knee) * (1.0 - cg * cg).sqrt();
        let gamma = sg.atan2(cg);
        let q2 = angle_near(self.sigma2 * (gamma - self.alpha3 + self.alpha2), near[2]);
        // q₁ + α₂ = ∠(d · conj(m)), m = l₂ + l₃e^{iγ}.
        let (mx, my) = (l2 + l3 * cg, l3 * sg);
        let (ex, ey) = (dx * mx + dy * my, dy * mx - dx * my);
        let q1 = angle_near(ey.atan2(ex) - self.alpha2, near[1]);
        let q = [q0, q1, q2];
        // Rates. Horizontal: (A + iB) = e^{−iq₀}(v_X + i v_Y) = −s q̇₀ + i(c q̇₀ + ṡ).
        let (vx, vy, vw) = (
            velocity.dot(&self.x),
            velocity.dot(&self.y),
            velocity.dot(&self.z),
        );
        let a = cos0 * vx + sin0 * vy;
        let b = cos0 * vy - sin0 * vx;
        // On a branch boundary J is singular (rates unbounded); the continuation's
        // pseudo-inverse fails there too.
        if s.abs() < 1e-12 || sg.abs() < 1e-12 {
            return Err(singular(&q));
        }
        let qd0 = -a / s;
        let sd = b - c * qd0;
        // Planar: ḋ = i(q̇₁ d + γ̇ u₃) with u₃ = e^{i(q₁+α₂)}·l₃e^{iγ}; Cramer with
        // det(d, u₃) = l₂l₃ sin γ.
        let e_norm = d2; // |d·conj(m)| = |d|·|m| = |d|²
        let (ux, uy) = (ex / e_norm, ey / e_norm); // e^{i(q₁+α₂)}
        let (u3x, u3y) = (l3 * (ux * cg - uy * sg), l3 * (ux * sg + uy * cg));
        let (rx, ry) = (vw, -sd); // −i·ḋ
        let det = l2 * l3 * sg;
        let qd1 = (rx * u3y - ry * u3x) / det;
        let gd = (dx * ry - dy * rx) / det;
        let qd = [qd0, qd1, self.sigma2 * gd];
        if q.iter().chain(&qd).all(|v| v.is_finite()) {
            Ok(ClosedFormSample { q, qd })
        } else {
            Err(singular(&q))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::{DhRow, LinkRow};
    use crate::illustrative::dh_rows;

    #[allow(clippy::needless_range_loop)] // joint i of three parallel arrays
    fn check_against_fk(chain: &SerialChain, q: [f64; 3], qd: [f64; 3]) {
        let ik = YawPitchPitch::of(chain).expect("a yaw-pitch-pitch chain");
        let k = chain.kinematics(&q).unwrap();
        let v = &k.jacobian * nalgebra::DVector::from_row_slice(&qd);
        let v = Vector3::new(v[0], v[1], v[2]);
        let branch = ik.branch_of(&q).unwrap();
        // Start the unwrapping a full turn away on the yaw: the solution comes back to q.
        let near = [q[0] + 0.3, q[1] - 0.2, q[2] + 0.1];
        let sol = ik.solve(k.position, v, branch, &near).unwrap();
        for i in 0..3 {
            assert!((sol.q[i] - q[i]).abs() < 1e-9, "{sol:?} vs {q:?}");
            assert!((sol.qd[i] - qd[i]).abs() < 1e-8, "{sol:?} vs {qd:?}");
        }
    }

    #[test]
    fn recovers_joints_and_rates_of_the_illustrative_leg() {
        let chain = SerialChain::from_dh(&dh_rows()).unwrap();
        for (q, qd) in [
            ([2.29, 0.70, -1.77], [1.0, -2.0, 3.0]),
            ([-0.506, 1.573, -2.412], [7.3, 6.8, 6.8]),
            ([0.3, -0.4, -0.6], [-0.5, 0.25, -4.0]),
            ([1.2, 2.0, -0.2], [0.0, 0.0, 1.0]),
        ] {
            check_against_fk(&chain, q, qd);
        }
    }

    #[test]
    fn handles_offsets_a_tilted_base_and_an_antiparallel_knee() {
        // A link table: a tilted base, an offset between the yaw and the first pitch axis
        // (lateral sprawl), and the knee axis reversed.
        let row = |name: &str, xyz: [f64; 3], rpy: [f64; 3], axis: [f64; 3]| LinkRow {
            name: name.into(),
            kind: JointKind::Revolute,
            xyz,
            rpy,
            axis,
            lower: -3.0,
            upper: 3.0,
            vmax: 10.0,
        };
        let chain = SerialChain::from_links(
            &[
                row(
                    "yaw",
                    [0.01, -0.02, 0.03],
                    [0.2, -0.1, 0.4],
                    [0.0, 0.0, 1.0],
                ),
                row(
                    "hip",
                    [0.04, 0.015, 0.005],
                    [0.0, 0.0, 0.0],
                    [0.0, 1.0, 0.0],
                ),
                row("knee", [0.06, 0.01, 0.0], [0.0, 0.0, 0.0], [0.0, -1.0, 0.0]),
            ],
            [0.09, 0.007, -0.01],
        )
        .unwrap();
        for (q, qd) in [
            ([0.4, 0.5, 1.2], [2.0, -1.0, 0.5]),
            ([-1.0, -0.3, -0.9], [-3.0, 2.5, -0.2]),
            ([2.8, 1.1, 2.2], [0.1, 0.2, 0.3]),
        ] {
            check_against_fk(&chain, q, qd);
        }
    }

    #[test]
    fn other_chains_have_no_closed_form() {
        let mut rows = dh_rows();
        // A twist on the knee: the pitch axes are no longer parallel.
        rows[1].alpha = 0.3;
        assert!(YawPitchPitch::of(&SerialChain::from_dh(&rows).unwrap()).is_none());
        let two: Vec<DhRow> = dh_rows().into_iter().take(2).collect();
        assert!(YawPitchPitch::of(&SerialChain::from_dh(&two).unwrap()).is_none());
        let mut prismatic = dh_rows();
        prismatic[2].kind = JointKind::Prismatic;
        prismatic[2].lower = 0.0;
        prismatic[2].upper = 0.1;
        assert!(YawPitchPitch::of(&SerialChain::from_dh(&prismatic).unwrap()).is_none());
    }

    #[test]
    fn out_of_reach_and_singular_targets_are_errors() {
        let chain = SerialChain::from_dh(&dh_rows()).unwrap();
        let ik = YawPitchPitch::of(&chain).unwrap();
        let q = [0.3, 0.5, -1.0];
        let b = ik.branch_of(&q).unwrap();
        let far = Vector3::new(0.5, 0.0, 0.0);
        let e = ik.solve(far, Vector3::zeros(), b, &q);
        assert!(
            matches!(e, Err(KinError::Unreachable { residual_m, .. }) if residual_m > 0.2),
            "{e:?}"
        );
        // The knee straight: on the boundary between the branches.
        let straight = chain.forward(&[0.3, 0.5, 0.0]).unwrap();
        match ik.solve(straight, Vector3::new(0.1, 0.0, 0.0), b, &q) {
            Err(_) => {}
            // Rounding may leave sin γ at ~1e-8: the rates are then unbounded in effect.
            Ok(s) => assert!(s.qd.iter().any(|r| r.abs() > 1e3), "{s:?}"),
        }
    }
}
