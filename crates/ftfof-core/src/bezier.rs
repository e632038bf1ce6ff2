//! The FTFOF foot trajectory: three C2-joined quintic Bezier segments (SPEC §1).
//!
//! Segment 1 (detachment) uses P0..P5, segment 2 (swing) P5..P10 and segment 3 (adhesion)
//! P10..P15. P0 = P1 = P2 and P13 = P14 = P15 give zero velocity and acceleration at both ends;
//! P6..P9 are derived so that position, velocity and acceleration are continuous **in time** at
//! both joins, whatever the segment durations.

use crate::curve::{FootCurve, KinematicState, Samples};
use crate::error::CoreError;
use crate::point::Point3;
use serde::{Deserialize, Serialize};

/// Names of the 12 decision variables, in the paper's order.
pub const DECISION_VARIABLE_NAMES: [&str; 12] = [
    "P3x", "P4x", "P5x", "P10x", "P11x", "P12x", "P3z", "P4z", "P5z", "P10z", "P11z", "P12z",
];

/// Number of decision variables.
pub const N_DECISION: usize = 12;

/// Number of control points of the three-segment trajectory.
pub const N_CONTROL_POINTS: usize = 16;

/// The 12 decision variables `[P3x, P4x, P5x, P10x, P11x, P12x, P3z, P4z, P5z, P10z, P11z, P12z]`
/// in metres (the paper prints them in millimetres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DecisionVector(pub [f64; N_DECISION]);

impl DecisionVector {
    /// Builds a decision vector from millimetre values in the paper's order.
    pub fn from_mm(mm: [f64; N_DECISION]) -> Self {
        DecisionVector(mm.map(|v| v * 1e-3))
    }

    /// The free control points (P3, P4, P5, P10, P11, P12) with the given lateral components:
    /// `y_start` for the detachment side, `y_landing` for the adhesion side.
    pub fn free_points(&self, y_start: f64, y_landing: f64) -> [Point3; 6] {
        let v = &self.0;
        [
            Point3::new(v[0], y_start, v[6]),
            Point3::new(v[1], y_start, v[7]),
            Point3::new(v[2], y_start, v[8]),
            Point3::new(v[3], y_landing, v[9]),
            Point3::new(v[4], y_landing, v[10]),
            Point3::new(v[5], y_landing, v[11]),
        ]
    }
}

/// Durations of the detachment, swing and adhesion segments, in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SegmentDurations {
    /// Detachment segment duration d1 = T1.
    pub detachment_s: f64,
    /// Swing segment duration d2 = T2 − T1.
    pub swing_s: f64,
    /// Adhesion segment duration d3 = T3 − T2.
    pub adhesion_s: f64,
}

impl SegmentDurations {
    /// Equal split of a total duration (what the paper used).
    pub fn equal(total_s: f64) -> Self {
        let d = total_s / 3.0;
        SegmentDurations {
            detachment_s: d,
            swing_s: d,
            adhesion_s: d,
        }
    }

    /// Splits `total_s` in proportion to `weights` (e.g. `[1, 1, 1]`).
    pub fn split(total_s: f64, weights: [f64; 3]) -> Result<Self, CoreError> {
        let sum: f64 = weights.iter().sum();
        if !(total_s.is_finite() && total_s > 0.0) {
            return Err(CoreError::InvalidDuration {
                what: "total duration",
                value: total_s,
            });
        }
        if weights.iter().any(|w| !(w.is_finite() && *w > 0.0)) || !sum.is_finite() {
            return Err(CoreError::InvalidPhaseSplit { weights });
        }
        let d = SegmentDurations {
            detachment_s: total_s * weights[0] / sum,
            swing_s: total_s * weights[1] / sum,
            adhesion_s: total_s * weights[2] / sum,
        };
        d.validate()?;
        Ok(d)
    }

    /// Checks every duration is finite and positive.
    pub fn validate(&self) -> Result<(), CoreError> {
        for (what, v) in [
            ("detachment duration", self.detachment_s),
            ("swing duration", self.swing_s),
            ("adhesion duration", self.adhesion_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(CoreError::InvalidDuration { what, value: v });
            }
        }
        Ok(())
    }

