//! The climbable trajectory set (SPEC §3): seeded uniform draws in the unit cube of the ordered
//! reparametrisation — each free variable uniform on its interval given the variables decoded
//! before it — keeping only trajectories that meet every curve constraint.

use crate::constraints::ConstraintValues;
use crate::error::SampleError;
use crate::profile::Profile;
use ftfof_core::{BezierTrajectory, ControlPoints, DecisionVector, FootCurve, N_DECISION, Samples};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// One kept trajectory.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClimbableTrajectory {
    /// Index in the set (0-based).
    pub id: usize,
    /// Which draw produced it (0-based), for reproducing it alone.
    pub draw: usize,
    /// Unit-cube coordinates.
    pub unit: [f64; N_DECISION],
    /// Decision vector, m.
    pub decision: DecisionVector,
    /// All 16 control points, m.
    pub control_points: ControlPoints,
}

/// The set and how it was drawn.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClimbableSet {
    /// Profile name.
    pub profile: String,
    /// Seed of the draws.
    pub seed: u64,
    /// Kept trajectories.
    pub trajectories: Vec<ClimbableTrajectory>,
    /// Draws made.
    pub draws: usize,
    /// Draws rejected (violating at least one constraint).
    pub rejected: usize,
    /// For each constraint (inequalities then equalities), how many draws violated it; a draw
    /// can violate several.
    pub rejections_by_rule: Vec<(String, usize)>,
}

impl ClimbableSet {
    /// Rejection rate in [0, 1].
    pub fn rejection_rate(&self) -> f64 {
        if self.draws == 0 {
            0.0
        } else {
            self.rejected as f64 / self.draws as f64
        }
    }
}

/// Reusable buffers for decoding, sampling and checking one trajectory.
#[derive(Debug, Default)]
pub struct Evaluator {
    env: Vec<f64>,
    /// Samples of the last trajectory.
    pub samples: Samples,
    /// Constraint values of the last trajectory.
    pub values: ConstraintValues,
}

impl Evaluator {
    /// Decodes `u`, samples the trajectory on the profile's grid and evaluates the curve
    /// constraints; results are left in `self.samples` and `self.values`.
    pub fn evaluate(
        &mut self,
        profile: &Profile,
        u: &[f64; N_DECISION],
    ) -> Result<(DecisionVector, BezierTrajectory), crate::DecodeError> {
        let dv = profile.policy.decode_with(u, &mut self.env, None)?;
        let tr = profile.trajectory(&dv)?;
        tr.sample_into(profile.samples, &mut self.samples)?;
        profile
            .constraints
            .evaluate_into(&tr, &self.samples, &mut self.values)?;
        Ok((dv, tr))
    }
}

/// Draws until `n` climbable trajectories are kept or `max_draws` draws are spent.
pub fn sample_climbable(
    profile: &Profile,
    n: usize,
    seed: u64,
    max_draws: usize,
) -> Result<ClimbableSet, SampleError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let names = profile.constraints.names();
    let mut counts = vec![0usize; names.len()];
    let mut ev = Evaluator::default();
    let mut kept = Vec::with_capacity(n);
    let mut draws = 0;
    let mut rejected = 0;
    while kept.len() < n && draws < max_draws {
        let u: [f64; N_DECISION] = std::array::from_fn(|_| rng.random::<f64>());
        let draw = draws;
        draws += 1;
        let (dv, tr) = ev.evaluate(profile, &u)?;
        let mut ok = true;
        for (i, g) in ev.values.g.iter().enumerate() {
            if *g > 0.0 {
                counts[i] += 1;
                ok = false;
            }
        }
        let ng = ev.values.g.len();
        for (i, h) in ev.values.h.iter().enumerate() {
            if !crate::constraints::equality_met(*h) {
                counts[ng + i] += 1;
                ok = false;
            }
        }
        if ok {
            kept.push(ClimbableTrajectory {
                id: kept.len(),
                draw,
                unit: u,
                decision: dv,
                control_points: *tr.control_points(),
            });
        } else {
            rejected += 1;
        }
    }
    let rejections_by_rule: Vec<(String, usize)> = names.into_iter().zip(counts).collect();
    if kept.len() < n {
        let (top_rule, top_count) = rejections_by_rule
            .iter()
            .max_by_key(|(_, c)| *c)
            .cloned()
            .unwrap_or(("none".into(), 0));
        return Err(SampleError::Exhausted(Box::new(crate::error::Exhausted {
            kept: kept.len(),
            wanted: n,
            draws,
            top_rule,
            top_count,
        })));
    }
    Ok(ClimbableSet {
        profile: profile.name.clone(),
        seed,
        trajectories: kept,
        draws,
        rejected,
        rejections_by_rule,
    })
}

/// The random feasible Bezier baseline: the first climbable draw for `seed`.
pub fn random_feasible_bezier(
    profile: &Profile,
    seed: u64,
) -> Result<ClimbableTrajectory, SampleError> {
    let set = sample_climbable(profile, 1, seed, 100_000)?;
    Ok(set.trajectories.into_iter().next().expect("one kept"))
}
