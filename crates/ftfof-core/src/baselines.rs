//! Baseline swing trajectories of the comparison (physics-model.md §4): the same start, landing
//! point and duration as the FTFOF trajectory, with a lift-height parameter H.
//!
//! With s = t/T and the displacement D = landing − start, each baseline is
//! `p(t) = start + D·q(s) + H·h(s)·ẑ`: q is the progression along the ground (q(0) = 0,
//! q(1) = 1) and h the lift profile (h(0) = h(1) = 0, max 1). The random feasible Bezier
//! baseline needs a robot profile and lives in `ftfof-profile`.

use crate::curve::{FootCurve, KinematicState};
use crate::error::CoreError;
use crate::point::Point3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The analytic baseline families.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BaselineKind {
    /// Quintic minimum-jerk progression q = 10s³ − 15s⁴ + 6s⁵ and sextic lift
    /// h = 64 s³(1 − s)³: zero velocity and acceleration at both ends, apex at s = ½.
    Polynomial,
    /// Cycloid: q = s − sin(2πs)/(2π), h = (1 − cos 2πs)/2. Zero end velocity, but
    /// z̈(0) = z̈(T) = 2π²H/T² ≠ 0.
    Cycloid,
    /// Low-impact (composite) cycloid: cycloidal progression and a lift made of two cycloidal
    /// halves, zero velocity and acceleration at both ends.
    LowImpactCycloid,
    /// MIT Cheetah-Software swing: b(u) = 3u² − 2u³, q = b(s), lift b(2s) then 1 − b(2s − 1).
    /// Zero end velocity, non-zero end acceleration.
    MitCheetah,
}

impl BaselineKind {
    /// All analytic baselines.
    pub const ALL: [BaselineKind; 4] = [
        BaselineKind::Polynomial,
        BaselineKind::Cycloid,
        BaselineKind::LowImpactCycloid,
        BaselineKind::MitCheetah,
    ];

    /// Kebab-case name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            BaselineKind::Polynomial => "polynomial",
            BaselineKind::Cycloid => "cycloid",
            BaselineKind::LowImpactCycloid => "low-impact-cycloid",
            BaselineKind::MitCheetah => "mit-cheetah",
        }
    }

    /// Progression q(s) and its first two derivatives with respect to s.
    fn progression(self, s: f64) -> (f64, f64, f64) {
        match self {
            BaselineKind::Polynomial => (
                s * s * s * (10.0 - 15.0 * s + 6.0 * s * s),
                30.0 * s * s * (1.0 - 2.0 * s + s * s),
                60.0 * s - 180.0 * s * s + 120.0 * s * s * s,
            ),
            BaselineKind::Cycloid | BaselineKind::LowImpactCycloid => {
                let w = 2.0 * PI * s;
                (s - w.sin() / (2.0 * PI), 1.0 - w.cos(), 2.0 * PI * w.sin())
            }
            BaselineKind::MitCheetah => (
                3.0 * s * s - 2.0 * s * s * s,
                6.0 * s - 6.0 * s * s,
                6.0 - 12.0 * s,
            ),
        }
    }

    /// Lift profile h(s) ∈ [0, 1] and its first two derivatives with respect to s.
    fn lift(self, s: f64) -> (f64, f64, f64) {
        match self {
            BaselineKind::Polynomial => {
                let s2 = s * s;
                let s3 = s2 * s;
                (
                    64.0 * (s3 - 3.0 * s2 * s2 + 3.0 * s3 * s2 - s3 * s3),
                    64.0 * (3.0 * s2 - 12.0 * s3 + 15.0 * s2 * s2 - 6.0 * s3 * s2),
                    64.0 * (6.0 * s - 36.0 * s2 + 60.0 * s3 - 30.0 * s2 * s2),
                )
            }
            BaselineKind::Cycloid => {
                let w = 2.0 * PI * s;
                ((1.0 - w.cos()) / 2.0, PI * w.sin(), 2.0 * PI * PI * w.cos())
            }
            BaselineKind::LowImpactCycloid => {
                let (u, sign) = if s <= 0.5 {
                    (2.0 * s, 1.0)
                } else {
                    (2.0 * s - 1.0, -1.0)
                };
                let w = 2.0 * PI * u;
                let c = u - w.sin() / (2.0 * PI);
                let h = if s <= 0.5 { c } else { 1.0 - c };
                (h, sign * 2.0 * (1.0 - w.cos()), sign * 8.0 * PI * w.sin())
            }
            BaselineKind::MitCheetah => {
                let (u, sign) = if s < 0.5 {
                    (2.0 * s, 1.0)
                } else {
                    (2.0 * s - 1.0, -1.0)
                };
                let b = 3.0 * u * u - 2.0 * u * u * u;
                let h = if s < 0.5 { b } else { 1.0 - b };
                (
                    h,
                    sign * 2.0 * (6.0 * u - 6.0 * u * u),
                    sign * 4.0 * (6.0 - 12.0 * u),
                )
            }
        }
    }
}

/// One analytic baseline trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    /// Which family.
    pub kind: BaselineKind,
    /// Start point P0, m.
    pub start: Point3,
    /// Landing point P15, m.
    pub landing: Point3,
    /// Lift height H above the start–landing chord, m.
    pub lift_height_m: f64,
    /// Duration T, s (the same as the FTFOF trajectory's T3).
    pub duration_s: f64,
}

