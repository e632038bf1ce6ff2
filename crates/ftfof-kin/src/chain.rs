//! A serial chain of revolute and prismatic joints separated by fixed transforms, built from
//! standard DH rows, a link table or (with the `urdf` feature) a URDF file.

use crate::error::KinError;
use crate::model::{FootKinematics, Joint, JointKind, LegModel};
use nalgebra::{Matrix3, Matrix3xX, Rotation3, Unit, Vector3};
use serde::{Deserialize, Serialize};

/// A rigid transform (rotation matrix and translation), the pose of a child frame in its parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Rotation from child to parent axes.
    pub rotation: Matrix3<f64>,
    /// Child origin in the parent frame, m.
    pub translation: Vector3<f64>,
}

impl Frame {
    /// The identity.
    pub fn identity() -> Self {
        Frame {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// A pure translation, m.
    pub fn translation(t: Vector3<f64>) -> Self {
        Frame {
            rotation: Matrix3::identity(),
            translation: t,
        }
    }

    /// URDF-style pose: translation `xyz` (m) and fixed-axis roll-pitch-yaw `rpy` (rad),
    /// R = Rz(yaw)·Ry(pitch)·Rx(roll).
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        Frame {
            rotation: Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).into_inner(),
            translation: Vector3::from(xyz),
        }
    }

    /// Rotation by `angle` (rad) about the unit `axis`.
    pub fn rotation_about(axis: &Unit<Vector3<f64>>, angle: f64) -> Self {
        Frame {
            rotation: Rotation3::from_axis_angle(axis, angle).into_inner(),
            translation: Vector3::zeros(),
        }
    }

    /// `self · other` (apply `other` in the child frame of `self`).
    pub fn compose(&self, other: &Frame) -> Frame {
        Frame {
            rotation: self.rotation * other.rotation,
            translation: self.translation + self.rotation * other.translation,
        }
    }
}

/// One row of a standard (distal) Denavit–Hartenberg table:
/// T_i = Rz(θ_i + offset)·Tz(d)·Tx(a)·Rx(alpha). For a prismatic joint the variable is added
/// to `d` instead of θ.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DhRow {
    /// Joint name.
    pub name: String,
    /// `revolute` (default) or `prismatic`.
    #[serde(default = "revolute", rename = "type")]
    pub kind: JointKind,
    /// Link length a, m.
    pub a: f64,
    /// Link twist α, rad.
    pub alpha: f64,
    /// Link offset d, m.
    #[serde(default)]
    pub d: f64,
    /// Joint offset added to the joint value (θ for revolute, d for prismatic), rad or m.
    #[serde(default)]
    pub offset: f64,
    /// Lower joint limit, rad or m.
    pub lower: f64,
    /// Upper joint limit, rad or m.
    pub upper: f64,
    /// Joint rate limit, rad/s or m/s.
    pub vmax: f64,
}

fn revolute() -> JointKind {
    JointKind::Revolute
}

/// One row of a link table: the joint frame's pose in the previous joint's frame (after that
/// joint's motion), URDF style, and the joint axis in its own frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkRow {
    /// Joint name.
    pub name: String,
    /// `revolute` (default) or `prismatic`.
    #[serde(default = "revolute", rename = "type")]
    pub kind: JointKind,
    /// Joint origin in the previous frame, m.
    #[serde(default)]
    pub xyz: [f64; 3],
    /// Joint frame orientation, fixed-axis roll-pitch-yaw, rad.
    #[serde(default)]
    pub rpy: [f64; 3],
    /// Joint axis in the joint frame (normalised), default z.
    #[serde(default = "z_axis")]
    pub axis: [f64; 3],
    /// Lower joint limit, rad or m.
    pub lower: f64,
    /// Upper joint limit, rad or m.
    pub upper: f64,
    /// Joint rate limit, rad/s or m/s.
    pub vmax: f64,
}

fn z_axis() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

/// A serial chain: base frame → (origin_i, joint i) … → tool → foot point.
#[derive(Debug, Clone, PartialEq)]
pub struct SerialChain {
    joints: Vec<Joint>,
    origins: Vec<Frame>,
    axes: Vec<Unit<Vector3<f64>>>,
    tool: Frame,
    /// The same geometry as plain row-major arrays for the hot loop.
    fast: Vec<FastJoint>,
    fast_tool: ([f64; 9], [f64; 3]),
}

