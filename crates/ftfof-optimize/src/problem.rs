//! The FTFOF problem as a batched multi-objective problem (paper Eq. multi_objective_fun).

use crate::error::OptimizeError;
use crate::force::{ForceModel, ForceSeries};
use crate::objectives::objective_values;
use ftfof_core::{BezierTrajectory, DecisionVector, FootCurve, N_DECISION, Samples};
use ftfof_moo::{EvalError, Evaluation, Matrix, Problem};
use ftfof_profile::{ConstraintValues, Profile};
use std::sync::Mutex;

/// One decoded optimisation row.
#[derive(Debug, Clone)]
pub struct DecodedRow {
    /// The 12 unit-cube coordinates (0 for fixed variables).
    pub unit: [f64; N_DECISION],
    /// The decision vector, m.
    pub decision: DecisionVector,
    /// The trajectory.
    pub trajectory: BezierTrajectory,
}

#[derive(Default)]
struct Scratch {
    env: Vec<f64>,
    samples: Vec<Samples>,
    trajectories: Vec<Option<BezierTrajectory>>,
    values: ConstraintValues,
    forces: ForceSeries,
    objective_row: Vec<f64>,
}

/// The FTFOF problem of a robot profile with a force model.
///
/// Decision variables are the unit-cube coordinates of the profile's **free** variables (fixed
/// and tied ones carry no freedom), bounds [0, 1]. Objectives are the profile's, in priority
/// order; inequality constraints are its curve constraints (`g ≤ 0`), equality constraints its
/// `no_bending` (f_s6 = 0). A row that cannot be decoded or scored gets NaN objectives, which
/// the optimiser treats as infeasible (with a warning) instead of aborting the run.
pub struct FtfofProblem<'a> {
    profile: &'a Profile,
    forces: &'a dyn ForceModel,
    free: Vec<usize>,
    n_ieq: usize,
    n_eq: usize,
    scratch: Mutex<Scratch>,
}

impl<'a> FtfofProblem<'a> {
    /// The problem of `profile` scored by `forces`.
    pub fn new(profile: &'a Profile, forces: &'a dyn ForceModel) -> Result<Self, OptimizeError> {
        let free = profile.free_variables();
        if free.is_empty() {
            return Err(OptimizeError::Invalid(format!(
                "profile {} has no free decision variable; there is nothing to optimise",
                profile.name
            )));
        }
        Ok(FtfofProblem {
            profile,
            forces,
            free,
            n_ieq: profile.constraints.inequality_names().len(),
            n_eq: profile.constraints.equality_names().len(),
            scratch: Mutex::new(Scratch::default()),
        })
    }

    /// Paper-order indices of the variables the optimiser moves.
    pub fn free_variables(&self) -> &[usize] {
        &self.free
    }

    /// The 12-coordinate unit vector of an optimiser row.
    pub fn unit_vector(&self, row: &[f64]) -> [f64; N_DECISION] {
        let mut u = [0.0; N_DECISION];
        for (k, &i) in self.free.iter().enumerate() {
            u[i] = row[k];
        }
        u
    }

    /// The optimiser row of a 12-coordinate unit vector (the inverse of
    /// [`unit_vector`](Self::unit_vector) on the free coordinates).
    pub fn row_of_unit(&self, u: &[f64; N_DECISION]) -> Vec<f64> {
        self.free.iter().map(|&i| u[i]).collect()
    }

    /// Decodes an optimiser row.
    pub fn decode_row(&self, row: &[f64]) -> Result<DecodedRow, OptimizeError> {
        if row.len() != self.free.len() {
            return Err(OptimizeError::Invalid(format!(
                "a row has {} values, the problem {} variables",
                row.len(),
                self.free.len()
            )));
        }
        let unit = self.unit_vector(row);
        let (decision, trajectory) = self.profile.decode_trajectory(&unit)?;
        Ok(DecodedRow {
            unit,
            decision,
            trajectory,
        })
    }
}

impl Problem for FtfofProblem<'_> {
    fn n_var(&self) -> usize {
        self.free.len()
    }

    fn n_obj(&self) -> usize {
        self.profile.objectives.len()
    }

    fn n_ieq_constr(&self) -> usize {
        self.n_ieq
    }

    fn n_eq_constr(&self) -> usize {
        self.n_eq
    }

    fn xl(&self) -> Vec<f64> {
        vec![0.0; self.free.len()]
    }

    fn xu(&self) -> Vec<f64> {
        vec![1.0; self.free.len()]
    }

    fn evaluate(&self, x: &Matrix, out: &mut Evaluation) -> Result<(), EvalError> {
        let rows = x.rows();
        let p = self.profile;
        let mut guard = self
            .scratch
            .lock()
            .map_err(|_| "FTFOF problem scratch poisoned by an earlier panic")?;
        let s = &mut *guard;
        s.samples.resize_with(rows, Samples::default);
        s.trajectories.clear();
        s.objective_row.resize(p.objectives.len(), 0.0);
        for i in 0..rows {
            let u = self.unit_vector(x.row(i));
            let decoded = p
                .policy
                .decode_with(&u, &mut s.env, None)
                .ok()
                .and_then(|dv| p.trajectory(&dv).ok());
            let ok = decoded.as_ref().is_some_and(|tr| {
                tr.sample_into(p.samples, &mut s.samples[i]).is_ok()
                    && p.constraints
                        .evaluate_into(tr, &s.samples[i], &mut s.values)
                        .is_ok()
            });
            if ok {
                out.g.row_mut(i).copy_from_slice(&s.values.g);
                out.h.row_mut(i).copy_from_slice(&s.values.h);
                s.trajectories.push(decoded);
            } else {
                out.g.row_mut(i).fill(f64::NAN);
                out.h.row_mut(i).fill(f64::NAN);
                out.f.row_mut(i).fill(f64::NAN);
                s.trajectories.push(None);
            }
        }
        let good: Vec<usize> = (0..rows).filter(|i| s.trajectories[*i].is_some()).collect();
        let batch: Vec<&Samples> = good.iter().map(|&i| &s.samples[i]).collect();
        let mut forces = std::mem::take(&mut s.forces);
        self.forces.predict(&batch, &mut forces)?;
        for (k, &i) in good.iter().enumerate() {
            let tr = s.trajectories[i]
                .as_ref()
                .expect("good rows have trajectories");
            let res = objective_values(
                p,
                tr,
                &s.samples[i],
                forces.detachment(k),
                forces.prepressure(k),
                &mut s.objective_row,
            );
            match res {
                Ok(()) => out.f.row_mut(i).copy_from_slice(&s.objective_row),
                Err(_) => out.f.row_mut(i).fill(f64::NAN),
            }
        }
        s.forces = forces;
        Ok(())
    }
}