impl Baseline {
    /// A validated baseline.
    pub fn new(
        kind: BaselineKind,
        start: Point3,
        landing: Point3,
        lift_height_m: f64,
        duration_s: f64,
    ) -> Result<Self, CoreError> {
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return Err(CoreError::InvalidBaseline {
                name: "duration_s",
                value: duration_s,
                why: "must be finite and > 0",
            });
        }
        if !(lift_height_m.is_finite() && lift_height_m >= 0.0) {
            return Err(CoreError::InvalidBaseline {
                name: "lift_height_m",
                value: lift_height_m,
                why: "must be finite and >= 0",
            });
        }
        if !start.is_finite() || !landing.is_finite() {
            return Err(CoreError::InvalidBaseline {
                name: "start/landing",
                value: f64::NAN,
                why: "must be finite points",
            });
        }
        Ok(Baseline {
            kind,
            start,
            landing,
            lift_height_m,
            duration_s,
        })
    }
}

impl FootCurve for Baseline {
    fn duration(&self) -> f64 {
        self.duration_s
    }

    fn state(&self, t: f64) -> KinematicState {
        let tt = self.duration_s;
        let s = (t / tt).clamp(0.0, 1.0);
        let d = self.landing - self.start;
        let (q, dq, ddq) = self.kind.progression(s);
        let (h, dh, ddh) = self.kind.lift(s);
        let up = Point3::new(0.0, 0.0, self.lift_height_m);
        KinematicState {
            position: self.start + d * q + up * h,
            velocity: (d * dq + up * dh) * (1.0 / tt),
            acceleration: (d * ddq + up * ddh) * (1.0 / (tt * tt)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn make(kind: BaselineKind) -> Baseline {
        Baseline::new(kind, Point3::ZERO, Point3::xz(0.12, 0.0), 0.05, 0.8).unwrap()
    }

    #[test]
    fn baselines_start_and_end_where_they_must() {
        for kind in BaselineKind::ALL {
            let b = make(kind);
            let s0 = b.state(0.0);
            let s1 = b.state(0.8);
            assert!(s0.position.max_abs_diff(Point3::ZERO) < 1e-15, "{kind:?}");
            assert!(
                s1.position.max_abs_diff(Point3::xz(0.12, 0.0)) < 1e-15,
                "{kind:?}"
            );
            assert!(
                s0.velocity.norm() < 1e-12 && s1.velocity.norm() < 1e-12,
                "{kind:?} end velocity"
            );
            // Apex: lift H at mid-swing for every family.
            let mid = b.state(0.4).position;
            assert!((mid.z - 0.05).abs() < 1e-12, "{kind:?} apex {mid:?}");
            assert!((mid.x - 0.06).abs() < 1e-12, "{kind:?} mid x {mid:?}");
        }
    }

    #[test]
    fn end_accelerations_are_as_stated() {
        let (h, t, sx) = (0.05, 0.8, 0.12);
        for kind in [BaselineKind::Polynomial, BaselineKind::LowImpactCycloid] {
            let b = make(kind);
            assert!(
                b.state(0.0).acceleration.norm() < 1e-12 && b.state(t).acceleration.norm() < 1e-12,
                "{kind:?}"
            );
        }
        let c = make(BaselineKind::Cycloid);
        let z_dd = 2.0 * PI * PI * h / (t * t);
        assert!((c.state(0.0).acceleration.z - z_dd).abs() < 1e-9);
        assert!((c.state(t).acceleration.z - z_dd).abs() < 1e-9);
        assert!(c.state(0.0).acceleration.x.abs() < 1e-12);
        let m = make(BaselineKind::MitCheetah);
        assert!((m.state(0.0).acceleration.x - 6.0 * sx / (t * t)).abs() < 1e-9);
        assert!((m.state(0.0).acceleration.z - 24.0 * h / (t * t)).abs() < 1e-9);
        assert!((m.state(t).acceleration.z - 24.0 * h / (t * t)).abs() < 1e-9);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let eps = 1e-6;
        for kind in BaselineKind::ALL {
            let b = make(kind);
            for t in [0.07, 0.23, 0.35, 0.45, 0.61, 0.77] {
                let s = b.state(t);
                let v = (b.state(t + eps).position - b.state(t - eps).position) * (0.5 / eps);
                let a = (b.state(t + eps).velocity - b.state(t - eps).velocity) * (0.5 / eps);
                assert!(s.velocity.max_abs_diff(v) < 1e-6, "{kind:?} v at {t}");
                assert!(s.acceleration.max_abs_diff(a) < 1e-3, "{kind:?} a at {t}");
            }
        }
    }

    #[test]
    fn rejects_bad_parameters() {
        assert!(
            Baseline::new(
                BaselineKind::Cycloid,
                Point3::ZERO,
                Point3::xz(0.12, 0.0),
                -0.01,
                1.0
            )
            .is_err()
        );
        assert!(
            Baseline::new(
                BaselineKind::Cycloid,
                Point3::ZERO,
                Point3::xz(0.12, 0.0),
                0.05,
                0.0
            )
            .is_err()
        );
        assert!(
            Baseline::new(
                BaselineKind::Cycloid,
                Point3::ZERO,
                Point3::xz(f64::NAN, 0.0),
                0.05,
                1.0
            )
            .is_err()
        );
    }
}
