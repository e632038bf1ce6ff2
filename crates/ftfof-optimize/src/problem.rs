//! The FTFOF problem as a batched multi-objective problem (paper Eq. multi_objective_fun).

use crate::detach::DetachClassifier;
use crate::error::OptimizeError;
use crate::force::{ForceModel, ForceSeries};
use crate::objectives::ensemble_objective_values;
use ftfof_core::{BezierTrajectory, DecisionVector, FootCurve, N_DECISION, Samples};
use ftfof_model::coverage::{Nearest, TrainingCurves};
use ftfof_moo::{EvalError, Evaluation, Matrix, Problem};
use ftfof_profile::{ConstraintValues, Profile};
use std::sync::Mutex;

/// Name of the distance-to-data objective column.
pub const DATA_DISTANCE_OBJECTIVE: &str = "data_distance";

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
    workers: Vec<RowScratch>,
    samples: Vec<Samples>,
    trajectories: Vec<Option<BezierTrajectory>>,
    forces: ForceSeries,
    objective_row: Vec<f64>,
    mean: Vec<f64>,
    spread: Vec<f64>,
    distances: Vec<f64>,
}

/// The FTFOF problem of a robot profile with a force model.
///
/// Decision variables are the unit-cube coordinates of the profile's **free** variables (fixed
/// and tied ones carry no freedom), bounds [0, 1]. Objectives are the profile's, in priority
/// order; inequality constraints are its curve constraints (`g ≤ 0`), equality constraints its
/// `no_bending` (f_s6 = 0). A row that cannot be decoded or scored gets NaN objectives, which
/// the optimiser treats as infeasible (with a warning) instead of aborting the run.
///
/// With an ensemble force model, each objective is the pessimistic estimate
/// `mean + κ·spread` over the members (κ = `profile.uncertainty.kappa`). With training curves
/// ([`with_training_curves`](Self::with_training_curves)) and
/// `profile.uncertainty.max_data_distance_m` set, one more inequality constraint, last,
/// `data_distance`: `d − d_max ≤ 0`, where `d` is the RMS distance of the foot curve to the
/// nearest training curve.
pub struct FtfofProblem<'a> {
    profile: &'a Profile,
    forces: &'a dyn ForceModel,
    free: Vec<usize>,
    n_ieq: usize,
    n_eq: usize,
    curves: Option<&'a TrainingCurves>,
    failures: Option<&'a TrainingCurves>,
    detach: Option<(&'a DetachClassifier, f64)>,
    threads: usize,
    skip_infeasible_forces: std::sync::atomic::AtomicBool,
    infeasible_skipped: std::sync::atomic::AtomicU64,
    rows_evaluated: std::sync::atomic::AtomicU64,
    scratch: Mutex<Scratch>,
    first_error: Mutex<Option<String>>,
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
            curves: None,
            failures: None,
            detach: None,
            threads: 1,
            skip_infeasible_forces: Default::default(),
            infeasible_skipped: Default::default(),
            rows_evaluated: Default::default(),
            scratch: Mutex::new(Scratch::default()),
            first_error: Mutex::new(None),
        })
    }

    /// Threads for the per-row part of [`evaluate`](Problem::evaluate) (decode, sample, curve
    /// constraints, distance guards); default 1. The results do not depend on it: each row is
    /// computed alone and written back in row order. The force model has its own setting.
    pub fn with_threads(mut self, threads: usize) -> Self {
        self.threads = threads.max(1);
        self
    }

    /// Skips the force models for rows that break a constraint (`CV > 0`, as the optimiser
    /// computes it): constrained NSGA-II ranks such rows by their violation alone and never
    /// reads their objectives, so the fronts, picks and histories are the same, at the cost of
    /// the GRU forward only for the feasible rows. Their profile objectives are set to
    /// [`SKIPPED_OBJECTIVE`] (finite, so the row is not taken for an invalid evaluation); only
    /// for an optimiser that ranks by constrained domination, and re-evaluate without skipping
    /// where infeasible rows' objectives are reported (a run that found no feasible row).
    pub fn skipping_infeasible_forces(self) -> Self {
        self.skip_infeasible_forces
            .store(true, std::sync::atomic::Ordering::Relaxed);
        self
    }

    /// Scores every row from now on (undoes
    /// [`skipping_infeasible_forces`](Self::skipping_infeasible_forces)), e.g. to re-evaluate
    /// a final population without a feasible row, whose objectives are then reported.
    pub fn score_every_row(&self) {
        self.skip_infeasible_forces
            .store(false, std::sync::atomic::Ordering::Relaxed);
    }

    /// (rows evaluated, rows whose forces were skipped) since the problem was built.
    pub fn skipped_rows(&self) -> (u64, u64) {
        use std::sync::atomic::Ordering::Relaxed;
        (
            self.rows_evaluated.load(Relaxed),
            self.infeasible_skipped.load(Relaxed),
        )
    }

    /// Adds the curves the models were trained on: [`data_distance`](Self::data_distance)
    /// becomes available, and with `max_data_distance_m` in the profile, the `data_distance`
    /// constraint. The curves must be on the profile's grid.
    pub fn with_training_curves(
        mut self,
        curves: &'a TrainingCurves,
    ) -> Result<Self, OptimizeError> {
        self.check_grid("training", curves)?;
        self.curves = Some(curves);
        Ok(self)
    }

    /// Curves must be sampled on the profile's grid to be compared with its candidates.
    fn check_grid(&self, what: &str, curves: &TrainingCurves) -> Result<(), OptimizeError> {
        if curves.n_steps() == self.profile.samples {
            return Ok(());
        }
        Err(OptimizeError::Invalid(format!(
            "the {what} curves have {} samples, the profile samples {}",
            curves.n_steps(),
            self.profile.samples
        )))
    }

    /// The nearest of `curves` to a sampled trajectory (`None` without curves).
    fn nearest_of(
        curves: Option<&TrainingCurves>,
        samples: &Samples,
    ) -> Result<Option<Nearest>, OptimizeError> {
        let Some(curves) = curves else {
            return Ok(None);
        };
        let xz: Vec<[f64; 2]> = samples.position.iter().map(|p| [p.x, p.z]).collect();
        Ok(Some(curves.nearest(&xz)?))
    }

    /// Adds the curves of trajectories that gave no valid force measurement on the platform: with
    /// training curves, and unless the profile sets `failure_guard = false`, the constraint
    /// `failure_nearest`,
    /// `d_valid − d_failed ≤ 0` (the candidate is at least as near to a trajectory the models
    /// were trained on as to any failed one).
    pub fn with_failure_curves(
        mut self,
        failures: &'a TrainingCurves,
    ) -> Result<Self, OptimizeError> {
        self.check_grid("failure", failures)?;
        self.failures = Some(failures);
        Ok(self)
    }

    /// Adds the learned detachability constraint `detachability`, `p_min − P(valid) ≤ 0`
    /// (last, after `failure_nearest`): the classifier's probability that the candidate gives
    /// a valid measurement on the platform must reach `p_min` ∈ (0, 1). It must be fitted on
    /// the profile's grid.
    pub fn with_detach_classifier(
        mut self,
        classifier: &'a DetachClassifier,
        p_min: f64,
    ) -> Result<Self, OptimizeError> {
        classifier.validate()?;
        if classifier.n_steps != self.profile.samples {
            return Err(OptimizeError::Invalid(format!(
                "the detachability classifier was fitted on {} samples per path, the profile samples {}",
                classifier.n_steps, self.profile.samples
            )));
        }
        if !(p_min > 0.0 && p_min < 1.0) {
            return Err(OptimizeError::Invalid(format!(
                "the detachability threshold must be in (0, 1), got {p_min}"
            )));
        }
        self.detach = Some((classifier, p_min));
        Ok(self)
    }

    /// Whether the `detachability` constraint is active.
    pub fn detach_guard_active(&self) -> bool {
        self.detach.is_some()
    }

    /// The classifier's P(valid measurement) of a sampled trajectory (`None` without one).
    pub fn detach_probability(&self, samples: &Samples) -> Result<Option<f64>, OptimizeError> {
        let Some((c, _)) = self.detach else {
            return Ok(None);
        };
        let xz: Vec<[f64; 2]> = samples.position.iter().map(|p| [p.x, p.z]).collect();
        c.probability(&xz).map(Some)
    }

    /// Whether the distance to data is an objective (the last, `data_distance`).
    pub fn distance_objective_active(&self) -> bool {
        self.curves.is_some() && self.profile.uncertainty.data_distance_objective
    }

    /// Objective codes in column order of `f`: the profile's in priority order, then
    /// `data_distance` when it is an objective.
    pub fn objective_codes(&self) -> Vec<String> {
        let mut codes: Vec<String> = self
            .profile
            .objectives
            .iter()
            .map(|o| o.code().to_string())
            .collect();
        if self.distance_objective_active() {
            codes.push(DATA_DISTANCE_OBJECTIVE.into());
        }
        codes
    }

    /// Whether the `failure_nearest` constraint is active.
    pub fn failure_guard_active(&self) -> bool {
        self.curves.is_some()
            && self.failures.is_some()
            && self.profile.uncertainty.failure_guard_wanted()
    }

    /// The nearest failed trajectory of a sampled trajectory (`None` without failure curves).
    pub fn failure_distance(&self, samples: &Samples) -> Result<Option<Nearest>, OptimizeError> {
        Self::nearest_of(self.failures, samples)
    }

    /// The failure curves, if given.
    pub fn failure_curves(&self) -> Option<&'a TrainingCurves> {
        self.failures
    }

    /// Why the first row that got NaN objectives could not be scored (decoding, sampling, a
    /// constraint or an objective), if any row so far could not.
    pub fn first_error(&self) -> Option<String> {
        self.first_error.lock().ok().and_then(|e| e.clone())
    }

    fn note_error(&self, e: impl std::fmt::Display) {
        if let Ok(mut slot) = self.first_error.lock()
            && slot.is_none()
        {
            *slot = Some(e.to_string());
        }
    }

    /// The training curves, if given.
    pub fn training_curves(&self) -> Option<&'a TrainingCurves> {
        self.curves
    }

    /// Whether the `data_distance` constraint is active.
    pub fn data_guard_active(&self) -> bool {
        self.curves.is_some() && self.profile.uncertainty.max_data_distance_m.is_some()
    }

    /// Names of the inequality constraints, in column order of `g`.
    pub fn inequality_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self
            .profile
            .constraints
            .inequality_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        if self.data_guard_active() {
            names.push("data_distance".into());
        }
        if self.failure_guard_active() {
            names.push("failure_nearest".into());
        }
        if self.detach_guard_active() {
            names.push("detachability".into());
        }
        names
    }

    /// The nearest training curve of a sampled trajectory (`None` without training curves).
    pub fn data_distance(&self, samples: &Samples) -> Result<Option<Nearest>, OptimizeError> {
        Self::nearest_of(self.curves, samples)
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
        decode_free_row(self.profile, row)
    }
}