/// One joint's origin (rotation, translation) and unit axis as plain arrays.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FastJoint {
    rotation: [f64; 9],
    translation: [f64; 3],
    axis: [f64; 3],
}

fn m3(m: &Matrix3<f64>) -> [f64; 9] {
    std::array::from_fn(|k| m[(k / 3, k % 3)])
}

#[inline]
fn mat_mul(a: &[f64; 9], b: &[f64; 9]) -> [f64; 9] {
    std::array::from_fn(|k| {
        let (i, j) = (k / 3, k % 3);
        a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j]
    })
}

#[inline]
fn mat_vec(a: &[f64; 9], v: &[f64; 3]) -> [f64; 3] {
    [
        a[0] * v[0] + a[1] * v[1] + a[2] * v[2],
        a[3] * v[0] + a[4] * v[1] + a[5] * v[2],
        a[6] * v[0] + a[7] * v[1] + a[8] * v[2],
    ]
}

/// Rodrigues: rotation by `angle` about the unit `k`.
#[inline]
fn axis_angle(k: &[f64; 3], angle: f64) -> [f64; 9] {
    let (s, c) = angle.sin_cos();
    let v = 1.0 - c;
    let [x, y, z] = *k;
    [
        c + v * x * x,
        v * x * y - s * z,
        v * x * z + s * y,
        v * x * y + s * z,
        c + v * y * y,
        v * y * z - s * x,
        v * x * z - s * y,
        v * y * z + s * x,
        c + v * z * z,
    ]
}

/// Per-joint position and rate overrides (e.g. from a profile over a URDF's `<limit>`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointOverride {
    /// New lower limit, rad or m.
    #[serde(default)]
    pub lower: Option<f64>,
    /// New upper limit, rad or m.
    #[serde(default)]
    pub upper: Option<f64>,
    /// New rate limit, rad/s or m/s.
    #[serde(default)]
    pub vmax: Option<f64>,
}

impl SerialChain {
    /// A chain from its parts: per joint the fixed transform from the previous joint frame
    /// (after its motion) to this joint's frame and the joint axis in that frame; `tool` goes
    /// from the last joint frame (after its motion) to the foot point.
    pub fn new(
        joints: Vec<Joint>,
        origins: Vec<Frame>,
        axes: Vec<[f64; 3]>,
        tool: Frame,
    ) -> Result<Self, KinError> {
        if joints.is_empty() {
            return Err(KinError::InvalidChain(
                "a leg needs at least one joint".into(),
            ));
        }
        if origins.len() != joints.len() || axes.len() != joints.len() {
            return Err(KinError::InvalidChain(format!(
                "{} joints but {} origins and {} axes",
                joints.len(),
                origins.len(),
                axes.len()
            )));
        }
        for (i, j) in joints.iter().enumerate() {
            j.validate()?;
            if joints[..i].iter().any(|o| o.name == j.name) {
                return Err(KinError::InvalidChain(format!(
                    "joint name `{}` is used twice",
                    j.name
                )));
            }
        }
        let mut units = Vec::with_capacity(axes.len());
        for (j, a) in joints.iter().zip(&axes) {
            let v = Vector3::from(*a);
            let n = v.norm();
            if !(n.is_finite() && n > 1e-12) {
                return Err(KinError::InvalidJoint {
                    joint: j.name.clone(),
                    message: format!("axis {a:?} is zero or not finite"),
                });
            }
            units.push(Unit::new_normalize(v));
        }
        for (j, o) in joints.iter().zip(&origins) {
            if !(o.rotation.iter().all(|v| v.is_finite())
                && o.translation.iter().all(|v| v.is_finite()))
            {
                return Err(KinError::InvalidJoint {
                    joint: j.name.clone(),
                    message: "origin is not finite".into(),
                });
            }
        }
        let fast = origins
            .iter()
            .zip(&units)
            .map(|(o, a)| FastJoint {
                rotation: m3(&o.rotation),
                translation: [o.translation.x, o.translation.y, o.translation.z],
                axis: [a.x, a.y, a.z],
            })
            .collect();
        let fast_tool = (
            m3(&tool.rotation),
            [tool.translation.x, tool.translation.y, tool.translation.z],
        );
        Ok(SerialChain {
            joints,
            origins,
            axes: units,
            tool,
            fast,
            fast_tool,
        })
    }

