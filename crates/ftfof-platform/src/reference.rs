//! Reference trajectories of physics-model.md §3.10 and §4 that are not in `ftfof-core`: the
//! paper's published optima and the vertical-lift worst case.

use ftfof_core::{BezierTrajectory, DecisionVector, FootCurve, KinematicState, Point3};
use ftfof_profile::Profile;

/// The paper's MST-M3F optimum P_f (mm, paper order).
pub const PAPER_OPTIMUM_M3F_MM: [f64; 12] = [
    2.3, 18.3, 31.4, 108.8, 123.7, 124.5, 23.6, 25.5, 29.0, 48.6, 30.5, 11.1,
];

/// The paper's MST-Q optimum (mm, paper order).
pub const PAPER_OPTIMUM_Q_MM: [f64; 12] = [
    0.0, 0.0, 0.0, 65.0, 65.0, 65.0, 10.0, 15.0, 19.0, 15.0, 1.0, -38.34,
];

/// Straight-lift height H_d of the vertical-lift reference row of physics-model.md §3.10
/// ("vertical lift 30 mm"), m.
pub const VERTICAL_LIFT_HEIGHT_M: f64 = 0.030;

/// Swing apex H of the vertical-lift reference row of physics-model.md §3.10, m.
pub const VERTICAL_LIFT_APEX_M: f64 = 0.050;

/// The paper's published optimum (mm, paper order) for a profile of one of the paper's robots
/// (by the profile's robot name, `MST-M3F` or `MST-Q`, case-insensitive); None for other robots.
pub fn paper_optimum_mm(profile: &Profile) -> Option<[f64; 12]> {
    match profile.name.to_ascii_uppercase().as_str() {
        "MST-M3F" => Some(PAPER_OPTIMUM_M3F_MM),
        "MST-Q" => Some(PAPER_OPTIMUM_Q_MM),
        _ => None,
    }
}

/// A paper optimum as a trajectory of `profile` (its start, landing point and durations).
pub fn paper_optimum(
    profile: &Profile,
    mm: [f64; 12],
) -> Result<BezierTrajectory, ftfof_core::CoreError> {
    BezierTrajectory::from_decision(
        &DecisionVector::from_mm(mm),
        profile.start,
        profile.landing,
        profile.durations,
    )
}

/// The vertical-lift reference (physics-model.md §3.10 and §4, "MST-Q style"), as documented
/// (issue 14 §6): with u the local parameter of each segment (u = 3s − k for equal thirds,
/// s = t/T), q(u) = 10u³ − 15u⁴ + 6u⁵, H_d the straight-lift height, H the apex and S the
/// landing point's x offset,
///
/// * detachment: x = 0, z = H_d·q(u) (a minimum-jerk quintic straight up);
/// * swing: x = S·q(u), z = H_d + (H − H_d)·sin(πu) (a half-sine arc over the swing);
/// * adhesion: x = S, z = H_d·(1 − q(u)) (a minimum-jerk quintic straight down).
///
/// Velocities and accelerations are analytic. The curve is continuous but, for H > H_d, not C1
/// at the swing's ends (ż jumps by ±π(H − H_d)/d₂, as the documented curve does); H = H_d gives
/// a flat swing at H_d, which is what recordings without `apex_height_m` hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerticalLift {
    /// Start point, m.
    pub start: Point3,
    /// Landing point, m.
    pub landing: Point3,
    /// Straight-lift height H_d above the start (and the landing point), m.
    pub height_m: f64,
    /// Swing apex H above the start, m (≥ `height_m`; equal to it for a flat swing).
    pub apex_m: f64,
    /// Segment end times [T1, T2, T3], s.
    pub end_times: [f64; 3],
}

impl VerticalLift {
    /// The vertical lift with the start, landing point and segment times of `profile`.
    pub fn for_profile(profile: &Profile, height_m: f64, apex_m: f64) -> Self {
        VerticalLift {
            start: profile.start,
            landing: profile.landing,
            height_m,
            apex_m,
            end_times: profile.durations.end_times(),
        }
    }

    /// The reference row "vertical lift 30 mm" of physics-model.md §3.10 for `profile`:
    /// H_d = 30 mm, H = 50 mm.
    pub fn reference(profile: &Profile) -> Self {
        Self::for_profile(profile, VERTICAL_LIFT_HEIGHT_M, VERTICAL_LIFT_APEX_M)
    }
}

/// Minimum-jerk q(s) = 10s³ − 15s⁴ + 6s⁵ and its first two derivatives.
fn min_jerk(s: f64) -> (f64, f64, f64) {
    let s = s.clamp(0.0, 1.0);
    (
        s * s * s * (10.0 - 15.0 * s + 6.0 * s * s),
        30.0 * s * s * (1.0 - 2.0 * s + s * s),
        60.0 * s - 180.0 * s * s + 120.0 * s * s * s,
    )
}

impl FootCurve for VerticalLift {
    fn duration(&self) -> f64 {
        self.end_times[2]
    }