/// The profile objectives of a row whose forces were skipped
/// ([`FtfofProblem::skipping_infeasible_forces`]): finite, and worse than any real value.
pub const SKIPPED_OBJECTIVE: f64 = f64::MAX;

/// Decodes an optimiser row of `profile` (its free variables' unit-cube coordinates, in the
/// profile's order) into the decision vector and the trajectory; no force model needed.
pub fn decode_free_row(profile: &Profile, row: &[f64]) -> Result<DecodedRow, OptimizeError> {
    let free = profile.free_variables();
    if row.len() != free.len() {
        return Err(OptimizeError::Invalid(format!(
            "a row has {} values, the problem {} variables",
            row.len(),
            free.len()
        )));
    }
    let mut unit = [0.0; N_DECISION];
    for (k, &i) in free.iter().enumerate() {
        unit[i] = row[k];
    }
    let (decision, trajectory) = profile.decode_trajectory(&unit)?;
    Ok(DecodedRow {
        unit,
        decision,
        trajectory,
    })
}

/// Rows per thread below which the row loop of [`FtfofProblem::evaluate`] stays on one thread
/// (a thread costs ~20 µs to start; a row ~5–25 µs).
const MIN_ROWS_PER_THREAD: usize = 16;

/// Scratch of one worker of the row loop.
#[derive(Default)]
struct RowScratch {
    env: Vec<f64>,
    values: ConstraintValues,
    xz: Vec<[f64; 2]>,
}