    /// A chain from standard DH rows (base → foot); the foot is the origin of the last DH frame.
    pub fn from_dh(rows: &[DhRow]) -> Result<Self, KinError> {
        let mut joints = Vec::new();
        let mut origins = Vec::new();
        let mut axes = Vec::new();
        let mut prev = Frame::identity();
        let z = Unit::new_normalize(Vector3::z());
        for r in rows {
            for (what, v) in [
                ("a", r.a),
                ("alpha", r.alpha),
                ("d", r.d),
                ("offset", r.offset),
            ] {
                if !v.is_finite() {
                    return Err(KinError::InvalidJoint {
                        joint: r.name.clone(),
                        message: format!("DH parameter {what} = {v} is not finite"),
                    });
                }
            }
            joints.push(Joint {
                name: r.name.clone(),
                kind: r.kind,
                lower: r.lower,
                upper: r.upper,
                max_rate: r.vmax,
            });
            // After the joint motion: [Rz(offset) (revolute)] · Tz(d [+ offset]) · Tx(a) · Rx(α).
            let (rot_off, d) = match r.kind {
                JointKind::Revolute => (r.offset, r.d),
                JointKind::Prismatic => (0.0, r.d + r.offset),
            };
            origins.push(prev.compose(&Frame::rotation_about(&z, rot_off)));
            axes.push([0.0, 0.0, 1.0]);
            prev = Frame::translation(Vector3::new(0.0, 0.0, d))
                .compose(&Frame::translation(Vector3::new(r.a, 0.0, 0.0)))
                .compose(&Frame::rotation_about(
                    &Unit::new_normalize(Vector3::x()),
                    r.alpha,
                ));
        }
        Self::new(joints, origins, axes, prev)
    }

    /// A chain from a link table (base → foot) and the foot point's offset from the last joint
    /// frame, m.
    pub fn from_links(rows: &[LinkRow], foot_offset_m: [f64; 3]) -> Result<Self, KinError> {
        let joints = rows
            .iter()
            .map(|r| Joint {
                name: r.name.clone(),
                kind: r.kind,
                lower: r.lower,
                upper: r.upper,
                max_rate: r.vmax,
            })
            .collect();
        for r in rows {
            if r.xyz.iter().chain(&r.rpy).any(|v| !v.is_finite()) {
                return Err(KinError::InvalidJoint {
                    joint: r.name.clone(),
                    message: "xyz/rpy must be finite".into(),
                });
            }
        }
        if foot_offset_m.iter().any(|v| !v.is_finite()) {
            return Err(KinError::InvalidChain(format!(
                "foot offset {foot_offset_m:?} is not finite"
            )));
        }
        Self::new(
            joints,
            rows.iter()
                .map(|r| Frame::from_xyz_rpy(r.xyz, r.rpy))
                .collect(),
            rows.iter().map(|r| r.axis).collect(),
            Frame::translation(Vector3::from(foot_offset_m)),
        )
    }