    /// Total duration T = T3.
    pub fn total(&self) -> f64 {
        self.detachment_s + self.swing_s + self.adhesion_s
    }

    /// Segment end times [T1, T2, T3].
    pub fn end_times(&self) -> [f64; 3] {
        let t1 = self.detachment_s;
        let t2 = t1 + self.swing_s;
        [t1, t2, t2 + self.adhesion_s]
    }

    /// The durations as an array [d1, d2, d3].
    pub fn as_array(&self) -> [f64; 3] {
        [self.detachment_s, self.swing_s, self.adhesion_s]
    }
}

/// The swing control points P6..P9 derived by C2 continuity in time (SPEC §1).
///
/// With r1 = d2/d1 and r3 = d2/d3:
/// P6 = P5 + r1 (P5 − P4), P7 = 2 P6 − P5 + r1² (P5 − 2 P4 + P3),
/// P9 = P10 − r3 (P11 − P10), P8 = 2 P9 − P10 + r3² (P10 − 2 P11 + P12).
pub fn swing_points_c2(free: &[Point3; 6], durations: &SegmentDurations) -> [Point3; 4] {
    let [p3, p4, p5, p10, p11, p12] = *free;
    let r1 = durations.swing_s / durations.detachment_s;
    let r3 = durations.swing_s / durations.adhesion_s;
    let p6 = p5 + (p5 - p4) * r1;
    let p7 = p6 * 2.0 - p5 + (p5 - p4 * 2.0 + p3) * (r1 * r1);
    let p9 = p10 - (p11 - p10) * r3;
    let p8 = p9 * 2.0 - p10 + (p10 - p11 * 2.0 + p12) * (r3 * r3);
    [p6, p7, p8, p9]
}

/// The swing control points exactly as the paper prints them:
/// P6 = 2P5 − P4, P7 = 4(P5 − P4) + P3, P9 = 2P10 − P11, P8 = 4(P10 − P11) + P12.
///
/// These equal [`swing_points_c2`] for equal durations and are only geometrically continuous
/// otherwise; kept so users can compare with the paper.
pub fn swing_points_paper(free: &[Point3; 6]) -> [Point3; 4] {
    let [p3, p4, p5, p10, p11, p12] = *free;
    [
        p5 * 2.0 - p4,
        (p5 - p4) * 4.0 + p3,
        (p10 - p11) * 4.0 + p12,
        p10 * 2.0 - p11,
    ]
}

/// All 16 control points P0..P15.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControlPoints(pub [Point3; N_CONTROL_POINTS]);

impl ControlPoints {
    /// Assembles P0..P15 from the start point, the landing point, the free points and the
    /// derived swing points.
    pub fn assemble(
        start: Point3,
        landing: Point3,
        free: &[Point3; 6],
        swing: &[Point3; 4],
    ) -> Self {
        let [p3, p4, p5, p10, p11, p12] = *free;
        let [p6, p7, p8, p9] = *swing;
        ControlPoints([
            start, start, start, p3, p4, p5, p6, p7, p8, p9, p10, p11, p12, landing, landing,
            landing,
        ])
    }

    /// Control points of the FTFOF trajectory for a decision vector, with P6..P9 derived by C2
    /// continuity in time. The free points take y from the start (P3..P5) and landing
    /// (P10..P12) points.
    pub fn from_decision(
        dv: &DecisionVector,
        start: Point3,
        landing: Point3,
        durations: &SegmentDurations,
    ) -> Self {
        let free = dv.free_points(start.y, landing.y);
        let swing = swing_points_c2(&free, durations);
        Self::assemble(start, landing, &free, &swing)
    }

    /// The control points of segment `k` (0 = detachment, 1 = swing, 2 = adhesion).
    pub fn segment(&self, k: usize) -> [Point3; 6] {
        let o = 5 * k;
        std::array::from_fn(|i| self.0[o + i])
    }
}