/// What the row loop found for one row.
struct RowResult {
    /// The trajectory, when the row could be decoded, sampled and constrained.
    trajectory: Option<BezierTrajectory>,
    /// (g, h) with the guards' columns after the profile's, when the row is scorable.
    values: Option<(Vec<f64>, Vec<f64>)>,
    /// RMS distance to the nearest training curve (NaN without one).
    distance: f64,
    /// Why the row could not be scored, if it could not.
    error: Option<String>,
}

impl FtfofProblem<'_> {
    /// Decodes, samples and constrains one optimiser row (into `samples`), with the guards'
    /// constraint values and the distance to the data.
    fn constrain_row(&self, row: &[f64], samples: &mut Samples, w: &mut RowScratch) -> RowResult {
        let p = self.profile;
        let max_distance = p
            .uncertainty
            .max_data_distance_m
            .filter(|_| self.data_guard_active());
        let failures = self.failures.filter(|_| self.failure_guard_active());
        let detach = self.detach;
        let extra = usize::from(max_distance.is_some())
            + usize::from(failures.is_some())
            + usize::from(detach.is_some());
        let dist_obj = self.distance_objective_active();
        let mut result = RowResult {
            trajectory: None,
            values: None,
            distance: f64::NAN,
            error: None,
        };
        let u = self.unit_vector(row);
        let tr = match p.policy.decode_with(&u, &mut w.env, None) {
            Ok(dv) => match p.trajectory(&dv) {
                Ok(tr) => tr,
                Err(e) => {
                    result.error = Some(format!("trajectory of a row: {e}"));
                    return result;
                }
            },
            Err(e) => {
                result.error = Some(format!("decoding a row: {e}"));
                return result;
            }
        };
        let r = tr
            .sample_into(p.samples, samples)
            .map_err(|e| format!("sampling a row: {e}"))
            .and_then(|()| {
                p.constraints
                    .evaluate_into(&tr, samples, &mut w.values)
                    .map_err(|e| format!("constraints of a row: {e}"))
            });
        if let Err(e) = r {
            result.error = Some(e);
            return result;
        }
        // The guards' constraint values, in column order after the profile's.
        let mut guards = [f64::NAN; 3];
        let mut n_guards = 0;
        if extra > 0 || dist_obj {
            w.xz.clear();
            w.xz.extend(samples.position.iter().map(|q| [q.x, q.z]));
            let d_valid = self.curves.and_then(|c| c.nearest(&w.xz).ok());
            if let Some(d) = d_valid {
                result.distance = d.rms_m;
            }
            if let (Some(max), Some(d)) = (max_distance, d_valid) {
                guards[n_guards] = d.rms_m - max;
                n_guards += 1;
            }
            if let (Some(failures), Some(d)) = (failures, d_valid)
                && let Ok(f) = failures.nearest(&w.xz)
            {
                guards[n_guards] = d.rms_m - f.rms_m;
                n_guards += 1;
            }
            if let Some((c, p_min)) = detach {
                match c.probability(&w.xz) {
                    Ok(prob) => {
                        guards[n_guards] = p_min - prob;
                        n_guards += 1;
                    }
                    Err(e) => result.error = Some(format!("detachability of a row: {e}")),
                }
            }
        }
        if n_guards == extra && (!dist_obj || result.distance.is_finite()) {
            let mut g = w.values.g.clone();
            g.extend_from_slice(&guards[..extra]);
            result.values = Some((g, w.values.h.clone()));
            result.trajectory = Some(tr);
        }
        result
    }
}