    fn state(&self, t: f64) -> KinematicState {
        let [t1, t2, t3] = self.end_times;
        let t = t.clamp(0.0, t3);
        let d = self.landing - self.start;
        let hd = self.height_m;
        let (t0, dur) = if t <= t1 {
            (0.0, t1)
        } else if t <= t2 {
            (t1, t2 - t1)
        } else {
            (t2, t3 - t2)
        };
        let u = ((t - t0) / dur).clamp(0.0, 1.0);
        let (q, dq, ddq) = min_jerk(u);
        let (position, velocity, acceleration) = if t <= t1 {
            (
                self.start + Point3::new(0.0, 0.0, hd * q),
                Point3::new(0.0, 0.0, hd * dq),
                Point3::new(0.0, 0.0, hd * ddq),
            )
        } else if t <= t2 {
            let bump = self.apex_m - hd;
            let (s, c) = (std::f64::consts::PI * u).sin_cos();
            let pi = std::f64::consts::PI;
            (
                self.start + Point3::new(d.x * q, d.y * q, hd + d.z * q + bump * s),
                Point3::new(d.x * dq, d.y * dq, d.z * dq + bump * pi * c),
                Point3::new(d.x * ddq, d.y * ddq, d.z * ddq - bump * pi * pi * s),
            )
        } else {
            (
                self.landing + Point3::new(0.0, 0.0, hd * (1.0 - q)),
                Point3::new(0.0, 0.0, -hd * dq),
                Point3::new(0.0, 0.0, -hd * ddq),
            )
        };
        KinematicState {
            position,
            velocity: velocity * (1.0 / dur),
            acceleration: acceleration * (1.0 / (dur * dur)),
        }
    }

    fn phase_end_times(&self) -> Option<[f64; 3]> {
        Some(self.end_times)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn documented(s: f64) -> (f64, f64) {
        // physics-model.md §3.10 "vertical lift 30 mm", written out independently.
        let q = |u: f64| 10.0 * u.powi(3) - 15.0 * u.powi(4) + 6.0 * u.powi(5);
        let (hd, sx, h) = (0.03, 0.12, 0.05);
        if s < 1.0 / 3.0 {
            (0.0, hd * q(3.0 * s))
        } else if s < 2.0 / 3.0 {
            (
                sx * q(3.0 * s - 1.0),
                hd + (h - hd) * (std::f64::consts::PI * (3.0 * s - 1.0)).sin(),
            )
        } else {
            (sx, hd * (1.0 - q(3.0 * s - 2.0)))
        }
    }

    #[test]
    fn vertical_lift_is_the_documented_curve_with_analytic_derivatives() {
        let p = ftfof_profile::builtin("mst-m3f").unwrap();
        let t = p.durations.total();
        let v = VerticalLift::reference(&p);
        assert!((v.duration() - t).abs() < 1e-12);
        let mut apex: f64 = 0.0;
        for i in 0..=3000 {
            let s = i as f64 / 3000.0;
            let st = v.state(s * t);
            let (x, z) = documented(s);
            assert!(
                (st.position.x - x).abs() < 1e-12,
                "s = {s}: x {}",
                st.position.x
            );
            assert!(
                (st.position.z - z).abs() < 1e-12,
                "s = {s}: z {}",
                st.position.z
            );
            apex = apex.max(st.position.z);
            // Central differences of the documented curve inside each segment (away from the
            // joins, where the documented ż jumps).
            let h = 1e-6;
            let local = (3.0 * s).fract();
            if (0.01..0.99).contains(&local) && s < 0.999 {
                let (xa, za) = documented(s - h / t);
                let (xb, zb) = documented(s + h / t);
                let (vx, vz) = ((xb - xa) / (2.0 * h), (zb - za) / (2.0 * h));
                assert!((st.velocity.x - vx).abs() < 1e-6, "s = {s}: vx");
                assert!((st.velocity.z - vz).abs() < 1e-6, "s = {s}: vz");
                let ax = (xb - 2.0 * x + xa) / (h * h);
                let az = (zb - 2.0 * z + za) / (h * h);
                assert!(
                    (st.acceleration.x - ax).abs() < 1e-3 * ax.abs().max(1.0),
                    "s = {s}: ax"
                );
                assert!(
                    (st.acceleration.z - az).abs() < 1e-3 * az.abs().max(1.0),
                    "s = {s}: az"
                );
            }
        }
        assert!((apex - 0.05).abs() < 1e-9, "apex {apex}");
        // At rest at both ends, and the sin term's velocity at the swing's start: πΔH/d₂.
        assert_eq!(v.state(0.0).velocity, Point3::ZERO);
        assert!(v.state(t).velocity.z.abs() < 1e-12);
        let d2 = t / 3.0;
        let vz = v.state(t / 3.0 + 1e-9).velocity.z;
        assert!((vz - std::f64::consts::PI * 0.02 / d2).abs() < 1e-6, "{vz}");
    }
}