    /// Applies per-joint limit overrides by joint name; an unknown name is an error listing
    /// the joints.
    pub fn with_overrides<'a>(
        mut self,
        overrides: impl IntoIterator<Item = (&'a str, JointOverride)>,
    ) -> Result<Self, KinError> {
        for (name, o) in overrides {
            let Some(j) = self.joints.iter_mut().find(|j| j.name == name) else {
                return Err(KinError::UnknownJoint {
                    name: name.to_string(),
                    available: self
                        .joints
                        .iter()
                        .map(|j| j.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            };
            if let Some(v) = o.lower {
                j.lower = v;
            }
            if let Some(v) = o.upper {
                j.upper = v;
            }
            if let Some(v) = o.vmax {
                j.max_rate = v;
            }
            j.validate()?;
        }
        Ok(self)
    }

    /// Joint frames along the chain: writes per joint its world axis to `buf[i]` and its
    /// origin to `buf[n + i]`, and returns the foot point.
    pub(crate) fn frames_into(&self, q: &[f64], buf: &mut Vec<Vector3<f64>>) -> Vector3<f64> {
        let n = self.joints.len();
        buf.clear();
        buf.resize(2 * n, Vector3::zeros());
        let mut r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let mut t = [0.0; 3];
        for (i, ((fj, joint), qi)) in self.fast.iter().zip(&self.joints).zip(q).enumerate() {
            let dt = mat_vec(&r, &fj.translation);
            t = [t[0] + dt[0], t[1] + dt[1], t[2] + dt[2]];
            r = mat_mul(&r, &fj.rotation);
            buf[i] = Vector3::from(mat_vec(&r, &fj.axis));
            buf[n + i] = Vector3::from(t);
            match joint.kind {
                JointKind::Revolute => r = mat_mul(&r, &axis_angle(&fj.axis, *qi)),
                JointKind::Prismatic => {
                    let a = fj.axis.map(|c| c * qi);
                    let d = mat_vec(&r, &a);
                    t = [t[0] + d[0], t[1] + d[1], t[2] + d[2]];
                }
            }
        }
        let d = mat_vec(&r, &self.fast_tool.1);
        Vector3::new(t[0] + d[0], t[1] + d[1], t[2] + d[2])
    }

    /// Joint axes, joint origins (world) and the foot point.
    fn frames(&self, q: &[f64]) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>, Vector3<f64>) {
        let mut buf = Vec::new();
        let p = self.frames_into(q, &mut buf);
        let o = buf.split_off(self.joints.len());
        (buf, o, p)
    }
}

impl LegModel for SerialChain {
    fn joints(&self) -> &[Joint] {
        &self.joints
    }

    fn kinematics(&self, q: &[f64]) -> Result<FootKinematics, KinError> {
        self.check_joints(q)?;
        let (z, o, p) = self.frames(q);
        let mut jac = Matrix3xX::zeros(self.joints.len());
        for i in 0..self.joints.len() {
            let col = match self.joints[i].kind {
                JointKind::Revolute => z[i].cross(&(p - o[i])),
                JointKind::Prismatic => z[i],
            };
            jac.set_column(i, &col);
        }
        Ok(FootKinematics {
            position: p,
            jacobian: jac,
        })
    }

    fn position_and_columns(
        &self,
        q: &[f64],
        cols: &mut Vec<Vector3<f64>>,
    ) -> Result<Vector3<f64>, KinError> {
        self.check_joints(q)?;
        let n = self.joints.len();
        let p = self.frames_into(q, cols);
        for i in 0..n {
            if self.joints[i].kind == JointKind::Revolute {
                cols[i] = cols[i].cross(&(p - cols[n + i]));
            }
        }
        cols.truncate(n);
        Ok(p)
    }

    fn jacobian_dot_times_rate(&self, q: &[f64], qdot: &[f64]) -> Result<Vector3<f64>, KinError> {
        self.check_joints(q)?;
        self.check_joints(qdot)?;
        let n = self.joints.len();
        let (z, o, p) = self.frames(q);
        let revolute = |i: usize| self.joints[i].kind == JointKind::Revolute;
        // Velocity of a point `x` fixed to link i−1 (moved by joints j < i).
        let point_velocity = |x: &Vector3<f64>, upto: usize| -> Vector3<f64> {
            (0..upto)
                .map(|j| {
                    if revolute(j) {
                        z[j].cross(&(x - o[j])) * qdot[j]
                    } else {
                        z[j] * qdot[j]
                    }
                })
                .sum()
        };
        let vp = point_velocity(&p, n);
        let mut out = Vector3::zeros();
        let mut omega = Vector3::zeros(); // angular velocity of link i−1
        for i in 0..n {
            let zdot = omega.cross(&z[i]);
            let col_dot = if revolute(i) {
                let vo = point_velocity(&o[i], i);
                zdot.cross(&(p - o[i])) + z[i].cross(&(vp - vo))
            } else {
                zdot
            };
            out += col_dot * qdot[i];
            if revolute(i) {
                omega += z[i] * qdot[i];
            }
        }
        Ok(out)
    }
}