/// One quintic segment ready for evaluation in time, kept in Bernstein form: the position
/// control points Q0..Q5, the velocity hodograph's 5·(Q_{i+1} − Q_i)/d and the acceleration's
/// 4·(H_{i+1} − H_i)/d, each evaluated by de Casteljau's algorithm.
///
/// Why not the power basis with Horner (what this used to be): its coefficients cancel at
/// u = 1, so z(T3) came out as −6e-17 instead of P15z = 0 and every curve constraint that a
/// curve touches by construction (P0 and P15 on the position box, rest points against the
/// velocity limits) was broken by rounding — 47 % of the truly feasible MST-M3F draws were
/// rejected. De Casteljau with the two-sided [`lerp`] below is exact at u = 0 and u = 1, exact
/// on constant runs of control points (P0 = P1 = P2 gives exactly zero velocity and
/// acceleration), and never leaves the bounding box of its control points, in floating point
/// as in exact arithmetic.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TimedQuintic {
    pos: [Point3; 6],
    vel: [Point3; 5],
    acc: [Point3; 4],
}

/// `a + u (b − a)` computed from the nearer end: exactly `a` at u = 0, exactly `b` at u = 1,
/// exactly `a` when a = b, and always between `a` and `b` (rounding is monotone and the
/// increment never exceeds the gap).
#[inline(always)]
fn lerp(a: f64, b: f64, u: f64) -> f64 {
    if u <= 0.5 {
        a + u * (b - a)
    } else {
        b + (1.0 - u) * (a - b)
    }
}

/// De Casteljau evaluation of a Bezier curve with `N` control points at u ∈ [0, 1].
#[inline(always)]
fn de_casteljau<const N: usize>(q: &[Point3; N], u: f64) -> Point3 {
    let mut x = [0.0; N];
    let mut y = [0.0; N];
    let mut z = [0.0; N];
    for i in 0..N {
        x[i] = q[i].x;
        y[i] = q[i].y;
        z[i] = q[i].z;
    }
    for level in 1..N {
        for i in 0..N - level {
            x[i] = lerp(x[i], x[i + 1], u);
            y[i] = lerp(y[i], y[i + 1], u);
            z[i] = lerp(z[i], z[i + 1], u);
        }
    }
    Point3::new(x[0], y[0], z[0])
}

impl TimedQuintic {
    fn new(q: &[Point3; 6], d: f64) -> Self {
        let vel: [Point3; 5] = std::array::from_fn(|i| (q[i + 1] - q[i]) * (5.0 / d));
        let acc = std::array::from_fn(|i| (vel[i + 1] - vel[i]) * (4.0 / d));
        TimedQuintic { pos: *q, vel, acc }
    }

    #[inline]
    fn eval(&self, u: f64) -> KinematicState {
        KinematicState {
            position: de_casteljau(&self.pos, u),
            velocity: de_casteljau(&self.vel, u),
            acceleration: de_casteljau(&self.acc, u),
        }
    }
}

/// The three-segment quintic Bezier foot trajectory with its timing.
#[derive(Debug, Clone, PartialEq)]
pub struct BezierTrajectory {
    control_points: ControlPoints,
    durations: SegmentDurations,
    end_times: [f64; 3],
    segments: [TimedQuintic; 3],
}

impl BezierTrajectory {
    /// A trajectory from its 16 control points and segment durations.
    pub fn new(
        control_points: ControlPoints,
        durations: SegmentDurations,
    ) -> Result<Self, CoreError> {
        durations.validate()?;
        if let Some(i) = control_points.0.iter().position(|p| !p.is_finite()) {
            return Err(CoreError::NonFiniteControlPoint { index: i });
        }
        let d = durations.as_array();
        let segments = std::array::from_fn(|k| TimedQuintic::new(&control_points.segment(k), d[k]));
        Ok(BezierTrajectory {
            control_points,
            durations,
            end_times: durations.end_times(),
            segments,
        })
    }

