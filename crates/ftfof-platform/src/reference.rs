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

/// The vertical-lift reference of physics-model.md §3.10 for MST-M3F as a three-segment Bezier
/// (mm, paper order): a quintic straight up to 30 mm (P3z, P4z, P5z = 5, 15, 30 mm, x = 0), the
/// C2 swing, and the mirror-image quintic straight down at the landing point. The prototype's
/// exact control points are not documented and the figures are sensitive to them through the
/// rate law: P3z, P4z = 10, 20 mm peels more slowly at the end and gives ≈ 11.3 N instead of
/// ≈ 12.5 N max F_d (the prototype's 12.7 N).
pub const VERTICAL_LIFT_M3F_MM: [f64; 12] = [
    0.0, 0.0, 0.0, 120.0, 120.0, 120.0, 5.0, 15.0, 30.0, 30.0, 15.0, 5.0,
];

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

/// The vertical-lift reference (physics-model.md §4, "MST-Q style"): a minimum-jerk quintic
/// straight up to `height_m` over the detachment segment, a minimum-jerk swing to above the
/// landing point at that height, and a minimum-jerk quintic straight down. Zero velocity and
/// acceleration at every join (C2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerticalLift {
    /// Start point, m.
    pub start: Point3,
    /// Landing point, m.
    pub landing: Point3,
    /// Lift height above the start, m.
    pub height_m: f64,
    /// Segment end times [T1, T2, T3], s.
    pub end_times: [f64; 3],
}

impl VerticalLift {
    /// The vertical lift with the start, landing point and segment times of `profile`.
    pub fn for_profile(profile: &Profile, height_m: f64) -> Self {
        VerticalLift {
            start: profile.start,
            landing: profile.landing,
            height_m,
            end_times: profile.durations.end_times(),
        }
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
        let up = Point3::new(0.0, 0.0, self.height_m);
        let (p0, delta, t0, dur) = if t <= t1 {
            (self.start, up, 0.0, t1)
        } else if t <= t2 {
            (self.start + up, Point3::new(d.x, d.y, d.z), t1, t2 - t1)
        } else {
            (self.landing + up, -up, t2, t3 - t2)
        };
        let (q, dq, ddq) = min_jerk((t - t0) / dur);
        KinematicState {
            position: p0 + delta * q,
            velocity: delta * (dq / dur),
            acceleration: delta * (ddq / (dur * dur)),
        }
    }

    fn phase_end_times(&self) -> Option<[f64; 3]> {
        Some(self.end_times)
    }
}