impl Problem for FtfofProblem<'_> {
    fn n_var(&self) -> usize {
        self.free.len()
    }

    fn n_obj(&self) -> usize {
        self.profile.objectives.len() + usize::from(self.distance_objective_active())
    }

    fn n_ieq_constr(&self) -> usize {
        self.n_ieq
            + usize::from(self.data_guard_active())
            + usize::from(self.failure_guard_active())
            + usize::from(self.detach_guard_active())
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
        s.mean.resize(p.objectives.len(), 0.0);
        s.spread.resize(p.objectives.len(), 0.0);
        let n_prof = p.objectives.len();
        let dist_obj = self.distance_objective_active();
        // Decode, sample and constrain every row: independent per row, so the rows are split
        // into contiguous chunks, one per thread, each with its own scratch; the results are
        // written back in row order, so they do not depend on the thread count.
        let threads = if rows >= 2 * MIN_ROWS_PER_THREAD {
            self.threads.clamp(1, rows / MIN_ROWS_PER_THREAD)
        } else {
            1
        };
        let chunk = rows.div_ceil(threads).max(1);
        s.workers.resize_with(threads, RowScratch::default);
        let mut results: Vec<RowResult> = Vec::with_capacity(rows);
        let (workers, samples) = (&mut s.workers, &mut s.samples);
        if threads == 1 {
            for (i, smp) in samples.iter_mut().enumerate() {
                results.push(self.constrain_row(x.row(i), smp, &mut workers[0]));
            }
        } else {
            let parts = std::thread::scope(|scope| {
                let handles: Vec<_> = samples
                    .chunks_mut(chunk)
                    .zip(workers.iter_mut())
                    .enumerate()
                    .map(|(c, (smp, w))| {
                        scope.spawn(move || {
                            smp.iter_mut()
                                .enumerate()
                                .map(|(j, smp)| self.constrain_row(x.row(c * chunk + j), smp, w))
                                .collect::<Vec<RowResult>>()
                        })
                    })
                    .collect();
                handles
                    .into_iter()
                    .map(|h| h.join())
                    .collect::<Result<Vec<_>, _>>()
            })
            .map_err(|_| "a worker thread of the FTFOF problem panicked")?;
            results.extend(parts.into_iter().flatten());
        }
        s.distances.clear();
        for (i, r) in results.into_iter().enumerate() {
            if let Some(e) = r.error {
                self.note_error(e);
            }
            s.distances.push(r.distance);
            match r.values {
                Some((g, h)) => {
                    out.g.row_mut(i).copy_from_slice(&g);
                    out.h.row_mut(i).copy_from_slice(&h);
                    s.trajectories.push(r.trajectory);
                }
                None => {
                    out.g.row_mut(i).fill(f64::NAN);
                    out.h.row_mut(i).fill(f64::NAN);
                    out.f.row_mut(i).fill(f64::NAN);
                    s.trajectories.push(None);
                }
            }
        }
        let decoded = (0..rows).filter(|i| s.trajectories[*i].is_some());
        let skip = self
            .skip_infeasible_forces
            .load(std::sync::atomic::Ordering::Relaxed);
        let good: Vec<usize> = if skip {
            let mut good = Vec::with_capacity(rows);
            let mut skipped = 0u64;
            for i in decoded {
                if ftfof_moo::cv_of(out.g.row(i), out.h.row(i)) > 0.0 {
                    skipped += 1;
                    out.f.row_mut(i)[..n_prof].fill(SKIPPED_OBJECTIVE);
                    if dist_obj {
                        out.f.row_mut(i)[n_prof] = s.distances[i];
                    }
                } else {
                    good.push(i);
                }
            }
            self.infeasible_skipped
                .fetch_add(skipped, std::sync::atomic::Ordering::Relaxed);
            good
        } else {
            decoded.collect()
        };
        self.rows_evaluated
            .fetch_add(rows as u64, std::sync::atomic::Ordering::Relaxed);
        let batch: Vec<&Samples> = good.iter().map(|&i| &s.samples[i]).collect();
        let mut forces = std::mem::take(&mut s.forces);
        self.forces.predict(&batch, &mut forces)?;
        for (k, &i) in good.iter().enumerate() {
            let tr = s.trajectories[i]
                .as_ref()
                .expect("good rows have trajectories");
            // One member gives its own values exactly (mean = value, spread = 0).
            let kappa = p.uncertainty.kappa;
            let res = ensemble_objective_values(
                p,
                tr,
                &s.samples[i],
                &forces,
                k,
                &mut s.objective_row,
                &mut s.mean,
                &mut s.spread,
            )
            .map(|()| {
                for ((o, m), sd) in s.objective_row.iter_mut().zip(&s.mean).zip(&s.spread) {
                    *o = m + kappa * sd;
                }
            });
            match res {
                Ok(()) => {
                    out.f.row_mut(i)[..n_prof].copy_from_slice(&s.objective_row);
                    if dist_obj {
                        out.f.row_mut(i)[n_prof] = s.distances[i];
                    }
                }
                Err(e) => {
                    self.note_error(format_args!("objectives of a row: {e}"));
                    out.f.row_mut(i).fill(f64::NAN)
                }
            }
        }
        s.forces = forces;
        Ok(())
    }
}