    /// The FTFOF trajectory of a decision vector (P6..P9 derived by C2 continuity in time).
    pub fn from_decision(
        dv: &DecisionVector,
        start: Point3,
        landing: Point3,
        durations: SegmentDurations,
    ) -> Result<Self, CoreError> {
        if let Some(i) = dv.0.iter().position(|v| !v.is_finite()) {
            return Err(CoreError::NonFiniteDecision {
                name: DECISION_VARIABLE_NAMES[i],
            });
        }
        durations.validate()?;
        Self::new(
            ControlPoints::from_decision(dv, start, landing, &durations),
            durations,
        )
    }

    /// The 16 control points.
    pub fn control_points(&self) -> &ControlPoints {
        &self.control_points
    }

    /// The segment durations.
    pub fn durations(&self) -> &SegmentDurations {
        &self.durations
    }

    /// Segment end times [T1, T2, T3] in seconds.
    pub fn end_times(&self) -> [f64; 3] {
        self.end_times
    }

    /// Which segment time `t` belongs to: segment k covers (T_{k−1}, T_k], t ≤ 0 is segment 0.
    pub fn segment_of(&self, t: f64) -> usize {
        if t <= self.end_times[0] {
            0
        } else if t <= self.end_times[1] {
            1
        } else {
            2
        }
    }

    /// The local parameter u ∈ [0, 1] of time `t` on segment `k`, which starts at `start`.
    ///
    /// A segment's end time maps to exactly u = 1 (and its start to u = 0): `(T3 − T2)/d3`
    /// need not round to 1, and the endpoints must be P5, P10 and P15 bit for bit.
    #[inline]
    fn local_parameter(&self, k: usize, start: f64, t: f64) -> f64 {
        if t >= self.end_times[k] {
            1.0
        } else if t <= start {
            0.0
        } else {
            ((t - start) / self.durations.as_array()[k]).min(1.0)
        }
    }

    /// State on segment `k` at local parameter u ∈ [0, 1] (used for one-sided continuity checks).
    pub fn segment_state(&self, k: usize, u: f64) -> KinematicState {
        self.segments[k].eval(u)
    }
}

impl FootCurve for BezierTrajectory {
    fn duration(&self) -> f64 {
        self.end_times[2]
    }

    #[inline]
    fn state(&self, t: f64) -> KinematicState {
        let k = self.segment_of(t);
        let start = if k == 0 { 0.0 } else { self.end_times[k - 1] };
        self.segment_state(k, self.local_parameter(k, start, t))
    }

    /// Same instants and values as the default implementation, without a segment search per
    /// sample (the instants are increasing).
    fn sample_into(&self, n: usize, out: &mut Samples) -> Result<(), CoreError> {
        if n < 2 {
            return Err(CoreError::TooFewSamples { n });
        }
        out.t.clear();
        out.position.clear();
        out.velocity.clear();
        out.acceleration.clear();
        let dur = self.end_times[2];
        let mut k = 0;
        let mut start = 0.0;
        for i in 0..n {
            let t = crate::curve::grid_instant(i, n, dur, Some(&self.end_times));
            while k < 2 && t > self.end_times[k] {
                start = self.end_times[k];
                k += 1;
            }
            let s = self.segments[k].eval(self.local_parameter(k, start, t));
            out.t.push(t);
            out.position.push(s.position);
            out.velocity.push(s.velocity);
            out.acceleration.push(s.acceleration);
        }
        out.phase_end_times = Some(self.end_times);
        Ok(())
    }

