//! Foot curves in time and their uniform-in-time sampling.

use crate::error::CoreError;
use crate::point::Point3;
use serde::{Deserialize, Serialize};

/// Position, velocity and acceleration of the foot at one instant (m, m/s, m/s²).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct KinematicState {
    /// Foot position in the trajectory frame, m.
    pub position: Point3,
    /// Foot velocity, m/s.
    pub velocity: Point3,
    /// Foot acceleration, m/s².
    pub acceleration: Point3,
}

/// The `i`-th of `n ≥ 2` instants uniform in time over [0, T]: `i·(T/(n − 1))`, the last
/// exactly T, and an instant within rounding of a phase end time (|t − T_k| ≤ 8 ulp of T)
/// exactly that end time.
///
/// Why snap: on the default grid (n = 100, equal thirds) samples 33 and 66 fall exactly on the
/// joins T1 and T2 in exact arithmetic, but `33·(1/99)` rounds one ulp past T1. Which phase the
/// join sample belongs to then depended on rounding — for MST-Q, whose `no_bending` rule covers
/// detachment and swing only, that decided whether a reversal at the end of the swing counted.
/// Snapped, the join sample is the join point itself (P5, P10 bit for bit) and lies in the
/// closed phase interval it ends.
pub fn grid_instant(i: usize, n: usize, duration: f64, phase_end_times: Option<&[f64; 3]>) -> f64 {
    if i + 1 >= n {
        return duration;
    }
    let t = i as f64 * (duration / (n - 1) as f64);
    if let Some(ends) = phase_end_times {
        let tol = 8.0 * f64::EPSILON * duration.abs();
        for &e in &ends[..2] {
            if (t - e).abs() <= tol {
                return e;
            }
        }
    }
    t
}

/// A foot trajectory defined on [0, T] with analytic derivatives.
pub trait FootCurve {
    /// Total duration T in seconds.
    fn duration(&self) -> f64;

    /// Analytic state at time `t` (s). Times outside [0, T] are evaluated at the nearest end.
    fn state(&self, t: f64) -> KinematicState;

    /// Segment end times [T1, T2, T3] when the curve has detachment/swing/adhesion phases.
    fn phase_end_times(&self) -> Option<[f64; 3]> {
        None
    }

    /// Samples the curve at `n ≥ 2` instants uniform in time over [0, T] into `out`,
    /// reusing its buffers.
    fn sample_into(&self, n: usize, out: &mut Samples) -> Result<(), CoreError> {
        if n < 2 {
            return Err(CoreError::TooFewSamples { n });
        }
        let dur = self.duration();
        out.t.clear();
        out.position.clear();
        out.velocity.clear();
        out.acceleration.clear();
        out.t.reserve(n);
        out.position.reserve(n);
        out.velocity.reserve(n);
        out.acceleration.reserve(n);
        let ends = self.phase_end_times();
        for i in 0..n {
            let t = grid_instant(i, n, dur, ends.as_ref());
            let s = self.state(t);
            out.t.push(t);
            out.position.push(s.position);
            out.velocity.push(s.velocity);
            out.acceleration.push(s.acceleration);
        }
        out.phase_end_times = ends;
        Ok(())
    }

    /// Samples the curve at `n ≥ 2` instants uniform in time over [0, T].
    fn sample(&self, n: usize) -> Result<Samples, CoreError> {
        let mut s = Samples::default();
        self.sample_into(n, &mut s)?;
        Ok(s)
    }
}

/// A curve sampled uniformly in time: t_i = i·T/(n − 1), i = 0..n−1.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Samples {
    /// Sample instants, s.
    pub t: Vec<f64>,
    /// Positions, m.
    pub position: Vec<Point3>,
    /// Velocities, m/s.
    pub velocity: Vec<Point3>,
    /// Accelerations, m/s².
    pub acceleration: Vec<Point3>,
    /// Segment end times [T1, T2, T3] of the sampled curve, when it has phases.
    pub phase_end_times: Option<[f64; 3]>,
}

impl Samples {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Largest x of the sampled positions.
    pub fn max_x(&self) -> f64 {
        self.position
            .iter()
            .map(|p| p.x)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Largest z of the sampled positions.
    pub fn max_z(&self) -> f64 {
        self.position
            .iter()
            .map(|p| p.z)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Smallest z of the sampled positions.
    pub fn min_z(&self) -> f64 {
        self.position
            .iter()
            .map(|p| p.z)
            .fold(f64::INFINITY, f64::min)
    }
}
