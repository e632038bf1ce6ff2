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
        let step = dur / (n - 1) as f64;
        for i in 0..n {
            // The last instant is exactly T (no rounding drift).
            let t = if i == n - 1 { dur } else { i as f64 * step };
            let s = self.state(t);
            out.t.push(t);
            out.position.push(s.position);
            out.velocity.push(s.velocity);
            out.acceleration.push(s.acceleration);
        }
        out.phase_end_times = self.phase_end_times();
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