    fn phase_end_times(&self) -> Option<[f64; 3]> {
        Some(self.end_times)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::curve::FootCurve;
    use proptest::prelude::*;

    const M3F_OPT_MM: [f64; 12] = [
        2.3, 18.3, 31.4, 108.8, 123.7, 124.5, 23.6, 25.5, 29.0, 48.6, 30.5, 11.1,
    ];
    const MSTQ_OPT_MM: [f64; 12] = [
        0.0, 0.0, 0.0, 65.0, 65.0, 65.0, 10.0, 15.0, 19.0, 15.0, 1.0, -38.34,
    ];

    fn m3f_optimum() -> BezierTrajectory {
        BezierTrajectory::from_decision(
            &DecisionVector::from_mm(M3F_OPT_MM),
            Point3::ZERO,
            Point3::xz(0.12, 0.0),
            SegmentDurations::equal(1.0),
        )
        .unwrap()
    }

    #[test]
    fn paper_m3f_optimum_peaks_on_the_z_bound() {
        let s = m3f_optimum().sample(20_001).unwrap();
        let max_z_mm = s.max_z() * 1e3;
        let max_x_mm = s.max_x() * 1e3;
        assert!((max_z_mm - 63.98).abs() <= 0.01, "max z = {max_z_mm} mm");
        assert!((max_x_mm - 121.7).abs() <= 0.05, "max x = {max_x_mm} mm");
        // The paper's derived P8 = (64.9, 83.5) mm lies above P_pl,z while the curve does not.
        let p8 = m3f_optimum().control_points().0[8];
        assert!(
            (p8.x * 1e3 - 64.9).abs() < 0.05 && (p8.z * 1e3 - 83.5).abs() < 0.05,
            "{p8:?}"
        );
    }

    #[test]
    fn paper_mstq_optimum_hits_md_and_press_in_bound() {
        let tr = BezierTrajectory::from_decision(
            &DecisionVector::from_mm(MSTQ_OPT_MM),
            Point3::ZERO,
            Point3::xz(0.065, 0.0),
            SegmentDurations::equal(1.0),
        )
        .unwrap();
        let t1 = tr.end_times()[0];
        let z_t1 = tr.state(t1).position.z * 1e3;
        assert!((z_t1 - 19.0).abs() < 1e-9, "z(T1) = {z_t1} mm");
        let s = tr.sample(200_001).unwrap();
        let min_z_mm = s.min_z() * 1e3;
        assert!((min_z_mm + 12.000).abs() < 5e-4, "min z = {min_z_mm} mm");
    }

    #[test]
    fn ends_have_zero_velocity_and_acceleration() {
        let tr = m3f_optimum();
        for t in [0.0, tr.duration()] {
            let s = tr.state(t);
            assert!(
                s.velocity.norm() < 1e-12 && s.acceleration.norm() < 1e-12,
                "{s:?}"
            );
        }
        assert_eq!(tr.state(0.0).position, Point3::ZERO);
        assert_eq!(tr.state(1.0).position, Point3::xz(0.12, 0.0));
    }

    /// The endpoints and joins are the control points bit for bit, whatever the durations; the
    /// rest points have exactly zero velocity and acceleration. (The power-basis evaluation
    /// this replaced gave z(T3) ≈ −6e-17 for the paper's optimum.)
    #[test]
    fn endpoints_and_joins_are_exact() {
        for d in [
            SegmentDurations::equal(1.0),
            SegmentDurations::equal(0.6),
            SegmentDurations {
                detachment_s: 0.21,
                swing_s: 0.5,
                adhesion_s: 0.37,
            },
        ] {
            let dv = DecisionVector::from_mm(M3F_OPT_MM);
            let landing = Point3::xz(0.12, 0.0);
            let tr = BezierTrajectory::from_decision(&dv, Point3::ZERO, landing, d).unwrap();
            let cp = tr.control_points().0;
            let [t1, t2, t3] = tr.end_times();
            let s = tr.sample(100).unwrap();
            assert_eq!(s.position[0], Point3::ZERO);
            assert_eq!(*s.position.last().unwrap(), landing, "{d:?}");
            for (i, st) in [tr.state(0.0), tr.state(t3)].iter().enumerate() {
                assert_eq!(st.velocity, Point3::ZERO, "end {i}");
                assert_eq!(st.acceleration, Point3::ZERO, "end {i}");
            }
            assert_eq!(tr.state(t1).position, cp[5]);
            assert_eq!(tr.state(t2).position, cp[10]);
            assert_eq!(tr.segment_state(1, 0.0).position, cp[5]);
            assert_eq!(tr.segment_state(2, 0.0).position, cp[10]);
            assert_eq!(tr.segment_state(2, 1.0).position, cp[15]);
        }
    }

    #[test]
    fn lerp_is_exact_at_the_ends_and_stays_between() {
        for (a, b) in [(0.1, 0.3), (-6e-17, 0.064), (0.064, 0.064), (1e300, -1e300)] {
            assert_eq!(lerp(a, b, 0.0), a);
            assert_eq!(lerp(a, b, 1.0), b);
            for u in [1e-17, 0.25, 0.5, 0.5000000000000001, 0.75, 1.0 - 1e-16] {
                let v = lerp(a, b, u);
                assert!(v >= a.min(b) && v <= a.max(b), "lerp({a}, {b}, {u}) = {v}");
            }
        }
        assert_eq!(lerp(0.064, 0.064, 0.3), 0.064);
    }

    fn join_mismatch(tr: &BezierTrajectory) -> [f64; 3] {
        let mut worst = [0.0f64; 3];
        for k in 0..2 {
            let a = tr.segment_state(k, 1.0);
            let b = tr.segment_state(k + 1, 0.0);
            worst[0] = worst[0].max(a.position.max_abs_diff(b.position));
            worst[1] = worst[1].max(a.velocity.max_abs_diff(b.velocity));
            worst[2] = worst[2].max(a.acceleration.max_abs_diff(b.acceleration));
        }
        worst
    }

    #[test]
    fn c2_in_time_for_unequal_durations_and_paper_formulas_break_it() {
        let d = SegmentDurations {
            detachment_s: 0.2,
            swing_s: 0.5,
            adhesion_s: 0.3,
        };
        let dv = DecisionVector::from_mm(M3F_OPT_MM);
        let ours =
            BezierTrajectory::from_decision(&dv, Point3::ZERO, Point3::xz(0.12, 0.0), d).unwrap();
        let m = join_mismatch(&ours);
        assert!(m.iter().all(|e| *e <= 1e-9), "C2 mismatch {m:?}");

        let free = dv.free_points(0.0, 0.0);
        let paper = ControlPoints::assemble(
            Point3::ZERO,
            Point3::xz(0.12, 0.0),
            &free,
            &swing_points_paper(&free),
        );
        let theirs = BezierTrajectory::new(paper, d).unwrap();
        let m = join_mismatch(&theirs);
        assert!(m[0] <= 1e-12, "positions still join");
        assert!(
            m[1] > 1e-3,
            "paper's formulas should break velocity continuity, mismatch {m:?}"
        );
    }

    #[test]
    fn equal_durations_reduce_to_paper_formulas() {
        let free = DecisionVector::from_mm(M3F_OPT_MM).free_points(0.0, 0.0);
        let a = swing_points_c2(&free, &SegmentDurations::equal(1.7));
        let b = swing_points_paper(&free);
        for (p, q) in a.iter().zip(b.iter()) {
            assert!(p.max_abs_diff(*q) < 1e-15);
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let tr = BezierTrajectory::from_decision(
            &DecisionVector::from_mm(M3F_OPT_MM),
            Point3::ZERO,
            Point3::xz(0.12, 0.0),
            SegmentDurations {
                detachment_s: 0.3,
                swing_s: 0.45,
                adhesion_s: 0.25,
            },
        )
        .unwrap();
        let h = 1e-6;
        for t in [0.1, 0.31, 0.5, 0.74, 0.9] {
            let s = tr.state(t);
            let fd_v = (tr.state(t + h).position - tr.state(t - h).position) * (0.5 / h);
            let fd_a = (tr.state(t + h).velocity - tr.state(t - h).velocity) * (0.5 / h);
            assert!(s.velocity.max_abs_diff(fd_v) < 1e-6, "v at {t}");
            assert!(s.acceleration.max_abs_diff(fd_a) < 1e-4, "a at {t}");
        }
    }

    #[test]
    fn fast_sampling_matches_pointwise_state() {
        let tr = BezierTrajectory::from_decision(
            &DecisionVector::from_mm(M3F_OPT_MM),
            Point3::ZERO,
            Point3::xz(0.12, 0.0),
            SegmentDurations {
                detachment_s: 0.21,
                swing_s: 0.5,
                adhesion_s: 0.37,
            },
        )
        .unwrap();
        let s = tr.sample(137).unwrap();
        for i in 0..s.len() {
            let st = tr.state(s.t[i]);
            assert_eq!(st.position, s.position[i], "sample {i}");
            assert_eq!(st.velocity, s.velocity[i], "sample {i}");
            assert_eq!(st.acceleration, s.acceleration[i], "sample {i}");
        }
    }

    #[test]
    fn sampling_is_uniform_in_time_and_ends_at_t() {
        let s = m3f_optimum().sample(100).unwrap();
        assert_eq!(s.len(), 100);
        assert_eq!(s.t[0], 0.0);
        assert_eq!(*s.t.last().unwrap(), 1.0);
        assert!((s.t[1] - 1.0 / 99.0).abs() < 1e-15);
        assert!(m3f_optimum().sample(1).is_err());
    }

    #[test]
    fn rejects_bad_input() {
        let mut dv = DecisionVector::from_mm(M3F_OPT_MM);
        dv.0[4] = f64::NAN;
        let e = BezierTrajectory::from_decision(
            &dv,
            Point3::ZERO,
            Point3::xz(0.12, 0.0),
            SegmentDurations::equal(1.0),
        );
        assert_eq!(
            e.unwrap_err(),
            CoreError::NonFiniteDecision { name: "P11x" }
        );
        assert!(SegmentDurations::split(1.0, [1.0, 0.0, 1.0]).is_err());
        assert!(SegmentDurations::split(-1.0, [1.0, 1.0, 1.0]).is_err());
    }

    proptest! {
        /// Every sample of every segment lies in the bounding box of that segment's control
        /// points, in floating point: a curve whose control points meet a box bound can never
        /// be pushed past it by rounding.
        #[test]
        fn samples_stay_in_each_segments_control_box(
            v in proptest::array::uniform12(-0.2f64..0.2),
            d1 in 0.05f64..2.0, d2 in 0.05f64..2.0, d3 in 0.05f64..2.0,
            n in 3usize..300,
        ) {
            let d = SegmentDurations { detachment_s: d1, swing_s: d2, adhesion_s: d3 };
            let tr = BezierTrajectory::from_decision(&DecisionVector(v), Point3::ZERO, Point3::xz(0.12, 0.0), d).unwrap();
            let s = tr.sample(n).unwrap();
            for (t, p) in s.t.iter().zip(&s.position) {
                let q = tr.control_points().segment(tr.segment_of(*t));
                let lo = |f: fn(&Point3) -> f64| q.iter().map(f).fold(f64::INFINITY, f64::min);
                let hi = |f: fn(&Point3) -> f64| q.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
                prop_assert!(p.x >= lo(|p| p.x) && p.x <= hi(|p| p.x), "x at {}", t);
                prop_assert!(p.z >= lo(|p| p.z) && p.z <= hi(|p| p.z), "z at {}", t);
            }
        }

        #[test]
        fn c2_for_random_points_and_durations(
            v in proptest::array::uniform12(-0.2f64..0.2),
            d1 in 0.05f64..2.0, d2 in 0.05f64..2.0, d3 in 0.05f64..2.0,
        ) {
            let d = SegmentDurations { detachment_s: d1, swing_s: d2, adhesion_s: d3 };
            let tr = BezierTrajectory::from_decision(&DecisionVector(v), Point3::ZERO, Point3::xz(0.12, 0.0), d).unwrap();
            let m = join_mismatch(&tr);
            // Scale-aware: accelerations grow like 1/d².
            let scale = 1.0 / (d1.min(d2).min(d3).powi(2));
            prop_assert!(m[0] <= 1e-9 && m[1] <= 1e-9 * scale.sqrt().max(1.0) && m[2] <= 1e-9 * scale, "{:?}", m);
        }
    }
}
